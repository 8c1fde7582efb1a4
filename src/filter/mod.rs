//! Point filters: the region of interest, statistical and radius outlier removal.

mod radius;
mod roi;
mod statistical;

pub use radius::radius_outliers;
pub use roi::{parse_roi, resolve as resolve_roi, Roi, RoiSpec};
pub use statistical::{
    mean_neighbour_distances, mean_of_nearest, neighbour_distances, sor_threshold,
    statistical_outliers, SorStats,
};

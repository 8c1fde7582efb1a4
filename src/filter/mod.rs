//! Point filters that mark points to drop: statistical and radius outlier removal.

mod radius;
mod statistical;

pub use radius::radius_outliers;
pub use statistical::{mean_neighbour_distances, sor_threshold, statistical_outliers, SorStats};

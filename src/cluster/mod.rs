//! Euclidean-distance clustering (MATLAB `pcsegdist`, PCL `EuclideanClusterExtraction`).

mod euclidean;
mod grid;
mod merge;

pub(crate) use euclidean::label_where;
pub use euclidean::{euclidean_clusters, Clusters};
pub(crate) use grid::connect;
pub use merge::UnionFind;

//! Euclidean-distance clustering (MATLAB `pcsegdist`, PCL `EuclideanClusterExtraction`).

mod euclidean;
mod merge;

pub use euclidean::{euclidean_clusters, Clusters};
pub use merge::UnionFind;

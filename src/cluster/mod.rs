//! Euclidean-distance clustering (MATLAB `pcsegdist`, PCL `EuclideanClusterExtraction`).

mod euclidean;
mod merge;

pub(crate) use euclidean::label_where;
pub use euclidean::{euclidean_clusters, Clusters};
pub use merge::UnionFind;

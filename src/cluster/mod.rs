//! Euclidean-distance clustering (MATLAB `pcsegdist`, PCL `EuclideanClusterExtraction`).

mod euclidean;
mod grid;
mod merge;

#[cfg(test)]
pub(crate) use euclidean::label_where;
pub use euclidean::{euclidean_clusters, ranked_sets, Clusters, RankedSet};
pub(crate) use grid::connect;
pub use merge::UnionFind;

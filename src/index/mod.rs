//! Spatial indexes over a set of points: kiddo's k-d tree, and zedi's own sorted grid for exact
//! k-nearest and radius queries.

mod grid;
pub mod hash;
mod kdtree;

pub use grid::KnnGrid;
pub use hash::{IntHasher, IntMap};
pub use kdtree::KdTree;

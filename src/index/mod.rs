//! Spatial indexes over a set of points.

mod kdtree;

pub use kdtree::KdTree;

//! A 3-D k-d tree over f32 points: the only file that names kiddo's types (kiddo 6: builder
//! queries, squared radii).

use std::num::NonZero;

use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// An immutable k-d tree over points given once; items are indices into that slice.
pub struct KdTree {
    tree: ImmutableKdTree<f32, 3>,
}

impl std::fmt::Debug for KdTree {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "KdTree({} points)", self.tree.size())
    }
}

impl KdTree {
    /// Builds the tree over `points` (on rayon's pool). `None` for an empty slice.
    pub fn new(points: &[[f32; 3]]) -> Option<KdTree> {
        if points.is_empty() {
            return None;
        }
        ImmutableKdTree::new_from_slice_parallel(points)
            .ok()
            .map(|tree| KdTree { tree })
    }

    /// The `k` nearest points to `p` as (squared distance, index), nearest first. A point of the
    /// set is its own nearest neighbour at distance 0.
    pub fn nearest(&self, p: &[f32; 3], k: usize) -> Vec<(f32, u32)> {
        let Some(k) = NonZero::new(k) else {
            return Vec::new();
        };
        self.tree
            .query(p)
            .nearest_n::<SquaredEuclidean<f32>>(k)
            .execute()
            .into_iter()
            .map(|r| (r.distance, r.item))
            .collect()
    }

    /// Indices of the points within `radius` of `p` (inclusive), in no particular order.
    pub fn within(&self, p: &[f32; 3], radius: f32, out: &mut Vec<u32>) {
        out.clear();
        out.extend(
            self.tree
                .query(p)
                .within::<SquaredEuclidean<f32>>(radius * radius)
                .unsorted()
                .execute()
                .into_iter()
                .map(|r| r.item),
        );
    }
}

//! Radius outlier removal: a point is an outlier when fewer than `min_neighbours` other points
//! lie within `radius` of it (PCL's `RadiusOutlierRemoval` with `setMinNeighborsInRadius`,
//! whose count includes the point itself, keeps a point when it has more than that many).

use rayon::prelude::*;

use crate::index::KdTree;

/// True where a point of `points` has fewer than `min_neighbours` others within `radius`.
pub fn radius_outliers(points: &[[f32; 3]], radius: f32, min_neighbours: usize) -> Vec<bool> {
    let Some(tree) = KdTree::new(points) else {
        return Vec::new();
    };
    points
        .par_iter()
        .map_init(Vec::new, |buf, p| {
            tree.within(p, radius, buf);
            // The point itself is in the result.
            buf.len().saturating_sub(1) < min_neighbours
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isolated_points_are_outliers() {
        let mut pts: Vec<[f32; 3]> = (0..100)
            .map(|i| [(i % 10) as f32 * 0.1, (i / 10) as f32 * 0.1, 0.0])
            .collect();
        pts.push([5.0, 5.0, 5.0]);
        pts.push([5.05, 5.0, 5.0]);
        // Grid points have ≥ 2 neighbours within 0.1 (corners have exactly 2).
        let out = radius_outliers(&pts, 0.1001, 2);
        assert_eq!(out.iter().filter(|&&o| o).count(), 2);
        assert!(out[100] && out[101]);
        // With one neighbour required, the isolated pair keeps each other.
        assert_eq!(
            radius_outliers(&pts, 0.1001, 1)
                .iter()
                .filter(|&&o| o)
                .count(),
            0
        );
    }
}

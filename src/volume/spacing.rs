//! The cloud's point spacing: the median distance from a point to its nearest neighbour,
//! measured exactly inside a few small boxes around sampled points, so it costs one streaming
//! pass and bounded memory whatever the cloud's size.

use crate::index::KdTree;

/// Collects the points inside boxes around seed points.
#[derive(Debug)]
pub struct SpacingProbe {
    centres: Vec<[f64; 3]>,
    half: f64,
    cap: usize,
    points: Vec<Vec<[f32; 3]>>,
}

impl SpacingProbe {
    /// Boxes of half-side `half` around `centres`, each keeping at most `cap` points.
    pub fn new(centres: Vec<[f64; 3]>, half: f64, cap: usize) -> SpacingProbe {
        let points = vec![Vec::new(); centres.len()];
        SpacingProbe {
            centres,
            half,
            cap,
            points,
        }
    }

    /// Offers one point.
    pub fn add(&mut self, p: [f64; 3]) {
        for (c, pts) in self.centres.iter().zip(&mut self.points) {
            let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
            if d.iter().all(|v| v.abs() <= self.half) && pts.len() < self.cap {
                pts.push([d[0] as f32, d[1] as f32, d[2] as f32]);
            }
        }
    }

    /// Median distance to the nearest other position, over the points in the inner half of
    /// each box (their neighbours are all in the box), or `None` with fewer than 20 such points.
    pub fn finish(self) -> Option<f64> {
        let inner = (self.half / 2.0) as f32;
        let mut d: Vec<f32> = Vec::new();
        for pts in &self.points {
            let Some(tree) = KdTree::new(pts) else {
                continue;
            };
            // The nearest point at a distance: duplicates (a mesh's shared vertices, a merged
            // scan) would make the spacing 0.
            for p in pts.iter().filter(|p| p.iter().all(|v| v.abs() <= inner)) {
                if let Some((d2, _)) = tree.nearest(p, 8).into_iter().find(|(d2, _)| *d2 > 0.0) {
                    d.push(d2.sqrt());
                }
            }
        }
        if d.len() < 20 {
            return None;
        }
        let mid = d.len() / 2;
        d.select_nth_unstable_by(mid, f32::total_cmp);
        Some(f64::from(d[mid]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_grid_has_its_pitch() {
        let mut probe = SpacingProbe::new(vec![[5.0, 5.0, 0.0]], 1.0, 100_000);
        for i in 0..200 {
            for j in 0..200 {
                probe.add([i as f64 * 0.05, j as f64 * 0.05, 0.0]);
            }
        }
        let d = probe.finish().unwrap();
        assert!((d - 0.05).abs() < 1e-4, "{d}");
    }

    #[test]
    fn duplicates_do_not_make_the_spacing_zero() {
        let mut probe = SpacingProbe::new(vec![[5.0, 5.0, 0.0]], 1.0, 100_000);
        for i in 0..200 {
            for j in 0..200 {
                for _ in 0..3 {
                    probe.add([i as f64 * 0.05, j as f64 * 0.05, 0.0]);
                }
            }
        }
        let d = probe.finish().unwrap();
        assert!((d - 0.05).abs() < 1e-4, "{d}");
    }
}

//! Statistical outlier removal, PCL's definition (`StatisticalOutlierRemoval`):
//!
//! - d̄ᵢ = mean distance from point i to its k nearest neighbours, the point itself excluded
//!   (k + 1 are searched and the first, at distance 0, skipped);
//! - μ = mean of the d̄ᵢ, σ = their sample standard deviation (n − 1);
//! - point i is an outlier when d̄ᵢ > μ + std_ratio · σ.
//!
//! Open3D's `remove_statistical_outlier(k + 1, r)` is the same test up to the boundary (< vs ≤) and
//! its treatment of exact duplicates. The two passes are separate functions so that a tiled run
//! can compute d̄ per tile, merge the sums, then threshold.

use crate::index::KnnGrid;

/// μ and σ of the mean neighbour distances. The sums are kept in fixed point (units of 2⁻⁴⁰,
/// each value rounded once), so they are exact and do not depend on the order values arrive
/// in: tiles of any size, in memory or spilled, give the same threshold to the last bit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SorStats {
    /// Values seen.
    pub n: u64,
    /// Σ d̄, in units of 2⁻⁴⁰.
    pub sum: i128,
    /// Σ d̄², in units of 2⁻⁴⁰.
    pub sum_sq: i128,
}

/// 2⁴⁰.
const FIXED: f64 = (1u64 << 40) as f64;

impl SorStats {
    /// Adds values.
    pub fn add(&mut self, d: &[f32]) {
        for &v in d {
            let v = f64::from(v);
            self.n += 1;
            // Saturating conversions: d̄ beyond 2²⁰ m (squares beyond 2⁴⁰) are not clouds.
            self.sum += (v * FIXED).round() as i128;
            self.sum_sq += (v * v * FIXED).round() as i128;
        }
    }

    /// Joins another tile's statistics.
    pub fn merge(&mut self, o: &SorStats) {
        self.n += o.n;
        self.sum += o.sum;
        self.sum_sq += o.sum_sq;
    }

    /// Mean and sample standard deviation (PCL's formula: √((Σd² − (Σd)²/n)/(n − 1))).
    pub fn mean_sd(&self) -> (f64, f64) {
        if self.n == 0 {
            return (0.0, 0.0);
        }
        let n = self.n as f64;
        let (sum, sum_sq) = (self.sum as f64 / FIXED, self.sum_sq as f64 / FIXED);
        let mean = sum / n;
        let var = if self.n > 1 {
            ((sum_sq - sum * sum / n) / (n - 1.0)).max(0.0)
        } else {
            0.0
        };
        (mean, var.sqrt())
    }
}

/// d̄ for the points `queries` (indices into the grid's points), in parallel. With fewer than
/// k + 1 points in the set, the mean is over all the others; a lone point gets 0.
pub fn mean_neighbour_distances(
    grid: &KnnGrid,
    points: &[[f32; 3]],
    queries: &[u32],
    k: usize,
) -> Vec<f32> {
    neighbour_distances(grid, points, queries, k)
        .into_iter()
        .map(|(d, _, _)| d)
        .collect()
}

/// Per query: d̄, the distance to the k-th neighbour, and how many neighbours were found (less
/// than k when the set is small): what a tiled caller needs to prove its answer exact. `points`
/// are those the grid was built on. Queries are answered column by column in the grid's order
/// (neighbouring queries share one sorted block of points, [`KnnGrid::nearest_of_members`])
/// and returned in the order given.
pub fn neighbour_distances(
    grid: &KnnGrid,
    points: &[[f32; 3]],
    queries: &[u32],
    k: usize,
) -> Vec<(f32, f32, usize)> {
    // The usual call asks for the first points (a tile's core): no table to look up then.
    let prefix = queries.iter().enumerate().all(|(s, &i)| s == i as usize);
    let mut slot = Vec::new();
    if !prefix {
        slot = vec![u32::MAX; points.len()];
        for (s, &i) in queries.iter().enumerate() {
            slot[i as usize] = s as u32;
        }
    }
    let n = queries.len() as u32;
    let slot_of = |i: u32| if prefix { i } else { slot[i as usize] };
    let found = grid.nearest_of_members(
        k + 1,
        |i| {
            if prefix {
                i < n
            } else {
                slot[i as usize] != u32::MAX
            }
        },
        mean_of_nearest,
    );
    let mut out = vec![(0.0, 0.0, 0); queries.len()];
    for (i, v) in found {
        out[slot_of(i) as usize] = v;
    }
    out
}

/// From the squared distances to the k + 1 nearest of a point of the set (itself first, at 0),
/// ascending: d̄ over the others, the k-th distance, and how many others there were.
pub fn mean_of_nearest(nn: &[f32]) -> (f32, f32, usize) {
    // The nearest is the point itself (or an exact duplicate: the same distance, 0).
    let others = &nn[1.min(nn.len())..];
    if others.is_empty() {
        return (0.0, 0.0, 0);
    }
    let s: f64 = others.iter().map(|d2| f64::from(*d2).sqrt()).sum();
    let last = others.last().map_or(0.0, |x| x.sqrt());
    ((s / others.len() as f64) as f32, last, others.len())
}

/// The outlier threshold μ + std_ratio · σ.
pub fn sor_threshold(stats: &SorStats, std_ratio: f64) -> f64 {
    let (mean, sd) = stats.mean_sd();
    mean + std_ratio * sd
}

/// Statistical outliers of a whole point set: true where a point is an outlier.
pub fn statistical_outliers(points: &[[f32; 3]], k: usize, std_ratio: f64) -> Vec<bool> {
    let Some(grid) = KnnGrid::new(points, k + 1) else {
        return Vec::new();
    };
    let all: Vec<u32> = (0..points.len() as u32).collect();
    let d = mean_neighbour_distances(&grid, points, &all, k);
    let mut stats = SorStats::default();
    stats.add(&d);
    let t = sor_threshold(&stats, std_ratio);
    d.iter().map(|&v| f64::from(v) > t).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Brute force d̄ with all pairs.
    fn oracle(points: &[[f32; 3]], k: usize) -> Vec<f64> {
        points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mut d: Vec<f64> = points
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, q)| {
                        (0..3)
                            .map(|a| f64::from(p[a] - q[a]).powi(2))
                            .sum::<f64>()
                            .sqrt()
                    })
                    .collect();
                d.sort_by(f64::total_cmp);
                d.iter().take(k).sum::<f64>() / k.min(d.len()) as f64
            })
            .collect()
    }

    #[test]
    fn mean_distances_match_brute_force() {
        let mut rng = Rng::new(4, 2);
        let pts: Vec<[f32; 3]> = (0..500)
            .map(|_| [0, 0, 0].map(|_: i32| rng.range(-1.0, 1.0) as f32))
            .collect();
        let all: Vec<u32> = (0..500).collect();
        for k in [1, 8, 20] {
            let grid = KnnGrid::new(&pts, k + 1).unwrap();
            let got = mean_neighbour_distances(&grid, &pts, &all, k);
            for (g, w) in got.iter().zip(oracle(&pts, k)) {
                assert!(
                    (f64::from(*g) - w).abs() < 1e-5 * w.max(1e-3),
                    "k {k}: {g} vs {w}"
                );
            }
        }
    }

    #[test]
    fn planted_outliers_are_found() {
        // A dense 1 cm grid sheet and 20 isolated points well off it.
        let mut pts: Vec<[f32; 3]> = (0..2500)
            .map(|i| [(i % 50) as f32 * 0.01, (i / 50) as f32 * 0.01, 0.0])
            .collect();
        let mut rng = Rng::new(1, 1);
        for _ in 0..20 {
            pts.push([
                rng.range(-2.0, 2.0) as f32,
                rng.range(-2.0, 2.0) as f32,
                rng.range(1.0, 3.0) as f32,
            ]);
        }
        let out = statistical_outliers(&pts, 8, 1.0);
        assert!(
            out[2500..].iter().all(|&o| o),
            "every planted point is an outlier"
        );
        assert_eq!(
            out[..2500].iter().filter(|&&o| o).count(),
            0,
            "no grid point is"
        );
    }

    #[test]
    fn threshold_uses_the_sample_deviation() {
        let mut s = SorStats::default();
        s.add(&[1.0, 2.0, 3.0, 4.0]);
        let (m, sd) = s.mean_sd();
        assert_eq!(m, 2.5);
        assert!((sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        let mut a = SorStats::default();
        a.add(&[1.0, 2.0]);
        let mut b = SorStats::default();
        b.add(&[3.0, 4.0]);
        a.merge(&b);
        assert_eq!(a, s);
    }
}

//! `--auto-params`: thresholds derived from the cloud itself instead of tuned by hand (the study
//! names hand tuning an open problem).
//!
//! | parameter | rule | measured on |
//! |---|---|---|
//! | plane distance | 2.5 σ, within [0.05, 0.5] | σ = 1.4826 × MAD of the sample's residuals within 1 m of the MSAC plane (noise and ground roughness) |
//! | cluster distance | 5 × median d̄, within [0.02, 1] | d̄ = SOR's mean distance to the k nearest, every candidate (a strided sample of at most 10⁶) |
//! | SOR std ratio | the robust rule median + 3 × 1.4826 × MAD of d̄, written as mean + ratio × sd, within [0.5, 3] | d̄ of every candidate (a strided sample of at most 10⁶) |
//! | SOR k | kept (8): the threshold adapts to the spacing through d̄ | – |
//!
//! The spacing (median distance to the nearest other candidate, over about 20 000 candidates,
//! capped at 2 m) is measured and reported, but the cluster distance is not built on it: in a
//! photogrammetric cloud the nearest neighbour is often a near-duplicate (1.8 cm on the synthetic
//! scenes where d̄ is 3.5 cm). 2.5 σ keeps 98.8 % of a normal ground's residuals; 5 × d̄ bridges
//! the sampling gaps of a surface. On the synthetic scenes both land near the published values
//! (0.2 m, 0.17 m).

use serde::Serialize;

use super::tiled::Tiled;
use crate::error::Result;
use crate::fit::Plane;

/// What `--auto-params` measured and chose, with the reasons (the JSON's `auto_params`).
#[derive(Debug, Clone, Default, Serialize)]
pub struct AutoReport {
    /// Robust spread of the residuals near the ground plane, cloud units.
    pub noise_m: Option<f64>,
    /// Median nearest-neighbour distance among the candidates, cloud units.
    pub spacing_m: Option<f64>,
    /// Chosen plane distance.
    pub plane_distance_m: Option<f64>,
    /// Chosen cluster distance.
    pub cluster_distance_m: Option<f64>,
    /// Chosen SOR std ratio.
    pub sor_std_ratio: Option<f64>,
    /// SOR k (kept).
    pub sor_k: usize,
    /// One line per choice: what was measured and the rule applied.
    pub why: Vec<String>,
}

/// Median of `v` (reordered); 0 for an empty slice.
pub(crate) fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let m = v.len() / 2;
    *v.select_nth_unstable_by(m, f64::total_cmp).1
}

/// Median and 1.4826 × median absolute deviation (σ for normal data).
fn robust(v: &mut [f64]) -> (f64, f64) {
    let med = median(v);
    let mut dev: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
    (med, 1.4826 * median(&mut dev))
}

/// σ of the residuals within 1 m of `plane` (relative coordinates), or None with too few.
pub(crate) fn plane_noise(sample: &[[f64; 3]], plane: &Plane) -> Option<f64> {
    let mut e: Vec<f64> = sample
        .iter()
        .map(|q| plane.distance(*q))
        .filter(|e| e.abs() < 1.0)
        .collect();
    (e.len() >= 100).then(|| robust(&mut e).1)
}

/// Candidates sampled for the spacing: about this many.
const SPACING_SAMPLE: usize = 20_000;
/// Nearest distances are capped at this (cloud units): a spacing that wide means no surface,
/// and the cap is the halo that makes each capped distance exact across tiles.
const SPACING_CAP_M: f64 = 2.0;

/// Median distance from a candidate to its nearest other one, over about 20 000 candidates
/// chosen by their input id: the same whatever the tiling (which follows --memory, --tile and
/// the threads; the fullest tile's points, measured before, changed with them).
pub(crate) fn spacing(tiled: &Tiled, batch: usize) -> Result<Option<f64>> {
    let step = (tiled.len() / SPACING_SAMPLE).max(1) as u32;
    let mut d = tiled.nearest_capped(|id| id.is_multiple_of(step), SPACING_CAP_M, batch)?;
    Ok((d.len() >= 10).then(|| median(&mut d)))
}

/// Median of a strided sample of at most 10⁶ of `d`.
pub(crate) fn median_of(d: &[f32]) -> Option<f64> {
    let step = (d.len() / 1_000_000).max(1);
    let mut v: Vec<f64> = d.iter().step_by(step).map(|&x| f64::from(x)).collect();
    (v.len() >= 10).then(|| median(&mut v))
}

/// The std ratio that puts PCL's threshold (mean + ratio × sd) where the robust rule
/// median + 3 σ_MAD puts it.
pub(crate) fn std_ratio(d: &[f32], mean: f64, sd: f64) -> Option<f64> {
    let step = (d.len() / 1_000_000).max(1);
    let mut v: Vec<f64> = d.iter().step_by(step).map(|&x| f64::from(x)).collect();
    if v.len() < 10 || sd <= 0.0 {
        return None;
    }
    let (med, s) = robust(&mut v);
    Some(((med + 3.0 * s - mean) / sd).clamp(0.5, 3.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn robust_spread_of_a_normal_sample() {
        let mut r = Rng::new(3, 1);
        let mut v: Vec<f64> = (0..20_001).map(|_| 0.02 * r.normal() + 5.0).collect();
        let (m, s) = robust(&mut v);
        assert!((m - 5.0).abs() < 1e-3, "{m}");
        assert!((s - 0.02).abs() < 1e-3, "{s}");
    }

    #[test]
    fn noise_of_a_plane_with_clutter() {
        let mut r = Rng::new(5, 2);
        // 2 cm noise on z = 0, and 30 % clutter well above.
        let sample: Vec<[f64; 3]> = (0..10_000)
            .map(|i| {
                let z = if i % 10 < 3 {
                    r.range(2.0, 20.0)
                } else {
                    0.02 * r.normal()
                };
                [r.range(0.0, 50.0), r.range(0.0, 50.0), z]
            })
            .collect();
        let plane = Plane {
            normal: [0.0, 0.0, 1.0],
            offset: 0.0,
        };
        let s = plane_noise(&sample, &plane).unwrap();
        assert!((s - 0.02).abs() < 0.003, "{s}");
    }

    /// d̄ ≈ 1 ± 0.1, with a share `every` of outliers at [lo, hi].
    fn distances(every: usize, lo: f64, hi: f64) -> (Vec<f32>, f64, f64) {
        let mut r = Rng::new(7, 3);
        let d: Vec<f32> = (0..20_000)
            .map(|i| {
                if i % every == 0 {
                    r.range(lo, hi) as f32
                } else {
                    (1.0 + 0.1 * r.normal()) as f32
                }
            })
            .collect();
        let n = d.len() as f64;
        let mean = d.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
        let var = d
            .iter()
            .map(|&x| (f64::from(x) - mean).powi(2))
            .sum::<f64>()
            / (n - 1.0);
        (d, mean, var.sqrt())
    }

    #[test]
    fn ratio_puts_the_threshold_at_the_robust_rule() {
        // 2 % outliers at 2–3: mean and sd are inflated, the robust rule (1.3) is not.
        let (d, mean, sd) = distances(50, 2.0, 3.0);
        let ratio = std_ratio(&d, mean, sd).unwrap();
        assert!(ratio > 0.5 && ratio < 3.0, "{ratio}");
        let limit = mean + ratio * sd;
        assert!((limit - 1.3).abs() < 0.02, "limit {limit}");
        // Heavy far outliers would put it below the mean: held at 0.5.
        let (d, mean, sd) = distances(20, 5.0, 10.0);
        assert_eq!(std_ratio(&d, mean, sd), Some(0.5));
        assert_eq!(std_ratio(&d[..5], mean, sd), None);
    }
}

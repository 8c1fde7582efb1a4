//! MSAC plane fitting (Torr & Zisserman, CVIU 78, 2000), as MATLAB's `pcfitplane` does it, plus a
//! least-squares refit on the inliers (ours: MATLAB returns the best sampled plane).
//!
//! - A hypothesis is the plane through 3 distinct random points; near-degenerate triples, and
//!   planes whose normal is more than `max_angle_deg` from the reference, are skipped and do not
//!   count as trials (at most 10 × `max_trials` skips).
//! - Cost: Σ min(|distance|, T) with T = `max_distance` (MATLAB's absolute-distance form of the
//!   truncated cost); a hypothesis is kept when its cost is lower than the best so far.
//! - After each improvement the trial budget shrinks to ⌈log(1 − p) / log(1 − w³)⌉, w the inlier
//!   fraction of the best plane and p the confidence.
//! - Inliers: |distance| < T. The refit replaces the plane by the least-squares plane of its
//!   inliers, then re-selects them, `refits` times, as long as the angle constraint still holds.

use rayon::prelude::*;

use super::plane::{least_squares_plane, Plane};
use crate::rng::Rng;

/// Parameters of a plane fit, with MATLAB's defaults where it has them.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MsacParams {
    /// Largest distance of an inlier from the plane, metres (MATLAB: required; the published
    /// method used 0.2).
    pub max_distance: f64,
    /// Direction the normal must be near, if any ([0, 0, 1]: the ground).
    pub reference: Option<[f64; 3]>,
    /// Largest angle between normal and reference, degrees (MATLAB default 5).
    pub max_angle_deg: f64,
    /// Confidence that the best plane was sampled, percent (MATLAB default 99).
    pub confidence: f64,
    /// Most hypotheses tried (MATLAB default 1000).
    pub max_trials: usize,
    /// Least-squares refits on the inliers (0: MATLAB's result).
    pub refits: usize,
    /// Seed of the random sampling.
    pub seed: u64,
}

impl Default for MsacParams {
    fn default() -> Self {
        MsacParams {
            max_distance: 0.2,
            reference: Some([0.0, 0.0, 1.0]),
            max_angle_deg: 5.0,
            confidence: 99.0,
            max_trials: 1000,
            refits: 2,
            seed: 1,
        }
    }
}

/// A fitted plane and how well it fits.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneFit {
    /// The plane, normal oriented towards the reference (or upwards without one).
    pub plane: Plane,
    /// Points within `max_distance`.
    pub inliers: usize,
    /// Root mean square distance of the inliers.
    pub rms: f64,
    /// Hypotheses evaluated.
    pub trials: usize,
}

/// Fits a plane to `points` (which should be near the origin for precision: pass coordinates
/// relative to the cloud). `None` when no admissible plane exists (fewer than 3 points, all
/// collinear, or none within the angle constraint).
pub fn fit_plane_msac(points: &[[f64; 3]], p: &MsacParams) -> Option<PlaneFit> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    let t = p.max_distance;
    let max_angle = p.max_angle_deg.to_radians();
    let admissible = |pl: &Plane| p.reference.is_none_or(|r| pl.angle_to(r) < max_angle);
    let cost = |pl: &Plane| -> f64 {
        points
            .par_iter()
            .map(|&q| pl.distance(q).abs().min(t))
            .sum()
    };
    let count = |pl: &Plane| {
        points
            .par_iter()
            .filter(|&&q| pl.distance(q).abs() < t)
            .count()
    };

    let mut rng = Rng::new(p.seed, 0x6d73_6163);
    let mut best: Option<(Plane, f64)> = None;
    let mut budget = p.max_trials;
    let (mut trials, mut skips) = (0usize, 0usize);
    while trials < budget && skips < 10 * p.max_trials {
        let i = (rng.f64() * n as f64) as usize % n;
        let j = (rng.f64() * n as f64) as usize % n;
        let k = (rng.f64() * n as f64) as usize % n;
        let plane = (i != j && j != k && i != k)
            .then(|| through(points[i], points[j], points[k]))
            .flatten();
        let Some(plane) = plane.filter(admissible) else {
            skips += 1;
            continue;
        };
        trials += 1;
        let c = cost(&plane);
        if best.as_ref().is_none_or(|b| c < b.1) {
            let w = count(&plane) as f64 / n as f64;
            best = Some((plane, c));
            let w3 = w * w * w;
            if w3 > f64::EPSILON {
                let need = ((1.0 - p.confidence / 100.0).log10() / (1.0 - w3).log10()).ceil();
                if need.is_finite() && need >= 0.0 {
                    budget = budget.min(need as usize);
                }
            }
        }
    }
    let (mut plane, _) = best?;
    for _ in 0..p.refits {
        let inliers = points
            .iter()
            .copied()
            .filter(|&q| plane.distance(q).abs() < t);
        match least_squares_plane(inliers) {
            Some(refit) if admissible(&refit) => plane = refit,
            _ => break,
        }
    }
    let plane = plane.oriented(p.reference.unwrap_or([0.0, 0.0, 1.0]));
    let (inliers, sq) = points
        .par_iter()
        .map(|&q| plane.distance(q))
        .filter(|e| e.abs() < t)
        .fold(|| (0usize, 0.0f64), |(n, s), e| (n + 1, s + e * e))
        .reduce(|| (0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    Some(PlaneFit {
        plane,
        inliers,
        rms: if inliers > 0 {
            (sq / inliers as f64).sqrt()
        } else {
            0.0
        },
        trials,
    })
}

/// The plane through three points, `None` when they are (nearly) collinear.
fn through(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> Option<Plane> {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let len2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    let scale =
        (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if len2 <= f64::EPSILON * scale || len2 == 0.0 {
        return None;
    }
    let len = len2.sqrt();
    let normal = n.map(|x| x / len);
    Some(Plane {
        normal,
        offset: -(normal[0] * a[0] + normal[1] * a[1] + normal[2] * a[2]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` points: a fraction `inlier` on z = 0.03x − 0.02y + 1 (±1 cm), the rest uniform clutter
    /// in a 20 m box; plus `wall` points on the vertical plane x = 5.
    fn scene(n: usize, inlier: f64, wall: usize, seed: u64) -> Vec<[f64; 3]> {
        let mut r = Rng::new(seed, 3);
        let mut pts: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let (x, y) = (r.range(-10.0, 10.0), r.range(-10.0, 10.0));
                if (i as f64) < inlier * n as f64 {
                    [x, y, 0.03 * x - 0.02 * y + 1.0 + 0.01 * r.normal()]
                } else {
                    [x, y, r.range(-10.0, 10.0)]
                }
            })
            .collect();
        pts.extend((0..wall).map(|_| {
            [
                5.0 + 0.01 * r.normal(),
                r.range(-10.0, 10.0),
                r.range(-10.0, 10.0),
            ]
        }));
        pts
    }

    fn true_normal() -> [f64; 3] {
        let n = (0.03f64 * 0.03 + 0.02 * 0.02 + 1.0).sqrt();
        [-0.03 / n, 0.02 / n, 1.0 / n]
    }

    #[test]
    fn planted_plane_with_60_percent_outliers_is_found() {
        for seed in 1..6 {
            let pts = scene(20_000, 0.4, 0, seed);
            let fit = fit_plane_msac(
                &pts,
                &MsacParams {
                    seed,
                    ..MsacParams::default()
                },
            )
            .unwrap();
            let angle = fit.plane.angle_to(true_normal()).to_degrees();
            assert!(angle < 0.1, "seed {seed}: {angle}°");
            // At x = y = 0 the plane passes z = 1.
            let z0 = -fit.plane.offset / fit.plane.normal[2];
            assert!((z0 - 1.0).abs() < 0.005, "seed {seed}: {z0}");
            assert!(fit.plane.normal[2] > 0.0, "normal points up");
            // 8000 on the plane, plus the clutter within ±0.2 m of it (≈ 2% of 12000).
            assert!((8000..8600).contains(&fit.inliers), "{}", fit.inliers);
            assert!(fit.rms < 0.05);
        }
    }

    #[test]
    fn the_angle_constraint_rejects_a_larger_wall() {
        let pts = scene(6000, 0.5, 8000, 2);
        let fit = fit_plane_msac(&pts, &MsacParams::default()).unwrap();
        assert!(fit.plane.angle_to(true_normal()).to_degrees() < 0.2);
        let free = fit_plane_msac(
            &pts,
            &MsacParams {
                reference: None,
                ..MsacParams::default()
            },
        )
        .unwrap();
        assert!(
            free.plane.angle_to([1.0, 0.0, 0.0]).to_degrees() < 1.0,
            "without a reference the wall wins"
        );
    }

    #[test]
    fn no_plane_is_a_none() {
        assert!(fit_plane_msac(&[[0.0; 3], [1.0, 0.0, 0.0]], &MsacParams::default()).is_none());
        let line: Vec<[f64; 3]> = (0..100).map(|i| [i as f64, 0.0, 0.0]).collect();
        assert!(fit_plane_msac(&line, &MsacParams::default()).is_none());
        // Only vertical structure: nothing within 5° of vertical normals.
        let wall: Vec<[f64; 3]> = scene(0, 0.0, 500, 1);
        assert!(fit_plane_msac(&wall, &MsacParams::default()).is_none());
    }

    #[test]
    fn least_squares_plane_is_exact_on_exact_points() {
        let pts: Vec<[f64; 3]> = (0..50)
            .map(|i| {
                let (x, y) = ((i % 7) as f64, (i / 7) as f64);
                [x, y, 0.5 * x - 0.25 * y + 2.0]
            })
            .collect();
        let p = least_squares_plane(pts.iter().copied())
            .unwrap()
            .oriented([0.0, 0.0, 1.0]);
        for q in &pts {
            assert!(p.distance(*q).abs() < 1e-9);
        }
    }
}

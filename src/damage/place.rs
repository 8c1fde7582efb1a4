//! Placing the reference profile on the measured monument: the base on the ground plane, the
//! centre and the rotation (yaw) from the lowest intact tier.
//!
//! - **Yaw**: the edges of the convex hull of the tier's outline, each voting with its length for
//!   its direction modulo the shape's symmetry (90° for a square, 45° for an octagon); the vote
//!   is a circular mean of `n·φ`, so a few cut edges of a damaged corner barely move it.
//! - **Centre**: for each face direction, the midpoint between the outline's extreme
//!   projections (1st and 99th percentiles); the centre is the least-squares point of those
//!   midpoints. A corner broken off leaves every face's extreme in place.
//! - **Base**: the ground plane's height under the centre; the two are refined twice.

use serde::Serialize;

use crate::fit::Plane;
use crate::profile::{Profile, Shape};
use crate::volume::hull::convex_hull;
use crate::volume::Measured;

/// What the user fixed (each `None` is fitted).
#[derive(Debug, Clone, Copy, Default)]
pub struct Overrides {
    /// Base height, absolute.
    pub base_z: Option<f64>,
    /// Centre, absolute.
    pub center: Option<[f64; 2]>,
    /// Yaw, degrees.
    pub yaw_deg: Option<f64>,
}

/// Where the reference stands.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Placement {
    /// Base centre, absolute.
    pub center: [f64; 2],
    /// Base height, absolute.
    pub base_z: f64,
    /// Rotation of the faces from the x axis, degrees, in [0, 360/n) for n-fold symmetry.
    pub yaw_deg: f64,
    /// Each of centre, base and yaw: "fitted" or "given".
    pub how: PlacementHow,
    /// Heights (above the base) of the band the fit used.
    pub fit_band_m: [f64; 2],
    /// RMS of measured − reference half-widths along the face directions in that band.
    pub width_residual_m: f64,
}

/// How each part of the placement was obtained.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PlacementHow {
    /// Centre.
    pub center: &'static str,
    /// Base.
    pub base_z: &'static str,
    /// Yaw.
    pub yaw_deg: &'static str,
}

fn how(given: bool) -> &'static str {
    if given {
        "given"
    } else {
        "fitted"
    }
}

/// Rotational symmetry order of a shape's section (0: any rotation).
pub fn symmetry(shape: Shape) -> usize {
    match shape {
        Shape::Square => 4,
        Shape::Octagon => 8,
        Shape::Circle => 0,
    }
}

/// Height of `plane` at (x, y), or `None` for a vertical plane.
pub fn plane_height(plane: &Plane, x: f64, y: f64) -> Option<f64> {
    let n = plane.normal;
    (n[2].abs() > 1e-9).then(|| -(n[0] * x + n[1] * y + plane.offset) / n[2])
}

/// Places `profile` on `m`. `guard` is the height above the base below which the outline is
/// not trusted (ground removal cuts it).
pub fn place(
    m: &Measured,
    profile: &Profile,
    plane: Option<&Plane>,
    over: &Overrides,
    guard: f64,
) -> Placement {
    let b = &m.bounds;
    let mut center = over
        .center
        .unwrap_or([(b.min[0] + b.max[0]) / 2.0, (b.min[1] + b.max[1]) / 2.0]);
    let base_at = |c: [f64; 2]| {
        over.base_z
            .or_else(|| plane.and_then(|p| plane_height(p, c[0], c[1])))
            .unwrap_or(b.min[2])
    };
    let mut base_z = base_at(center);
    let first = &profile.tiers[0];
    let n = symmetry(first.shape);
    let top = first.to_m;
    // The band: above the guard, below the tier's top by a slab; at least two slabs.
    let slab = m.voxels.lattice.slice;
    let lo = guard.min(top - 3.0 * slab).max(0.0);
    let hi = (top - slab).max(lo + 2.0 * slab);
    let mut yaw = over.yaw_deg.unwrap_or(0.0);
    let mut residual = f64::NAN;
    for _ in 0..3 {
        let pts = outline_points(m, base_z + lo, base_z + hi);
        if pts.len() < 8 {
            break;
        }
        if over.yaw_deg.is_none() && n > 0 {
            yaw = fit_yaw(&pts, n, m.voxels.lattice.cell);
        }
        let extents = face_extents(&pts, n, yaw);
        if over.center.is_none() {
            center = least_squares_centre(&extents);
        }
        base_z = base_at(center);
        let half = |h: f64| first.width_at(h) / 2.0;
        let want = half((lo + hi) / 2.0);
        residual = (extents
            .iter()
            .map(|(u, a, z)| {
                let c = center[0] * u[0] + center[1] * u[1];
                ((z - c - want).powi(2) + (c - a - want).powi(2)) / 2.0
            })
            .sum::<f64>()
            / extents.len() as f64)
            .sqrt();
    }
    let period = if n > 0 { 360.0 / n as f64 } else { 360.0 };
    Placement {
        center,
        base_z,
        yaw_deg: yaw.rem_euclid(period),
        how: PlacementHow {
            center: how(over.center.is_some()),
            base_z: how(over.base_z.is_some()),
            yaw_deg: how(over.yaw_deg.is_some() || n == 0),
        },
        fit_band_m: [lo, hi],
        width_residual_m: residual,
    }
}

/// Mean positions of the occupied voxels between heights `z0` and `z1`.
fn outline_points(m: &Measured, z0: f64, z1: f64) -> Vec<[f64; 2]> {
    let l = m.voxels.lattice;
    let mut out = Vec::new();
    for k in 0..l.nz {
        let (zb, zt) = (l.bottom(k), l.bottom(k) + l.slice);
        if zb < z0 || zt > z1 {
            continue;
        }
        out.extend(m.voxels.slab(k).iter().map(|v| l.mean_xy(v)));
    }
    out
}

/// Yaw (degrees) of an outline with `n`-fold symmetry, from its hull edges, each weighted by
/// the outline points within `near` of it. An edge across a gap (a base hidden over 90–150° of
/// azimuth, a broken corner) carries none: weighted by its length, the edge across a hidden
/// corner turned a small bulbous stupa's plinth 2.6° and 3.6° (two scenes with holes at
/// 150 000 points).
fn fit_yaw(pts: &[[f64; 2]], n: usize, near: f64) -> f64 {
    let hull = convex_hull(pts);
    let (mut sx, mut sy) = (0.0, 0.0);
    for i in 0..hull.len() {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy);
        if len == 0.0 {
            continue;
        }
        let along = |p: &[f64; 2]| ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len;
        let off = |p: &[f64; 2]| ((p[0] - a[0]) * dy - (p[1] - a[1]) * dx).abs() / len;
        let support = pts
            .iter()
            .filter(|p| off(p) <= near && (0.0..len).contains(&along(p)))
            .count() as f64;
        let phi = dy.atan2(dx) * n as f64;
        sx += support * phi.cos();
        sy += support * phi.sin();
    }
    sy.atan2(sx).to_degrees() / n as f64
}

/// Unit directions of the faces' normals (half of them: opposite faces share one), or 8
/// directions for a circle.
fn face_directions(n: usize, yaw_deg: f64) -> Vec<[f64; 2]> {
    let count = if n == 0 { 8 } else { n / 2 };
    let step = 180.0 / count as f64;
    (0..count)
        .map(|j| {
            let a = (yaw_deg + j as f64 * step).to_radians();
            [a.cos(), a.sin()]
        })
        .collect()
}

/// Each face direction with the outline's 1st and 99th percentile projections on it.
fn face_extents(pts: &[[f64; 2]], n: usize, yaw_deg: f64) -> Vec<([f64; 2], f64, f64)> {
    face_directions(n, yaw_deg)
        .into_iter()
        .map(|u| {
            let mut p: Vec<f64> = pts.iter().map(|q| q[0] * u[0] + q[1] * u[1]).collect();
            let (a, z) = quantiles(&mut p, 0.01, 0.99);
            (u, a, z)
        })
        .collect()
}

/// The `lo` and `hi` quantiles of `v` (nearest rank; sorts `v`), or zeros when it is empty.
pub(crate) fn quantiles(v: &mut [f64], lo: f64, hi: f64) -> (f64, f64) {
    if v.is_empty() {
        return (0.0, 0.0);
    }
    v.sort_unstable_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(lo), at(hi))
}

/// The point c minimising Σ (c·u − (a + z)/2)².
fn least_squares_centre(extents: &[([f64; 2], f64, f64)]) -> [f64; 2] {
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (u, a, z) in extents {
        let mid = (a + z) / 2.0;
        a11 += u[0] * u[0];
        a12 += u[0] * u[1];
        a22 += u[1] * u[1];
        b1 += u[0] * mid;
        b2 += u[1] * mid;
    }
    let det = a11 * a22 - a12 * a12;
    [(b1 * a22 - b2 * a12) / det, (a11 * b2 - a12 * b1) / det]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(c: [f64; 2], half: f64, yaw_deg: f64) -> Vec<[f64; 2]> {
        let (s, co) = yaw_deg.to_radians().sin_cos();
        let mut pts = Vec::new();
        for t in 0..400 {
            let u = -half + 2.0 * half * t as f64 / 399.0;
            for (x, y) in [(u, -half), (u, half), (-half, u), (half, u)] {
                // A corner broken off: no points near (+half, +half).
                if x > 0.6 * half && y > 0.6 * half {
                    continue;
                }
                pts.push([c[0] + co * x - s * y, c[1] + s * x + co * y]);
            }
        }
        pts
    }

    #[test]
    fn yaw_and_centre_of_a_damaged_square() {
        let pts = square([10.0, -4.0], 5.0, 33.0);
        let yaw = fit_yaw(&pts, 4, 0.1);
        assert!((yaw - 33.0).abs() < 0.5, "yaw {yaw}");
        let c = least_squares_centre(&face_extents(&pts, 4, yaw));
        assert!(
            (c[0] - 10.0).abs() < 0.1 && (c[1] + 4.0).abs() < 0.1,
            "{c:?}"
        );
    }

    /// A square whose points are missing over 120° of azimuth round its centre (a base hidden
    /// on one side): the hull edge across the gap carries no points and does not turn the yaw.
    #[test]
    fn yaw_of_a_square_hidden_on_one_side() {
        let (c, yaw) = ([3.0, 7.0], 21.0);
        let pts: Vec<[f64; 2]> = square(c, 5.0, yaw)
            .into_iter()
            .filter(|p| {
                let a = (p[1] - c[1])
                    .atan2(p[0] - c[0])
                    .to_degrees()
                    .rem_euclid(360.0);
                !(100.0..220.0).contains(&a)
            })
            .collect();
        let fitted = fit_yaw(&pts, 4, 0.1);
        assert!((fitted - yaw).abs() < 0.5, "yaw {fitted}");
    }
}

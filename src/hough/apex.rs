//! The apex: the point nearest, in least squares, to the lines along a spire's flanks.
//!
//! For lines a_i + t·d_i (|d_i| = 1) with weights w_i the point x minimising
//! Σ w_i ‖P_i (x − a_i)‖², P_i = I − d_i d_iᵀ, solves the 3×3 system (Σ w_i P_i) x = Σ w_i P_i a_i.
//! The matrix is singular exactly when all lines are parallel; its smallest eigenvalue measures
//! how well the lines pin the point down, and is checked before solving. For two lines the
//! answer is the midpoint of their closest approach.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::fit::robust_sigma;
use super::Line;

/// The closest approach of the lines p1 + t·u and p2 + s·v: the midpoint of the two closest
/// points and the gap between them. Parallel lines (no unique answer) give the midpoint between
/// p1 and its foot on the second line.
pub fn closest_point_two_lines(
    p1: [f64; 3],
    u: [f64; 3],
    p2: [f64; 3],
    v: [f64; 3],
) -> ([f64; 3], f64) {
    let dot = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    let w = [p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]];
    let (a, b, c, d, e) = (dot(u, u), dot(u, v), dot(v, v), dot(u, w), dot(v, w));
    let den = a * c - b * b;
    let (t, s) = if den <= 1e-12 * a * c {
        (0.0, e / c)
    } else {
        ((b * e - c * d) / den, (a * e - b * d) / den)
    };
    let q1 = [0, 1, 2].map(|k| p1[k] + t * u[k]);
    let q2 = [0, 1, 2].map(|k| p2[k] + s * v[k]);
    let gap = (0..3).map(|k| (q1[k] - q2[k]).powi(2)).sum::<f64>().sqrt();
    ([0, 1, 2].map(|k| (q1[k] + q2[k]) / 2.0), gap)
}

/// The point nearest, in weighted least squares, to lines given as (point, direction, weight).
/// `None` for fewer than two lines or lines too close to parallel to meet anywhere definite
/// (the smallest eigenvalue of Σ w_i P_i below 10⁻⁶ of the largest: within ≈ 0.06° of parallel).
pub fn closest_point_lines(lines: &[([f64; 3], [f64; 3], f64)]) -> Option<[f64; 3]> {
    if lines.len() < 2 {
        return None;
    }
    let mut m = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for &(a, d, w) in lines {
        let d = Vector3::from(d).normalize();
        let p = Matrix3::identity() - d * d.transpose();
        m += w * p;
        rhs += w * (p * Vector3::from(a));
    }
    let eig = SymmetricEigen::new(m);
    let lo = eig.eigenvalues.min();
    let hi = eig.eigenvalues.max();
    if hi.is_nan() || hi <= 0.0 || lo <= 1e-6 * hi {
        return None;
    }
    let x = eig.eigenvectors
        * Matrix3::from_diagonal(&eig.eigenvalues.map(|l| 1.0 / l))
        * eig.eigenvectors.transpose()
        * rhs;
    Some([x[0], x[1], x[2]])
}

/// Distance from `x` to the line (a, d).
pub(crate) fn distance(x: [f64; 3], a: [f64; 3], d: [f64; 3]) -> f64 {
    super::fit::distance2(x, a, d).sqrt()
}

/// The apex found from candidate lines, with its fit quality.
#[derive(Debug, Clone)]
pub(crate) struct ApexFit {
    pub(crate) point: [f64; 3],
    /// Root-mean-square distance of the apex from the lines (weighted by points), m.
    pub(crate) residual_m: f64,
    /// The candidate lines used, indices into the list given.
    pub(crate) used: Vec<usize>,
}

/// Candidates for the flanks of a spire whose axis is the vertical through `axis_xy`: lines
/// within `max_tilt` radians of vertical that lean towards the axis going up by at least
/// [`MIN_LEAN_DEG`] (their upper end nearer the axis than their lower end by that slope over
/// their height, less `tol`). A vertical wall's lines are parallel to the axis and meet nothing.
pub(crate) fn candidates(lines: &[Line], axis_xy: [f64; 2], max_tilt: f64, tol: f64) -> Vec<usize> {
    let radial = |p: [f64; 3]| (p[0] - axis_xy[0]).hypot(p[1] - axis_xy[1]);
    let lean = MIN_LEAN_DEG.to_radians().tan();
    lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.b[2].clamp(-1.0, 1.0).acos() <= max_tilt)
        .filter(|(_, l)| {
            let (lo, hi) = if l.ends[0][2] <= l.ends[1][2] {
                (l.ends[0], l.ends[1])
            } else {
                (l.ends[1], l.ends[0])
            };
            let inward = radial(lo) - radial(hi);
            inward >= lean * (hi[2] - lo[2]) && inward + tol > 0.0
        })
        .map(|(i, _)| i)
        .collect()
}

/// Least lean towards the axis of a flank line, degrees: a spire's flanks lean in (7.9° on the
/// synthetic pagoda); lines leaning less are walls or noise, and lines nearly parallel to the
/// axis meet it nowhere definite.
pub(crate) const MIN_LEAN_DEG: f64 = 2.0;

/// The line reduced to its meridian plane: the plane through the axis (the vertical through
/// `axis_xy`) and the line's anchor. A spire's straight flank lines (the generators of a cone,
/// the ridges of a pyramid) lie in such planes, but on a curved flank the transform also finds
/// lines tilted sideways in the tangent plane, which hold as many points over a short band and
/// pass the axis at about the flank's radius. Removing the direction's horizontal component
/// across the meridian plane turns such a line into the generator it crosses (the tangent plane
/// meets the meridian plane in that generator). A line whose anchor is on the axis is kept.
pub(crate) fn meridian(l: &Line, axis_xy: [f64; 2]) -> Line {
    let r = [l.a[0] - axis_xy[0], l.a[1] - axis_xy[1]];
    let len = r[0].hypot(r[1]);
    if len < 1e-9 {
        return l.clone();
    }
    let t = [-r[1] / len, r[0] / len];
    let across = l.b[0] * t[0] + l.b[1] * t[1];
    let b = [l.b[0] - across * t[0], l.b[1] - across * t[1], l.b[2]];
    let n = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    Line {
        b: b.map(|c| c / n),
        ..l.clone()
    }
}

/// A flank line refitted as a generator, in its meridian plane: the straight line r(z) fitted
/// by orthogonal regression to the (horizontal distance from the axis, height) of the points of
/// `pts` (in the axis frame: the axis is the vertical through the origin) in the sector of
/// ±[`SECTOR`] around the line's azimuth whose distance from the axis is within the tolerance
/// of the line's (`dx`, or more on a noisier flank), over the stretch of the flank that follows
/// the line (see [`follow`]), leaving out the spire's tip; `band_z` is the apex band's foot and
/// `top` the structure's highest point. `None` for a line on the axis or when fewer than
/// `min_points` points remain.
///
/// Why refit: fitting the points within dx of the line in 3-D centres the fit on the points'
/// centroid, and on a curved flank those points curve away from the line towards the axis: the
/// fit lies inside the flank by about dx²/(6r) at radius r. On a thin spire that lowers the apex
/// by this offset / tan of the flank's angle (seven times, at 7.9°), a few centimetres, growing
/// towards the tip. Distances from the axis have no such offset: on a solid of revolution every
/// point of a sector lies at the flank's radius, whatever its azimuth.
///
/// Why a sector of ±22.5°: the apex's error is set by the number of points that fix each line.
/// A sector as wide as the tolerance (±dx/r, the first choice) held 7 points per 0.3 m of a
/// spire at 2 M scene points, too few to follow the flank down (see [`follow`]), and the apex was
/// 0.4–9.7 cm off over eight seeds; at ±22.5° 0.2–1.7 cm over sixteen. On a solid of revolution
/// (a cone, a bell, the usual finial) every point of the sector is at the flank's radius, so a
/// wide sector adds points, not bias. On a square pyramid it does not: the radius varies across
/// the sector (up to 1.41× at a corner), the points within the tolerance of the line are a
/// subset that changes with height, and the apex is 2–10 cm off intact and −2.2…+0.6 % of the
/// height (or not found) broken (`cargo run --release --example apex-shapes`).
///
/// Why without the tip: where the spire is thinner than a few tolerances its points are few and
/// noisy against its radius; only points more than h = 3·dx / tan(tilt) below the apex estimate
/// `apex`, and more than 2·dx below the highest point of `pts` (a broken spire's fracture
/// surface), are used.
pub(crate) fn refit(
    pts: &[[f64; 3]],
    l: &Line,
    apex: [f64; 3],
    dx: f64,
    band_z: f64,
    top: f64,
    min_points: usize,
) -> Option<Line> {
    let e = [l.a[0], l.a[1]];
    let ra = e[0].hypot(e[1]);
    if ra < dx || l.b[2] <= 1e-9 {
        return None;
    }
    let u = [e[0] / ra, e[1] / ra];
    let slope = (l.b[0] * u[0] + l.b[1] * u[1]) / l.b[2]; // dr/dz along the line
    let tilt = l.b[2].clamp(-1.0, 1.0).acos();
    let h = if tilt > 1e-3 {
        3.0 * dx / tilt.tan()
    } else {
        f64::INFINITY
    };
    // Also below the band's top by two tolerances: a broken spire's top is a fracture surface,
    // whose rim points sit inside the flank's radius and would bend the fit towards the axis.
    let below = (apex[2] - h).min(top - 2.0 * dx);
    let cos_sector = SECTOR.cos();
    // (r, z) of the sector's points, highest first.
    let mut sector: Vec<[f64; 2]> = pts
        .iter()
        .filter_map(|p| {
            let q = [p[0], p[1]];
            let r = q[0].hypot(q[1]);
            let in_sector = r > 0.0 && (q[0] * u[0] + q[1] * u[1]) >= cos_sector * r;
            (p[2] <= below && in_sector).then_some([r, p[2]])
        })
        .collect();
    sector.sort_unstable_by(|p, q| q[1].total_cmp(&p[1]));
    let start = RzLine {
        r: ra,
        z: l.a[2],
        dr: slope,
        dz: 1.0,
    };
    let step = ((top - band_z) / 8.0).max(2.0 * dx);
    let (fitted, rz) = follow(&sector, start, band_z, step, dx)?;
    if rz.len() < min_points.max(2) {
        return None;
    }
    let RzLine {
        r: rm,
        z: zm,
        dr,
        dz,
    } = fitted;
    let b = [dr * u[0], dr * u[1], dz];
    let a = [rm * u[0], rm * u[1], zm];
    let (z0, z1) = rz
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v[1]), hi.max(v[1]))
        });
    let at = |z: f64| [0, 1, 2].map(|k| a[k] + (z - zm) / dz * b[k]);
    Some(Line {
        npoints: rz.len(),
        a,
        b,
        ends: [at(z0), at(z1)],
    })
}

/// Half-width of the sector of azimuths around a flank line whose points refit it, radians.
const SECTOR: f64 = std::f64::consts::PI / 8.0;

/// A line in a meridian plane: through (r, z), direction (dr, dz) with dz > 0.
#[derive(Debug, Clone, Copy)]
struct RzLine {
    r: f64,
    z: f64,
    dr: f64,
    dz: f64,
}

impl RzLine {
    /// Horizontal distance of (r, z) from the line.
    fn off(&self, p: [f64; 2]) -> f64 {
        (p[0] - (self.r + (p[1] - self.z) * self.dr / self.dz)).abs()
    }

    /// Orthogonal regression in the (r, z) plane: the centroid and the principal direction.
    /// `None` for fewer than two points or a horizontal fit.
    fn fit(pts: &[[f64; 2]]) -> Option<RzLine> {
        if pts.len() < 2 {
            return None;
        }
        let n = pts.len() as f64;
        let r = pts.iter().map(|v| v[0]).sum::<f64>() / n;
        let z = pts.iter().map(|v| v[1]).sum::<f64>() / n;
        let (mut srr, mut szz, mut srz) = (0.0, 0.0, 0.0);
        for v in pts {
            let (a, b) = (v[0] - r, v[1] - z);
            srr += a * a;
            szz += b * b;
            srz += a * b;
        }
        let theta = 0.5 * (2.0 * srz).atan2(srr - szz);
        let (mut dr, mut dz) = (theta.cos(), theta.sin());
        if dz < 0.0 {
            (dr, dz) = (-dr, -dz);
        }
        (dz > 1e-9).then_some(RzLine { r, z, dr, dz })
    }
}

/// Share of a slab's points near a line (within [`NEAR`] tolerances) that must be on it (within
/// one) for the slab to count as flank. With noise of σ ≤ tol/2.5 across the flank 99 % of its
/// points are on the line; a ring or a ledge adds points near the line but off it, and a tier of
/// another slope has none near it.
const ON_SHARE: f64 = 0.8;
/// How far from the line, in tolerances, a point counts as a witness of where the flank is.
const NEAR: f64 = 4.0;
/// The tolerance follows the flank's noise: 2.5 robust standard deviations of the distances of
/// the points near the line, but never below dx nor above [`NEAR`] × dx.
const NOISE_TOLERANCES: f64 = 2.5;

/// Follows a flank line down the flank. The points of `sector` ((r, z), highest first) above
/// the apex band's foot `band_z` within the tolerance of `start` are fitted first (the band's
/// transform found the line there); then slabs of `step` below are taken one at a time. A slab
/// whose points near the line are at least [`ON_SHARE`] on it is flank: its points on the line
/// are added. A slab with points near the line but fewer on it (a ring, a ledge) is skipped; two
/// skipped in a row, or a slab with no point near the line (a tier of another slope, the end of
/// the flank), end the walk. After each step the line is refitted to all the points so far and
/// the tolerance re-estimated from their noise. Returns the last fit and the points it was
/// fitted to; `None` when nothing was on the line.
///
/// Why: the apex band is a tenth of the height, and of a tall spire only its top is in it; the
/// apex's error is set by how many points, over how long a stretch, fix each flank line (on the
/// synthetic pagoda the band holds 2.4 m of a 9 m cone, ≈ 350 points at 2 M scene points). A
/// straight flank goes on below the band; following it, refitting as it goes so that a small
/// error of the band's slope does not lead it off the flank, adds its points, and a ring below
/// the band is stepped over. A tolerance from the measured noise keeps a noisier scan on its
/// flank (at 4 cm of noise and dx = 4 cm a fixed tolerance of dx stalled in the band).
fn follow(
    sector: &[[f64; 2]],
    start: RzLine,
    band_z: f64,
    step: f64,
    dx: f64,
) -> Option<(RzLine, Vec<[f64; 2]>)> {
    let mut line = start;
    let mut tol = dx;
    let split = sector.partition_point(|p| p[1] >= band_z);
    let mut near_all: Vec<[f64; 2]> = sector[..split]
        .iter()
        .copied()
        .filter(|p| start.off(*p) <= NEAR * tol)
        .collect();
    let mut on: Vec<[f64; 2]> = Vec::new();
    // Fit the points so far, re-estimate the noise from all the points near the line.
    let mut refit = |line: &mut RzLine, tol: &mut f64, near_all: &[[f64; 2]]| -> Option<()> {
        for _ in 0..2 {
            on = near_all
                .iter()
                .copied()
                .filter(|p| line.off(*p) <= *tol)
                .collect();
            *line = RzLine::fit(&on)?;
            let mut offs: Vec<f64> = near_all.iter().map(|p| line.off(*p)).collect();
            *tol = (NOISE_TOLERANCES * robust_sigma(&mut offs)).clamp(dx, NEAR * dx);
        }
        Some(())
    };
    refit(&mut line, &mut tol, &near_all)?;
    let mut rest = &sector[split..];
    let mut bottom = band_z;
    let mut skipped = 0;
    while !rest.is_empty() {
        let n = rest.partition_point(|p| p[1] >= bottom - step);
        let slab = &rest[..n];
        rest = &rest[n..];
        bottom -= step;
        let near: Vec<[f64; 2]> = slab
            .iter()
            .copied()
            .filter(|p| line.off(*p) <= NEAR * tol)
            .collect();
        if near.is_empty() {
            break;
        }
        let slab_on = near.iter().filter(|p| line.off(**p) <= tol).count();
        if (slab_on as f64) < ON_SHARE * near.len() as f64 {
            skipped += 1;
            if skipped >= 2 {
                break;
            }
            continue;
        }
        skipped = 0;
        near_all.extend(near);
        refit(&mut line, &mut tol, &near_all)?;
    }
    let on: Vec<[f64; 2]> = near_all
        .iter()
        .copied()
        .filter(|p| line.off(*p) <= tol)
        .collect();
    Some((RzLine::fit(&on)?, on))
}

/// The apex of the `chosen` lines: weighted least squares (weight = the line's points), then a
/// few rounds of iteratively reweighted least squares (weight / max(distance, `delta`)), which
/// lowers the pull of a stray line without a hard threshold.
pub(crate) fn fit(lines: &[Line], chosen: &[usize], delta: f64) -> Option<ApexFit> {
    let mut w: Vec<f64> = chosen.iter().map(|&i| lines[i].npoints as f64).collect();
    let system = |w: &[f64]| -> Vec<([f64; 3], [f64; 3], f64)> {
        chosen
            .iter()
            .zip(w)
            .map(|(&i, &w)| (lines[i].a, lines[i].b, w))
            .collect()
    };
    let mut x = closest_point_lines(&system(&w))?;
    for _ in 0..10 {
        w = chosen
            .iter()
            .map(|&i| {
                let l = &lines[i];
                l.npoints as f64 / distance(x, l.a, l.b).max(delta)
            })
            .collect();
        x = closest_point_lines(&system(&w))?;
    }
    let (mut num, mut den) = (0.0, 0.0);
    for &i in chosen {
        let l = &lines[i];
        num += l.npoints as f64 * distance(x, l.a, l.b).powi(2);
        den += l.npoints as f64;
    }
    Some(ApexFit {
        point: x,
        residual_m: (num / den).sqrt(),
        used: chosen.to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_skew_lines_meet_at_the_midpoint_of_their_common_perpendicular() {
        // x axis at z = 0 and the y axis shifted to z = 2: closest points (0,0,0) and (0,0,2).
        let (m, gap) = closest_point_two_lines(
            [5.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, -3.0, 2.0],
            [0.0, 2.0, 0.0],
        );
        assert!((gap - 2.0).abs() < 1e-12);
        for (k, want) in [0.0, 0.0, 1.0].iter().enumerate() {
            assert!((m[k] - want).abs() < 1e-12, "{m:?}");
        }
        // The N-line solution agrees with the two-line one.
        let x = closest_point_lines(&[
            ([5.0, 0.0, 0.0], [1.0, 0.0, 0.0], 1.0),
            ([0.0, -3.0, 2.0], [0.0, 1.0, 0.0], 1.0),
        ])
        .unwrap();
        for k in 0..3 {
            assert!((x[k] - m[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn parallel_lines_have_no_apex() {
        let (_, gap) =
            closest_point_two_lines([0.0; 3], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
        assert!((gap - 1.0).abs() < 1e-12);
        assert!(closest_point_lines(&[
            ([0.0; 3], [0.0, 0.0, 1.0], 1.0),
            ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 1.0),
        ])
        .is_none());
    }

    /// Gaussian noise of deviation `sigma`, deterministic (an LCG and Box–Muller).
    fn noise(seed: &mut u64, sigma: f64) -> f64 {
        let mut u = || {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((*seed >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        sigma * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }

    /// A meridian of a spire, highest first: a flank r = 0.1·(10 − z) from z = 4 up to 9.5, on a
    /// drum top (a ring at z = 4 from r = 0.6 to 1.5) over a wall r = 1.5 below; `extra` adds
    /// more (r, z) before the noise of deviation `sigma` across the surface.
    fn meridian(sigma: f64, extra: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let mut seed = 7;
        let mut pts = Vec::new();
        for i in 0..600 {
            let z = 4.0 + 5.5 * i as f64 / 600.0;
            pts.push([0.1 * (10.0 - z) + noise(&mut seed, sigma), z]);
        }
        for i in 0..300 {
            let t = i as f64 / 300.0;
            pts.push([0.6 + 0.9 * t, 4.0 + noise(&mut seed, sigma)]);
            pts.push([1.5 + noise(&mut seed, sigma), 4.0 * t]);
        }
        pts.extend_from_slice(extra);
        pts.sort_unstable_by(|p, q| q[1].total_cmp(&p[1]));
        pts
    }

    /// A rough start, as the band's transform gives it: 5 % too steep, 1 cm out.
    const START: RzLine = RzLine {
        r: 0.21,
        z: 8.0,
        dr: -0.105,
        dz: 1.0,
    };

    /// Checks that the line meets r = 0 at the apex, z = 10, within `within`.
    fn assert_apex(l: &RzLine, within: f64) {
        let z = l.z - l.r * l.dz / l.dr;
        assert!((z - 10.0).abs() < within, "apex {z}");
    }

    fn lowest(on: &[[f64; 2]]) -> f64 {
        on.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn a_flank_is_followed_down_to_where_it_ends_and_not_into_the_ring() {
        let pts = meridian(0.01, &[]);
        let (line, on) = follow(&pts, START, 7.5, 0.3, 0.04).unwrap();
        let low = lowest(&on);
        assert!(low > 3.9 && low < 4.35, "followed down to {low}");
        assert!(on.iter().all(|p| p[1] > 4.05 || p[0] < 0.64), "ring taken");
        assert_apex(&line, 0.01);
    }

    #[test]
    fn a_ledge_on_the_flank_is_skipped_not_fitted() {
        // A ring 8 cm deep at z = 7: its top (r from the flank out 8 cm) and its face.
        let ledge: Vec<[f64; 2]> = (0..120)
            .map(|i| {
                let t = i as f64 / 120.0;
                if i % 2 == 0 {
                    [0.3 + 0.08 * t, 7.0]
                } else {
                    [0.38, 7.0 - 0.1 * t]
                }
            })
            .collect();
        let pts = meridian(0.01, &ledge);
        let (line, on) = follow(&pts, START, 7.5, 0.3, 0.04).unwrap();
        assert!(lowest(&on) < 4.35, "stopped at {}", lowest(&on));
        let taken = on
            .iter()
            .filter(|p| (p[1] - 7.0).abs() < 0.11 && p[0] > 0.33)
            .count();
        assert!(taken <= 3, "{taken} ledge points fitted");
        assert_apex(&line, 0.01);
    }

    #[test]
    fn a_flank_that_flares_ends_the_walk_where_its_slope_changes() {
        // Below z = 6 the flank flares out: r = 0.4 + 0.3·(6 − z); the straight part is above.
        let mut seed = 3;
        let pts: Vec<[f64; 2]> = {
            let mut v: Vec<[f64; 2]> = (0..800)
                .map(|i| {
                    let z = 3.0 + 6.5 * i as f64 / 800.0;
                    let r = if z >= 6.0 {
                        0.1 * (10.0 - z)
                    } else {
                        0.4 + 0.3 * (6.0 - z)
                    };
                    [r + noise(&mut seed, 0.01), z]
                })
                .collect();
            v.sort_unstable_by(|p, q| q[1].total_cmp(&p[1]));
            v
        };
        let (line, on) = follow(&pts, START, 7.5, 0.3, 0.04).unwrap();
        let low = lowest(&on);
        assert!(low > 5.6 && low < 6.35, "followed down to {low}");
        assert_apex(&line, 0.02);
    }

    #[test]
    fn the_tolerance_follows_the_noise() {
        // 4 cm of noise against dx = 4 cm: a fixed tolerance of dx loses a third of the flank's
        // points and stalls; the measured one keeps walking.
        let pts = meridian(0.04, &[]);
        let (line, on) = follow(&pts, START, 7.5, 0.3, 0.04).unwrap();
        assert!(lowest(&on) < 4.6, "stopped at {}", lowest(&on));
        assert!(on.len() > 450, "{} points", on.len());
        assert_apex(&line, 0.05);
    }

    #[test]
    fn a_line_beside_the_flank_finds_nothing_to_follow() {
        // 50 cm outside the flank: no point within four tolerances anywhere.
        let pts = meridian(0.01, &[]);
        let start = RzLine { r: 0.7, ..START };
        assert!(follow(&pts, start, 7.5, 0.3, 0.04).is_none());
    }
}

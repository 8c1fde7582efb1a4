//! The apex: the point nearest, in least squares, to the lines along a spire's flanks.
//!
//! For lines a_i + t·d_i (|d_i| = 1) with weights w_i the point x minimising
//! Σ w_i ‖P_i (x − a_i)‖², P_i = I − d_i d_iᵀ, solves the 3×3 system (Σ w_i P_i) x = Σ w_i P_i a_i.
//! The matrix is singular exactly when all lines are parallel; its smallest eigenvalue measures
//! how well the lines pin the point down, and is checked before solving. For two lines the
//! answer is the midpoint of their closest approach.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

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
/// within `max_tilt` radians of vertical that lean towards the axis going up (their upper end no
/// farther from the axis than their lower end, within `tol`).
pub(crate) fn candidates(lines: &[Line], axis_xy: [f64; 2], max_tilt: f64, tol: f64) -> Vec<usize> {
    let radial = |p: [f64; 3]| (p[0] - axis_xy[0]).hypot(p[1] - axis_xy[1]);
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
            radial(hi) <= radial(lo) + tol
        })
        .map(|(i, _)| i)
        .collect()
}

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
/// `pts` in the sector of ±[`SECTOR`] around the line's azimuth whose distance from the axis is
/// within `dx` of the line's, over the stretch of the flank that follows the line (see
/// [`follow`]), leaving out the spire's tip. `None` for a line on the axis or when fewer than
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
/// 0.4–9.7 cm off over eight seeds; at ±22.5° 0.3–1.7 cm. Any spire whose flanks meet at its apex
/// (a cone, a pyramid, a fluted spire) has r = k(φ)·(z_apex − z) on every meridian, so the points
/// of a wide sector still scatter about a line through r = 0 at the apex: a wide sector adds
/// points, not bias.
///
/// Why without the tip: where the spire is thinner than a few tolerances its points are few and
/// noisy against its radius; only points more than h = 3·dx / tan(tilt) below the apex estimate
/// `apex`, and more than 2·dx below the highest point of `pts` (a broken spire's fracture
/// surface), are used.
pub(crate) fn refit(
    pts: &[[f64; 3]],
    l: &Line,
    apex: [f64; 3],
    axis_xy: [f64; 2],
    dx: f64,
    band_z: f64,
    min_points: usize,
) -> Option<Line> {
    let e = [l.a[0] - axis_xy[0], l.a[1] - axis_xy[1]];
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
    let top = pts.iter().map(|p| p[2]).fold(f64::NEG_INFINITY, f64::max);
    let below = (apex[2] - h).min(top - 2.0 * dx);
    let cos_sector = SECTOR.cos();
    // (r, z) of the sector's points, highest first.
    let mut sector: Vec<[f64; 2]> = pts
        .iter()
        .filter_map(|p| {
            let q = [p[0] - axis_xy[0], p[1] - axis_xy[1]];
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
    let a = [axis_xy[0] + rm * u[0], axis_xy[1] + rm * u[1], zm];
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
/// one) for the flank to be followed into the slab. With noise of σ ≤ dx/2 across the flank,
/// 95 % of its points are on the line; a ring or a tier's top where the flank ends adds points
/// near the line but off it, and a tier of another slope has none near it.
const ON_SHARE: f64 = 0.8;
/// How far from the line, in tolerances, a point counts as a witness of where the flank is.
const NEAR: f64 = 4.0;

/// Follows a flank line down the flank: starting with the points of `sector` ((r, z), highest
/// first) above the apex band's foot `band_z` that are on `start` (within `dx`), fits them, and
/// takes the next slab of `step` below while at least [`ON_SHARE`] of its points near the fitted
/// line are on it, refitting after each slab. Returns the last fit and the points it was fitted
/// to.
///
/// Why: the apex band is a tenth of the height, and of a tall spire only its top is in it; the
/// apex's error is set by how many points, over how long a stretch, fix each flank line (on the
/// synthetic pagoda the band holds 2.4 m of a 9 m cone, ≈ 350 points at 2 M scene points). A
/// straight flank goes on below the band; following it, refitting as it goes so that a small
/// error of the band's slope does not lead it off the flank, adds its points and stops where
/// a ring, a terrace or a flank of another slope begins.
fn follow(
    sector: &[[f64; 2]],
    start: RzLine,
    band_z: f64,
    step: f64,
    dx: f64,
) -> Option<(RzLine, Vec<[f64; 2]>)> {
    let split = sector.partition_point(|p| p[1] >= band_z);
    let mut on: Vec<[f64; 2]> = sector[..split]
        .iter()
        .copied()
        .filter(|p| start.off(*p) <= dx)
        .collect();
    let mut line = RzLine::fit(&on)?;
    let mut rest = &sector[split..];
    let mut bottom = band_z;
    loop {
        let n = rest.partition_point(|p| p[1] >= bottom - step);
        let (slab, below) = rest.split_at(n);
        let near = slab.iter().filter(|p| line.off(**p) <= NEAR * dx).count();
        let slab_on: Vec<[f64; 2]> = slab
            .iter()
            .copied()
            .filter(|p| line.off(*p) <= dx)
            .collect();
        if below.is_empty() || near == 0 || (slab_on.len() as f64) < ON_SHARE * near as f64 {
            break;
        }
        on.extend(slab_on);
        line = RzLine::fit(&on)?;
        // The refitted line decides which of the points so far are on it.
        on.retain(|p| line.off(*p) <= dx);
        rest = below;
        bottom -= step;
    }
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

    /// A meridian of a spire: a flank r = 0.1·(10 − z) from z = 4 up, on a drum top (a ring at
    /// z = 4 from r = 0.6 to 1.5) over a wall r = 1.5 below; the points jitter by ±1 cm.
    fn meridian_points() -> Vec<[f64; 2]> {
        let jitter = |i: usize| 0.01 * (((i * 7919) % 21) as f64 / 10.0 - 1.0);
        let mut pts = Vec::new();
        for i in 0..600 {
            let z = 4.0 + 5.5 * i as f64 / 600.0;
            pts.push([0.1 * (10.0 - z) + jitter(i), z]);
        }
        for i in 0..300 {
            pts.push([0.6 + 0.9 * i as f64 / 300.0, 4.0 + jitter(i + 1) / 2.0]);
            pts.push([1.5 + jitter(i + 2), 4.0 * i as f64 / 300.0]);
        }
        pts.sort_unstable_by(|p, q| q[1].total_cmp(&p[1]));
        pts
    }

    #[test]
    fn a_flank_is_followed_down_to_where_it_ends_and_not_into_the_ring() {
        let pts = meridian_points();
        // Start from a rough line fitted in the top 2 m (band foot 7.5): 5 % steep.
        let start = RzLine {
            r: 0.2,
            z: 8.0,
            dr: -0.105,
            dz: 1.0,
        };
        let (line, on) = follow(&pts, start, 7.5, 0.3, 0.04).unwrap();
        let lowest = on.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        assert!(lowest > 3.9 && lowest < 4.35, "followed down to {lowest}");
        // No ring point (r > 0.62 at z ≈ 4) is taken.
        assert!(on.iter().all(|p| p[1] > 4.05 || p[0] < 0.64), "ring taken");
        // The line meets r = 0 at the apex, z = 10, within a centimetre.
        let apex_z = line.z - line.r * line.dz / line.dr;
        assert!((apex_z - 10.0).abs() < 0.01, "apex {apex_z}");
    }

    #[test]
    fn a_line_that_misses_the_flank_is_not_followed() {
        let pts = meridian_points();
        // 20 cm outside the flank: nothing near it on the way down.
        let start = RzLine {
            r: 0.4,
            z: 8.0,
            dr: -0.1,
            dz: 1.0,
        };
        assert!(follow(&pts, start, 7.5, 0.3, 0.04).is_none());
    }
}

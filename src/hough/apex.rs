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

/// A flank line refitted as a generator: the least-squares line of the points of `pts` within
/// `dx` of `l`, reduced to its meridian plane ([`meridian`]), leaving out the spire's tip.
///
/// Why refit: a line the transform found tilted sideways on a curved flank holds points that
/// curve away from it towards the axis, so its centroid lies a little inside the flank; reduced
/// to the meridian plane it is parallel to the generator but inside it, and meets the axis low
/// (by the offset / tan of the flank's angle, seven times the offset on a thin spire). The points
/// near the reduced line are the generator's own, centred on the flank. Why without the tip:
/// where the spire's radius falls below a few tolerances the tube around one flank line holds
/// the whole spire, whose points pull the fit towards the axis; so only points more than
/// h = 3·dx / tan(tilt) below the apex estimate `apex` are used. `None` when fewer than
/// `min_points` remain.
pub(crate) fn refit(
    pts: &[[f64; 3]],
    l: &Line,
    apex: [f64; 3],
    axis_xy: [f64; 2],
    dx: f64,
    min_points: usize,
) -> Option<Line> {
    let tilt = l.b[2].clamp(-1.0, 1.0).acos();
    let h = if tilt > 1e-3 {
        3.0 * dx / tilt.tan()
    } else {
        f64::INFINITY
    };
    let below = apex[2] - h;
    let idx: Vec<u32> = (0..pts.len() as u32)
        .filter(|&i| {
            let p = pts[i as usize];
            p[2] <= below && super::fit::distance2(p, l.a, l.b) <= dx * dx
        })
        .collect();
    if idx.len() < min_points.max(2) {
        return None;
    }
    let f = super::fit::fit_line(pts, &idx, l.b)?;
    Some(meridian(
        &super::transform::line(pts, &idx, &f, [0.0; 3]),
        axis_xy,
    ))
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
}

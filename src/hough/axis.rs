//! The spire's axis: the vertical through the centres of circles fitted to horizontal slabs of
//! the apex band.
//!
//! Why not the band's centroid: a drone sees one side of a spire better than another, and the
//! centroid follows the denser side. A flank line's distance from the axis sets where it meets
//! the axis, so an axis 1 cm off moves the apex of a spire leaning in at 7.9° by 7 cm (the
//! synthetic pagoda's spire; its band centroids were 0.6–1.9 cm off). A circle through a slab's
//! points has its centre where the points' distances agree, however they are spread around it.

use nalgebra::{Matrix3, Vector3};

/// The centre and radius of the circle nearest, in least squares of the distances, to `pts`:
/// Gauss–Newton from the algebraic (Kåsa) fit, dropping points more than three robust standard
/// deviations off the circle (a fracture's rim, a ring) and fitting again. `None` for fewer
/// than [`MIN_POINTS`] points or points on a line.
pub(crate) fn circle(pts: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    let mut kept: Vec<[f64; 2]> = pts.to_vec();
    let mut fit = None;
    for _ in 0..3 {
        if kept.len() < MIN_POINTS {
            break;
        }
        let Some((c, r)) = kasa(&kept).and_then(|s| geometric(&kept, s)) else {
            break;
        };
        let off = |p: &[f64; 2]| ((p[0] - c[0]).hypot(p[1] - c[1]) - r).abs();
        let mut offs: Vec<f64> = kept.iter().map(off).collect();
        offs.sort_unstable_by(f64::total_cmp);
        let limit = (3.0 * 1.4826 * offs[offs.len() / 2]).max(1e-6 * r);
        fit = Some((c, r));
        let before = kept.len();
        kept.retain(|p| off(p) <= limit);
        if kept.len() == before {
            break;
        }
    }
    fit
}

/// Fewest points a slab's circle is fitted to.
const MIN_POINTS: usize = 12;

/// The algebraic circle fit: x² + y² + D x + E y + F = 0 in least squares, in coordinates centred
/// on the points' mean for conditioning.
fn kasa(pts: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    let n = pts.len() as f64;
    let m = [
        pts.iter().map(|p| p[0]).sum::<f64>() / n,
        pts.iter().map(|p| p[1]).sum::<f64>() / n,
    ];
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for p in pts {
        let (x, y) = (p[0] - m[0], p[1] - m[1]);
        let row = Vector3::new(x, y, 1.0);
        a += row * row.transpose();
        b -= row * (x * x + y * y);
    }
    let s = a.cholesky()?.solve(&b);
    let c = [-s[0] / 2.0, -s[1] / 2.0];
    let r2 = c[0] * c[0] + c[1] * c[1] - s[2];
    (r2 > 0.0).then(|| ([c[0] + m[0], c[1] + m[1]], r2.sqrt()))
}

/// Gauss–Newton on Σ (|p − c| − R)², from `start`.
fn geometric(pts: &[[f64; 2]], start: ([f64; 2], f64)) -> Option<([f64; 2], f64)> {
    let (mut c, mut r) = start;
    for _ in 0..20 {
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        for p in pts {
            let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
            let d = dx.hypot(dy);
            if d <= 0.0 {
                continue;
            }
            let j = Vector3::new(-dx / d, -dy / d, -1.0);
            jtj += j * j.transpose();
            jtr += j * (d - r);
        }
        let step = jtj.cholesky()?.solve(&(-jtr));
        c = [c[0] + step[0], c[1] + step[1]];
        r += step[2];
        if step.norm() <= 1e-9 * r.abs().max(1.0) {
            break;
        }
    }
    (r.is_finite() && r > 0.0).then_some((c, r))
}

/// The axis through the apex band: the mean of the centres of circles fitted to `slabs` equal
/// slabs of the points between `z_lo` and `z_hi`, weighted by their points, leaving out circles
/// smaller than `min_radius` (a tip thinner than the noise has no definite centre). `None` when
/// no slab gives a circle.
pub(crate) fn axis(
    points: &[[f64; 3]],
    z_lo: f64,
    z_hi: f64,
    slabs: usize,
    min_radius: f64,
) -> Option<[f64; 2]> {
    if slabs == 0 || z_hi <= z_lo {
        return None;
    }
    let h = (z_hi - z_lo) / slabs as f64;
    let mut by_slab: Vec<Vec<[f64; 2]>> = vec![Vec::new(); slabs];
    for p in points {
        if p[2] >= z_lo && p[2] < z_hi {
            let k = (((p[2] - z_lo) / h) as usize).min(slabs - 1);
            by_slab[k].push([p[0], p[1]]);
        }
    }
    let (mut sum, mut weight) = ([0.0; 2], 0.0);
    for s in &by_slab {
        if let Some((c, r)) = circle(s) {
            if r >= min_radius {
                let w = s.len() as f64;
                sum = [sum[0] + w * c[0], sum[1] + w * c[1]];
                weight += w;
            }
        }
    }
    (weight > 0.0).then(|| [sum[0] / weight, sum[1] / weight])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on half a circle, unevenly spread, with a few stray points inside.
    #[test]
    fn circle_centre_of_an_uneven_arc_with_strays() {
        let (c, r) = ([3.0, -2.0], 0.4);
        let mut pts: Vec<[f64; 2]> = (0..90)
            .map(|i| {
                let t = (i as f64 / 90.0).powi(2) * std::f64::consts::PI; // dense at one end
                let wobble = 0.002 * ((i * 7919) % 11) as f64 / 11.0 - 0.001;
                [c[0] + (r + wobble) * t.cos(), c[1] + (r + wobble) * t.sin()]
            })
            .collect();
        pts.extend((0..4).map(|i| [c[0] + 0.05 * i as f64, c[1] + 0.1]));
        let (got, rad) = circle(&pts).unwrap();
        assert!(
            (got[0] - c[0]).abs() < 2e-3 && (got[1] - c[1]).abs() < 2e-3,
            "{got:?}"
        );
        assert!((rad - r).abs() < 2e-3, "{rad}");
        // The centroid of the same points is far off: the reason for the fit.
        let n = pts.len() as f64;
        let mx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
        assert!((mx - c[0]).abs() > 0.1);
    }

    #[test]
    fn collinear_or_too_few_points_give_no_circle() {
        let line: Vec<[f64; 2]> = (0..30).map(|i| [i as f64, 2.0 * i as f64]).collect();
        assert!(circle(&line).is_none());
        assert!(circle(&line[..5]).is_none());
    }

    #[test]
    fn axis_of_a_cone_seen_from_one_side() {
        // A cone of radius 1 − z/10 around (5, 7), sampled only over azimuths 0..π.
        let mut pts = Vec::new();
        for i in 0..4000 {
            let z = (i % 97) as f64 / 97.0 * 9.0;
            let t = (i as f64 * 0.618_034).fract() * std::f64::consts::PI;
            let r = 1.0 - z / 10.0;
            pts.push([5.0 + r * t.cos(), 7.0 + r * t.sin(), z]);
        }
        let a = axis(&pts, 0.0, 8.0, 8, 0.05).unwrap();
        // Each slab is a metre of a tapering cone, not one circle: within a millimetre.
        assert!(
            (a[0] - 5.0).abs() < 1e-3 && (a[1] - 7.0).abs() < 1e-3,
            "{a:?}"
        );
        assert!(axis(&pts, 20.0, 30.0, 8, 0.05).is_none());
    }
}

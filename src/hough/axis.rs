//! The spire's axis: the vertical through the centres of circles fitted to horizontal slabs of
//! the apex band.
//!
//! Why not the band's centroid: a drone sees one side of a spire better than another, and the
//! centroid follows the denser side. A flank line's distance from the axis sets where it meets
//! the axis, so an axis 1 cm off moves the apex of a spire leaning in at 7.9° by 7 cm (the
//! synthetic pagoda's spire; its band centroids were 0.6–1.9 cm off). A circle through a slab's
//! points has its centre where the points' distances agree, however they are spread around it.

use nalgebra::{Matrix3, Vector3};

use super::fit::robust_sigma;
use super::Line;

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
        let limit = (3.0 * robust_sigma(&mut offs)).max(1e-6 * r);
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

/// A spire's axis: the line through (c, z0) rising by `lean` horizontally per unit height. Its
/// frame ([`Axis::to_local`]) shifts each point by the axis's position at the point's height,
/// so that the axis becomes the vertical through the origin and a spire's horizontal sections
/// stay horizontal (for a lean of a few degrees the shear and a rotation differ by cos(lean),
/// 0.14 % of the radius at 3°).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Axis {
    pub(crate) z0: f64,
    pub(crate) c: [f64; 2],
    pub(crate) lean: [f64; 2],
}

impl Axis {
    /// The vertical through `c`.
    pub(crate) fn vertical(c: [f64; 2]) -> Axis {
        Axis {
            z0: 0.0,
            c,
            lean: [0.0; 2],
        }
    }

    /// The axis's position at height `z`.
    pub(crate) fn at(&self, z: f64) -> [f64; 2] {
        let t = z - self.z0;
        [self.c[0] + self.lean[0] * t, self.c[1] + self.lean[1] * t]
    }

    /// The lean from vertical, degrees.
    pub(crate) fn lean_deg(&self) -> f64 {
        self.lean[0].hypot(self.lean[1]).atan().to_degrees()
    }

    pub(crate) fn to_local(self, p: [f64; 3]) -> [f64; 3] {
        let a = self.at(p[2]);
        [p[0] - a[0], p[1] - a[1], p[2]]
    }

    pub(crate) fn to_global(self, p: [f64; 3]) -> [f64; 3] {
        let a = self.at(p[2]);
        [p[0] + a[0], p[1] + a[1], p[2]]
    }

    /// A line's image in the axis frame (`sign` 1) or back (`sign` −1).
    fn map_line(&self, l: &Line, sign: f64) -> Line {
        let map = |p: [f64; 3]| {
            if sign > 0.0 {
                self.to_local(p)
            } else {
                self.to_global(p)
            }
        };
        let b = [
            l.b[0] - sign * self.lean[0] * l.b[2],
            l.b[1] - sign * self.lean[1] * l.b[2],
            l.b[2],
        ];
        let n = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        Line {
            npoints: l.npoints,
            a: map(l.a),
            b: b.map(|c| c / n),
            ends: [map(l.ends[0]), map(l.ends[1])],
        }
    }

    pub(crate) fn line_to_local(&self, l: &Line) -> Line {
        self.map_line(l, 1.0)
    }

    pub(crate) fn line_to_global(&self, l: &Line) -> Line {
        self.map_line(l, -1.0)
    }
}

/// The axis of a spire from `slabs` equal slabs of the points between `z_lo` and `z_hi`: a circle through each slab (circles smaller than `min_radius`, whose centre
/// a tip thinner than the noise leaves indefinite, and circles wider than their slab's points'
/// box, which a flat face seen from one side can give, are left out), then the line
/// through their centres by least squares weighted by points: its position and, with `lean`, its
/// lean. Without `lean`, or with fewer than three circles, the vertical through their weighted
/// mean. `None` when no slab
/// gives a circle.
pub(crate) fn axis(
    points: &[[f64; 3]],
    z_lo: f64,
    z_hi: f64,
    slabs: usize,
    min_radius: f64,
    lean: bool,
) -> Option<Axis> {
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
    // (z, centre, weight) of each slab's circle.
    let centres: Vec<(f64, [f64; 2], f64)> = by_slab
        .iter()
        .enumerate()
        .filter_map(|(k, s)| {
            let (c, r) = circle(s)?;
            let extent = (0..2)
                .map(|a| {
                    let lo = s.iter().map(|p| p[a]).fold(f64::INFINITY, f64::min);
                    let hi = s.iter().map(|p| p[a]).fold(f64::NEG_INFINITY, f64::max);
                    (hi - lo).powi(2)
                })
                .sum::<f64>()
                .sqrt();
            (r >= min_radius && r <= extent).then_some((
                z_lo + (k as f64 + 0.5) * h,
                c,
                s.len() as f64,
            ))
        })
        .collect();
    let w: f64 = centres.iter().map(|c| c.2).sum();
    if w <= 0.0 {
        return None;
    }
    let zm = centres.iter().map(|c| c.2 * c.0).sum::<f64>() / w;
    let cm = [0, 1].map(|a| centres.iter().map(|c| c.2 * c.1[a]).sum::<f64>() / w);
    let szz: f64 = centres.iter().map(|c| c.2 * (c.0 - zm).powi(2)).sum();
    let lean = if lean && centres.len() >= 3 && szz > 0.0 {
        [0, 1].map(|a| {
            centres
                .iter()
                .map(|c| c.2 * (c.0 - zm) * (c.1[a] - cm[a]))
                .sum::<f64>()
                / szz
        })
    } else {
        [0.0; 2]
    };
    Some(Axis {
        z0: zm,
        c: cm,
        lean,
    })
}

/// The axis refined by fitting a cone to `pts` (in the frame where `start` was found): the
/// centre and lean of the axis, the cone's slope k and its apex height z_a minimising
/// Σ (|q_xy − c(z)| − k·(z_a − z))² by Gauss–Newton from (`start`, `k`, `apex_z`), refitted
/// without points more than three robust standard deviations off. `None` for fewer than
/// [`MIN_POINTS`] × 4 points or a singular system.
///
/// Why, beyond the circles: each slab's circle is fitted on its own, and on an arc seen from one
/// side a noisy circle's centre is biased (≈ noise²/radius, and from slab to slab the bias
/// changes); one cone through all the slabs' points has four parameters fewer per slab and its
/// centre is pinned by the whole stretch.
pub(crate) fn cone(pts: &[[f64; 3]], start: Axis, k: f64, apex_z: f64) -> Option<Axis> {
    use nalgebra::{SMatrix, SVector};
    let mut x = SVector::<f64, 6>::new(
        start.c[0],
        start.c[1],
        start.lean[0],
        start.lean[1],
        k,
        apex_z,
    );
    let mut kept: Vec<[f64; 3]> = pts.to_vec();
    let z0 = start.z0;
    for round in 0..12 {
        if kept.len() < 4 * MIN_POINTS {
            return None;
        }
        let mut jtj = SMatrix::<f64, 6, 6>::zeros();
        let mut jtr = SVector::<f64, 6>::zeros();
        for p in &kept {
            let t = p[2] - z0;
            let (dx, dy) = (p[0] - x[0] - x[2] * t, p[1] - x[1] - x[3] * t);
            let d = dx.hypot(dy);
            if d <= 0.0 {
                continue;
            }
            let (ux, uy) = (dx / d, dy / d);
            let e = d - x[4] * (x[5] - p[2]);
            let j = SVector::<f64, 6>::new(-ux, -uy, -ux * t, -uy * t, -(x[5] - p[2]), -x[4]);
            jtj += j * j.transpose();
            jtr += j * e;
        }
        let step = jtj.cholesky()?.solve(&(-jtr));
        x += step;
        if !x.iter().all(|v| v.is_finite()) {
            return None;
        }
        if round == 3 || round == 7 {
            let off = |p: &[f64; 3]| {
                let t = p[2] - z0;
                ((p[0] - x[0] - x[2] * t).hypot(p[1] - x[1] - x[3] * t) - x[4] * (x[5] - p[2]))
                    .abs()
            };
            let mut offs: Vec<f64> = kept.iter().map(off).collect();
            let limit = 3.0 * robust_sigma(&mut offs);
            kept.retain(|p| off(p) <= limit.max(1e-9));
        }
    }
    Some(Axis {
        z0,
        c: [x[0], x[1]],
        lean: [x[2], x[3]],
    })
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
        let a = axis(&pts, 0.0, 8.0, 8, 0.05, true).unwrap();
        // Each slab is a metre of a tapering cone, not one circle: within a millimetre.
        let c = a.at(4.0);
        assert!(
            (c[0] - 5.0).abs() < 1e-3 && (c[1] - 7.0).abs() < 1e-3,
            "{a:?}"
        );
        assert!(a.lean_deg() < 0.05, "{a:?}");
        assert!(axis(&pts, 20.0, 30.0, 8, 0.05, true).is_none());
    }

    #[test]
    fn axis_of_a_leaning_cone_and_its_frame() {
        let lean = [0.05, -0.02];
        // Full rings at 90 heights, each centred on the leaning axis.
        let mut pts = Vec::new();
        for j in 0..90 {
            let z = j as f64 * 0.1;
            let r = 1.0 - z / 10.0;
            for i in 0..60 {
                let t = i as f64 / 60.0 * std::f64::consts::TAU;
                pts.push([
                    5.0 + lean[0] * z + r * t.cos(),
                    7.0 + lean[1] * z + r * t.sin(),
                    z,
                ]);
            }
        }
        // Thin slabs: within one the sheared, tapering cone is nearly a circle.
        let a = axis(&pts, 0.0, 8.0, 32, 0.05, true).unwrap();
        let c = a.at(0.0);
        assert!(
            (c[0] - 5.0).abs() < 2e-3 && (c[1] - 7.0).abs() < 2e-3,
            "{a:?}"
        );
        assert!((a.lean[0] - lean[0]).abs() < 1e-3 && (a.lean[1] - lean[1]).abs() < 1e-3);
        // In the axis frame every point is at the cone's radius for its height.
        for p in pts.iter().take(500) {
            let q = a.to_local(*p);
            assert!((q[0].hypot(q[1]) - (1.0 - p[2] / 10.0)).abs() < 3e-3);
            let back = a.to_global(q);
            assert!((0..3).all(|k| (back[k] - p[k]).abs() < 1e-9));
        }
        // A line maps into the frame and back.
        let l = Line {
            npoints: 3,
            a: [5.5, 7.0, 2.0],
            b: [0.6, 0.0, 0.8],
            ends: [[5.2, 7.0, 1.6], [5.8, 7.0, 2.4]],
        };
        let back = a.line_to_global(&a.line_to_local(&l));
        for k in 0..3 {
            assert!((back.a[k] - l.a[k]).abs() < 1e-9 && (back.b[k] - l.b[k]).abs() < 1e-9);
        }
    }

    #[test]
    fn a_cone_seen_from_one_side_pins_the_axis_better_than_its_circles() {
        // r = 0.139·(24 − z) for z in 15..22, azimuths within ±72°, 2 cm of noise.
        let mut seed = 11u64;
        let mut u = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let k = 1.25 / 9.0;
        let pts: Vec<[f64; 3]> = (0..6000)
            .map(|_| {
                let z = 15.0 + 7.0 * u();
                let t = (u() - 0.5) * 2.0 * 72f64.to_radians();
                let n = 0.02
                    * (-2.0 * u().max(1e-12).ln()).sqrt()
                    * (std::f64::consts::TAU * u()).cos();
                let r = k * (24.0 - z) + n;
                [r * t.cos(), r * t.sin(), z]
            })
            .collect();
        let circles = axis(&pts, 15.0, 22.0, 8, 0.04, true).unwrap();
        let refined = cone(&pts, circles, k * 1.02, 23.9).unwrap();
        let off = |a: &Axis| {
            let c = a.at(24.0);
            c[0].hypot(c[1])
        };
        assert!(
            off(&refined) < 0.01 && off(&refined) < off(&circles) / 2.0,
            "at the apex the cone's axis is {:.4} m off, the circles' {:.4} m",
            off(&refined),
            off(&circles)
        );
    }
}

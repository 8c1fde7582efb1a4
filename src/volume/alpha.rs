//! Alpha-shape area of a planar point set with every hole filled — the measure of MATLAB's
//! `boundary`/`alphaShape` with `HoleThreshold` = the hull's area, as the study used it.
//!
//! The outside of the shape is what a disc of radius α can reach from far away without
//! covering a point: on the Delaunay triangulation (delaunator), it enters through hull edges
//! longer than 2α and passes between triangles across edges longer than 2α. The area is the
//! hull's minus that outside, so holes are filled. (Removing every triangle whose circumradius
//! exceeds α instead, and flooding the removed ones, leaks through the slivers a straight
//! wall's nearly collinear points make: a sampled cube's slab came out at 3 % of its area.)

use delaunator::{triangulate, Point, EMPTY};

/// Area of the α-shape of `pts` with its holes filled (0 for fewer than 3 points).
pub fn alpha_area(pts: &[[f64; 2]], alpha: f64) -> f64 {
    if pts.len() < 3 {
        return 0.0;
    }
    let points: Vec<Point> = pts.iter().map(|p| Point { x: p[0], y: p[1] }).collect();
    let t = triangulate(&points);
    let n = t.triangles.len() / 3;
    let corner = |tri: usize, k: usize| pts[t.triangles[3 * tri + k]];
    let area: Vec<f64> = (0..n)
        .map(|tri| {
            let (a, b, c) = (corner(tri, 0), corner(tri, 1), corner(tri, 2));
            ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs() / 2.0
        })
        .collect();
    // Half-edge e runs from triangles[e] to triangles[next(e)].
    let open = |e: usize| {
        let next = if e % 3 == 2 { e - 2 } else { e + 1 };
        let (p, q) = (pts[t.triangles[e]], pts[t.triangles[next]]);
        (p[0] - q[0]).hypot(p[1] - q[1]) > 2.0 * alpha
    };
    let mut exterior = vec![false; n];
    let mut stack: Vec<usize> = (0..t.triangles.len())
        .filter(|e| t.halfedges[*e] == EMPTY && open(*e))
        .map(|e| e / 3)
        .collect();
    while let Some(tri) = stack.pop() {
        if exterior[tri] {
            continue;
        }
        exterior[tri] = true;
        for e in 3 * tri..3 * tri + 3 {
            let opp = t.halfedges[e];
            if opp != EMPTY && !exterior[opp / 3] && open(e) {
                stack.push(opp / 3);
            }
        }
    }
    (0..n)
        .filter(|tri| !exterior[*tri])
        .map(|tri| area[tri])
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An annulus of points: with a small α the hole is filled, as `boundary` does; with
    /// α = ∞ it is the convex hull.
    #[test]
    fn an_annulus_is_filled() {
        let mut pts = Vec::new();
        for i in 0..200 {
            for r in [0.9, 0.95, 1.0] {
                let a = i as f64 / 200.0 * std::f64::consts::TAU;
                pts.push([r * a.cos(), r * a.sin()]);
            }
        }
        let disc = std::f64::consts::PI;
        let filled = alpha_area(&pts, 0.1);
        assert!((filled - disc).abs() / disc < 0.01, "{filled}");
        let hull = alpha_area(&pts, f64::INFINITY);
        assert!((hull - filled).abs() < 0.01, "{hull}");
        // A C shape with α small: the gap is exterior.
        let c: Vec<[f64; 2]> = pts
            .iter()
            .copied()
            .filter(|p| p[1].atan2(p[0]).abs() < 2.8)
            .collect();
        assert!(alpha_area(&c, 0.1) < 0.5 * disc);
    }
}

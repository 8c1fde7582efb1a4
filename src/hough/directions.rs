//! The direction set of the transform: the vertices of a subdivided icosahedron, one of each
//! antipodal pair (a line's direction has no sign).
//!
//! Dalitz et al. (IPOL 2017, §2.2) discretise directions this way because the vertices of a
//! subdivided icosahedron are spread almost uniformly over the sphere, unlike a grid in polar
//! angles that crowds the poles. Each subdivision splits every triangle into four through the
//! normalised edge midpoints, so `granularity` g gives 10·4^g + 2 vertices, and the half sphere
//! keeps 5·4^g + 1 of them: 6, 21, 81, 321, 1281 (the paper's default, g = 4), 5121, …

use std::collections::HashMap;

/// The largest granularity accepted: 7 gives 81 921 directions; beyond that the accumulator of
/// even a coarse transform no longer fits any sensible memory budget.
pub const MAX_GRANULARITY: u32 = 7;

/// Directions of granularity `g` (clamped to [`MAX_GRANULARITY`]) as unit vectors on the half
/// sphere: z > 0, or z = 0 and x > 0, or the single direction (0, 1, 0). Sorted as generated,
/// so the order (and hence tie-breaking in the accumulator) is fixed.
pub fn directions(g: u32) -> Vec<[f64; 3]> {
    let (vertices, _) = subdivided_icosahedron(g.min(MAX_GRANULARITY));
    // Vertices of the icosahedron and of its midpoints come out exactly symmetric, but their
    // normalisation can leave a "zero" coordinate at ±1e-17: compare against a tolerance.
    const EPS: f64 = 1e-9;
    vertices
        .into_iter()
        .filter(|v| {
            v[2] > EPS
                || (v[2].abs() <= EPS && v[0] > EPS)
                || (v[2].abs() <= EPS && v[0].abs() <= EPS && v[1] > 0.0)
        })
        .collect()
}

/// Number of directions for granularity `g`, without building them: 5·4^g + 1.
pub fn count(g: u32) -> usize {
    5 * 4usize.pow(g.min(MAX_GRANULARITY)) + 1
}

/// Vertices (unit vectors) and triangles of the icosahedron subdivided `g` times.
fn subdivided_icosahedron(g: u32) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    // The 12 vertices (0, ±1, ±φ) and their cyclic permutations. This orientation puts four
    // vertices, and later whole great-circle arcs of midpoints, on the plane z = 0, which is
    // why the half-sphere rule needs its tie-breaks.
    let mut v: Vec<[f64; 3]> = vec![
        [-1.0, phi, 0.0],
        [1.0, phi, 0.0],
        [-1.0, -phi, 0.0],
        [1.0, -phi, 0.0],
        [0.0, -1.0, phi],
        [0.0, 1.0, phi],
        [0.0, -1.0, -phi],
        [0.0, 1.0, -phi],
        [phi, 0.0, -1.0],
        [phi, 0.0, 1.0],
        [-phi, 0.0, -1.0],
        [-phi, 0.0, 1.0],
    ];
    let mut faces: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for p in &mut v {
        *p = normalise(*p);
    }
    for _ in 0..g {
        // Each edge is shared by two triangles: its midpoint must be made once.
        let mut midpoint: HashMap<(usize, usize), usize> = HashMap::new();
        let mut mid = |a: usize, b: usize, v: &mut Vec<[f64; 3]>| -> usize {
            let key = (a.min(b), a.max(b));
            *midpoint.entry(key).or_insert_with(|| {
                let (p, q) = (v[a], v[b]);
                v.push(normalise([p[0] + q[0], p[1] + q[1], p[2] + q[2]]));
                v.len() - 1
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for [a, b, c] in faces {
            let ab = mid(a, b, &mut v);
            let bc = mid(b, c, &mut v);
            let ca = mid(c, a, &mut v);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    (v, faces)
}

fn normalise(p: [f64; 3]) -> [f64; 3] {
    let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    p.map(|c| c / n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_match_the_paper() {
        for g in 0..=5 {
            let (all, faces) = subdivided_icosahedron(g);
            assert_eq!(all.len(), 10 * 4usize.pow(g) + 2);
            assert_eq!(faces.len(), 20 * 4usize.pow(g));
            assert_eq!(directions(g).len(), count(g), "granularity {g}");
        }
        assert_eq!(directions(4).len(), 1281);
    }

    #[test]
    fn half_sphere_has_no_antiparallel_pairs_and_covers_the_sphere() {
        let d = directions(3);
        let (all, _) = subdivided_icosahedron(3);
        for (i, a) in d.iter().enumerate() {
            assert!((a[0] * a[0] + a[1] * a[1] + a[2] * a[2] - 1.0).abs() < 1e-12);
            for b in &d[i + 1..] {
                let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                assert!(dot > -1.0 + 1e-9, "{a:?} and {b:?} are antiparallel");
                assert!(dot < 1.0 - 1e-9, "{a:?} repeated");
            }
        }
        // Every vertex of the full sphere is a kept direction or the negation of one.
        for v in &all {
            let near = |s: f64| {
                d.iter()
                    .any(|a| (0..3).all(|k| (a[k] - s * v[k]).abs() < 1e-9))
            };
            assert!(near(1.0) || near(-1.0), "{v:?} not represented");
        }
    }
}

//! Orthogonal least-squares lines: the line through a point set's centroid along its direction of
//! greatest scatter, which minimises the sum of squared distances from the points to the line.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// A line p = a + t·b with |b| = 1, b_z ≥ 0 (and b_x > 0 or b = (0, 1, 0) when b_z = 0), so that
/// one geometric line has one direction vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Fitted {
    pub(crate) a: [f64; 3],
    pub(crate) b: [f64; 3],
}

/// Distance of `p` from the line (a, b), squared.
#[inline]
pub(crate) fn distance2(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
    let t = d[0] * b[0] + d[1] * b[1] + d[2] * b[2];
    let r = [d[0] - t * b[0], d[1] - t * b[1], d[2] - t * b[2]];
    r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
}

/// A robust standard deviation of residuals given as their absolute values: 1.4826 × their
/// median (the normal distribution's ratio), so that up to half of them may be strays. Reorders
/// `offs`; 0 for none.
pub(crate) fn robust_sigma(offs: &mut [f64]) -> f64 {
    if offs.is_empty() {
        return 0.0;
    }
    let mid = offs.len() / 2;
    1.4826 * *offs.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// The sign convention of [`Fitted::b`].
pub(crate) fn canonical(b: [f64; 3]) -> [f64; 3] {
    let flip = b[2] < 0.0 || (b[2] == 0.0 && (b[0] < 0.0 || (b[0] == 0.0 && b[1] < 0.0)));
    if flip {
        b.map(|c| -c)
    } else {
        b
    }
}

/// The orthogonal-regression line of `pts` (indices into `all`). `None` for fewer than two
/// points. When every point coincides the direction is undefined and `fallback` is kept.
pub(crate) fn fit_line(all: &[[f64; 3]], pts: &[u32], fallback: [f64; 3]) -> Option<Fitted> {
    if pts.len() < 2 {
        return None;
    }
    let mut c = Vector3::zeros();
    for &i in pts {
        c += Vector3::from(all[i as usize]);
    }
    c /= pts.len() as f64;
    let mut m = Matrix3::zeros();
    for &i in pts {
        let d = Vector3::from(all[i as usize]) - c;
        m += d * d.transpose();
    }
    let eig = SymmetricEigen::new(m);
    // nalgebra does not sort eigenvalues.
    let (k, &largest) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .expect("invariant: a 3×3 matrix has three eigenvalues");
    let b = if largest > 0.0 {
        let v = eig.eigenvectors.column(k).normalize();
        [v[0], v[1], v[2]]
    } else {
        fallback
    };
    Some(Fitted {
        a: [c[0], c[1], c[2]],
        b: canonical(b),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_an_exact_line() {
        let b = [0.6, 0.0, 0.8];
        let pts: Vec<[f64; 3]> = (0..10)
            .map(|k| {
                let t = k as f64;
                [1.0 - t * b[0], 2.0 - t * b[1], 3.0 - t * b[2]]
            })
            .collect();
        let idx: Vec<u32> = (0..10).collect();
        let f = fit_line(&pts, &idx, [0.0, 0.0, 1.0]).unwrap();
        for (got, want) in f.b.iter().zip(b) {
            assert!((got - want).abs() < 1e-12, "{:?}", f.b);
        }
        assert!(distance2([1.0, 2.0, 3.0], f.a, f.b) < 1e-20);
    }

    #[test]
    fn identical_points_keep_the_fallback_direction() {
        let pts = vec![[1.0, 1.0, 1.0]; 5];
        let f = fit_line(&pts, &[0, 1, 2, 3, 4], [0.0, 1.0, 0.0]).unwrap();
        assert_eq!(f.b, [0.0, 1.0, 0.0]);
        assert!(fit_line(&pts, &[0], [0.0, 0.0, 1.0]).is_none());
    }
}

//! Planes, and the least-squares (orthogonal regression) plane of a point set.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// The plane `normal · p + offset = 0`, `normal` of unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: [f64; 3],
    /// Offset: the plane holds the points with `normal · p = −offset`.
    pub offset: f64,
}

impl Plane {
    /// Signed distance of `p` from the plane, positive on the normal's side.
    pub fn distance(&self, p: [f64; 3]) -> f64 {
        self.normal[0] * p[0] + self.normal[1] * p[1] + self.normal[2] * p[2] + self.offset
    }

    /// The same plane with its normal on the side of `reference` (n · r ≥ 0).
    pub fn oriented(self, reference: [f64; 3]) -> Plane {
        let dot: f64 = (0..3).map(|k| self.normal[k] * reference[k]).sum();
        if dot < 0.0 {
            Plane {
                normal: self.normal.map(|v| -v),
                offset: -self.offset,
            }
        } else {
            self
        }
    }

    /// Angle between the plane's normal and `reference`, ignoring orientation, radians.
    pub fn angle_to(&self, reference: [f64; 3]) -> f64 {
        let r = Vector3::from(reference).normalize();
        let c = (Vector3::from(self.normal).dot(&r)).clamp(-1.0, 1.0);
        let a = c.acos();
        a.min(std::f64::consts::PI - a)
    }
}

/// The plane through the centroid of `points` whose normal is the direction of least scatter
/// (the eigenvector of the smallest eigenvalue of the scatter matrix). `None` for fewer than 3
/// points or a degenerate (collinear) set.
pub fn least_squares_plane(points: impl Iterator<Item = [f64; 3]> + Clone) -> Option<Plane> {
    let (mut n, mut c) = (0usize, Vector3::zeros());
    for p in points.clone() {
        n += 1;
        c += Vector3::from(p);
    }
    if n < 3 {
        return None;
    }
    c /= n as f64;
    let mut m = Matrix3::zeros();
    for p in points {
        let d = Vector3::from(p) - c;
        m += d * d.transpose();
    }
    let eig = SymmetricEigen::new(m);
    // nalgebra does not sort eigenvalues.
    let (i, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let mut sorted: Vec<f64> = eig.eigenvalues.iter().copied().collect();
    sorted.sort_by(f64::total_cmp);
    if sorted[1] <= f64::EPSILON * sorted[2].max(f64::MIN_POSITIVE) {
        return None; // collinear: no unique plane
    }
    let normal = eig.eigenvectors.column(i).normalize();
    Some(Plane {
        normal: [normal[0], normal[1], normal[2]],
        offset: -normal.dot(&c),
    })
}

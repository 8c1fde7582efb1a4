//! Axis-aligned bounding box, accumulated chunk by chunk.

use super::PointChunk;

/// Axis-aligned bounding box in absolute coordinates. An empty box has min = +inf, max = −inf.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Smallest x, y, z.
    pub min: [f64; 3],
    /// Largest x, y, z.
    pub max: [f64; 3],
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds {
            min: [f64::INFINITY; 3],
            max: [f64::NEG_INFINITY; 3],
        }
    }
}

impl Bounds {
    /// True when no point was added.
    pub fn is_empty(&self) -> bool {
        self.min[0] > self.max[0]
    }

    /// Grows the box to hold every point of `chunk`.
    pub fn add_chunk(&mut self, chunk: &PointChunk) {
        for (axis, col) in [&chunk.x, &chunk.y, &chunk.z].into_iter().enumerate() {
            if let Some((lo, hi)) = min_max(col) {
                self.min[axis] = self.min[axis].min(chunk.origin[axis] + f64::from(lo));
                self.max[axis] = self.max[axis].max(chunk.origin[axis] + f64::from(hi));
            }
        }
    }

    /// Grows the box to hold one point.
    pub fn add_point(&mut self, p: [f64; 3]) {
        for (axis, v) in p.into_iter().enumerate() {
            self.min[axis] = self.min[axis].min(v);
            self.max[axis] = self.max[axis].max(v);
        }
    }

    /// Grows the box to hold `other`.
    pub fn merge(&mut self, other: &Bounds) {
        for a in 0..3 {
            self.min[a] = self.min[a].min(other.min[a]);
            self.max[a] = self.max[a].max(other.max[a]);
        }
    }
}

/// Minimum and maximum of a column, written as eight independent lanes so that the compiler
/// vectorises it (a single running min/max is a serial dependency chain).
fn min_max(v: &[f32]) -> Option<(f32, f32)> {
    let first = *v.first()?;
    let mut lo = [first; 8];
    let mut hi = [first; 8];
    let mut blocks = v.chunks_exact(8);
    for b in &mut blocks {
        for l in 0..8 {
            lo[l] = lo[l].min(b[l]);
            hi[l] = hi[l].max(b[l]);
        }
    }
    let mut l = lo.iter().copied().fold(first, f32::min);
    let mut h = hi.iter().copied().fold(first, f32::max);
    for &x in blocks.remainder() {
        l = l.min(x);
        h = h.max(x);
    }
    Some((l, h))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_of_chunk_match_brute_force() {
        let x: Vec<f32> = (0..37).map(|i| ((i * 7919) % 101) as f32 - 50.0).collect();
        let chunk = PointChunk {
            origin: [1000.0, 0.0, -5.0],
            y: x.iter().map(|v| v * 2.0).collect(),
            z: x.iter().map(|v| -v).collect(),
            x,
            ..Default::default()
        };
        let mut b = Bounds::default();
        assert!(b.is_empty());
        b.add_chunk(&chunk);
        let lo = chunk.x.iter().copied().fold(f32::INFINITY, f32::min) as f64;
        let hi = chunk.x.iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64;
        assert_eq!(b.min[0], 1000.0 + lo);
        assert_eq!(b.max[0], 1000.0 + hi);
        assert_eq!(b.min[2], -5.0 - hi);
        assert_eq!(b.max[1], 2.0 * hi);
    }
}

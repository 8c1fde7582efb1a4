//! The vote array of the transform: for every direction b, a square grid of anchors (x′, y′) on
//! the plane through the origin orthogonal to b.
//!
//! ```text
//!  counts: [ direction 0: n×n cells | direction 1: n×n cells | … | direction D−1 ]
//!           cell (i, j) of direction d = counts[d·n² + i·n + j]
//!           x′ = i·dx − R,  y′ = j·dx − R
//! ```
//!
//! Direction-major layout is what makes voting parallel without atomics: each rayon task owns
//! the slice of one direction (n² u32s, 16 KiB at the default n = 65, which stays in L1) and
//! streams every point through it. A u32 counter cannot overflow because a cell gets at most
//! one vote per point and the transform refuses clouds of more than `u32::MAX` points.
//!
//! The anchor coordinates use Roberts' basis of the plane ⊥ b (Dalitz et al. 2017, eq. 3, after
//! Roberts 1988): with β = 1/(1 + b_z),
//! x′ = (1 − βb_x²)p_x − βb_xb_y p_y − b_x p_z and y′ = −βb_xb_y p_x + (1 − βb_y²)p_y − b_y p_z.
//! The half sphere has b_z ≥ 0, so β ≤ 1 is always defined.

use rayon::prelude::*;

/// Cells of the anchor grid per axis for anchors within `radius` of the origin at spacing `dx`:
/// round(2R/dx) + 1, so that both −R and +R have a cell.
pub(crate) fn cells_per_axis(radius: f64, dx: f64) -> usize {
    (2.0 * radius / dx).round() as usize + 1
}

/// Bytes of the vote array for `directions` directions and `n` cells per axis.
pub(crate) fn bytes(directions: usize, n: usize) -> u64 {
    directions as u64 * (n as u64) * (n as u64) * 4
}

/// The two basis vectors (u, v) of the plane ⊥ `b`, so that x′ = u·p and y′ = v·p.
pub(crate) fn basis(b: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let beta = 1.0 / (1.0 + b[2]);
    let u = [1.0 - beta * b[0] * b[0], -beta * b[0] * b[1], -b[0]];
    let v = [-beta * b[0] * b[1], 1.0 - beta * b[1] * b[1], -b[1]];
    (u, v)
}

/// Points whose cell indices are computed together before their votes are added.
const BLOCK: usize = 256;

/// Votes of centred points for every (direction, anchor) cell.
pub(crate) struct Accumulator {
    dirs: Vec<[f64; 3]>,
    /// Per direction, (u, v) of [`basis`] in f32, for the voting loop.
    coef: Vec<[f32; 6]>,
    n: usize,
    radius: f64,
    dx: f64,
    counts: Vec<u32>,
}

/// Centred coordinates of the points that vote, as columns (the voting loop reads all three).
pub(crate) struct Columns<'a> {
    pub(crate) x: &'a [f32],
    pub(crate) y: &'a [f32],
    pub(crate) z: &'a [f32],
}

/// The best cell: a line with its vote count.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Peak {
    pub(crate) votes: u32,
    /// A point of the line (centred coordinates): its point nearest the origin.
    pub(crate) anchor: [f64; 3],
    /// Unit direction.
    pub(crate) dir: [f64; 3],
}

impl Accumulator {
    /// An empty accumulator; the caller has checked its size against the memory budget.
    pub(crate) fn new(dirs: Vec<[f64; 3]>, radius: f64, dx: f64) -> Accumulator {
        let n = cells_per_axis(radius, dx);
        let coef = dirs
            .iter()
            .map(|&b| {
                let (u, v) = basis(b);
                [u[0], u[1], u[2], v[0], v[1], v[2]].map(|c| c as f32)
            })
            .collect();
        let counts = vec![0u32; dirs.len() * n * n];
        Accumulator {
            dirs,
            coef,
            n,
            radius,
            dx,
            counts,
        }
    }

    /// Adds (`add`) or withdraws the votes of `pts` in every direction, in parallel over
    /// directions. Withdrawing repeats the very same f32 arithmetic, so each point leaves
    /// exactly the cells it voted for.
    pub(crate) fn vote(&mut self, pts: &Columns<'_>, add: bool) {
        let n = self.n;
        let (r, inv) = (self.radius as f32, (1.0 / self.dx) as f32);
        let last = (n - 1) as f32;
        // +1 or −1 in wrapping u32 arithmetic: one loop for both, no branch inside it.
        let delta: u32 = if add { 1 } else { u32::MAX };
        self.counts
            .par_chunks_mut(n * n)
            .zip(self.coef.par_iter())
            .for_each(|(cells, c)| {
                // Cell indices are computed a block at a time (a loop the compiler vectorises:
                // six multiply-adds, clamps and conversions per point), then the block's votes
                // are added; mixing the two in one loop keeps it scalar.
                let mut idx = [0u32; BLOCK];
                for ((bx, by), bz) in pts
                    .x
                    .chunks(BLOCK)
                    .zip(pts.y.chunks(BLOCK))
                    .zip(pts.z.chunks(BLOCK))
                {
                    let m = bx.len();
                    for k in 0..m {
                        let (x, y, z) = (bx[k], by[k], bz[k]);
                        let xp = c[0] * x + c[1] * y + c[2] * z;
                        let yp = c[3] * x + c[4] * y + c[5] * z;
                        // Anchors lie within R of the origin by construction; the clamp only
                        // guards against rounding at the rim.
                        let i = ((xp + r) * inv + 0.5).clamp(0.0, last) as u32;
                        let j = ((yp + r) * inv + 0.5).clamp(0.0, last) as u32;
                        idx[k] = i * n as u32 + j;
                    }
                    for &k in &idx[..m] {
                        let cell = &mut cells[k as usize];
                        *cell = cell.wrapping_add(delta);
                    }
                }
            });
    }

    /// The cell with the most votes (ties: the lowest direction, then the lowest cell, so the
    /// answer is the same for any thread count), as a line.
    pub(crate) fn peak(&self) -> Peak {
        let nn = self.n * self.n;
        let (d, cell, votes) = self
            .counts
            .par_chunks(nn)
            .enumerate()
            .map(|(d, cells)| {
                let (k, v) = cells.iter().enumerate().fold((0, 0u32), |best, (k, &v)| {
                    if v > best.1 {
                        (k, v)
                    } else {
                        best
                    }
                });
                (d, k, v)
            })
            .reduce(
                || (usize::MAX, 0, 0),
                |a, b| {
                    if b.2 > a.2 || (b.2 == a.2 && b.0 < a.0) {
                        b
                    } else {
                        a
                    }
                },
            );
        let d = d.min(self.dirs.len() - 1);
        let (i, j) = (cell / self.n, cell % self.n);
        let (xp, yp) = (
            i as f64 * self.dx - self.radius,
            j as f64 * self.dx - self.radius,
        );
        let (u, v) = basis(self.dirs[d]);
        Peak {
            votes,
            anchor: [0, 1, 2].map(|k| xp * u[k] + yp * v[k]),
            dir: self.dirs[d],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hough::directions::directions;

    #[test]
    fn basis_is_orthonormal_and_orthogonal_to_b() {
        for b in directions(3) {
            let (u, v) = basis(b);
            let dot = |p: [f64; 3], q: [f64; 3]| p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
            assert!((dot(u, u) - 1.0).abs() < 1e-12 && (dot(v, v) - 1.0).abs() < 1e-12);
            assert!(dot(u, v).abs() < 1e-12 && dot(u, b).abs() < 1e-12 && dot(v, b).abs() < 1e-12);
        }
    }

    #[test]
    fn points_on_a_line_peak_at_that_line_and_withdrawal_empties_the_array() {
        let dirs = directions(2);
        let b = dirs[17];
        let a = [0.4, -0.3, 0.2];
        let pts: Vec<[f32; 3]> = (0..50)
            .map(|k| {
                let t = -2.0 + 0.08 * k as f64;
                [0, 1, 2].map(|c| (a[c] + t * b[c]) as f32)
            })
            .collect();
        let col = |c: usize| pts.iter().map(|p| p[c]).collect::<Vec<f32>>();
        let (x, y, z) = (col(0), col(1), col(2));
        let cols = Columns {
            x: &x,
            y: &y,
            z: &z,
        };
        let mut acc = Accumulator::new(dirs, 3.0, 0.1);
        acc.vote(&cols, true);
        let p = acc.peak();
        assert_eq!(p.votes, 50);
        assert_eq!(p.dir, b);
        // The anchor is the line's point nearest the origin, within a cell.
        let t: f64 = (0..3).map(|c| -a[c] * b[c]).sum();
        let nearest = [0, 1, 2].map(|c| a[c] + t * b[c]);
        let err: f64 = (0..3).map(|c| (nearest[c] - p.anchor[c]).powi(2)).sum();
        assert!(err.sqrt() < 0.1, "anchor {:?} vs {nearest:?}", p.anchor);
        acc.vote(&cols, false);
        assert!(acc.counts.iter().all(|&c| c == 0));
    }
}

//! Per-voxel statistics on a 2-D grid of square columns ("voxels" of unbounded height) in the
//! cloud's own coordinates, gathered in one streaming pass. Later stages read density and height
//! above ground from them, and the tiling reads point counts.
//!
//! ```text
//!  y ▲  ┌────┬────┬────┐   cell (i, j) covers x in [x0 + i·s, x0 + (i+1)·s), same for y;
//!    │  │    │    │    │   stats per cell: n, Σz, Σz², min z, max z (z relative to z0)
//!    │  ├────┼────┼────┤
//!    └──┴────┴────┴────┴─> x
//! ```

use serde::Serialize;

use crate::cloud::{Bounds, PointChunk};

/// Statistics of one grid column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellStats {
    /// Points.
    pub count: u32,
    /// Σ z (relative to the grid's z0).
    pub sum: f64,
    /// Σ z².
    pub sum_sq: f64,
    /// Lowest z (relative).
    pub min: f32,
    /// Highest z (relative).
    pub max: f32,
}

impl Default for CellStats {
    fn default() -> Self {
        CellStats {
            count: 0,
            sum: 0.0,
            sum_sq: 0.0,
            min: f32::INFINITY,
            max: f32::NEG_INFINITY,
        }
    }
}

impl CellStats {
    /// Mean z (relative), or NaN for an empty cell.
    pub fn mean(&self) -> f64 {
        self.sum / f64::from(self.count)
    }

    /// Standard deviation of z (population), 0 for fewer than two points.
    pub fn sd(&self) -> f64 {
        if self.count < 2 {
            return 0.0;
        }
        let n = f64::from(self.count);
        ((self.sum_sq - self.sum * self.sum / n) / n)
            .max(0.0)
            .sqrt()
    }
}

/// Column statistics over a grid covering known bounds.
#[derive(Debug, Clone)]
pub struct VoxelGrid {
    /// Absolute x, y of the grid's lower corner, and the z that stats are relative to.
    pub origin: [f64; 3],
    /// Cell side, cloud units.
    pub cell: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Row-major (y rows of x cells).
    pub cells: Vec<CellStats>,
}

/// Most cells a grid may have (4 Mi cells of 32 bytes = 128 MiB); the cell grows to fit.
const MAX_CELLS: f64 = (1u64 << 22) as f64;

/// A summary for `zedi info --tiles`.
#[derive(Debug, Clone, Serialize)]
pub struct GridSummary {
    /// Cell side.
    pub cell_m: f64,
    /// Cells along x and y.
    pub size: [usize; 2],
    /// Cells holding points.
    pub occupied: usize,
    /// Points per occupied cell: min, median, max.
    pub points_per_cell: [u32; 3],
    /// Mean point density over occupied cells, points per square unit.
    pub density: f64,
    /// Cells whose z spread (highest − lowest) exceeds 2 units: structure rather than ground.
    pub tall_cells: usize,
}

impl VoxelGrid {
    /// An empty grid over `bounds` with cells of `cell` (grown if the grid would be too large).
    pub fn new(bounds: &Bounds, cell: f64) -> VoxelGrid {
        let (w, h) = (bounds.max[0] - bounds.min[0], bounds.max[1] - bounds.min[1]);
        let cell = cell.max((w * h / MAX_CELLS).sqrt()).max(1e-9);
        let nx = ((w / cell).floor() as usize + 1).max(1);
        let ny = ((h / cell).floor() as usize + 1).max(1);
        VoxelGrid {
            origin: [bounds.min[0], bounds.min[1], bounds.min[2]],
            cell,
            nx,
            ny,
            cells: vec![CellStats::default(); nx * ny],
        }
    }

    /// The cell index of absolute (x, y), clamped to the grid.
    pub fn index(&self, x: f64, y: f64) -> usize {
        let i = (((x - self.origin[0]) / self.cell).floor().max(0.0) as usize).min(self.nx - 1);
        let j = (((y - self.origin[1]) / self.cell).floor().max(0.0) as usize).min(self.ny - 1);
        j * self.nx + i
    }

    /// Absolute x, y of the centre of cell `k`.
    pub fn centre(&self, k: usize) -> [f64; 2] {
        let (i, j) = (k % self.nx, k / self.nx);
        [
            self.origin[0] + (i as f64 + 0.5) * self.cell,
            self.origin[1] + (j as f64 + 0.5) * self.cell,
        ]
    }

    /// Adds every point of `chunk`.
    pub fn add_chunk(&mut self, c: &PointChunk) {
        let dz = c.origin[2] - self.origin[2];
        for i in 0..c.len() {
            let k = self.index(
                c.origin[0] + f64::from(c.x[i]),
                c.origin[1] + f64::from(c.y[i]),
            );
            let z = f64::from(c.z[i]) + dz;
            let s = &mut self.cells[k];
            s.count += 1;
            s.sum += z;
            s.sum_sq += z * z;
            s.min = s.min.min(z as f32);
            s.max = s.max.max(z as f32);
        }
    }

    /// Numbers for a report.
    pub fn summary(&self) -> GridSummary {
        let mut counts: Vec<u32> = self
            .cells
            .iter()
            .map(|c| c.count)
            .filter(|&n| n > 0)
            .collect();
        counts.sort_unstable();
        let occupied = counts.len();
        let pick = |q: usize| counts.get(q).copied().unwrap_or(0);
        let total: u64 = counts.iter().map(|&n| u64::from(n)).sum();
        GridSummary {
            cell_m: self.cell,
            size: [self.nx, self.ny],
            occupied,
            points_per_cell: [
                pick(0),
                pick(occupied / 2),
                counts.last().copied().unwrap_or(0),
            ],
            density: total as f64 / (occupied.max(1) as f64 * self.cell * self.cell),
            tall_cells: self
                .cells
                .iter()
                .filter(|c| c.count > 0 && c.max - c.min > 2.0)
                .count(),
        }
    }
}

/// Point counts per grid column gathered before the cloud's bounds are known: columns of side
/// `cell` on the lattice of absolute multiples of `cell`, the grid growing as points arrive and
/// its cell doubling when it would pass `MAX_CELLS`. Once the bounds are known, [`onto`]
/// carries the counts onto a [`VoxelGrid`] over them (each column to the cell holding its
/// centre): close enough for what they are used for, planning memory and tiles.
///
/// [`onto`]: ColumnCounts::onto
#[derive(Debug, Clone)]
pub struct ColumnCounts {
    cell: f64,
    /// Lattice index of column (0, 0).
    lo: [i64; 2],
    nx: usize,
    ny: usize,
    counts: Vec<u32>,
}

impl ColumnCounts {
    /// No column yet, columns of side `cell`.
    pub fn new(cell: f64) -> ColumnCounts {
        ColumnCounts {
            cell: cell.max(1e-9),
            lo: [0, 0],
            nx: 0,
            ny: 0,
            counts: Vec::new(),
        }
    }

    /// Counts every point of `chunk`.
    pub fn add_chunk(&mut self, c: &PointChunk) {
        for i in 0..c.len() {
            let x = c.origin[0] + f64::from(c.x[i]);
            let y = c.origin[1] + f64::from(c.y[i]);
            self.add(x, y);
        }
    }

    /// Counts one point at absolute (x, y).
    pub fn add(&mut self, x: f64, y: f64) {
        let (i, j) = ((x / self.cell).floor(), (y / self.cell).floor());
        if !(i.is_finite() && j.is_finite()) {
            return;
        }
        let (i, j) = (i as i64, j as i64);
        let (di, dj) = (i - self.lo[0], j - self.lo[1]);
        if di < 0 || dj < 0 || di >= self.nx as i64 || dj >= self.ny as i64 {
            self.grow(i, j);
            return self.add(x, y);
        }
        self.counts[dj as usize * self.nx + di as usize] += 1;
    }

    /// Grows the grid to hold lattice column (i, j), with room to spare, coarsening as needed.
    fn grow(&mut self, i: i64, j: i64) {
        if self.counts.is_empty() {
            (self.lo, self.nx, self.ny) = ([i - 8, j - 8], 17, 17);
            self.counts = vec![0; 17 * 17];
            return;
        }
        let span = |lo: i64, n: usize, v: i64| {
            let (a, b) = (lo.min(v), (lo + n as i64 - 1).max(v));
            // Double the side along a growing axis: O(log) regrowths.
            let extra = if v < lo || v > lo + n as i64 - 1 {
                (b - a + 1).max(16)
            } else {
                0
            };
            if v < lo {
                (a - extra / 2, (b - a + 1 + extra) as usize)
            } else {
                (a, (b - a + 1 + extra) as usize)
            }
        };
        let (x0, nx) = span(self.lo[0], self.nx, i);
        let (y0, ny) = span(self.lo[1], self.ny, j);
        if (nx as f64) * (ny as f64) > MAX_CELLS {
            self.coarsen();
            return;
        }
        let mut counts = vec![0; nx * ny];
        for r in 0..self.ny {
            let (oj, oi) = (
                (self.lo[1] + r as i64 - y0) as usize,
                (self.lo[0] - x0) as usize,
            );
            counts[oj * nx + oi..oj * nx + oi + self.nx]
                .copy_from_slice(&self.counts[r * self.nx..(r + 1) * self.nx]);
        }
        (self.lo, self.nx, self.ny, self.counts) = ([x0, y0], nx, ny, counts);
    }

    /// Columns twice as wide (each the sum of four).
    fn coarsen(&mut self) {
        let lo = [self.lo[0].div_euclid(2), self.lo[1].div_euclid(2)];
        let hi = [
            (self.lo[0] + self.nx as i64 - 1).div_euclid(2),
            (self.lo[1] + self.ny as i64 - 1).div_euclid(2),
        ];
        let (nx, ny) = ((hi[0] - lo[0] + 1) as usize, (hi[1] - lo[1] + 1) as usize);
        let mut counts = vec![0; nx * ny];
        for r in 0..self.ny {
            for q in 0..self.nx {
                let i = ((self.lo[0] + q as i64).div_euclid(2) - lo[0]) as usize;
                let j = ((self.lo[1] + r as i64).div_euclid(2) - lo[1]) as usize;
                counts[j * nx + i] += self.counts[r * self.nx + q];
            }
        }
        (self.cell, self.lo, self.nx, self.ny, self.counts) = (2.0 * self.cell, lo, nx, ny, counts);
    }

    /// Adds the counts to `grid`'s cells, each column to the cell holding its centre.
    pub fn onto(&self, grid: &mut VoxelGrid) {
        for r in 0..self.ny {
            for q in 0..self.nx {
                let n = self.counts[r * self.nx + q];
                if n > 0 {
                    let x = (self.lo[0] + q as i64) as f64 * self.cell + self.cell / 2.0;
                    let y = (self.lo[1] + r as i64) as f64 * self.cell + self.cell / 2.0;
                    let k = grid.index(x, y);
                    grid.cells[k].count += n;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_hold_the_statistics_of_their_points() {
        let b = Bounds {
            min: [100.0, 200.0, 10.0],
            max: [110.0, 205.0, 20.0],
        };
        let mut g = VoxelGrid::new(&b, 1.0);
        assert_eq!((g.nx, g.ny), (11, 6));
        let mut c = PointChunk {
            origin: [0.0, 0.0, 0.0],
            ..Default::default()
        };
        for p in [
            [100.5, 200.5, 11.0],
            [100.7, 200.2, 13.0],
            [109.99, 204.99, 20.0],
            [110.0, 205.0, 15.0],
        ] {
            c.push_absolute(p);
        }
        g.add_chunk(&c);
        let first = g.cells[0];
        assert_eq!(first.count, 2);
        assert!((first.mean() - 2.0).abs() < 1e-6);
        assert!((first.sd() - 1.0).abs() < 1e-6);
        assert_eq!((first.min, first.max), (1.0, 3.0));
        assert_eq!(g.cells[g.index(109.99, 204.99)].count, 1);
        assert_eq!(g.cells[g.index(110.0, 205.0)].count, 1);
        assert_eq!(g.cells.iter().map(|c| c.count).sum::<u32>(), 4);
        assert_eq!(g.centre(0), [100.5, 200.5]);
    }

    #[test]
    fn huge_extents_get_coarser_cells() {
        let b = Bounds {
            min: [0.0; 3],
            max: [100_000.0, 100_000.0, 1.0],
        };
        let g = VoxelGrid::new(&b, 0.5);
        assert!(g.cells.len() as f64 <= MAX_CELLS * 1.01);
        assert!(g.cell > 40.0);
    }

    #[test]
    fn column_counts_grow_and_land_on_the_grid() {
        let mut c = ColumnCounts::new(1.0);
        let pts = [
            [690_000.5, 2_340_000.5],
            [689_950.2, 2_340_030.0],
            [690_080.9, 2_339_900.1],
            [690_000.7, 2_340_000.2],
        ];
        for p in pts {
            c.add(p[0], p[1]);
        }
        let b = Bounds {
            min: [689_950.0, 2_339_900.0, 0.0],
            max: [690_081.0, 2_340_031.0, 1.0],
        };
        let mut g = VoxelGrid::new(&b, 1.0);
        c.onto(&mut g);
        assert_eq!(g.cells.iter().map(|c| c.count).sum::<u32>(), 4);
        assert_eq!(g.cells[g.index(690_000.5, 2_340_000.5)].count, 2);
        // Far apart: the columns coarsen instead of growing past the cap.
        let mut far = ColumnCounts::new(1.0);
        far.add(0.0, 0.0);
        far.add(1.0e5, 1.0e5);
        far.add(-1.0e5, 3.0);
        assert!(far.counts.len() as f64 <= MAX_CELLS);
        assert_eq!(far.counts.iter().sum::<u32>(), 3);
    }
}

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
}

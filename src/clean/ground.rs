//! The ground a point is measured against: the global MSAC plane (default), or a local model
//! built from the voxel statistics, for ground that is not one plane over the ROI.
//!
//! ```text
//!   the seeded sample (≈ 2·10⁵ points)          ground tiles (10 m) over the voxel grid: a
//!   · ·  ·  ·   ·  ·  ·                         plane fitted robustly to the sample's points
//!   ▁▁▂▂▃▃▃▂▂▁▁ ← those within 1 m of the plane  in the tile and half a tile around; heights
//!                                               blended bilinearly between tile centres
//! ```
//!
//! A tile's fit starts from the sample points within 1 m (vertically) of the global plane and is
//! refitted twice on those within 3 σ_MAD (at least 5 cm) of the last fit. A tile with fewer
//! than 10 such points, or whose plane leans more than the plane's angle limit from the global
//! one, uses the global plane. Heights are vertical: z − ground(x, y). (The voxel columns'
//! lowest points were tried first: one low outlier per column, which a survey always has, pulls
//! that statistic down by metres.)

use super::auto::median;
use crate::fit::Plane;
use crate::voxels::VoxelGrid;

/// Side of a ground tile, cloud units.
pub const GROUND_TILE_M: f64 = 10.0;

/// A ground surface: heights above it, in the cloud's relative coordinates.
#[derive(Debug, Clone)]
pub enum Ground {
    /// One plane (distance along its normal).
    Plane(Plane),
    /// Planes per tile, blended.
    Local(LocalGround),
}

impl Ground {
    /// Height of relative point `p` above the ground (negative below).
    pub fn height(&self, p: [f64; 3]) -> f64 {
        match self {
            Ground::Plane(pl) => pl.distance(p),
            Ground::Local(g) => p[2] - g.z_at(p[0], p[1]),
        }
    }
}

/// Tile planes z = a + b (x − cx) + c (y − cy), in relative coordinates.
#[derive(Debug, Clone)]
pub struct LocalGround {
    x0: f64,
    y0: f64,
    nx: usize,
    ny: usize,
    /// Per tile: (a, b, c) about its centre.
    planes: Vec<[f64; 3]>,
    /// Tiles that kept the global plane.
    pub fallback_tiles: usize,
}

/// z of `plane` at (x, y), for a plane that is not vertical.
fn plane_z(pl: &Plane, x: f64, y: f64) -> f64 {
    -(pl.normal[0] * x + pl.normal[1] * y + pl.offset) / pl.normal[2]
}

/// Least squares z = a + b dx + c dy over `pts` (dx, dy, z); None when degenerate.
fn fit(pts: &[[f64; 3]]) -> Option<[f64; 3]> {
    let m = nalgebra::Matrix3::from_fn(|r, c| {
        pts.iter()
            .map(|p| [1.0, p[0], p[1]][r] * [1.0, p[0], p[1]][c])
            .sum::<f64>()
    });
    let v =
        nalgebra::Vector3::from_fn(|r, _| pts.iter().map(|p| [1.0, p[0], p[1]][r] * p[2]).sum());
    m.lu().solve(&v).map(|s| [s[0], s[1], s[2]])
}

impl LocalGround {
    /// From the grid's columns (`origin` is the cloud's, as the plane's coordinates are
    /// relative to it), the global plane and the angle limit.
    pub fn new(
        grid: &VoxelGrid,
        origin: [f64; 3],
        sample: &[[f64; 3]],
        global: &Plane,
        max_angle_deg: f64,
    ) -> LocalGround {
        // Ground candidates: sampled points within 1 m (vertically) of the global plane.
        let cols: Vec<[f64; 3]> = sample
            .iter()
            .copied()
            .filter(|p| (p[2] - plane_z(global, p[0], p[1])).abs() < 1.0)
            .collect();
        let (x0, y0) = (grid.origin[0] - origin[0], grid.origin[1] - origin[1]);
        let w = grid.nx as f64 * grid.cell;
        let h = grid.ny as f64 * grid.cell;
        let nx = (w / GROUND_TILE_M).ceil().max(1.0) as usize;
        let ny = (h / GROUND_TILE_M).ceil().max(1.0) as usize;
        // Columns by tile, each also lent to the tiles within half a tile.
        let mut by_tile: Vec<Vec<[f64; 3]>> = vec![Vec::new(); nx * ny];
        let reach = GROUND_TILE_M / 2.0;
        for p in &cols {
            let (fx, fy) = ((p[0] - x0) / GROUND_TILE_M, (p[1] - y0) / GROUND_TILE_M);
            let i0 = ((fx - 0.5).floor().max(0.0) as usize).min(nx - 1);
            let j0 = ((fy - 0.5).floor().max(0.0) as usize).min(ny - 1);
            for j in j0..=(j0 + 1).min(ny - 1) {
                for i in i0..=(i0 + 1).min(nx - 1) {
                    let (lx, hx) = (
                        x0 + i as f64 * GROUND_TILE_M,
                        x0 + (i + 1) as f64 * GROUND_TILE_M,
                    );
                    let (ly, hy) = (
                        y0 + j as f64 * GROUND_TILE_M,
                        y0 + (j + 1) as f64 * GROUND_TILE_M,
                    );
                    if p[0] >= lx - reach
                        && p[0] <= hx + reach
                        && p[1] >= ly - reach
                        && p[1] <= hy + reach
                    {
                        by_tile[j * nx + i].push(*p);
                    }
                }
            }
        }
        let limit = max_angle_deg.to_radians().tan();
        let gb = -global.normal[0] / global.normal[2];
        let gc = -global.normal[1] / global.normal[2];
        let mut fallback_tiles = 0;
        let planes = by_tile
            .iter()
            .enumerate()
            .map(|(t, pts)| {
                let (cx, cy) = (
                    x0 + ((t % nx) as f64 + 0.5) * GROUND_TILE_M,
                    y0 + ((t / nx) as f64 + 0.5) * GROUND_TILE_M,
                );
                let global_here = [plane_z(global, cx, cy), gb, gc];
                let local: Vec<[f64; 3]> =
                    pts.iter().map(|p| [p[0] - cx, p[1] - cy, p[2]]).collect();
                let mut s = global_here;
                let mut ok = local.len() >= 10;
                for _ in 0..2 {
                    if !ok {
                        break;
                    }
                    let mut r: Vec<f64> = local
                        .iter()
                        .map(|p| (p[2] - (s[0] + s[1] * p[0] + s[2] * p[1])).abs())
                        .collect();
                    let tol = (3.0 * 1.4826 * median(&mut r)).max(0.05);
                    let keep: Vec<[f64; 3]> = local
                        .iter()
                        .copied()
                        .filter(|p| (p[2] - (s[0] + s[1] * p[0] + s[2] * p[1])).abs() <= tol)
                        .collect();
                    match (keep.len() >= 10).then(|| fit(&keep)).flatten() {
                        Some(f) => s = f,
                        None => ok = false,
                    }
                }
                // The tile's slope against the global plane's: within the angle limit.
                let lean = ((s[1] - gb).powi(2) + (s[2] - gc).powi(2)).sqrt();
                if !ok || lean > limit {
                    fallback_tiles += 1;
                    global_here
                } else {
                    s
                }
            })
            .collect();
        LocalGround {
            x0,
            y0,
            nx,
            ny,
            planes,
            fallback_tiles,
        }
    }

    /// Ground z at relative (x, y): the four nearest tile centres' planes, blended bilinearly.
    pub fn z_at(&self, x: f64, y: f64) -> f64 {
        let fx = ((x - self.x0) / GROUND_TILE_M - 0.5).clamp(0.0, (self.nx - 1) as f64);
        let fy = ((y - self.y0) / GROUND_TILE_M - 0.5).clamp(0.0, (self.ny - 1) as f64);
        let (i, j) = (fx.floor() as usize, fy.floor() as usize);
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let z = |i: usize, j: usize| {
            let (i, j) = (i.min(self.nx - 1), j.min(self.ny - 1));
            let s = self.planes[j * self.nx + i];
            let (cx, cy) = (
                self.x0 + (i as f64 + 0.5) * GROUND_TILE_M,
                self.y0 + (j as f64 + 0.5) * GROUND_TILE_M,
            );
            s[0] + s[1] * (x - cx) + s[2] * (y - cy)
        };
        (1.0 - ty) * ((1.0 - tx) * z(i, j) + tx * z(i + 1, j))
            + ty * ((1.0 - tx) * z(i, j + 1) + tx * z(i + 1, j + 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::Bounds;

    /// A bumpy ground: the local model follows it where the plane cannot.
    #[test]
    fn follows_a_bumpy_ground() {
        let ground = |x: f64, y: f64| 0.02 * x + 0.6 * (x / 15.0).sin() * (y / 12.0).cos();
        let b = Bounds {
            min: [0.0, 0.0, -2.0],
            max: [100.0, 100.0, 10.0],
        };
        let grid = VoxelGrid::new(&b, 1.0);
        let mut r = crate::rng::Rng::new(2, 2);
        let sample: Vec<[f64; 3]> = (0..40_000)
            .map(|i| {
                let (x, y) = (r.range(0.0, 100.0), r.range(0.0, 100.0));
                // 2 cm noise, roofs and trees, low outliers.
                let z = match i % 20 {
                    0 => ground(x, y) - r.range(0.5, 5.0),
                    1..=3 => ground(x, y) + r.range(0.5, 20.0),
                    _ => ground(x, y) + 0.02 * r.normal(),
                };
                [x, y, z]
            })
            .collect();
        let global = Plane {
            normal: {
                let n = [-0.02f64, 0.0, 1.0];
                let l = (n[0] * n[0] + n[2] * n[2]).sqrt();
                [n[0] / l, 0.0, n[2] / l]
            },
            offset: 0.0,
        };
        let g = LocalGround::new(&grid, [0.0; 3], &sample, &global, 5.0);
        let mut worst_local: f64 = 0.0;
        let mut worst_plane: f64 = 0.0;
        for x in (5..95).step_by(3) {
            for y in (5..95).step_by(3) {
                let (x, y) = (x as f64 + 0.5, y as f64 + 0.5);
                worst_local = worst_local.max((g.z_at(x, y) - ground(x, y)).abs());
                worst_plane = worst_plane.max((0.02 * x - ground(x, y)).abs());
            }
        }
        assert!(worst_plane > 0.5, "{worst_plane}");
        assert!(worst_local < 0.15, "local ground off by {worst_local}");
        assert!(Ground::Local(g).height([10.0, 10.0, 50.0]) > 40.0);
    }
}

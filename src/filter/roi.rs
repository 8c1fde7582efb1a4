//! The region of interest around the monument: an explicit box, the published rule ("thesis"),
//! or found automatically from the voxel statistics (the default).

use crate::cloud::Bounds;
use crate::fit::Plane;
use crate::voxels::VoxelGrid;

/// How to choose the region of interest.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RoiSpec {
    /// The tallest compact structure near the scene centre, plus a margin.
    Auto,
    /// The published rule on the x extent after centring: half-extent < 96 → ±20, 96–150 → ±35,
    /// ≥ 150 → ±50 (cloud units), z unbounded.
    Thesis,
    /// A box: x range, y range, optional z range; relative to the cloud's centre if `relative`.
    Box {
        /// xmin, xmax.
        x: [f64; 2],
        /// ymin, ymax.
        y: [f64; 2],
        /// zmin, zmax.
        z: Option<[f64; 2]>,
        /// Offsets from the bounds' centre rather than absolute coordinates.
        relative: bool,
    },
}

/// A resolved region: an absolute box (z may be unbounded), and how it was chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct Roi {
    /// Lower corner.
    pub min: [f64; 3],
    /// Upper corner.
    pub max: [f64; 3],
    /// How it was found, for the report.
    pub how: String,
}

impl Roi {
    /// Whether the absolute point `p` lies in the region (bounds inclusive).
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|a| p[a] >= self.min[a] && p[a] <= self.max[a])
    }
}

/// Parses `auto`, `thesis` or `xmin,xmax,ymin,ymax[,zmin,zmax]`.
pub fn parse_roi(s: &str, relative: bool) -> Result<RoiSpec, String> {
    match s.trim() {
        "auto" => return Ok(RoiSpec::Auto),
        "thesis" => return Ok(RoiSpec::Thesis),
        _ => {}
    }
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| {
            format!("--roi '{s}': expected auto, thesis or xmin,xmax,ymin,ymax[,zmin,zmax] numbers")
        })?;
    if v.len() != 4 && v.len() != 6 {
        return Err(format!(
            "--roi '{s}': expected 4 or 6 numbers, got {}",
            v.len()
        ));
    }
    for (lo, hi, axis) in [(v[0], v[1], "x"), (v[2], v[3], "y")]
        .into_iter()
        .chain((v.len() == 6).then(|| (v[4], v[5], "z")))
    {
        if lo >= hi {
            return Err(format!("--roi '{s}': {axis}min must be below {axis}max"));
        }
    }
    Ok(RoiSpec::Box {
        x: [v[0], v[1]],
        y: [v[2], v[3]],
        z: (v.len() == 6).then(|| [v[4], v[5]]),
        relative,
    })
}

/// Resolves `spec` for a cloud with `bounds`, its voxel `grid`, its ground `plane` (absolute
/// coordinates) and a uniform `sample` of its points (absolute). `margin` widens an automatic
/// region on every side.
pub fn resolve(
    spec: &RoiSpec,
    bounds: &Bounds,
    grid: &VoxelGrid,
    plane: Option<&Plane>,
    sample: &[[f64; 3]],
    margin: f64,
) -> Result<Roi, String> {
    let centre = [0, 1, 2].map(|a| (bounds.min[a] + bounds.max[a]) / 2.0);
    match *spec {
        RoiSpec::Box { x, y, z, relative } => {
            let o = if relative { centre } else { [0.0; 3] };
            let (zl, zh) = z.map_or((f64::NEG_INFINITY, f64::INFINITY), |z| {
                (z[0] + o[2], z[1] + o[2])
            });
            Ok(Roi {
                min: [x[0] + o[0], y[0] + o[1], zl],
                max: [x[1] + o[0], y[1] + o[1], zh],
                how: if relative {
                    "box relative to the cloud's centre".into()
                } else {
                    "box".into()
                },
            })
        }
        RoiSpec::Thesis => {
            let half_x = (bounds.max[0] - bounds.min[0]) / 2.0;
            let h = if half_x < 96.0 {
                20.0
            } else if half_x < 150.0 {
                35.0
            } else {
                50.0
            };
            Ok(Roi {
                min: [centre[0] - h, centre[1] - h, f64::NEG_INFINITY],
                max: [centre[0] + h, centre[1] + h, f64::INFINITY],
                how: format!("thesis rule: x half-extent {half_x:.1} → ±{h}"),
            })
        }
        RoiSpec::Auto => auto(grid, plane, sample, centre, margin),
    }
}

/// The monument as the strongest compact structure near the centre. A grid column is structure
/// when most of the sample's points in it stand more than `STRUCTURE_M` above the ground plane
/// (a robust test: scattered outliers and floaters shift a column's mean, not its majority).
/// 8-connected groups of structure columns are candidate objects, scored by a volume proxy
/// (Σ mean height of the standing points × cell area) divided by
/// 1 + (distance to the scene centre / half the scene's size)²; the best one's footprint, plus
/// the margin, is the region.
fn auto(
    grid: &VoxelGrid,
    plane: Option<&Plane>,
    sample: &[[f64; 3]],
    centre: [f64; 3],
    margin: f64,
) -> Result<Roi, String> {
    const STRUCTURE_M: f64 = 0.5;
    let plane = plane
        .ok_or("--roi auto needs a ground plane, and none was found; give --roi explicitly")?;
    if plane.normal[2].abs() < 1e-6 {
        return Err("--roi auto: the ground plane is vertical".into());
    }
    // Per column: sampled points, those standing, and the sum of their heights.
    let mut count = vec![0u32; grid.cells.len()];
    let mut standing = vec![0u32; grid.cells.len()];
    let mut sum = vec![0f64; grid.cells.len()];
    for q in sample {
        let k = grid.index(q[0], q[1]);
        let h = plane.distance(*q) / plane.normal[2];
        count[k] += 1;
        if h > STRUCTURE_M {
            standing[k] += 1;
            sum[k] += h;
        }
    }
    let height: Vec<f64> = (0..grid.cells.len())
        .map(|k| {
            if standing[k] > 0 && 2 * standing[k] > count[k] {
                sum[k] / f64::from(standing[k])
            } else {
                0.0
            }
        })
        .collect();
    let structure: Vec<bool> = height.iter().map(|&h| h > STRUCTURE_M).collect();
    let mut seen = vec![false; structure.len()];
    let half = (grid.nx.max(grid.ny) as f64) * grid.cell / 2.0;
    let mut best: Option<(f64, [usize; 4])> = None;
    for start in 0..structure.len() {
        if !structure[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        let mut stack = vec![start];
        let (mut volume, mut box_) = (0.0, [usize::MAX, usize::MAX, 0, 0]);
        let (mut cx, mut cy) = (0.0, 0.0);
        while let Some(k) = stack.pop() {
            let (i, j) = (k % grid.nx, k / grid.nx);
            let v = height[k] * grid.cell * grid.cell;
            volume += v;
            let [x, y] = grid.centre(k);
            cx += v * x;
            cy += v * y;
            box_ = [
                box_[0].min(i),
                box_[1].min(j),
                box_[2].max(i),
                box_[3].max(j),
            ];
            for dj in -1i64..=1 {
                for di in -1i64..=1 {
                    let (ni, nj) = (i as i64 + di, j as i64 + dj);
                    if ni < 0 || nj < 0 || ni >= grid.nx as i64 || nj >= grid.ny as i64 {
                        continue;
                    }
                    let n = nj as usize * grid.nx + ni as usize;
                    if structure[n] && !seen[n] {
                        seen[n] = true;
                        stack.push(n);
                    }
                }
            }
        }
        let d = (cx / volume - centre[0]).hypot(cy / volume - centre[1]);
        let score = volume / (1.0 + (d / half.max(1e-9)).powi(2));
        if best.as_ref().is_none_or(|b| score > b.0) {
            best = Some((score, box_));
        }
    }
    let (_, b) =
        best.ok_or("--roi auto: no structure stands above the ground; give --roi explicitly")?;
    let (o, s) = (grid.origin, grid.cell);
    Ok(Roi {
        min: [o[0] + b[0] as f64 * s - margin, o[1] + b[1] as f64 * s - margin, f64::NEG_INFINITY],
        max: [o[0] + (b[2] + 1) as f64 * s + margin, o[1] + (b[3] + 1) as f64 * s + margin, f64::INFINITY],
        how: format!("auto: the strongest structure near the centre, {}×{} cells of {:.2}, plus {margin} margin", b[2] - b[0] + 1, b[3] - b[1] + 1, s),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_forms() {
        assert_eq!(parse_roi("auto", false), Ok(RoiSpec::Auto));
        assert_eq!(parse_roi("thesis", false), Ok(RoiSpec::Thesis));
        assert_eq!(
            parse_roi("-20,20,-20,20", true),
            Ok(RoiSpec::Box {
                x: [-20.0, 20.0],
                y: [-20.0, 20.0],
                z: None,
                relative: true
            })
        );
        assert!(parse_roi("1,2,3", false).unwrap_err().contains("4 or 6"));
        assert!(parse_roi("2,1,3,4", false)
            .unwrap_err()
            .contains("xmin must be below xmax"));
        assert!(parse_roi("a,b,c,d", false).is_err());
    }

    #[test]
    fn thesis_rule_thresholds() {
        let grid = VoxelGrid::new(
            &Bounds {
                min: [0.0; 3],
                max: [1.0; 3],
            },
            1.0,
        );
        for (half, h) in [
            (50.0, 20.0),
            (95.9, 20.0),
            (96.0, 35.0),
            (149.0, 35.0),
            (150.0, 50.0),
        ] {
            let b = Bounds {
                min: [1000.0 - half, 0.0, 0.0],
                max: [1000.0 + half, 10.0, 5.0],
            };
            let r = resolve(&RoiSpec::Thesis, &b, &grid, None, &[], 0.0).unwrap();
            assert_eq!(r.max[0] - 1000.0, h, "half extent {half}");
            assert_eq!(r.min[1], 5.0 - h);
            assert!(r.contains([1000.0, 5.0, 1e9]));
        }
    }
}

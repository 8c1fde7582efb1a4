//! How the survey saw the monument: scan holes (patches of masonry no image covered), a base
//! hidden on one side, walls sparser than roofs (nadir-heavy flights), the noise, and a small
//! neighbouring stupa. None of it changes the truth volumes: what is unseen is still there.

use serde::Serialize;

use super::scene::NOISE_M;

/// Options of the capture. `Capture::default()` is today's scene: no holes, no occlusion, even
/// density, 2 cm noise, no neighbour.
#[derive(Debug, Clone, PartialEq)]
pub struct Capture {
    /// `--holes N:R`: N patches of radius R m on the monument's surface with no points.
    pub holes: Option<HoleSpec>,
    /// `--occlude H`: the lowest H m of the monument unseen over one azimuth range.
    pub occlude_m: Option<f64>,
    /// `--wall-share F`: vertical surfaces get F × the density of horizontal ones.
    pub wall_share: f64,
    /// `--noise M`: σ of the surfaces' Gaussian noise per axis, m.
    pub noise_m: f64,
    /// `--neighbour`: a small stupa 1–3 m from the monument's footprint.
    pub neighbour: bool,
}

impl Default for Capture {
    fn default() -> Capture {
        Capture {
            holes: None,
            occlude_m: None,
            wall_share: 1.0,
            noise_m: NOISE_M,
            neighbour: false,
        }
    }
}

/// `--holes N:R`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoleSpec {
    /// Number of patches, 1..=1000.
    pub count: usize,
    /// Radius, m, in (0, 10].
    pub radius_m: f64,
}

/// Most patches `--holes` takes.
pub const MAX_HOLES: usize = 1000;

impl HoleSpec {
    /// Parses `N:R`.
    pub fn parse(s: &str) -> Result<HoleSpec, String> {
        let bad = || {
            format!("--holes '{s}': give N:R, N patches (1 to {MAX_HOLES}) of radius R m (0 < R ≤ 10), e.g. 30:1.2")
        };
        let (n, r) = s.split_once(':').ok_or_else(bad)?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        let radius_m: f64 = r.trim().parse().map_err(|_| bad())?;
        if !((1..=MAX_HOLES).contains(&count) && radius_m > 0.0 && radius_m <= 10.0) {
            return Err(bad());
        }
        Ok(HoleSpec { count, radius_m })
    }
}

impl Capture {
    /// Checks the ranges of the options; the message names the option.
    pub fn validate(&self) -> Result<(), String> {
        if let Some(h) = self.occlude_m {
            if !(h > 0.0 && h <= 5.0) {
                return Err(format!(
                    "--occlude {h}: the hidden height must be in (0, 5] m"
                ));
            }
        }
        if !(self.wall_share >= 0.05 && self.wall_share <= 1.0) {
            return Err(format!(
                "--wall-share {}: give a share of the roofs' density in [0.05, 1]",
                self.wall_share
            ));
        }
        if !(self.noise_m >= 0.0 && self.noise_m <= 0.1) {
            return Err(format!("--noise {}: σ must be in [0, 0.1] m", self.noise_m));
        }
        Ok(())
    }

    /// Whether anything hides part of the monument (holes or occlusion).
    pub(crate) fn hides(&self) -> bool {
        self.holes.is_some() || self.occlude_m.is_some()
    }

    /// Relative density of a surface whose normal has vertical component ±`up` (0 vertical,
    /// 1 horizontal): F on walls, 1 on roofs, linear in between (a nadir camera sees a surface
    /// in proportion to `up`; oblique images give walls the floor F).
    pub(crate) fn weight(&self, up: f64) -> f64 {
        self.wall_share + (1.0 - self.wall_share) * up
    }
}

/// Spheres of one radius, found through a grid of cells that each list the spheres reaching
/// into them: a point is tested against a handful of spheres whatever their number.
#[derive(Debug, Clone)]
pub(crate) struct HoleGrid {
    centres: Vec<[f64; 3]>,
    r2: f64,
    lo: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    /// CSR: the spheres of cell c are `items[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    items: Vec<u32>,
}

impl HoleGrid {
    /// Spheres of radius `r` at `centres`, looked up in a grid over the box `lo..hi`.
    pub(crate) fn new(centres: Vec<[f64; 3]>, r: f64, lo: [f64; 3], hi: [f64; 3]) -> HoleGrid {
        let span = (0..3).map(|k| hi[k] - lo[k]).fold(1.0, f64::max);
        let cell = (2.0 * r).max(span / 64.0);
        let dims = [0, 1, 2].map(|k| (((hi[k] - lo[k]) / cell).ceil() as usize).max(1));
        let mut grid = HoleGrid {
            centres,
            r2: r * r,
            lo,
            cell,
            dims,
            start: Vec::new(),
            items: Vec::new(),
        };
        let ranges: Vec<[(usize, usize); 3]> = grid
            .centres
            .iter()
            .map(|c| [0, 1, 2].map(|k| (grid.axis(k, c[k] - r), grid.axis(k, c[k] + r))))
            .collect();
        let n = dims[0] * dims[1] * dims[2];
        let mut count = vec![0u32; n + 1];
        let each = |f: &mut dyn FnMut(usize, u32)| {
            for (i, rg) in ranges.iter().enumerate() {
                for a in rg[0].0..=rg[0].1 {
                    for b in rg[1].0..=rg[1].1 {
                        for c in rg[2].0..=rg[2].1 {
                            f((a * dims[1] + b) * dims[2] + c, i as u32);
                        }
                    }
                }
            }
        };
        each(&mut |c, _| count[c + 1] += 1);
        for c in 0..n {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[n] as usize];
        each(&mut |c, i| {
            items[fill[c] as usize] = i;
            fill[c] += 1;
        });
        grid.start = count;
        grid.items = items;
        grid
    }

    /// The cell index along axis `k` of coordinate `x`, clamped to the grid.
    fn axis(&self, k: usize, x: f64) -> usize {
        (((x - self.lo[k]) / self.cell).floor().max(0.0) as usize).min(self.dims[k] - 1)
    }

    /// Whether `p` lies in one of the spheres.
    pub(crate) fn contains(&self, p: [f64; 3]) -> bool {
        let [a, b, c] = [0, 1, 2].map(|k| self.axis(k, p[k]));
        let cell = (a * self.dims[1] + b) * self.dims[2] + c;
        let (s, e) = (self.start[cell] as usize, self.start[cell + 1] as usize);
        self.items[s..e].iter().any(|&i| {
            let q = self.centres[i as usize];
            (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>() <= self.r2
        })
    }
}

/// The base hidden over one azimuth range of the scene (from +x, counter-clockwise).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Occlusion {
    pub(crate) height_m: f64,
    pub(crate) from: f64,
    pub(crate) width: f64,
}

impl Occlusion {
    /// Whether the scene point (`x`, `y`, `z`), relative to the base centre, is hidden.
    pub(crate) fn hides(&self, x: f64, y: f64, z: f64) -> bool {
        z < self.height_m
            && (y.atan2(x) - self.from).rem_euclid(std::f64::consts::TAU) <= self.width
    }
}

/// `holes` in the truth file.
#[derive(Debug, Clone, Serialize)]
pub struct HolesTruth {
    /// Patches placed.
    pub patches: usize,
    /// Their radius, m.
    pub radius_m: f64,
    /// How many were centred on a vertical edge (a corner) of a square or octagonal tier.
    pub on_edges: usize,
    /// Expected share of the monument's points the holes remove (of those it would have without
    /// holes and occlusion).
    pub monument_points_removed_share: f64,
}

/// `occlusion` in the truth file.
#[derive(Debug, Clone, Serialize)]
pub struct OcclusionTruth {
    /// Hidden below this height above the base centre, m.
    pub height_m: f64,
    /// The hidden azimuths, degrees from +x counter-clockwise, from → to.
    pub azimuth_from_deg: f64,
    /// End of the hidden azimuths (may exceed 360: it wraps).
    pub azimuth_to_deg: f64,
    /// Expected share of the monument's points it removes.
    pub monument_points_removed_share: f64,
}

/// `neighbour` in the truth file.
#[derive(Debug, Clone, Serialize)]
pub struct NeighbourTruth {
    /// Absolute coordinates of its base centre.
    pub base_center: [f64; 3],
    /// Distance from its plinth to the monument's footprint, m.
    pub gap_m: f64,
    /// Height, m.
    pub height_m: f64,
    /// Plinth width, m.
    pub width_m: f64,
    /// Volume (not part of the monument's truth), m³.
    pub volume_m3: f64,
    /// Classification code of its points.
    pub label: u8,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn hole_grid_agrees_with_brute_force() {
        let mut rng = Rng::new(3, 0);
        for r in [0.05, 0.7, 3.0, 10.0] {
            let centres: Vec<[f64; 3]> = (0..200)
                .map(|_| {
                    [
                        rng.range(-10.0, 10.0),
                        rng.range(-10.0, 10.0),
                        rng.range(0.0, 20.0),
                    ]
                })
                .collect();
            let g = HoleGrid::new(centres.clone(), r, [-11.0, -11.0, -1.0], [11.0, 11.0, 21.0]);
            for _ in 0..20_000 {
                let p = [
                    rng.range(-12.0, 12.0),
                    rng.range(-12.0, 12.0),
                    rng.range(-2.0, 22.0),
                ];
                let brute = centres
                    .iter()
                    .any(|q| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>() <= r * r);
                assert_eq!(g.contains(p), brute, "{p:?} r {r}");
            }
        }
    }

    #[test]
    fn hole_specs_are_bounded() {
        assert_eq!(
            HoleSpec::parse("30:1.2").unwrap(),
            HoleSpec {
                count: 30,
                radius_m: 1.2
            }
        );
        for bad in ["0:1", "1001:1", "5:0", "5:10.5", "5", "a:1", "5:x"] {
            assert!(HoleSpec::parse(bad).is_err(), "{bad}");
        }
    }
}

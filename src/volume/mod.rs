//! The slice integrator: the structure is cut into horizontal slabs, each slab's cross-section
//! area is measured, and the volume is Σ area × thickness.
//!
//! ```text
//! pass A  bounds + a reservoir of seed points          (points)
//! pass B  point spacing in boxes around the seeds      (points)  → cell, slice
//! pass C  occupancy of the slab lattice                (points)  → voxels (sparse)
//!         sections: band / interior / exterior per slab (rayon, 2 bits per cell)
//! ```
//!
//! The points are a file streamed three times (`zedi volume`) or what the cleaning kept
//! (`zedi run`). Memory is the sparse voxels (≈ 24 B per occupied voxel) and 2 bits per lattice
//! cell; the points themselves are never held here.

pub mod along;
pub mod alpha;
pub mod hull;
pub mod lattice;
pub mod section;
pub mod spacing;

use std::path::PathBuf;
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use crate::clean::Stage;
use crate::cloud::Bounds;
use crate::error::{Error, Result};
use crate::reservoir::Reservoir;
use crate::rng::Rng;
use crate::stream::{progress, PointSet};
use lattice::{Lattice, Occupancy, Voxels};
use section::{Saved, Sections};
use spacing::SpacingProbe;

/// How a slab's cross-section area is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AreaMethod {
    /// Filled raster outline with half-band surface and face heights (the default).
    Raster,
    /// Convex hull of the slab's occupied cells.
    Convex,
    /// Alpha shape of the slab's occupied cells (their points' mean positions), holes filled;
    /// α = `ALPHA_CELLS` cells.
    Alpha,
}

/// α of the alpha-shape method, in cells: the points are one per occupied cell, so a ring's
/// triangles have edges of one to two cells and circumradii under two.
pub const ALPHA_CELLS: f64 = 2.0;

/// Parameters of the integrator.
#[derive(Debug, Clone, Serialize)]
pub struct VolumeParams {
    /// Cell side; `None`: `CELL_SPACINGS` × the measured point spacing.
    pub cell_m: Option<f64>,
    /// Slab thickness; `None`: `SLICE_SPACINGS` × the measured point spacing.
    pub slice_m: Option<f64>,
    /// Area method.
    pub area: AreaMethod,
    /// Closing radius in cells (bridges gaps in sparse rings).
    pub closing: usize,
    /// Longest opening in a ring closed by a chord (a hole in the scan), cloud units; `None`:
    /// `BRIDGE_M`, at most `BRIDGE_SHARE` of the structure's narrower horizontal extent.
    pub bridge_m: Option<f64>,
    /// Budget for the lattice labels and voxels, bytes.
    pub memory_bytes: u64,
    /// Seed of the spacing probe's sample.
    pub seed: u64,
}

/// Default cell side in point spacings. The median nearest-neighbour distance of uniformly
/// scattered points is ≈ ½/√density, so a wall voxel of 4 × 4 spacings holds ≈ 4 points: a ring
/// has few empty cells (e⁻⁴ ≈ 2 %) and the closing bridges them. Measured on sampled cubes,
/// cylinders and cones (1 cm noise): 2 spacings leaves rings open, 4–8 give the volume within
/// 0.1 %.
pub const CELL_SPACINGS: f64 = 4.0;
/// Default slab thickness in point spacings (as the cell, for the same reason).
pub const SLICE_SPACINGS: f64 = 4.0;
/// Default longest opening bridged, metres: photogrammetric holes (occlusions, texture-less
/// faces) seen on surveys are up to about 3 m across; removed masonry leaves a scanned fracture
/// surface instead of an opening.
pub const BRIDGE_M: f64 = 3.0;
/// The bridge is at most this share of the structure's narrower horizontal extent (a small
/// object is not bridged across its whole width).
pub const BRIDGE_SHARE: f64 = 0.25;

/// A section whose band encloses nothing while more than this share of the slabs do the same
/// means the outlines are open: the lattice is coarsened (twice at most).
const OPEN_SHARE: f64 = 0.3;

impl Default for VolumeParams {
    fn default() -> Self {
        VolumeParams {
            cell_m: None,
            slice_m: None,
            area: AreaMethod::Raster,
            closing: 1,
            bridge_m: None,
            memory_bytes: 1 << 30,
            seed: 1,
        }
    }
}

/// The measured structure: its occupancy and sections.
#[derive(Debug)]
pub struct Measured {
    /// Occupied voxels.
    pub voxels: Voxels,
    /// Cell labels.
    pub sections: Sections,
    /// Measured point spacing, if it could be measured.
    pub spacing_m: Option<f64>,
    /// Longest opening bridged, and why.
    pub bridge: (f64, String),
    /// Bounds of the measured points.
    pub bounds: Bounds,
    /// Points measured.
    pub points: u64,
    /// The lattice was coarsened to fit the memory budget: the figures depend on `--memory`.
    pub fitted_to_memory: bool,
    /// Stages run.
    pub stages: Vec<Stage>,
    /// Warnings for the user.
    pub warnings: Vec<String>,
}

/// Heights (absolute) the lattice must reach, from the measured points' bounds.
pub type ZSpan<'a> = &'a dyn Fn(&Bounds) -> (f64, f64);

/// Reads `points` three times (bounds, spacing, occupancy) and labels the sections. The
/// lattice's slabs reach at least `z_span` when given, so a reference taller than what remains
/// can be compared slab by slab.
pub fn measure(
    points: &dyn PointSet,
    p: &VolumeParams,
    z_span: Option<ZSpan<'_>>,
) -> Result<Measured> {
    let mut m = Passes::new(points);
    let (bounds, seeds, n) = m.bounds_and_seeds(p.seed)?;
    let (spacing_m, spacing) = m.spacing(p, &bounds, seeds, n)?;
    let (cell, slice) = m.cell_and_slice(p, spacing)?;
    let (lattice, fitted_to_memory) = m.lattice(p, &bounds, z_span, cell, slice);
    let voxels = m.occupancy(lattice, n)?;
    let (voxels, sections, bridge) = m.sections(voxels, p, &bounds);
    Ok(Measured {
        voxels,
        sections,
        spacing_m,
        bridge,
        bounds,
        points: n,
        fitted_to_memory,
        stages: m.stages,
        warnings: m.warnings,
    })
}

/// The passes of [`measure`] over the points, and what they record.
struct Passes<'a> {
    points: &'a dyn PointSet,
    path: PathBuf,
    /// A pass decodes the input (a file), rather than reading points already held.
    reads_input: bool,
    stages: Vec<Stage>,
    warnings: Vec<String>,
}

impl<'a> Passes<'a> {
    fn new(points: &'a dyn PointSet) -> Self {
        Passes {
            points,
            path: points.path().to_path_buf(),
            reads_input: points.decodes_input(),
            stages: Vec::new(),
            warnings: Vec::new(),
        }
    }

    /// One pass: `f` sees every point (absolute); returns how many.
    fn each(&self, f: &mut dyn FnMut([f64; 3])) -> Result<u64> {
        self.points.for_each(&mut |c| {
            for i in 0..c.len() {
                f(c.absolute(i));
            }
            Ok(())
        })
    }

    /// Points of the input decoded by a pass that read `n`.
    fn decoded(&self, n: u64) -> u64 {
        if self.reads_input {
            n
        } else {
            0
        }
    }

    /// Pass A: the bounds, seeds for the spacing probe (Algorithm R) and the point count.
    fn bounds_and_seeds(&mut self, seed: u64) -> Result<(Bounds, Vec<[f64; 3]>, u64)> {
        let t = Instant::now();
        let mut bounds = Bounds::default();
        const SEEDS: usize = 32;
        progress::pass(self.reads_input, "structure bounds");
        let mut seeds = Reservoir::seeded(SEEDS, Rng::new(seed, 0x5eed));
        let n = self.each(&mut |q| {
            bounds.add_point(q);
            seeds.push(q);
        })?;
        let seeds = seeds.into_points();
        if n == 0 {
            return Err(Error::NoPoints {
                path: self.path.clone(),
            });
        }
        let decoded = self.decoded(n);
        self.stages
            .push(Stage::since("structure bounds", t, n, n).decoded(decoded));
        Ok((bounds, seeds, n))
    }

    /// Pass B, unless cell and slice are both given: the measured point spacing, and the
    /// spacing to use (the measured one, or else a guess from the density, with a warning).
    fn spacing(
        &mut self,
        p: &VolumeParams,
        bounds: &Bounds,
        seeds: Vec<[f64; 3]>,
        n: u64,
    ) -> Result<(Option<f64>, f64)> {
        let t = Instant::now();
        let ext: Vec<f64> = (0..3).map(|a| bounds.max[a] - bounds.min[a]).collect();
        if let Some(axis) = (0..3).find(|a| ext[*a].is_nan() || ext[*a] <= 0.0) {
            return Err(Error::Invalid(format!(
                "{}: the points span no volume (their extent along {} is 0)",
                self.path.display(),
                ["x", "y", "z"][axis]
            )));
        }
        let surface = 2.0 * (ext[0] * ext[1] + ext[0] * ext[2] + ext[1] * ext[2]);
        let guess = (surface / n as f64).sqrt().max(f64::MIN_POSITIVE);
        let mut spacing_read = 0;
        let spacing_m = if p.cell_m.is_some() && p.slice_m.is_some() {
            None
        } else {
            progress::pass(self.reads_input, "point spacing");
            let mut probe = SpacingProbe::new(seeds, 10.0 * guess, 20_000);
            spacing_read = self.each(&mut |q| probe.add(q))?;
            probe.finish()
        };
        let decoded = self.decoded(spacing_read);
        self.stages
            .push(Stage::since("spacing", t, n, n).decoded(decoded));
        let spacing = spacing_m.unwrap_or_else(|| {
            if p.cell_m.is_none() || p.slice_m.is_none() {
                self.warnings.push(format!(
                    "{}: the point spacing could not be measured; using {guess:.4} from the density",
                    self.path.display()
                ));
            }
            guess
        });
        Ok((spacing_m, spacing))
    }

    /// The cell side and slab thickness: as given, else from the spacing.
    fn cell_and_slice(&self, p: &VolumeParams, spacing: f64) -> Result<(f64, f64)> {
        let cell = p.cell_m.unwrap_or(CELL_SPACINGS * spacing);
        let slice = p.slice_m.unwrap_or(SLICE_SPACINGS * spacing);
        if !(cell > 0.0 && slice > 0.0 && cell.is_finite() && slice.is_finite()) {
            return Err(Error::Invalid(format!(
                "{}: cannot slice: the points have no measurable spacing (all at one position?); give --cell and --slice",
                self.path.display()
            )));
        }
        Ok((cell, slice))
    }

    /// The lattice over `bounds` (and `z_span`), coarsened until its labels fit a quarter of
    /// the budget; and whether it had to be.
    fn lattice(
        &mut self,
        p: &VolumeParams,
        bounds: &Bounds,
        z_span: Option<ZSpan<'_>>,
        mut cell: f64,
        mut slice: f64,
    ) -> (Lattice, bool) {
        let (mut lo, mut hi) = (bounds.min, bounds.max);
        if let Some((a, b)) = z_span.map(|f| f(bounds)) {
            lo[2] = lo[2].min(a);
            hi[2] = hi[2].max(b);
        }
        let mut lattice = Lattice::covering(lo, hi, cell, slice, 4);
        let fitted_to_memory = lattice.voxels() / 4 > p.memory_bytes / 4;
        while lattice.voxels() / 4 > p.memory_bytes / 4 {
            cell *= 1.25;
            slice *= 1.25;
            lattice = Lattice::covering(lo, hi, cell, slice, 4);
        }
        if p.cell_m.is_some_and(|c| c != cell) || p.slice_m.is_some_and(|s| s != slice) {
            self.warnings.push(format!(
                "the lattice was coarsened to cell {cell:.4}, slice {slice:.4} to fit --memory"
            ));
        }
        (lattice, fitted_to_memory)
    }

    /// Pass C: the occupied voxels of `lattice`.
    fn occupancy(&mut self, lattice: Lattice, n: u64) -> Result<Voxels> {
        let t = Instant::now();
        progress::pass(self.reads_input, "occupancy");
        // The lattice's error names the cloud it was made for.
        Occupancy::new(lattice).map_err(|e| match e {
            Error::Invalid(msg) => Error::malformed(
                &self.path,
                format!("{msg} (its extent over --cell and --slice)"),
            ),
            e => e,
        })?;
        let bands = if self.reads_input { 1 } else { bands(n) };
        let (voxels, _) = Occupancy::of_points(lattice, self.points, bands)?;
        let decoded = self.decoded(n);
        self.stages
            .push(Stage::since("occupancy", t, n, voxels.all().len() as u64).decoded(decoded));
        Ok(voxels)
    }

    /// The sections of `voxels`, coarsened (twice at most) while too many are open rings; with
    /// the voxels they were labelled on and the longest opening bridged.
    fn sections(
        &mut self,
        mut voxels: Voxels,
        p: &VolumeParams,
        bounds: &Bounds,
    ) -> (Voxels, Sections, (f64, String)) {
        let t = Instant::now();
        progress::set_stage("sections");
        let bridge = bridge(p.bridge_m, bounds);
        let mut sections = Sections::new(&voxels, p.closing, bridge.0);
        for _ in 0..2 {
            let open = sections.open_share(&voxels);
            if open <= OPEN_SHARE {
                break;
            }
            voxels = voxels.coarsen(2, 2);
            sections = Sections::new(&voxels, p.closing, bridge.0);
            let l = voxels.lattice;
            self.warnings.push(format!(
                "{}: {:.0} % of the sections were open rings; coarsened to cell {:.4}, slice {:.4}",
                self.path.display(),
                open * 100.0,
                l.cell,
                l.slice
            ));
        }
        self.stages.push(Stage::since(
            "sections",
            t,
            voxels.all().len() as u64,
            voxels.lattice.voxels(),
        ));
        (voxels, sections, bridge)
    }
}

/// Points per band of slabs when the occupancy reads points held in memory or spilled
/// (`Occupancy::of_points`, which deals them to bands whose maps fill in parallel): about 2^19
/// points occupy a map that stays in cache (the 25 M bench scene: 4.14 M points, 0.78 M voxels,
/// 7 bands).
const BAND_POINTS: u64 = 1 << 19;

/// Bands of slabs for an occupancy of `n` points that are not decoded from the input.
fn bands(n: u64) -> usize {
    (n / BAND_POINTS).clamp(1, 16) as usize
}

/// The longest opening to bridge: the given one, or `BRIDGE_M` capped by the structure's size.
fn bridge(given: Option<f64>, b: &Bounds) -> (f64, String) {
    if let Some(m) = given {
        return (m, "given".into());
    }
    let narrow = (b.max[0] - b.min[0]).min(b.max[1] - b.min[1]);
    let cap = BRIDGE_SHARE * narrow;
    if cap < BRIDGE_M {
        (
            cap,
            format!(
                "{BRIDGE_SHARE} × the structure's narrower extent {narrow:.3} (under {BRIDGE_M})"
            ),
        )
    } else {
        (
            BRIDGE_M,
            format!("{BRIDGE_M}: the holes of photogrammetric surveys (the structure is {narrow:.1} wide)"),
        )
    }
}

impl Measured {
    /// The same points on a lattice `f` times coarser (for the sensitivity of a result to the
    /// cell and slice).
    pub fn coarsened(&self, f: usize, closing: usize) -> Measured {
        self.coarsened_from(self.voxels.coarsen(f, f), closing)
    }

    /// Other points (`points`: a variant of the structure) on this lattice made `f` times
    /// coarser, as `coarsened` makes it for these: the two compare like for like. Points off
    /// the lattice are left out.
    pub fn other_points_coarsened(
        &self,
        points: &dyn PointSet,
        f: usize,
        closing: usize,
    ) -> Result<Measured> {
        let bands = if points.decodes_input() {
            1
        } else {
            bands(self.points)
        };
        let (voxels, n) = Occupancy::of_points(self.voxels.lattice, points, bands)?;
        let mut m = self.coarsened_from(voxels.coarsen(f, f), closing);
        m.points = n;
        Ok(m)
    }

    fn coarsened_from(&self, voxels: Voxels, closing: usize) -> Measured {
        let sections = Sections::new(&voxels, closing, self.bridge.0);
        Measured {
            voxels,
            sections,
            spacing_m: self.spacing_m,
            bridge: self.bridge.clone(),
            bounds: self.bounds,
            points: self.points,
            fitted_to_memory: self.fitted_to_memory,
            stages: Vec::new(),
            warnings: Vec::new(),
        }
    }
}

/// One slab of the integrator's output.
#[derive(Debug, Clone, Serialize)]
pub struct Slab {
    /// Bottom height (absolute).
    pub z_m: f64,
    /// Cross-section area.
    pub area_m2: f64,
}

/// The JSON of `zedi volume` (stable keys).
#[derive(Debug, Clone, Serialize)]
pub struct VolumeReport {
    /// Σ area × thickness, cloud units³.
    pub volume_m3: f64,
    /// Height of the measured points (max z − min z).
    pub height_m: f64,
    /// Slabs with a non-empty section.
    pub slices: usize,
    /// Slab thickness.
    pub slice_m: f64,
    /// Cell side.
    pub cell_m: f64,
    /// Area method.
    pub area_method: AreaMethod,
    /// Measured point spacing (median nearest-neighbour distance), if measured.
    pub spacing_m: Option<f64>,
    /// Longest opening of a ring bridged by a chord.
    pub bridge_m: f64,
    /// Where the bridge came from.
    pub bridge_why: String,
    /// Points measured.
    pub points: u64,
    /// The lattice was coarsened to fit the memory budget.
    pub fitted_to_memory: bool,
    /// Bounds of the points.
    pub min: [f64; 3],
    /// Bounds of the points.
    pub max: [f64; 3],
    /// Every slab from the bottom.
    pub slabs: Vec<Slab>,
}

/// Section areas of `m` by `method`, one per slab.
pub fn areas(m: &Measured, method: AreaMethod) -> Vec<f64> {
    match method {
        AreaMethod::Raster => m.sections.areas(&m.voxels),
        AreaMethod::Convex | AreaMethod::Alpha => {
            let l = m.voxels.lattice;
            (0..l.nz)
                .into_par_iter()
                .map(|k| {
                    let pts: Vec<[f64; 2]> =
                        m.voxels.slab(k).iter().map(|v| l.mean_xy(v)).collect();
                    if method == AreaMethod::Alpha {
                        alpha::alpha_area(&pts, ALPHA_CELLS * l.cell)
                    } else {
                        hull::polygon_area(&hull::convex_hull(&pts)).max(0.0)
                    }
                })
                .collect()
        }
    }
}

/// The volume of `m` by `method`.
pub fn report(m: &Measured, method: AreaMethod) -> VolumeReport {
    report_of(m, method, areas(m, method))
}

/// The volume of `m` by `method` as it was before its sections changed (`saved`: the changed
/// slabs' labels then; `now`: the raster areas since), without the areas of the slabs the
/// change did not reach computed again.
pub fn report_before(
    m: &mut Measured,
    method: AreaMethod,
    saved: &mut Saved,
    now: &[f64],
) -> VolumeReport {
    let a = match method {
        AreaMethod::Raster => m.sections.areas_before(&m.voxels, saved, now),
        // From the voxels alone.
        AreaMethod::Convex | AreaMethod::Alpha => areas(m, method),
    };
    report_of(m, method, a)
}

/// The volume of `m` by `method` from its section areas `a`.
fn report_of(m: &Measured, method: AreaMethod, a: Vec<f64>) -> VolumeReport {
    let l = m.voxels.lattice;
    let slabs: Vec<Slab> = a
        .iter()
        .enumerate()
        .map(|(k, area)| Slab {
            z_m: l.bottom(k),
            area_m2: *area,
        })
        .collect();
    VolumeReport {
        volume_m3: a.iter().sum::<f64>() * l.slice,
        height_m: m.bounds.max[2] - m.bounds.min[2],
        slices: a.iter().filter(|v| **v > 0.0).count(),
        slice_m: l.slice,
        cell_m: l.cell,
        area_method: method,
        spacing_m: m.spacing_m,
        bridge_m: m.bridge.0,
        bridge_why: m.bridge.1.clone(),
        points: m.points,
        fitted_to_memory: m.fitted_to_memory,
        min: m.bounds.min,
        max: m.bounds.max,
        slabs,
    }
}

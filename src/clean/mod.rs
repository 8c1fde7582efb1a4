//! Cleaning a survey cloud down to the monument, on the stream, as the published method does it:
//! ROI crop → ground plane by MSAC → statistical outliers → Euclidean clusters → keep the
//! monument (the largest cluster in the ROI).
//!
//! ```text
//! pass 1  bounds + column counts + reservoir sample (stream)   → MSAC plane, ROI
//! pass 2  ROI ∩ above the plane → candidates       (stream)   → tiles (+ the kept log)
//!         SOR distances, clusters                  (tiles with halos, rayon; exact)
//! pass 3  the kept points written                  (stream, by `zedi clean`)
//! ```
//!
//! `clean` runs them as named passes, each handing the next what it found in a small struct:
//! `bounds_and_sample` (`Scan`) → `ground_and_roi` (`GroundFit`) → `plan_tiles` (`Layout`) →
//! `candidates` (`Candidates`) → `statistical_outliers`, `radius_outliers` (`Outliers`) →
//! `clusters` (`Monument`) → `cleaned`; the parameters `--auto-params` measures are replaced in
//! the `Journal` the passes share, so each reads the values the earlier ones chose.
//!
//! The input is decoded twice, or once when its decode is expensive (LAZ, E57, text) and the
//! caller gave a spill folder: pass 1 then writes the points it decoded to a spill file that
//! pass 2 reads instead (`spill`). Later stages of `zedi run` (volume, Hough, the monument's
//! cloud) read the candidates the cleaning kept, in input order (`Kept`), not the input.
//!
//! Memory: the voxel grid, the sample, the candidates (in memory, or spilled to one file per
//! tile when the budget is short), the kept log beside them, and the working sets of the tiles
//! being processed; one class byte per input point only when `Outputs::classes` asks for it.
//! `clean` plans tile sizes from `--memory` and refuses only when even spilled tiles of a few
//! thousand points would not fit.

pub mod auto;
pub mod ground;
pub mod kept;
pub mod spill;
pub mod tiled;

use std::time::Instant;

use serde::Serialize;

use crate::cloud::{Bounds, Columns, PointChunk};
use crate::cluster::ranked_sets;
use crate::error::{Error, Result};
use crate::filter::{resolve_roi, Roi, RoiSpec, SorStats};
use crate::fit::{fit_plane_msac, least_squares_plane, MsacParams, Plane, PlaneFit};
use crate::io::Source;
use crate::rng::Rng;
use crate::stream::{for_each_chunk, progress, StreamOptions};
use crate::voxels::{ColumnCounts, VoxelGrid};
use auto::AutoReport;
use ground::{Ground, LocalGround};
pub use kept::Kept;
use spill::Spill;
use tiled::{Cand, TileGrid, TileWriter};

/// Class codes written with `--keep-classes` (ASPRS): never classified / other.
pub const CLASS_OTHER: u8 = 1;
/// Ground: plane inliers and everything below the plane.
pub const CLASS_GROUND: u8 = 2;
/// The monument.
pub const CLASS_MONUMENT: u8 = 6;
/// Noise: statistical outliers.
pub const CLASS_NOISE: u8 = 7;

/// The ground model of `--ground`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GroundModel {
    /// One MSAC plane (refined in the ROI): the default.
    Plane,
    /// A plane per 10 m tile from the voxel columns' lowest points, blended.
    Local,
}

/// Where a parameter's value comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Provenance {
    /// An option or catalog entry gave it.
    Given,
    /// The published study's value.
    Published,
    /// To be measured on the cloud (the published value when it cannot be measured).
    Measured,
}

/// Where the cleaning's data-dependent parameters come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Derive {
    /// The ground-plane distance, from the ground's noise.
    pub plane_distance: Provenance,
    /// The SOR std ratio, from the spread of the mean neighbour distances.
    pub sor_std_ratio: Provenance,
    /// The cluster distance, from the mean neighbour distances.
    pub cluster_distance: Provenance,
}

impl Derive {
    /// Every value the published one.
    pub const NONE: Derive = Derive {
        plane_distance: Provenance::Published,
        sor_std_ratio: Provenance::Published,
        cluster_distance: Provenance::Published,
    };
    /// Every value measured.
    pub const ALL: Derive = Derive {
        plane_distance: Provenance::Measured,
        sor_std_ratio: Provenance::Measured,
        cluster_distance: Provenance::Measured,
    };

    fn any(self) -> bool {
        [
            self.plane_distance,
            self.sor_std_ratio,
            self.cluster_distance,
        ]
        .contains(&Provenance::Measured)
    }
}

/// One parameter as used, and where its value came from (report.json's `parameters_used`).
#[derive(Debug, Clone, Serialize)]
pub struct Choice {
    /// The option's name.
    pub name: &'static str,
    /// The value used.
    pub value: f64,
    /// `given`, `published` or `measured`.
    pub from: Provenance,
    /// What was measured and the rule, or why the value stands.
    pub why: String,
}

/// Parameters of `clean`, with their defaults (see docs for where they come from).
#[derive(Debug, Clone, Serialize)]
pub struct CleanParams {
    /// Region of interest.
    pub roi: RoiSpec,
    /// Margin around an automatic ROI, cloud units.
    pub roi_margin_m: f64,
    /// Ground plane fit.
    pub plane: MsacParams,
    /// Points sampled (reservoir) for the plane fit.
    pub sample_points: usize,
    /// Neighbours of statistical outlier removal.
    pub sor_k: usize,
    /// Threshold of statistical outlier removal: mean + ratio × sd.
    pub sor_std_ratio: f64,
    /// Points closer than this are in one cluster.
    pub cluster_distance_m: f64,
    /// Smallest cluster kept as a cluster.
    pub min_cluster_points: usize,
    /// Side of a voxel column.
    pub voxel_m: f64,
    /// Side of a tile (default: about a million candidate points per tile).
    pub tile_m: Option<f64>,
    /// Memory budget, bytes.
    pub memory_bytes: u64,
    /// Radius outlier removal: (radius, fewest other points within it), after SOR.
    pub radius_outliers: Option<(f64, usize)>,
    /// Spill tiles to disk even when they would fit in memory.
    pub force_spill: bool,
    /// The ground points are measured against: the global plane or a local model.
    pub ground_model: GroundModel,
    /// Which of the plane distance, cluster distance and SOR ratio are measured on the cloud
    /// (the rest are used as given).
    pub derive: Derive,
    /// The ground-plane distance used to classify ground (the plane fit's own, or derived).
    #[serde(rename = "plane_distance_m")]
    pub ground_distance_m: Option<f64>,
    /// Where spilled tiles go (default: the system's temporary folder).
    #[serde(skip)]
    pub spill_dir: Option<std::path::PathBuf>,
    /// What the caller needs from the cleaning besides its report.
    #[serde(skip)]
    pub outputs: Outputs,
}

/// What `clean` hands back besides its report (what later stages read instead of the input).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Outputs {
    /// A class per input point (`Cleaned::classes`): one byte per point, for writing every
    /// point with its class.
    pub classes: bool,
    /// The candidates and the monument among them (`Cleaned::kept`).
    pub kept: bool,
    /// The kept points also carry the source's colour, intensity and class (to write them).
    pub attributes: bool,
    /// The kept points also mark the monument found at half and at twice the cluster distance
    /// (`Kept::variant`, for the uncertainty).
    pub cluster_variants: bool,
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs {
            classes: true,
            kept: false,
            attributes: false,
            cluster_variants: false,
        }
    }
}

impl Default for CleanParams {
    fn default() -> Self {
        CleanParams {
            roi: RoiSpec::Auto,
            roi_margin_m: 2.0,
            plane: MsacParams::default(),
            sample_points: 200_000,
            sor_k: 8,
            sor_std_ratio: 1.0,
            cluster_distance_m: 0.17,
            min_cluster_points: 1,
            voxel_m: 1.0,
            tile_m: None,
            memory_bytes: 1 << 30,
            radius_outliers: None,
            force_spill: false,
            derive: Derive::NONE,
            ground_distance_m: None,
            ground_model: GroundModel::Plane,
            spill_dir: None,
            outputs: Outputs::default(),
        }
    }
}

/// Time and counts of one stage.
#[derive(Debug, Clone, Serialize)]
pub struct Stage {
    /// Name.
    pub name: &'static str,
    /// Wall time, seconds.
    pub seconds: f64,
    /// Points in.
    pub points_in: u64,
    /// Points out.
    pub points_out: u64,
    /// Points this stage decoded from the input file (0 when it read what an earlier stage
    /// kept): a run's sum is the number of passes over the input times its points.
    pub points_decoded: u64,
    /// Points this stage read back from the spill of an earlier stage's decode (`spill`)
    /// instead of decoding the input again.
    pub points_from_spill: u64,
    /// The process's peak resident memory when the stage ended, bytes (where the platform tells).
    pub peak_rss_bytes: Option<u64>,
}

impl Stage {
    /// A stage that started at `started` and has just finished.
    pub fn since(name: &'static str, started: Instant, points_in: u64, points_out: u64) -> Stage {
        Stage {
            name,
            seconds: started.elapsed().as_secs_f64(),
            points_in,
            points_out,
            points_decoded: 0,
            points_from_spill: 0,
            peak_rss_bytes: crate::memory::peak_rss_bytes(),
        }
    }

    /// The same stage, recorded as having decoded `n` points of the input.
    pub fn decoded(mut self, n: u64) -> Stage {
        self.points_decoded = n;
        self
    }

    /// The same stage, recorded as having read `n` points from a spill.
    pub fn from_spill(mut self, n: u64) -> Stage {
        self.points_from_spill = n;
        self
    }
}

/// The fitted ground plane, in absolute coordinates.
#[derive(Debug, Clone, Serialize)]
pub struct PlaneReport {
    /// Unit normal, pointing up.
    pub normal: [f64; 3],
    /// normal · p + offset = 0 on the plane.
    pub offset: f64,
    /// Points classified as ground (inliers and below the plane) in the ROI.
    pub inliers: u64,
    /// RMS distance of the sample's inliers, cloud units.
    pub rms_m: f64,
    /// Tilt from vertical, degrees.
    pub tilt_deg: f64,
}

impl PlaneReport {
    /// The plane itself.
    pub fn plane(&self) -> Plane {
        Plane {
            normal: self.normal,
            offset: self.offset,
        }
    }
}

/// How `clean` fitted its budget.
#[derive(Debug, Clone, Serialize)]
pub struct MemoryReport {
    /// The `--memory` budget.
    pub budget_bytes: u64,
    /// What the plan expected to use at the peak.
    pub estimate_bytes: u64,
    /// Whether the tiles were spilled to a temporary folder.
    pub spilled: bool,
    /// Side of a tile.
    pub tile_m: f64,
    /// Candidates in the largest tile.
    pub largest_tile: u64,
}

/// The ROI used.
#[derive(Debug, Clone, Serialize)]
pub struct RoiReport {
    /// Lower corner (z may be −∞, printed as null).
    pub min: [Option<f64>; 3],
    /// Upper corner.
    pub max: [Option<f64>; 3],
    /// How it was chosen.
    pub how: String,
}

/// What `clean` did: the JSON summary of `zedi clean` (stable keys).
#[derive(Debug, Clone, Serialize)]
pub struct CleanReport {
    /// Points read.
    pub points_in: u64,
    /// Points inside the ROI.
    pub points_roi: u64,
    /// Outliers removed (statistical, plus radius outliers when asked for).
    pub outliers: u64,
    /// Of those, radius outliers.
    pub radius_outliers: u64,
    /// Ground points removed (plane inliers and below).
    pub ground: u64,
    /// Clusters found among the rest.
    pub clusters: u64,
    /// Points of the monument (the largest cluster).
    pub points_kept: u64,
    /// Sizes of the largest clusters, largest first (at most 10).
    pub largest_clusters: Vec<u32>,
    /// The ground plane, if one was found.
    pub plane: Option<PlaneReport>,
    /// The ROI.
    pub roi: RoiReport,
    /// Bounds of the whole cloud.
    #[serde(skip)]
    pub bounds: Bounds,
    /// Tiles used for the neighbourhood stages.
    pub tiles: usize,
    /// How the neighbourhood stages fitted the memory budget.
    pub memory: MemoryReport,
    /// Stages in order.
    pub stages: Vec<Stage>,
    /// Parameters as used: the measured ones where they were derived.
    pub params: CleanParams,
    /// What was measured and chosen from the data (null when nothing was derived).
    pub auto_params: Option<AutoReport>,
    /// The data-dependent parameters as used, each with where its value came from.
    pub choices: Vec<Choice>,
}

/// The result: the report, and what `CleanParams::outputs` asked for.
#[derive(Debug)]
pub struct Cleaned {
    /// Summary.
    pub report: CleanReport,
    /// Class code per input point (`CLASS_*`, in stream order); empty unless asked for.
    pub classes: Vec<u8>,
    /// The candidates and the monument, when asked for.
    pub kept: Option<Kept>,
    /// Warnings for the user (no plane found, …).
    pub warnings: Vec<String>,
}

/// The data-dependent parameters as used by `p` (after derivation), with their provenance: a
/// parameter to be measured that could not be keeps its published value and says so.
fn choices(p: &CleanParams, auto: Option<&AutoReport>) -> Vec<Choice> {
    let line =
        |prefix: &str| auto.and_then(|a| a.why.iter().find(|w| w.starts_with(prefix)).cloned());
    let one = |name: &'static str, value: f64, from: Provenance, prefix: &str| {
        let (from, why) = match (from, line(prefix)) {
            (Provenance::Measured, Some(w)) => (from, w),
            (Provenance::Measured, None) => (
                Provenance::Published,
                "could not be measured on this cloud: the published value".to_string(),
            ),
            (Provenance::Given, _) => (from, "given".to_string()),
            (Provenance::Published, _) => (from, "the published study's value".to_string()),
        };
        Choice {
            name,
            value,
            from,
            why,
        }
    };
    vec![
        one(
            "plane_distance_m",
            p.plane.max_distance,
            p.derive.plane_distance,
            "plane distance",
        ),
        one(
            "sor_std_ratio",
            p.sor_std_ratio,
            p.derive.sor_std_ratio,
            "SOR std ratio",
        ),
        one(
            "cluster_distance_m",
            p.cluster_distance_m,
            p.derive.cluster_distance,
            "cluster distance",
        ),
    ]
}

/// Sample points an explicit box needs for its own ground fit.
const LOCAL_FIT_MIN_SAMPLE: usize = 500;

/// `roi` scaled by `f` about its centre in x and y (z unchanged).
fn grown_roi(roi: &Roi, f: f64) -> Roi {
    let mut g = roi.clone();
    for a in 0..2 {
        if roi.min[a].is_finite() && roi.max[a].is_finite() {
            let (c, h) = (
                (roi.min[a] + roi.max[a]) / 2.0,
                (roi.max[a] - roi.min[a]) / 2.0,
            );
            g.min[a] = c - f * h;
            g.max[a] = c + f * h;
        }
    }
    g
}

/// The plane refitted by least squares on the sample's inliers inside the ROI (kept when the
/// refit stays within the angle constraint and has enough support).
fn refine_in_roi(
    fit: PlaneFit,
    sample: &[[f64; 3]],
    sample_abs: &[[f64; 3]],
    roi: &Roi,
    p: &MsacParams,
) -> PlaneFit {
    let t = p.max_distance;
    let near = || {
        sample
            .iter()
            .zip(sample_abs)
            .filter(|(q, a)| roi.contains(**a) && fit.plane.distance(**q).abs() < t)
            .map(|(q, _)| *q)
    };
    if near().count() < 100 {
        return fit;
    }
    let Some(refit) = least_squares_plane(near()) else {
        return fit;
    };
    let refit = refit.oriented(p.reference.unwrap_or([0.0, 0.0, 1.0]));
    if p.reference
        .is_some_and(|r| refit.angle_to(r) >= p.max_angle_deg.to_radians())
    {
        return fit;
    }
    let (inliers, sq) = near()
        .map(|q| refit.distance(q))
        .filter(|e| e.abs() < t)
        .fold((0usize, 0.0), |(n, s), e| (n + 1, s + e * e));
    PlaneFit {
        plane: refit,
        inliers,
        rms: (sq / inliers.max(1) as f64).sqrt(),
        trials: fit.trials,
    }
}

/// Bytes the process holds whatever the cloud: the binary, allocator, thread stacks.
const BASE_BYTES: u64 = 24 << 20;
/// Spill buffers across all tiles.
const SPILL_BUFFER_BYTES: usize = 8 << 20;
/// Per candidate with tiles in memory: the candidate (16), the stable sort's scratch (8), and
/// later the SOR distance (4) or the keep flag and union-find (9).
const MEMORY_PER_CANDIDATE: u64 = 28;
/// Per candidate with tiles on disk: the SOR distance, then the keep flag and union-find.
const DISK_PER_CANDIDATE: u64 = 10;
/// Per point of a tile with its halo being worked on: the k-NN grids, the cluster cells, the
/// gathered copy and the results.
const WORKING_PER_POINT: u64 = 160;
/// Most candidates wanted in a tile (the working set stays near 100 MB).
const MAX_TILE: u64 = 600_000;
/// Fewest candidates in a tile before the halos' overhead dominates.
const MIN_TILE: u64 = 5_000;

/// Voxel columns overlapping the ROI: (x, y) of the centre and count.
fn roi_columns(grid: &VoxelGrid, roi: &Roi) -> Vec<(f64, f64, u32)> {
    grid.cells
        .iter()
        .enumerate()
        .filter(|(_, c)| c.count > 0)
        .filter_map(|(k, c)| {
            let [x, y] = grid.centre(k);
            (x >= roi.min[0] - grid.cell
                && x <= roi.max[0] + grid.cell
                && y >= roi.min[1] - grid.cell
                && y <= roi.max[1] + grid.cell)
                .then_some((x, y, c.count))
        })
        .collect()
}

/// Most tiles of a given `--tile` (a spilled tile may become a file of its own).
const MAX_TILES: u64 = 1 << 20;
/// Bytes of the per-tile tables, a tile (counts, offsets, the spill buffers' headers of the
/// tile and of its four strips).
const TILE_TABLE_BYTES: u64 = 192;

/// How the neighbourhood stages will run.
#[derive(Debug, Clone, Copy)]
struct MemoryPlan {
    spill: bool,
    tile_m: f64,
    batch: usize,
    estimate: u64,
}

/// The tile side whose fullest tile (estimated from the voxel columns) holds at most `most`
/// points.
fn tile_side_for(
    columns: &[(f64, f64, u32)],
    origin: [f64; 3],
    extent: [f64; 2],
    most: u64,
) -> f64 {
    let mut side = extent[0].max(extent[1]).max(1.0) + 1.0;
    loop {
        let g = TileGrid::new(extent[0], extent[1], side);
        let mut count = vec![0u64; g.tiles()];
        for &(x, y, c) in columns {
            let p = [(x - origin[0]) as f32, (y - origin[1]) as f32, 0.0];
            count[g.tile_of_point(&p)] += u64::from(c);
        }
        if count.iter().max().copied().unwrap_or(0) <= most || side < 2.0 {
            return side;
        }
        side *= 0.8;
    }
}

/// Memory or disk, tile side and parallel tiles, from the budget: memory when everything fits
/// with tiles of a useful size, else spilled tiles as large as the budget allows.
fn plan_memory(
    p: &CleanParams,
    fixed: u64,
    candidates: u64,
    columns: &[(f64, f64, u32)],
    origin: [f64; 3],
    extent: [f64; 2],
    kept_per: u64,
) -> std::result::Result<MemoryPlan, String> {
    let batch = rayon::current_num_threads().max(1);
    let budget = p.memory_bytes;
    if let Some(side) = p.tile_m {
        // The per-tile tables (counts, offsets, spill buffers) come before any point.
        let tiles = TileGrid::new(extent[0], extent[1], side).tiles() as u64;
        if tiles > MAX_TILES || tiles * TILE_TABLE_BYTES > budget / 4 {
            return Err(format!(
                "--tile {} cuts the ROI ({:.1} × {:.1}) into {tiles} tiles; at most {MAX_TILES}, whose tables ({TILE_TABLE_BYTES} B a tile) fit a quarter of the --memory budget of {} MiB: give a larger --tile",
                crate::limits::num(side),
                extent[0],
                extent[1],
                budget >> 20
            ));
        }
    }
    let plan = |spill: bool, per: u64, min_tile: u64| -> Option<MemoryPlan> {
        // The kept points are on disk when the tiles are.
        let per = per + if spill { 0 } else { kept_per };
        let base = fixed + candidates * per + if spill { SPILL_BUFFER_BYTES as u64 } else { 0 };
        let room = budget.checked_sub(base)?;
        // The halo adds about half a tile at small sides.
        let most = (room / (batch as u64 * WORKING_PER_POINT * 3 / 2)).min(MAX_TILE);
        if most < min_tile {
            return None;
        }
        let tile_m = p
            .tile_m
            .unwrap_or_else(|| tile_side_for(columns, origin, extent, most));
        Some(MemoryPlan {
            spill,
            tile_m,
            batch,
            estimate: base + most * batch as u64 * WORKING_PER_POINT * 3 / 2,
        })
    };
    (!p.force_spill)
        .then(|| plan(false, MEMORY_PER_CANDIDATE, MAX_TILE / 4))
        .flatten()
        .or_else(|| plan(true, DISK_PER_CANDIDATE, MIN_TILE))
        .ok_or_else(|| {
            format!(
                "cleaning needs at least about {} MiB (about {candidates} candidate points in the ROI, tiles spilled to disk), over the --memory budget of {} MiB; raise --memory or narrow --roi",
                (fixed
                    + candidates * DISK_PER_CANDIDATE
                    + SPILL_BUFFER_BYTES as u64
                    + MIN_TILE * batch as u64 * WORKING_PER_POINT * 3 / 2)
                    >> 20,
                budget >> 20
            )
        })
}

/// The ranks of the monument's points when the candidates are clustered at `distance`, whose
/// components are `sets` (over all kept points). At a shorter distance than the monument's the
/// clusters split it, so only its points (`in_monument`) count, unless its largest piece is no
/// larger than `second`, the next cluster found at the cleaning's distance (then another
/// cluster may be the largest, and all count). The pieces of the monument are sets of `sets`
/// as they stand: no path shorter than the cleaning's distance leaves it.
fn variant_monument(
    tiled: &tiled::Tiled,
    (distance, sets): (f64, &mut crate::cluster::UnionFind),
    keep: &[bool],
    in_monument: &[bool],
    second: u32,
    p: &CleanParams,
) -> Result<Vec<u32>> {
    let mut largest = |mask: &[bool]| {
        ranked_sets(sets, mask, p.min_cluster_points)
            .first()
            .copied()
    };
    let mut pick = None;
    if distance < p.cluster_distance_m {
        pick = largest(in_monument)
            .filter(|f| f.size > second)
            .map(|f| (f, in_monument));
    }
    let pick = pick.or_else(|| largest(keep).map(|f| (f, keep)));
    let mut marks = Vec::new();
    if let Some((m, mask)) = pick {
        tiled.for_each_id(|i, rank| {
            if mask[i] && sets.find(i as u32) == m.root {
                marks.push(rank);
            }
        })?;
    }
    Ok(marks)
}

/// Runs passes 1–2 over `source` (`zedi clean` streams pass 3 with `classes`): each pass below
/// takes what the ones before it found and hands on what the next ones read.
pub fn clean(source: &dyn Source, opts: &StreamOptions, p: &CleanParams) -> Result<Cleaned> {
    let mut j = Journal::new(source, p);
    let mut o = opts.clone();
    o.columns = Columns::XYZ;
    let mut spill = start_spill(source, &mut j);
    let scan = bounds_and_sample(source, &o, &mut spill, &mut j)?;
    let ground = ground_and_roi(&scan, &mut j)?;
    let layout = plan_tiles(source, opts, &scan, &ground, &j)?;
    let cands = candidates(source, &o, &scan, &ground, &layout, spill, &mut j)?;
    let out = statistical_outliers(&cands, &layout.plan, &mut j)?;
    let out = radius_outliers(&cands, &layout.plan, out, &mut j)?;
    let (cands, monument) = clusters(cands, &out, &layout.plan, &mut j)?;
    Ok(cleaned(j, scan, ground, layout.plan, cands, out, monument))
}

/// What the passes share as they go: the parameters as used (those `--auto-params` measures
/// replaced once measured, so that later passes read the values chosen), what was measured,
/// the stages done and the warnings.
struct Journal {
    path: std::path::PathBuf,
    p: CleanParams,
    auto: Option<AutoReport>,
    stages: Vec<Stage>,
    warnings: Vec<String>,
}

impl Journal {
    fn new(source: &dyn Source, p: &CleanParams) -> Journal {
        // The parameters used: the caller's, or those `--auto-params` derives along the way.
        let p = p.clone();
        let auto = p.derive.any().then(|| AutoReport {
            sor_k: p.sor_k,
            ..AutoReport::default()
        });
        Journal {
            path: source.meta().path.clone(),
            p,
            auto,
            stages: Vec::new(),
            warnings: Vec::new(),
        }
    }
}

/// Pass 1: the whole cloud's extent, its voxel columns and a sample of it.
struct Scan {
    /// Points read.
    n: u64,
    /// The source's origin, which the sample is relative to.
    origin: [f64; 3],
    bounds: Bounds,
    /// The grid over the bounds, with the column counts.
    grid: VoxelGrid,
    /// The reservoir sample, relative to `origin`.
    sample: Vec<[f64; 3]>,
}

/// The spill pass 1 writes for pass 2 (`spill`): when the input's decode is expensive and the
/// caller gave a folder for it. `None`, with a warning, when it cannot be created.
fn start_spill(source: &dyn Source, j: &mut Journal) -> Option<Spill> {
    let dir = j.p.spill_dir.as_deref()?;
    if !spill::worth_it(source) {
        return None;
    }
    let columns = kept_columns(source, &j.p);
    Spill::create(dir, columns, source.meta().origin)
        .map_err(|e| j.warnings.push(spill::lost(dir, &e)))
        .ok()
}

/// Appends `c` to the spill; a spill that cannot take it is dropped (its file removed), and
/// why is kept for the warning.
fn spill_chunk(spill: &mut Option<Spill>, lost: &mut Option<Error>, c: &PointChunk) {
    if let Some(s) = spill {
        if let Err(e) = s.push(c) {
            *lost = Some(e);
            *spill = None;
        }
    }
}

/// The columns the kept points carry: colour, intensity and class (those the source has) when
/// a later stage writes or draws them, else x, y, z only.
fn kept_columns(source: &dyn Source, p: &CleanParams) -> Columns {
    if p.outputs.attributes {
        Columns::ALL.present_in(&source.meta().schema)
    } else {
        Columns::XYZ
    }
}

/// Pass 1: bounds, column counts and a reservoir sample (Algorithm R, seeded: reproducible);
/// every point also goes to `spill`, when there is one, with the columns pass 2 reads.
fn bounds_and_sample(
    source: &dyn Source,
    o: &StreamOptions,
    spill: &mut Option<Spill>,
    j: &mut Journal,
) -> Result<Scan> {
    let p = &j.p;
    let t = Instant::now();
    let mut o = o.clone();
    if let Some(s) = spill {
        o.columns = s.columns();
    }
    let mut lost = None;
    let origin = source.meta().origin;
    let mut bounds = Bounds::default();
    let mut counts = ColumnCounts::new(p.voxel_m);
    let mut sample: Vec<[f64; 3]> = Vec::with_capacity(
        p.sample_points
            .min(source.meta().declared_points.unwrap_or(0) as usize),
    );
    let mut rng = Rng::new(p.plane.seed, 0x5a6d);
    let mut seen = 0u64;
    progress::reading("bounds and sample");
    let s1 = for_each_chunk(source, &o, |c| {
        spill_chunk(spill, &mut lost, c);
        bounds.add_chunk(c);
        counts.add_chunk(c);
        for i in 0..c.len() {
            let a = c.absolute(i);
            let rel = [a[0] - origin[0], a[1] - origin[1], a[2] - origin[2]];
            if sample.len() < p.sample_points {
                sample.push(rel);
            } else {
                let j = (rng.f64() * (seen + 1) as f64) as u64;
                if (j as usize) < p.sample_points {
                    sample[j as usize] = rel;
                }
            }
            seen += 1;
        }
        Ok(())
    })?;
    if let (Some(e), Some(dir)) = (lost, &p.spill_dir) {
        j.warnings.push(spill::lost(dir, &e));
    }
    let n = s1.points;
    if n == 0 {
        return Err(Error::NoPoints {
            path: j.path.clone(),
        });
    }
    if n > u64::from(u32::MAX) {
        return Err(Error::Invalid(format!(
            "{}: {n} points: clean handles at most 2^32 − 1",
            j.path.display()
        )));
    }
    // The grid over the bounds (the ROI and the local ground read its geometry), with the
    // column counts the memory plan reads.
    let mut grid = VoxelGrid::new(&bounds, p.voxel_m);
    counts.onto(&mut grid);
    drop(counts);
    j.stages
        .push(Stage::since("bounds+sample", t, n, n).decoded(s1.points));
    Ok(Scan {
        n,
        origin,
        bounds,
        grid,
        sample,
    })
}

/// `pl`, relative to `origin`, in absolute coordinates.
fn to_abs(pl: Plane, origin: [f64; 3]) -> Plane {
    Plane {
        normal: pl.normal,
        offset: pl.offset - (0..3).map(|k| pl.normal[k] * origin[k]).sum::<f64>(),
    }
}

/// The ground plane and the ROI.
struct GroundFit {
    roi: Roi,
    /// The plane, relative to the source's origin; `None` when none was found.
    fit: Option<PlaneFit>,
    /// The sample in absolute coordinates.
    sample_abs: Vec<[f64; 3]>,
}

/// The ground: MSAC on the whole sample (where ground dominates) finds the plane and with it
/// the ROI; the plane is then refined by least squares on the sample's inliers inside the ROI.
/// (A free MSAC inside the ROI, as the published method does, can lock onto a terrace top
/// when the monument fills the ROI.)
fn ground_and_roi(scan: &Scan, j: &mut Journal) -> Result<GroundFit> {
    let Scan {
        origin,
        bounds,
        grid,
        sample,
        ..
    } = scan;
    let (origin, p, path) = (*origin, &mut j.p, &j.path);
    let t = Instant::now();
    progress::set_stage("ground plane and ROI");
    let global = fit_plane_msac(sample, &p.plane);
    let sample_abs: Vec<[f64; 3]> = sample
        .iter()
        .map(|q| [q[0] + origin[0], q[1] + origin[1], q[2] + origin[2]])
        .collect();
    let roi = resolve_roi(
        &p.roi,
        bounds,
        grid,
        global.as_ref().map(|f| to_abs(f.plane, origin)).as_ref(),
        &sample_abs,
        p.roi_margin_m,
    )
    .map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
    let global = fit_in_box(global, &roi, sample, &sample_abs, p);
    let fit = global.map(|g| refine_in_roi(g, sample, &sample_abs, &roi, &p.plane));
    if let (Some(a), Some(f), true) = (
        j.auto.as_mut(),
        fit.as_ref(),
        p.derive.plane_distance == Provenance::Measured,
    ) {
        if let Some(sigma) = auto::plane_noise(sample, &f.plane) {
            let d = (2.5 * sigma).clamp(0.05, 0.5);
            a.noise_m = Some(sigma);
            a.plane_distance_m = Some(d);
            a.why.push(format!(
                "plane distance {d:.3}: 2.5 × σ = {sigma:.4}, the robust spread (1.4826 × MAD) of the sample's residuals within 1 m of the plane"
            ));
            p.plane.max_distance = d;
        }
    }
    if fit.is_none() {
        j.warnings.push(format!(
            "{}: no ground plane within {}° of the reference; nothing is removed as ground",
            path.display(),
            p.plane.max_angle_deg
        ));
    }
    j.stages.push(Stage::since(
        "plane",
        t,
        sample.len() as u64,
        fit.as_ref().map_or(0, |f| f.inliers as u64),
    ));
    Ok(GroundFit {
        roi,
        fit,
        sample_abs,
    })
}

/// The plane for an explicit box: a box the user gave may hold another ground than the whole
/// survey's (a site of a mosaic on its own terrace or slope): there, MSAC runs on the sample
/// inside the box grown to twice its size, so ground dominates it even when the monument fills
/// the box. Otherwise `global`.
fn fit_in_box(
    global: Option<PlaneFit>,
    roi: &Roi,
    sample: &[[f64; 3]],
    sample_abs: &[[f64; 3]],
    p: &CleanParams,
) -> Option<PlaneFit> {
    match (&p.roi, global) {
        (RoiSpec::Box { .. }, g) => {
            let grown = grown_roi(roi, 2.0);
            let local: Vec<[f64; 3]> = sample
                .iter()
                .zip(sample_abs)
                .filter(|(_, a)| grown.contains(**a))
                .map(|(q, _)| *q)
                .collect();
            if local.len() >= LOCAL_FIT_MIN_SAMPLE {
                fit_plane_msac(&local, &p.plane).or(g)
            } else {
                g
            }
        }
        (_, g) => g,
    }
}

/// Where the candidates go: their frame, how many are expected, what is kept of each, and the
/// tiles the memory budget allows.
struct Layout {
    /// The candidates' origin: the ROI's corner within the bounds, at the bounds' lowest z.
    roi_origin: [f64; 3],
    /// The ROI's extent in x and y within the bounds, from `roi_origin`.
    extent: [f64; 2],
    /// Candidates expected, from the voxel counts and the sample.
    cand_estimate: u64,
    /// The columns the kept points carry.
    kept_columns: Columns,
    plan: MemoryPlan,
}

/// Estimates the candidates (the ROI's points less the ground) and plans the tiles for them
/// within the memory budget.
fn plan_tiles(
    source: &dyn Source,
    opts: &StreamOptions,
    scan: &Scan,
    ground: &GroundFit,
    j: &Journal,
) -> Result<Layout> {
    let (
        Scan {
            n, bounds, grid, ..
        },
        roi,
    ) = (scan, &ground.roi);
    let (p, path) = (&j.p, &j.path);
    let roi_origin = [
        roi.min[0].max(bounds.min[0]),
        roi.min[1].max(bounds.min[1]),
        bounds.min[2],
    ];
    let extent = [
        (roi.max[0].min(bounds.max[0]) - roi_origin[0]).max(0.0),
        (roi.max[1].min(bounds.max[1]) - roi_origin[1]).max(0.0),
    ];
    let (columns, cand_estimate) = estimate_candidates(scan, ground, p);
    let outputs = p.outputs;
    let kept_columns = kept_columns(source, p);
    // Per candidate beyond the tiles: its record kept for the later stages, and its input id
    // when classes per input point are asked for.
    let kept_per = if outputs.kept {
        Kept::memory_per_record(kept_columns) as u64
    } else {
        0
    } + if outputs.classes { 4 } else { 0 };
    let fixed = if outputs.classes { *n } else { 0 }
        + grid.cells.len() as u64 * 32
        + p.sample_points as u64 * 48
        + opts.memory_bound_bytes() as u64
        + BASE_BYTES;
    let plan = plan_memory(
        p,
        fixed,
        cand_estimate,
        &columns,
        roi_origin,
        extent,
        kept_per,
    )
    .map_err(|m| Error::Invalid(format!("{}: {m}", path.display())))?;
    Ok(Layout {
        roi_origin,
        extent,
        cand_estimate,
        kept_columns,
        plan,
    })
}

/// The voxel columns over the ROI, and the candidates expected: the ROI's points less the
/// ground, in the sample's proportion (and a margin).
fn estimate_candidates(
    scan: &Scan,
    ground: &GroundFit,
    p: &CleanParams,
) -> (Vec<(f64, f64, u32)>, u64) {
    let (
        Scan { grid, sample, .. },
        GroundFit {
            roi,
            fit,
            sample_abs,
        },
    ) = (scan, ground);
    let columns = roi_columns(grid, roi);
    let roi_estimate: u64 = columns.iter().map(|c| u64::from(c.2)).sum();
    let (in_roi, above) = sample
        .iter()
        .zip(sample_abs)
        .filter(|(_, a)| roi.contains(**a))
        .fold((0u64, 0u64), |(n, k), (q, _)| {
            let off = fit
                .as_ref()
                .is_none_or(|f| f.plane.distance(*q) >= p.plane.max_distance);
            (n + 1, k + u64::from(off))
        });
    let cand_estimate = if in_roi < 1000 {
        roi_estimate
    } else {
        (roi_estimate as f64 * (above as f64 / in_roi as f64 * 1.1 + 0.01)).min(roi_estimate as f64)
            as u64
    };
    (columns, cand_estimate)
}

/// Pass 2's findings: the candidates in their tiles, and what was told apart on the way.
struct Candidates {
    /// The candidates, tiled.
    tiled: tiled::Tiled,
    /// The candidates as decoded, when asked for.
    kept: Option<Kept>,
    /// Class per input point, when asked for (ground and other so far).
    classes: Vec<u8>,
    /// Input ids of the candidates, when classes are asked for.
    cand_ids: Vec<u32>,
    /// Points inside the ROI.
    points_roi: u64,
    /// Of those, ground.
    ground: u64,
    /// Candidates.
    count: usize,
}

/// Pass 2: ROI and ground; the rest become candidates, relative to the ROI's corner, sorted
/// into tiles as they come: in memory, or spilled to disk when the budget says so.
fn candidates(
    source: &dyn Source,
    o: &StreamOptions,
    scan: &Scan,
    ground: &GroundFit,
    layout: &Layout,
    spill: Option<Spill>,
    j: &mut Journal,
) -> Result<Candidates> {
    let (n, origin, roi) = (scan.n, scan.origin, &ground.roi);
    let Layout {
        roi_origin,
        kept_columns,
        ..
    } = *layout;
    let outputs = j.p.outputs;
    let t = Instant::now();
    let ground_model = ground_model(scan, ground, j);
    let (p, path) = (&mut j.p, &j.path);
    let thr = p.plane.max_distance;
    p.ground_distance_m = Some(thr);
    let mut classes = if outputs.classes {
        vec![CLASS_OTHER; n as usize]
    } else {
        Vec::new()
    };
    // Input ids of the candidates, for the classes.
    let mut cand_ids: Vec<u32> = Vec::new();
    let (mut kept, mut writer) = candidate_sinks(origin, layout, p, path)?;
    let (mut points_roi, mut ground) = (0u64, 0u64);
    let mut pid = 0u32;
    // Candidates are named by their rank in the stream.
    let mut rank = 0u32;
    let mut o2 = o.clone();
    if outputs.attributes {
        o2.columns = kept_columns;
    }
    progress::reading("ROI, ground and candidates");
    let (decoded, from_spill) = second_read(source, &o2, spill, &mut |c| {
        for i in 0..c.len() {
            let a = c.absolute(i);
            if roi.contains(a) {
                points_roi += 1;
                let d = ground_model.as_ref().map_or(f64::INFINITY, |g| {
                    g.height([a[0] - origin[0], a[1] - origin[1], a[2] - origin[2]])
                });
                if d < thr {
                    if outputs.classes {
                        classes[pid as usize] = CLASS_GROUND;
                    }
                    ground += 1;
                } else {
                    writer.push(Cand {
                        p: [
                            (a[0] - roi_origin[0]) as f32,
                            (a[1] - roi_origin[1]) as f32,
                            (a[2] - roi_origin[2]) as f32,
                        ],
                        id: rank,
                    })?;
                    rank += 1;
                    if outputs.classes {
                        cand_ids.push(pid);
                    }
                    if let Some(k) = kept.as_mut() {
                        k.push(c, i)?;
                    }
                }
            }
            pid += 1;
        }
        Ok(())
    })?;
    if points_roi == 0 {
        return Err(Error::Invalid(format!(
            "{}: the ROI ({}) selects no point",
            path.display(),
            roi.how
        )));
    }
    let candidates = writer.len();
    let tiled = writer.finish()?;
    j.stages.push(
        Stage::since("roi+ground", t, n, candidates as u64)
            .decoded(decoded)
            .from_spill(from_spill),
    );
    Ok(Candidates {
        tiled,
        kept,
        classes,
        cand_ids,
        points_roi,
        ground,
        count: candidates,
    })
}

/// Pass 2's points: those pass 1 spilled, when it did (the spill is removed once read), else
/// the input decoded again. Returns the points decoded from the input and those read from the
/// spill.
fn second_read(
    source: &dyn Source,
    o: &StreamOptions,
    spill: Option<Spill>,
    f: &mut dyn FnMut(&PointChunk) -> Result<()>,
) -> Result<(u64, u64)> {
    let Some(mut s) = spill else {
        return Ok((for_each_chunk(source, o, f)?.points, 0));
    };
    let bar = progress::Progress::new(o.progress, Some(s.points()));
    let n = s.for_each(&mut |c| {
        f(c)?;
        bar.advance(c.records);
        Ok(())
    });
    bar.finish();
    Ok((0, n?))
}

/// The ground the candidates are measured against (`None` without a plane): the plane, or the
/// local model around it.
fn ground_model(scan: &Scan, ground: &GroundFit, j: &mut Journal) -> Option<Ground> {
    let (
        Scan {
            origin,
            grid,
            sample,
            ..
        },
        p,
    ) = (scan, &j.p);
    let ground_model = ground.fit.as_ref().map(|f| match p.ground_model {
        GroundModel::Plane => Ground::Plane(f.plane),
        GroundModel::Local => Ground::Local(LocalGround::new(
            grid,
            *origin,
            sample,
            &f.plane,
            p.plane.max_angle_deg,
        )),
    });
    if let Some(Ground::Local(g)) = &ground_model {
        if g.fallback_tiles > 0 {
            j.warnings.push(format!(
                "{}: --ground local: {} ground tiles had too few ground columns or leaned too far and use the global plane",
                j.path.display(),
                g.fallback_tiles
            ));
        }
    }
    ground_model
}

/// Where the candidates go: the kept log (when asked for) and the tiles, in memory or on disk
/// as the plan says.
fn candidate_sinks(
    origin: [f64; 3],
    layout: &Layout,
    p: &CleanParams,
    path: &std::path::Path,
) -> Result<(Option<Kept>, TileWriter)> {
    let Layout {
        extent,
        cand_estimate,
        kept_columns,
        plan,
        ..
    } = *layout;
    let outputs = p.outputs;
    let spill_dir = p.spill_dir.clone().unwrap_or_else(std::env::temp_dir);
    let kept = outputs
        .kept
        .then(|| {
            Kept::new(
                path,
                origin,
                kept_columns,
                cand_estimate as usize,
                plan.spill.then_some(spill_dir.as_path()),
            )
        })
        .transpose()?;
    let tile_grid = TileGrid::new(extent[0], extent[1], plan.tile_m);
    let writer = if plan.spill {
        // The SOR's halo is the widest: the clusters' are at most twice the cluster distance.
        TileWriter::disk(
            tile_grid,
            p.spill_dir.as_deref(),
            SPILL_BUFFER_BYTES,
            sor_halo_m(p),
        )?
    } else {
        // Reserved from the voxel counts: growth by doubling would hold up to twice the
        // candidates.
        TileWriter::memory(tile_grid, cand_estimate as usize)
    };
    Ok((kept, writer))
}

/// The candidates that are not outliers, and how many were removed.
struct Outliers {
    /// Per candidate (by its place in the tiles), whether it stays.
    keep: Vec<bool>,
    /// Outliers removed, statistical and radius.
    removed: u64,
    /// Of those, radius outliers.
    radius_removed: u64,
}

/// The halo of the SOR's tiles: beyond it a k-th neighbour is searched again.
fn sor_halo_m(p: &CleanParams) -> f64 {
    (5.0 * p.cluster_distance_m).max(0.5)
}

/// Statistical outliers (with `--auto-params`, the SOR ratio and the cluster distance measured
/// on the candidates' mean neighbour distances first).
fn statistical_outliers(c: &Candidates, plan: &MemoryPlan, j: &mut Journal) -> Result<Outliers> {
    let (tiled, candidates, p, auto) = (&c.tiled, c.count, &mut j.p, &mut j.auto);
    if let Some(a) = auto.as_mut() {
        a.spacing_m = auto::spacing(tiled, plan.batch)?;
        a.why.push(format!(
            "SOR k {}: kept; the threshold adapts to the spacing through the mean distances",
            p.sor_k
        ));
    }

    let t = Instant::now();
    progress::set_stage("outliers");
    let d = tiled.mean_distances(p.sor_k, sor_halo_m(p), plan.batch)?;
    let mut stats = SorStats::default();
    stats.add(&d);
    let (mean, sd) = stats.mean_sd();
    if let (Some(a), true) = (
        auto.as_mut(),
        p.derive.sor_std_ratio == Provenance::Measured,
    ) {
        if let Some(r) = auto::std_ratio(&d, mean, sd) {
            a.sor_std_ratio = Some(r);
            a.why.push(format!(
                "SOR std ratio {r:.3}: puts mean + ratio × sd ({mean:.4} + ratio × {sd:.4}) at median + 3 σ_MAD of the mean distances"
            ));
            p.sor_std_ratio = r;
        }
    }
    let limit = mean + p.sor_std_ratio * sd;
    if let (Some(a), true) = (
        auto.as_mut(),
        p.derive.cluster_distance == Provenance::Measured,
    ) {
        if let Some(m) = auto::median_of(&d) {
            let c = (5.0 * m).clamp(0.02, 1.0);
            a.cluster_distance_m = Some(c);
            a.why.push(format!(
                "cluster distance {c:.3}: 5 × {m:.4}, the median distance of a candidate to its {} nearest (the nearest alone, {}, is mostly photogrammetric near-duplicates)",
                p.sor_k,
                a.spacing_m.map_or("unmeasured".into(), |s| format!("{s:.4}"))
            ));
            p.cluster_distance_m = c;
        }
    }
    let keep: Vec<bool> = d.iter().map(|&v| f64::from(v) <= limit).collect();
    drop(d);
    let outliers = keep.iter().filter(|k| !**k).count() as u64;
    j.stages.push(Stage::since(
        "outliers",
        t,
        candidates as u64,
        candidates as u64 - outliers,
    ));
    Ok(Outliers {
        keep,
        removed: outliers,
        radius_removed: 0,
    })
}

/// Radius outliers (optional): fewer than MIN others within R among the SOR survivors'
/// candidates (counted over all candidates, as PCL counts over its input).
fn radius_outliers(
    c: &Candidates,
    plan: &MemoryPlan,
    out: Outliers,
    j: &mut Journal,
) -> Result<Outliers> {
    let Some((r, min)) = j.p.radius_outliers else {
        return Ok(out);
    };
    let (tiled, candidates) = (&c.tiled, c.count);
    let Outliers {
        mut keep,
        removed: mut outliers,
        ..
    } = out;
    let mut radius_removed = 0u64;
    let t = Instant::now();
    progress::set_stage("radius outliers");
    let counts = tiled.radius_counts(r as f32, plan.batch)?;
    for (k, &c) in keep.iter_mut().zip(&counts) {
        if *k && (c as usize) < min {
            *k = false;
            radius_removed += 1;
        }
    }
    outliers += radius_removed;
    j.stages.push(Stage::since(
        "radius",
        t,
        candidates as u64 - (outliers - radius_removed),
        candidates as u64 - outliers,
    ));
    Ok(Outliers {
        keep,
        removed: outliers,
        radius_removed,
    })
}

/// The clusters found among the candidates kept, largest first; the first is the monument.
struct Monument {
    ranked: Vec<crate::cluster::RankedSet>,
    /// Points of the monument.
    points_kept: u64,
}

/// Clusters; the largest is the monument, whose points are marked in the kept log and the
/// classes. With the variants (d/2 and 2d, for the uncertainty), the components at d/2 come
/// first: those at d are unions of them, and those at 2d unions of those at d, each found
/// without searching again between points of a set.
fn clusters(
    mut c: Candidates,
    out: &Outliers,
    plan: &MemoryPlan,
    j: &mut Journal,
) -> Result<(Candidates, Monument)> {
    let (tiled, keep, p) = (&c.tiled, &out.keep, &j.p);
    let outputs = p.outputs;
    let t = Instant::now();
    progress::set_stage("clusters");
    let d = p.cluster_distance_m;
    let variants = c.kept.is_some() && outputs.cluster_variants;
    let half_d = d * 0.5;
    let finer = if variants {
        Some(tiled.cluster_sets(half_d as f32, keep, plan.batch)?.roots())
    } else {
        None
    };
    let mut sets = match &finer {
        Some(f) => tiled.coarsen_sets(d as f32, keep, plan.batch, f)?,
        None => tiled.cluster_sets(d as f32, keep, plan.batch)?,
    };
    let ranked = ranked_sets(&mut sets, keep, p.min_cluster_points);
    let monument = ranked.first().map(|r| r.root);
    let mut points_kept = 0u64;
    let mut marks: Vec<u32> = Vec::new();
    let (classes, cand_ids, has_kept) = (&mut c.classes, &c.cand_ids, c.kept.is_some());
    tiled.for_each_id(|i, rank| {
        let class = if !keep[i] {
            CLASS_NOISE
        } else if monument.is_some_and(|m| sets.find(i as u32) == m) {
            points_kept += 1;
            if has_kept {
                marks.push(rank);
            }
            CLASS_MONUMENT
        } else {
            return;
        };
        if outputs.classes {
            classes[cand_ids[rank as usize] as usize] = class;
        }
    })?;
    drop(std::mem::take(&mut c.cand_ids));
    if let Some(k) = c.kept.as_mut() {
        k.set_monument(|mark| marks.iter().for_each(|&r| mark(u64::from(r))))?;
        if let Some(finer) = finer {
            let second = ranked.get(1).map_or(0, |r| r.size);
            mark_variants(&c.tiled, k, keep, (monument, sets, finer, second), plan, p)?;
        }
    }
    drop(marks);
    j.stages.push(Stage::since(
        "clusters",
        t,
        c.count as u64 - out.removed,
        points_kept,
    ));
    Ok((
        c,
        Monument {
            ranked,
            points_kept,
        },
    ))
}

/// Marks in `k` the monument found at half and at twice the cluster distance, from the sets at
/// the cleaning's distance and the components at half of it (`finer`); `second` is the size
/// of the second cluster at the cleaning's distance.
fn mark_variants(
    tiled: &tiled::Tiled,
    k: &mut Kept,
    keep: &[bool],
    (monument, mut sets, finer, second): (Option<u32>, crate::cluster::UnionFind, Vec<u32>, u32),
    plan: &MemoryPlan,
    p: &CleanParams,
) -> Result<()> {
    let d = p.cluster_distance_m;
    let (half_d, wide_d) = (d * 0.5, d * 2.0);
    let in_monument: Vec<bool> = (0..keep.len() as u32)
        .map(|i| keep[i as usize] && monument.is_some_and(|m| sets.find(i) == m))
        .collect();
    let at_d = sets.roots();
    drop(sets);
    let mut half = crate::cluster::UnionFind::from_roots(&finer);
    drop(finer);
    let marks = variant_monument(tiled, (half_d, &mut half), keep, &in_monument, second, p)?;
    drop(half);
    k.add_variant(half_d, |mark| {
        marks.iter().for_each(|&r| mark(u64::from(r)))
    });
    let mut wide = tiled.coarsen_sets(wide_d as f32, keep, plan.batch, &at_d)?;
    drop(at_d);
    let marks = variant_monument(tiled, (wide_d, &mut wide), keep, &in_monument, second, p)?;
    k.add_variant(wide_d, |mark| {
        marks.iter().for_each(|&r| mark(u64::from(r)))
    });
    Ok(())
}

/// The report of what the passes did, with what `CleanParams::outputs` asked for.
fn cleaned(
    j: Journal,
    scan: Scan,
    ground: GroundFit,
    plan: MemoryPlan,
    c: Candidates,
    out: Outliers,
    m: Monument,
) -> Cleaned {
    let Journal {
        p,
        auto,
        stages,
        warnings,
        ..
    } = j;
    let (roi, tiled) = (ground.roi, c.tiled);
    let plane = ground.fit.as_ref().map(|f| {
        let abs = to_abs(f.plane, scan.origin);
        PlaneReport {
            normal: abs.normal,
            offset: abs.offset,
            inliers: c.ground,
            rms_m: f.rms,
            tilt_deg: abs.normal[2].clamp(-1.0, 1.0).acos().to_degrees(),
        }
    });
    let fin = |v: f64| v.is_finite().then_some(v);
    Cleaned {
        report: CleanReport {
            points_in: scan.n,
            points_roi: c.points_roi,
            outliers: out.removed,
            ground: c.ground,
            clusters: m.ranked.len() as u64,
            points_kept: m.points_kept,
            largest_clusters: m.ranked.iter().take(10).map(|r| r.size).collect(),
            radius_outliers: out.radius_removed,
            plane,
            bounds: scan.bounds,
            roi: RoiReport {
                min: roi.min.map(fin),
                max: roi.max.map(fin),
                how: roi.how.clone(),
            },
            tiles: tiled.tiles(),
            memory: MemoryReport {
                budget_bytes: p.memory_bytes,
                estimate_bytes: plan.estimate,
                spilled: tiled.spilled(),
                tile_m: plan.tile_m,
                largest_tile: tiled.largest_tile() as u64,
            },
            stages,
            choices: choices(&p, auto.as_ref()),
            params: p,
            auto_params: auto,
        },
        classes: c.classes,
        kept: c.kept,
        warnings,
    }
}

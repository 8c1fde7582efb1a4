//! The whole measurement of one monument: clean → volume → damage, with the uncertainty of the
//! damage figure (`damage::uncertainty`). `zedi run` calls it on a file; a survey calls it per
//! site.

use std::time::Instant;

use crate::clean::{clean, CleanParams, CleanReport, Cleaned, Kept, Outputs, PlaneReport, Stage};
use crate::cloud::Bounds;
use crate::damage::uncertainty::{self, uncertainty, Uncertainty};
pub use crate::damage::uncertainty::{Sensitivity, ALONG_ERROR_SHARE, INTERVAL_FLOOR_PP};
use crate::damage::verdict::{judge, Evidence, Verdict};
use crate::damage::{
    close_along, compare, place, plane_height, Damage, DamageParams, Overrides, Placement,
};
use crate::error::{Error, Result};
use crate::fit::Plane;
use crate::hough::{hough, HoughParams, HoughResult, Reservoir, DEFAULT_MAX_POINTS};
use crate::io::units::{in_metres, CloudUnits};
use crate::io::write::{self, OutFormat, WriteOptions};
use crate::io::Source;
use crate::profile::Profile;
use crate::stream::{progress, PointSet, StreamOptions};
use crate::volume::{self, Measured, VolumeParams, VolumeReport};

/// Parameters of a run. Every length and coordinate is in metres; `units` turns the cloud's
/// coordinates into metres as they are read (`io::units`).
#[derive(Debug, Clone)]
pub struct RunParams {
    /// The units of the cloud's coordinates.
    pub units: CloudUnits,
    /// Cleaning.
    pub clean: CleanParams,
    /// Slice integrator.
    pub volume: VolumeParams,
    /// Placement overrides.
    pub overrides: Overrides,
    /// Tolerance outside the reference section; `None`: `TOLERANCE_CELLS` cells.
    pub tolerance_m: Option<f64>,
    /// Also run the Hough baseline on the monument (its base set to the placed base).
    pub hough: Option<HoughParams>,
    /// Also write the monument's points, with every column of the source, to this PLY file.
    pub keep_cloud: Option<std::path::PathBuf>,
    /// Points of the monument sampled for the report's 3-D view (0: none).
    pub view_points: usize,
}

/// The run parameters (as JSON pointers into the report's `parameters`) that bound how the
/// work is done, not what it finds: the memory budget, the tile side and spilling give the same
/// figures (the tiles' halos make the cleaning exact; tests/survey.rs checks it). The one
/// exception, the lattice coarsened to fit `--memory`, is flagged by
/// [`VolumeReport::fitted_to_memory`].
pub const RESOURCE_PARAMETERS: [&str; 4] = [
    "/clean/memory_bytes",
    "/clean/tile_m",
    "/clean/force_spill",
    "/volume/memory_bytes",
];

/// `parameters` without [`RESOURCE_PARAMETERS`]: what the figures depend on.
pub fn figure_parameters(parameters: &serde_json::Value) -> serde_json::Value {
    let mut v = parameters.clone();
    for pointer in RESOURCE_PARAMETERS {
        let (parent, key) = pointer
            .rsplit_once('/')
            .expect("invariant: a pointer has a parent");
        if let Some(serde_json::Value::Object(o)) = v.pointer_mut(parent) {
            o.remove(key);
        }
    }
    v
}

/// Default tolerance in cells: the band of a noisy surface spans about two cells, and its
/// outer half must count.
pub const TOLERANCE_CELLS: f64 = 2.0;

/// What a run found.
#[derive(Debug)]
pub struct RunResult {
    /// Cleaning summary.
    pub clean: CleanReport,
    /// The slice integrator's volume of the monument (everything kept, no reference).
    pub volume: VolumeReport,
    /// The comparison with the reference.
    pub damage: Damage,
    /// [lo, hi] of the damage figure, within [0, 100].
    pub interval: [f64; 2],
    /// Whether the figure can be trusted, and why not.
    pub verdict: Verdict,
    /// The sensitivities behind the interval.
    pub sensitivities: Vec<Sensitivity>,
    /// The Hough baseline, when asked for.
    pub hough: Option<HoughResult>,
    /// The sample of the monument for the report's 3-D view, when asked for.
    pub view: Option<crate::report::sample::ViewSample>,
    /// Seconds of the slice method after cleaning (volume, damage, uncertainty), to set beside
    /// the Hough baseline's.
    pub slice_seconds: f64,
    /// All stages, in order.
    pub stages: Vec<Stage>,
    /// Warnings for the user.
    pub warnings: Vec<String>,
    /// Which lattice and damage values were given rather than measured.
    pub given: Given,
    /// The units of the cloud's coordinates (every figure above is in metres).
    pub units: CloudUnits,
}

/// Which of the run's data-dependent values an option gave.
#[derive(Debug, Clone, Copy, Default)]
pub struct Given {
    /// `--cell`.
    pub cell: bool,
    /// `--slice`.
    pub slice: bool,
    /// `--tolerance`.
    pub tolerance: bool,
}

/// Runs the pipeline on `source` against `profile`: each step below reads what the ones
/// before it found.
pub fn run(
    source: &dyn Source,
    opts: &StreamOptions,
    profile: &Profile,
    p: &RunParams,
) -> Result<RunResult> {
    let metric = in_metres(source, &p.units);
    let source = metric.as_ref();
    let (c, mut notes) = clean_monument(source, opts, p)?;
    let mut m = measure_monument(&c, profile, p, &mut notes)?;
    let cmp = compare_with_reference(&mut m, &c, profile, p, &mut notes)?;
    let u = uncertainty_stage(&m, &c, profile, &cmp, p, &mut notes)?;
    let slice_seconds = notes.stages[c.cleaned.report.stages.len()..]
        .iter()
        .map(|st| st.seconds)
        .sum();
    let hough = hough_baseline(c.kept(), &cmp.placement, p, &mut notes)?;
    let verdict = judge_evidence(&m, &c, profile, &cmp, u.half, p, &mut notes);
    let view = view_sample(source, c.kept(), p, &mut notes)?;
    if let Some(out) = &p.keep_cloud {
        keep_cloud(source, c.kept(), out, &mut notes)?;
    }
    Ok(RunResult {
        clean: c.cleaned.report,
        volume: cmp.volume,
        interval: u.interval(&cmp.damage),
        verdict,
        damage: cmp.damage,
        sensitivities: u.sensitivities,
        hough,
        view,
        slice_seconds,
        stages: notes.stages,
        warnings: notes.warnings,
        given: Given {
            cell: p.volume.cell_m.is_some(),
            slice: p.volume.slice_m.is_some(),
            tolerance: p.tolerance_m.is_some(),
        },
        units: p.units.clone(),
    })
}

/// The stages a run has done and its warnings, as its steps add them.
struct Notes {
    path: std::path::PathBuf,
    stages: Vec<Stage>,
    warnings: Vec<String>,
}

/// The cleaning as the later steps read it.
struct Cleaning {
    cleaned: Cleaned,
    /// Points above the ground and not outliers.
    candidates: u64,
    /// The ground plane, if one was found.
    plane: Option<Plane>,
}

impl Cleaning {
    /// The candidates and the monument the cleaning kept.
    fn kept(&self) -> &Kept {
        self.cleaned
            .kept
            .as_ref()
            .expect("invariant: the cleaning was asked to keep the monument")
    }
}

/// Cleans `source` down to the monument, keeping the candidates and the monument among them:
/// the later steps read them, never the input again (two decodes of the input in all).
fn clean_monument(
    source: &dyn Source,
    opts: &StreamOptions,
    p: &RunParams,
) -> Result<(Cleaning, Notes)> {
    let path = source.meta().path.clone();
    let mut cp = p.clean.clone();
    cp.outputs = Outputs {
        classes: false,
        kept: true,
        attributes: p.keep_cloud.is_some() || p.view_points > 0,
        cluster_variants: true,
    };
    let cleaned = clean(source, opts, &cp)?;
    let stages = cleaned.report.stages.clone();
    let mut warnings = cleaned.warnings.clone();
    if cleaned.report.points_kept == 0 {
        return Err(Error::Invalid(format!(
            "{}: no monument left after cleaning",
            path.display()
        )));
    }
    let r = &cleaned.report;
    let candidates = r.points_roi.saturating_sub(r.ground + r.outliers);
    if r.points_kept * 2 < candidates {
        warnings.push(format!(
            "{}: the monument is only {} of {} points above the ground: it may have broken into \
             clusters (points sparser than --cluster-distance {}); the result is unreliable",
            path.display(),
            r.points_kept,
            candidates,
            r.params.cluster_distance_m
        ));
    }
    let plane = cleaned.report.plane.as_ref().map(PlaneReport::plane);
    if plane.is_none() && p.overrides.base_z.is_none() {
        warnings.push(format!(
            "{}: no ground plane; the base is the monument's lowest point (give --base-z)",
            path.display()
        ));
    }
    let c = Cleaning {
        cleaned,
        candidates,
        plane,
    };
    Ok((
        c,
        Notes {
            path,
            stages,
            warnings,
        },
    ))
}

/// The slice integrator on the monument's points, over the height the reference may take
/// from the first guess of its base.
fn measure_monument(
    c: &Cleaning,
    profile: &Profile,
    p: &RunParams,
    notes: &mut Notes,
) -> Result<Measured> {
    let plane = c.plane;
    let height = profile.height();
    let base_guess = |b: &Bounds| {
        p.overrides
            .base_z
            .or_else(|| ground_under(plane.as_ref(), b))
            .unwrap_or(b.min[2])
    };
    let span = |b: &crate::cloud::Bounds| {
        let base = base_guess(b);
        (base - 1.0, base + height + 1.0)
    };
    let m = volume::measure(c.kept(), &p.volume, Some(&span))?;
    notes.stages.extend(m.stages.iter().cloned());
    notes.warnings.extend(m.warnings.iter().cloned());
    Ok(m)
}

/// The monument's volume, the reference placed on it and the damage figure.
struct Compared {
    /// The slice integrator's volume of everything kept.
    volume: VolumeReport,
    placement: Placement,
    params: DamageParams,
    damage: Damage,
    /// The figures of the uncertainty's variations (`uncertainty::variants`).
    figures: Vec<f64>,
}

/// Places the reference on the measured monument and compares them. The volume report is
/// that of the sections before they were closed along the reference, its areas those the
/// comparison found where the closing did not reach.
fn compare_with_reference(
    m: &mut Measured,
    c: &Cleaning,
    profile: &Profile,
    p: &RunParams,
    notes: &mut Notes,
) -> Result<Compared> {
    let (cleaned, plane) = (&c.cleaned, c.plane);
    let t = Instant::now();
    let l = m.voxels.lattice;
    // Below the guard the outline is cut by the ground removal: the plane's band plus the
    // ground's rise across the footprint (tilt), plus two slabs.
    let reach = profile.max_width() * std::f64::consts::FRAC_1_SQRT_2;
    let guard = match (&cleaned.report.plane, p.overrides.base_z) {
        (Some(pl), _) => {
            pl.tilt_deg.to_radians().tan() * reach
                + cleaned.report.params.plane.max_distance
                + 2.0 * l.slice
        }
        (None, _) => 2.0 * l.slice,
    };
    progress::set_stage("placement and damage");
    let placement = place(m, profile, plane.as_ref(), &p.overrides, guard);
    let params = DamageParams {
        tolerance_m: p.tolerance_m.unwrap_or(TOLERANCE_CELLS * l.cell),
        guard_m: guard,
    };
    check_views(profile, &params, &l, p.volume.memory_bytes, &notes.path)?;
    // Under half the guard no variant measures a slab (halving the plane distance moves the
    // guard by at most half of it).
    let (along_m3, mut saved) = close_along(m, profile, &placement, guard / 2.0);
    let variants = uncertainty::variants(&placement, &params, l.cell, plane_distance(c));
    let (mut damage, pass) = compare(m, profile, &placement, &params, &variants);
    damage.along_m3 = along_m3;
    let vol = volume::report_before(m, p.volume.area, &mut saved, &pass.areas);
    notes.stages.push(Stage::since(
        "damage",
        t,
        m.voxels.all().len() as u64,
        damage.slabs.len() as u64,
    ));
    Ok(Compared {
        volume: vol,
        placement,
        params,
        damage,
        figures: pass.figures,
    })
}

/// The ground plane's distance, when the cleaning found a plane (a variation of the
/// uncertainty).
fn plane_distance(c: &Cleaning) -> Option<f64> {
    let r = &c.cleaned.report;
    r.plane.as_ref().map(|_| r.params.plane.max_distance)
}

/// The uncertainty of the damage figure, as a stage of the run.
fn uncertainty_stage(
    m: &Measured,
    c: &Cleaning,
    profile: &Profile,
    cmp: &Compared,
    p: &RunParams,
    notes: &mut Notes,
) -> Result<Uncertainty> {
    let t = Instant::now();
    progress::set_stage("uncertainty");
    let u = uncertainty(
        m,
        c.kept(),
        profile,
        (&cmp.placement, &cmp.params, &cmp.damage),
        &p.volume,
        &cmp.figures,
    )?;
    let n = u.sensitivities.len() as u64;
    notes.stages.push(Stage::since("uncertainty", t, n, n));
    Ok(u)
}

/// The Hough baseline on a sample of the monument, its base set to the placed base, when
/// asked for.
fn hough_baseline(
    kept: &Kept,
    placement: &Placement,
    p: &RunParams,
    notes: &mut Notes,
) -> Result<Option<HoughResult>> {
    let Some(hp) = &p.hough else {
        return Ok(None);
    };
    let t = Instant::now();
    progress::set_stage("hough baseline");
    let sample = sample_points(kept, DEFAULT_MAX_POINTS)?;
    let seen = sample.seen();
    let hp = HoughParams {
        base_z: Some(placement.base_z),
        ..*hp
    };
    let r = hough(&sample.into_points(), &hp)?;
    notes
        .warnings
        .extend(r.notes.iter().map(|n| format!("hough: {n}")));
    notes
        .stages
        .push(Stage::since("hough", t, seen, r.lines.len() as u64));
    Ok(Some(r))
}

/// Whether the figure can be trusted, from the evidence the steps gathered; each reason it
/// cannot is also a warning.
fn judge_evidence(
    m: &Measured,
    cleaning: &Cleaning,
    profile: &Profile,
    cmp: &Compared,
    half: f64,
    p: &RunParams,
    notes: &mut Notes,
) -> Verdict {
    let Compared {
        placement,
        params,
        damage,
        ..
    } = cmp;
    let l = m.voxels.lattice;
    let b = &m.bounds;
    let c = placement.center;
    let cloud = &cleaning.cleaned.report.bounds;
    let edge = l.cell.max(0.5);
    let verdict = judge(&Evidence {
        kept: cleaning.cleaned.report.points_kept,
        candidates: cleaning.candidates,
        base_known: cleaning.plane.is_some() || p.overrides.base_z.is_some(),
        width_residual_m: placement.width_residual_m,
        tolerance_m: params.tolerance_m,
        reference_width_m: profile.max_width(),
        cell_m: l.cell,
        bridged_share: m.sections.bridged_share(&m.voxels),
        open_pp: damage.open_pp(),
        center_on_structure: (b.min[0]..=b.max[0]).contains(&c[0])
            && (b.min[1]..=b.max[1]).contains(&c[1]),
        at_cloud_edge: (0..2)
            .any(|a| b.min[a] - cloud.min[a] < edge || cloud.max[a] - b.max[a] < edge),
        half_width_pp: half,
    });
    for r in &verdict.reasons {
        notes.warnings.push(format!(
            "{}: unreliable: {}",
            notes.path.display(),
            r.message
        ));
    }
    verdict
}

/// The sample of the monument for the report's 3-D view, when asked for.
fn view_sample(
    source: &dyn Source,
    kept: &Kept,
    p: &RunParams,
    notes: &mut Notes,
) -> Result<Option<crate::report::sample::ViewSample>> {
    if p.view_points == 0 {
        return Ok(None);
    }
    let t = Instant::now();
    progress::set_stage("report sample");
    let has_rgb = source.meta().schema.rgb_bits.is_some();
    let s = crate::report::sample::monument_sample(kept, has_rgb, p.view_points)?;
    notes.stages.push(Stage::since(
        "report sample",
        t,
        s.seen,
        s.points.len() as u64,
    ));
    Ok(Some(s))
}

/// Writes the monument's points to `out` (`--keep-cloud`).
fn keep_cloud(
    source: &dyn Source,
    kept: &Kept,
    out: &std::path::Path,
    notes: &mut Notes,
) -> Result<()> {
    let t = Instant::now();
    progress::set_stage("writing the monument's cloud");
    let (n, w) = write_kept(source, kept, out)?;
    notes.warnings.extend(w);
    notes
        .stages
        .push(Stage::since("write cloud", t, kept.monument_points(), n));
    Ok(())
}

/// Fails when the comparison's elevation views (two flags per column of the reference's reach,
/// per slab, at twice the tolerance for the uncertainty) would need more than a quarter of
/// `budget`: a tolerance or a reference far wider than the monument, or a cloud whose units
/// were taken wrongly.
fn check_views(
    profile: &Profile,
    params: &DamageParams,
    l: &crate::volume::lattice::Lattice,
    budget: u64,
    path: &std::path::Path,
) -> Result<()> {
    let reach =
        profile.max_width() * std::f64::consts::FRAC_1_SQRT_2 + 2.0 * params.tolerance_m + l.cell;
    let columns = 2.0 * reach / l.cell + 1.0;
    let bytes = 2.0 * columns * l.nz as f64;
    if bytes.is_finite() && bytes <= (budget / 4) as f64 {
        return Ok(());
    }
    Err(Error::Invalid(format!(
        "{}: comparing with the reference (widest {} across, tolerance {}) on cells of {:.4} needs {} of views, over a quarter of the --memory budget of {}: are the reference's sizes metres and the cloud's --units right? (or narrow --tolerance)",
        path.display(),
        crate::limits::num(profile.max_width()),
        crate::limits::num(params.tolerance_m),
        l.cell,
        crate::limits::size(bytes.min(u64::MAX as f64) as u64),
        crate::limits::size(budget)
    )))
}

/// Height of `plane` under the centre of `b`'s extent in x and y: the first guess of a
/// monument's base; `None` without a plane (or for a vertical one).
pub fn ground_under(plane: Option<&Plane>, b: &Bounds) -> Option<f64> {
    let c = [(b.min[0] + b.max[0]) / 2.0, (b.min[1] + b.max[1]) / 2.0];
    plane.and_then(|pl| plane_height(pl, c[0], c[1]))
}

/// Reads `points` (every point of a file, or the monument the cleaning kept) into a bounded
/// uniform sample of `capacity` points, in input order: the input of the Hough baseline. The
/// same points in the same order give the same sample, so `zedi hough --clean` on a raw cloud
/// and `zedi hough` on the monument `zedi clean` wrote from it see the same points.
pub fn sample_points(points: &dyn PointSet, capacity: usize) -> Result<Reservoir> {
    let mut sample = Reservoir::new(capacity);
    points.for_each(&mut |c| {
        (0..c.len()).for_each(|i| sample.push(c.absolute(i)));
        Ok(())
    })?;
    Ok(sample)
}

/// Writes the monument's kept points (every column of `source` the cleaning kept) to the PLY
/// file `out`, in input order and in the file's own units: the points written and the
/// writer's warnings.
fn write_kept(
    source: &dyn Source,
    kept: &Kept,
    out: &std::path::Path,
) -> Result<(u64, Vec<String>)> {
    let mut meta = source.meta().clone();
    let scale = meta.scale.take();
    if let Some(s) = &scale {
        meta.origin = s.decode_origin;
    }
    let mut w = write::create(out, OutFormat::Ply, &meta, &WriteOptions::default())?;
    let mut own = crate::cloud::PointChunk::default();
    kept.for_each(&mut |c| match &scale {
        None => w.write(c),
        Some(s) => {
            own.clone_from(c);
            s.undo(&mut own);
            w.write(&own)
        }
    })?;
    let warnings = w.warnings();
    let n = w.finish()?;
    Ok((n, warnings))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each resource parameter names a field that exists (a renamed field would otherwise stay
    /// in the survey's key, and every change of --memory would measure every site again).
    #[test]
    fn figure_parameters_drop_exactly_the_resource_fields() {
        let full = serde_json::json!({
            "clean": CleanParams::default(),
            "volume": VolumeParams::default(),
            "tolerance_m": null,
        });
        let kept = figure_parameters(&full);
        for pointer in RESOURCE_PARAMETERS {
            assert!(full.pointer(pointer).is_some(), "{pointer}");
            assert!(kept.pointer(pointer).is_none(), "{pointer}");
        }
        let fields = |v: &serde_json::Value| {
            ["/clean", "/volume"]
                .map(|p| {
                    v.pointer(p)
                        .and_then(|o| o.as_object())
                        .map_or(0, |o| o.len())
                })
                .iter()
                .sum::<usize>()
        };
        assert_eq!(fields(&kept) + RESOURCE_PARAMETERS.len(), fields(&full));
        assert_eq!(kept["clean"]["plane"], full["clean"]["plane"]);
    }
}

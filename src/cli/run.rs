//! `zedi run`: clean → volume → damage on one survey cloud, and the report.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde_json::json;

use super::args::{CleanOptions, ParamsArg, RunArgs, VolumeOptions};
use super::clean::{clean_params, cloud_units, memory_option, units_option};
use super::volume::volume_params;
use super::{print, Exit, Global, Usage};
use zedi::damage::verdict::Status;
use zedi::damage::Overrides;
use zedi::io::guard::Cleanup;
use zedi::io::units::CloudUnits;
use zedi::io::write::write_file_atomic;
use zedi::pipeline::{self, RunParams, RunResult};
use zedi::profile::Profile;
use zedi::report;
use zedi::stream::progress;

/// The report's files in `dir`.
pub(crate) struct ReportFiles {
    pub(crate) json: PathBuf,
    pub(crate) html: PathBuf,
    pub(crate) csv: PathBuf,
    pub(crate) cloud: PathBuf,
}

impl ReportFiles {
    pub(crate) fn in_dir(dir: &Path) -> ReportFiles {
        ReportFiles {
            json: dir.join("report.json"),
            html: dir.join("report.html"),
            csv: dir.join("slices.csv"),
            cloud: dir.join("monument.ply"),
        }
    }
}

/// `scene.ply` → `scene.zedi`.
fn default_dir(input: &Path) -> PathBuf {
    input.with_extension("zedi")
}

/// Exit code of a run whose figure is unreliable (report written, reasons in it).
pub(crate) const EXIT_UNRELIABLE: u8 = 5;

pub(crate) fn run(g: &Global, a: &RunArgs) -> Result<()> {
    let dir = a.out.clone().unwrap_or_else(|| default_dir(&a.input));
    let (result, json) = run_to(g, a, &dir)?;
    if a.json {
        print(&(serde_json::to_string_pretty(&json)? + "\n"))?;
    } else {
        print(&summary(&result, &dir))?;
    }
    match result.verdict.status {
        Status::Ok => Ok(()),
        _ => Err(Exit {
            code: EXIT_UNRELIABLE,
            msg: format!(
                "{}: the figure is unreliable ({})",
                a.input.display(),
                result
                    .verdict
                    .reasons
                    .iter()
                    .map(|r| r.code)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
        .into()),
    }
}

/// Runs the pipeline for `a` and writes the report into `dir`.
pub(crate) fn run_to(
    g: &Global,
    a: &RunArgs,
    dir: &Path,
) -> Result<(RunResult, serde_json::Value)> {
    let overrides = Overrides {
        base_z: a.base_z,
        center: center_option(a.center.as_deref())?,
        yaw_deg: a.yaw,
    };
    // Checked before anything is read; made again in metres once the units are known. As
    // given (in the cloud's units), the ROI box is the COPC read's.
    let (asked, _) = run_params(
        &a.clean,
        &a.volume,
        overrides,
        a.tolerance,
        &CloudUnits::metres(),
    )?;
    view_points_option(a.view_points)?;
    let profile = Profile::load(&a.reference)?;
    let files = ReportFiles::in_dir(dir);
    check_outputs(a, &files)?;
    // A run that fails leaves no empty output folder behind.
    let created = Cleanup::create_dir_all(dir)
        .with_context(|| format!("{}: cannot create", dir.display()))?;
    let source = zedi::io::open(&a.input)?;
    source.meta().warnings.iter().for_each(|w| g.warn(w));
    let units = cloud_units(g, &a.clean.units, source.meta().srs.as_ref())?;
    let (params, parameters) = full_run_params(a, overrides, &units, &files, dir)?;
    // The cleaning reads the input twice; every later stage reads what it kept.
    progress::plan_passes(2);
    // A COPC input with an absolute --roi box: only the octree nodes meeting the box grown to
    // twice its size are read, as `zedi clean --roi` does.
    let copc = super::clean::within_roi(g, source.as_ref(), &asked.clean)?;
    let read: &dyn zedi::io::Source = match &copc {
        Some(b) => b,
        None => source.as_ref(),
    };
    let result = pipeline::run(read, &g.stream, &profile, &params)?;
    super::clean::tell_choices(g, &result.clean);
    g.explain(&super::explain::run_lines(&result));
    result.warnings.iter().for_each(|w| g.warn(w));
    let json = run_json(a, &result, parameters, source.meta(), copc.as_ref())?;
    write_run_report(a, &profile, source.meta(), &files, &result, &json)?;
    created.into_iter().for_each(Cleanup::keep);
    g.debug(&format!("wrote {}", files.json.display()));
    Ok((result, json))
}

/// Parses `--center x,y`.
fn center_option(center: Option<&str>) -> Result<Option<[f64; 2]>> {
    let Some(s) = center else { return Ok(None) };
    let v: Option<Vec<f64>> = s.split(',').map(|t| t.trim().parse().ok()).collect();
    let range = zedi::limits::CENTER;
    match v.as_deref() {
        Some([x, y]) if range.holds(*x) && range.holds(*y) => Ok(Some([*x, *y])),
        _ => Err(Usage(format!(
            "--center '{s}': expected x,y, each {}",
            range.allowed()
        ))
        .into()),
    }
}

/// Refuses to replace a report without --force, and to write over the input, before anything
/// is made.
fn check_outputs(a: &RunArgs, files: &ReportFiles) -> Result<()> {
    if !a.force {
        for f in [&files.json, &files.html, &files.csv] {
            if f.exists() {
                anyhow::bail!(
                    "{}: already exists; pass --force to replace the report",
                    f.display()
                );
            }
        }
    }
    zedi::io::guard::note_input(&a.input);
    for f in [&files.json, &files.html, &files.csv, &files.cloud] {
        zedi::io::guard::check_output(f)?;
    }
    Ok(())
}

/// The run's parameters in the cloud's `units`, with what only `zedi run` sets (the Hough
/// baseline, the view's points, the kept cloud, the spill folder), and their JSON.
fn full_run_params(
    a: &RunArgs,
    overrides: Overrides,
    units: &CloudUnits,
    files: &ReportFiles,
    dir: &Path,
) -> Result<(RunParams, serde_json::Value)> {
    let (mut params, mut parameters) =
        run_params(&a.clean, &a.volume, overrides, a.tolerance, units)?;
    parameters["hough"] = json!(a.hough);
    if a.hough {
        params.hough = Some(zedi::hough::HoughParams {
            memory_bytes: params.clean.memory_bytes,
            ..zedi::hough::HoughParams::default()
        });
    }
    params.view_points = a.view_points;
    parameters["view_points"] = json!(a.view_points);
    if a.keep_cloud {
        params.keep_cloud = Some(files.cloud.clone());
    }
    // Spilled tiles and kept points go beside the report.
    params.clean.spill_dir = Some(dir.to_path_buf());
    Ok((params, parameters))
}

/// The report's JSON: the result, the parameters, the cloud's coordinate system and what a
/// COPC read decoded.
fn run_json(
    a: &RunArgs,
    result: &RunResult,
    parameters: serde_json::Value,
    meta: &zedi::io::Meta,
    copc: Option<&zedi::io::copc::CopcSource>,
) -> Result<serde_json::Value> {
    let mut json = report::to_json(
        result,
        &a.input.display().to_string(),
        &a.reference.display().to_string(),
        parameters,
    );
    // The cloud's coordinate system, as its file states it (null when it states none).
    json["srs"] = serde_json::to_value(&meta.srs)?;
    if let Some(c) = copc {
        json["copc_read"] = super::clean::copc_read_json(c);
    }
    Ok(json)
}

/// Writes the report's files, the HTML page titled after the input and the profile.
fn write_run_report(
    a: &RunArgs,
    profile: &Profile,
    meta: &zedi::io::Meta,
    files: &ReportFiles,
    result: &RunResult,
    json: &serde_json::Value,
) -> Result<()> {
    let title = format!("{} — {}", a.input.display(), profile.name);
    let input = a.input.display().to_string();
    let reference = a.reference.display().to_string();
    let page = report::html::Page {
        title: &title,
        input: &input,
        reference: &reference,
        profile,
        srs: meta.srs.as_ref(),
        sample: result.view.as_ref(),
    };
    progress::set_stage("writing the report");
    write_report(files, result, json, &page)
}

/// Checks `--view-points`.
pub(crate) fn view_points_option(n: usize) -> Result<()> {
    let max = zedi::report::sample::MAX_VIEW_POINTS;
    if n > max {
        return Err(Usage(format!("--view-points {n}: at most {max}")).into());
    }
    Ok(())
}

/// The Hough baseline's line of the summary.
fn result_hough(r: &RunResult) -> Option<String> {
    let h = r.hough.as_ref()?;
    Some(match (h.apex, h.intact_height_m, h.damage_percent) {
        (Some(a), Some(ih), Some(d)) => format!(
            "hough baseline: apex ({:.2}, {:.2}, {:.2}), intact height {ih:.2} m, damage {d:.2} % ({:.1} s; slices {:.1} s)\n",
            a[0], a[1], a[2], h.seconds, r.slice_seconds
        ),
        _ => format!("hough baseline: no apex found ({:.1} s)\n", h.seconds),
    })
}

/// The run's parameters from the command-line options, checked, and their JSON as the report
/// records them: in metres, the lengths and coordinates given being in the cloud's `units`
/// (which `CloudUnits::metres()` takes as they are, to check them, or to record them as given).
pub(crate) fn run_params(
    clean: &CleanOptions,
    volume: &VolumeOptions,
    overrides: Overrides,
    tolerance: Option<f64>,
    units: &CloudUnits,
) -> Result<(RunParams, serde_json::Value)> {
    let memory = memory_option(&clean.memory)?;
    use zedi::limits as l;
    for (r, v) in [
        (l::TOLERANCE, tolerance),
        (l::BASE_Z, overrides.base_z),
        (l::YAW, overrides.yaw_deg),
    ] {
        if let Some(v) = v {
            r.check_option(v).map_err(Usage)?;
        }
    }
    let mut volume_p = volume_params(volume, memory, units)?;
    // The published method bridges nothing: its runs are reproduced exactly.
    if clean.params == ParamsArg::Published && volume_p.bridge_m.is_none() {
        volume_p.bridge_m = Some(0.0);
    }
    let overrides = Overrides {
        base_z: overrides.base_z.map(|z| units.v(z)),
        center: overrides.center.map(|c| c.map(|v| units.h(v))),
        yaw_deg: overrides.yaw_deg,
    };
    let tolerance = tolerance.map(|t| units.h(t));
    let params = RunParams {
        units: units.clone(),
        clean: clean_params(clean, units)?,
        volume: volume_p,
        overrides,
        tolerance_m: tolerance,
        hough: None,
        keep_cloud: None,
        view_points: 0,
    };
    let json = json!({
        "clean": params.clean,
        "volume": params.volume,
        "base_z": overrides.base_z,
        "center": overrides.center,
        "yaw_deg": overrides.yaw_deg,
        "tolerance_m": tolerance,
        "units": units_option(&clean.units)?.spec(),
    });
    Ok((params, json))
}

/// Writes a run's report files. An old report.json is removed first and the new one written
/// last, so that report.json present means the set beside it is complete and of one run, even
/// when a re-run is killed or fails part way (the disk full, say).
pub(crate) fn write_report(
    files: &ReportFiles,
    result: &RunResult,
    json: &serde_json::Value,
    page: &report::html::Page,
) -> Result<()> {
    match std::fs::remove_file(&files.json) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(zedi::Error::io(&files.json, e).into())
        }
        _ => {}
    }
    write_file_atomic(&files.csv, report::to_csv(result).as_bytes())?;
    write_file_atomic(&files.html, report::html::to_html(result, page).as_bytes())?;
    write_file_atomic(
        &files.json,
        (serde_json::to_string_pretty(json)? + "\n").as_bytes(),
    )?;
    Ok(())
}

/// The human summary on stdout.
pub(crate) fn summary(r: &RunResult, dir: &Path) -> String {
    let d = &r.damage;
    let pl = &d.placement;
    let mut s = format!(
        "status {}{}\n",
        serde_json::to_value(r.verdict.status)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
        r.verdict
            .reasons
            .iter()
            .map(|x| format!("\n  {}: {}", x.code, x.message))
            .collect::<String>()
    );
    s += &format!(
        "damage {:.2} % [{:.2}, {:.2}]: remaining {:.1} m³ of {:.1} m³ (missing {:.1} m³)\n",
        d.damage_percent,
        r.interval[0],
        r.interval[1],
        d.remaining_volume_m3,
        d.reference_volume_m3,
        d.damaged_volume_m3
    );
    s += &format!(
        "reference placed at ({:.2}, {:.2}), base z {:.3}, yaw {:.2}° (centre {}, base {}, yaw {}; width residual {:.3} m)\n",
        pl.center[0], pl.center[1], pl.base_z, pl.yaw_deg, pl.how.center, pl.how.base_z, pl.how.yaw_deg, pl.width_residual_m
    );
    s += &format!(
        "published figures: pixel fill {:.2} %, rectangle model {:.2} %\n",
        d.pixel_fill.damage_percent, d.rectangle.damage_percent
    );
    if let Some(h) = &result_hough(r) {
        s += h;
    }
    for t in &d.tiers {
        s += &format!(
            "  tier {} {:<8} {:>6.2}–{:<6.2} m  reference {:>9.2} m³  remaining {:>9.2} m³  damage {:>6.2} %\n",
            t.tier,
            format!("{:?}", t.shape).to_lowercase(),
            t.from_m,
            t.to_m,
            t.reference_volume_m3,
            t.remaining_volume_m3,
            t.damage_percent
        );
    }
    let total: f64 = r.stages.iter().map(|st| st.seconds).sum();
    s += &format!(
        "{} points, {} kept as monument; {:.1} s; report in {}\n",
        r.clean.points_in,
        r.clean.points_kept,
        total,
        dir.display()
    );
    s
}

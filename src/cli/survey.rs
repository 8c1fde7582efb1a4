//! `zedi survey`: every site of a catalog measured over whole mosaics, in one pass over them;
//! `zedi survey-merge`: the outputs of sharded surveys combined.
//!
//! The order of a run, and why it survives `kill -9` at any point:
//!
//! 1. lock DIR (`.lock`, exclusive; a dead owner's lock is taken over);
//! 2. load and check the catalog, compute every site's content key;
//! 3. skip the sites whose key, status and report in DIR are current (no pass at all if none is
//!    left); route the points of the others into spill files in DIR/.spill (one pass);
//! 4. measure the sites one at a time: report files, then the site's entry in state.json, each
//!    written through a temporary file and a rename, then the spill file removed;
//! 5. summary.json, summary.csv, summary.geojson, index.html (atomic too), unlock.
//!
//! A kill leaves finished sites complete and recorded; the next run clears DIR/.spill and
//! measures the rest.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::{json, Value};

use super::args::{CleanOptions, LogFormat, SurveyArgs, SurveyMergeArgs, VolumeOptions};
use super::run::{run_params, write_report, ReportFiles};
use super::{Exit, Global, Usage};
use zedi::damage::Overrides;
use zedi::io::guard::{Cleanup, FileId};
use zedi::io::srs::Srs;
use zedi::io::units::CloudUnits;
use zedi::io::write::write_file_atomic;
use zedi::pipeline::{self, RunParams};
use zedi::profile::Profile;
use zedi::report;
use zedi::stream::progress;
use zedi::survey::route::{route, Routed};
use zedi::survey::state::{mosaic_identity, Entry, Lock, Locked, State};
use zedi::survey::summary::{Summary, SummarySite};
use zedi::survey::{content_key, shard_of, Catalog, Fnv, Site, SiteResult};

/// Exit code: some sites failed.
const EXIT_FAILED: u8 = 3;
/// Exit code: another run holds the folder.
const EXIT_BUSY: u8 = 4;

/// One line per event on stderr.
struct Log {
    json: bool,
    quiet: bool,
    start: Instant,
}

impl Log {
    /// `level` is `debug` (`-v`), `info`, `warn` or `error`; with --quiet only errors are
    /// printed.
    fn event(&self, level: &str, event: &str, site: Option<&str>, msg: &str, fields: Value) {
        if self.quiet && level != "error" {
            return;
        }
        if self.json {
            let time = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64());
            let mut o = json!({
                "time": (time * 1000.0).round() / 1000.0,
                "elapsed_s": (self.start.elapsed().as_secs_f64() * 1000.0).round() / 1000.0,
                "level": level,
                "event": event,
                "site": site,
                "message": msg,
            });
            if let (Some(o), Value::Object(f)) = (o.as_object_mut(), fields) {
                o.extend(f);
            }
            progress::eprint_line(&o.to_string());
        } else {
            let lvl = match level {
                "info" => String::new(),
                l => format!("{l}: "),
            };
            let site = site.map_or(String::new(), |s| format!("site {s}: "));
            progress::eprint_line(&format!(
                "zedi survey: {:>7.1} s {lvl}{site}{msg}",
                self.start.elapsed().as_secs_f64()
            ));
        }
    }
}

/// A site ready to measure: its catalog entry, parameters, reference and content key.
struct Planned {
    site: Site,
    /// The parameters as given (lengths in the cloud's units), which the key holds.
    params: RunParams,
    /// The options they come from, to make them again in metres once the units are known.
    options: SiteOptions,
    profile: Profile,
    key: String,
}

/// A site's options: the command line's, with the catalog entry's own values.
struct SiteOptions {
    clean: CleanOptions,
    volume: VolumeOptions,
    overrides: Overrides,
    tolerance: Option<f64>,
}

impl SiteOptions {
    /// The run's parameters and their JSON in metres, under `units`.
    fn params(&self, units: &CloudUnits, view_points: usize) -> Result<(RunParams, Value)> {
        let (mut params, mut parameters) = run_params(
            &self.clean,
            &self.volume,
            self.overrides,
            self.tolerance,
            units,
        )
        .map_err(|e| anyhow::anyhow!("{}", super::one_line(&e)))?;
        // The 3-D view's sample is part of the site's report.
        params.view_points = view_points;
        parameters["view_points"] = json!(view_points);
        Ok((params, parameters))
    }
}

/// What the steps of a run share: the global flags, the command line and the log.
struct Ctx<'a> {
    g: &'a Global,
    a: &'a SurveyArgs,
    log: &'a Log,
}

pub(crate) fn run(g: &Global, a: &SurveyArgs) -> Result<()> {
    let start = Instant::now();
    let log = Log {
        json: a.log_format == LogFormat::Json,
        quiet: g.quiet,
        start,
    };
    let cx = Ctx { g, a, log: &log };
    let shard = a.shard.as_deref().map(parse_shard).transpose()?;
    let budget = routing_budget(a)?;
    // A run that fails before writing anything leaves no empty folder behind.
    let _created = Cleanup::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create", a.out.display()))?;
    let _lock = lock(&a.out, &log)?;

    let catalog = Catalog::load(&a.catalog)?;
    refuse_repeated_mosaics(&a.mosaics)?;
    let mosaic_ids = a
        .mosaics
        .iter()
        .map(|m| mosaic_identity(m))
        .collect::<zedi::Result<Vec<_>>>()?;
    let plans = plan_sites(a, &catalog, shard, &mosaic_ids)?;
    log_start(&cx, &catalog, plans.len(), shard);

    let mut state = State::load(&a.out)?;
    let spill_dir = clear_spill(&a.out)?;
    // The spill files go on every error path (a full disk), on SIGINT and SIGTERM too.
    let _spill = Cleanup::tree(&spill_dir);
    let todo = to_measure(&cx, &plans, &state);
    let (measured, srs) = if todo.is_empty() {
        (0, None)
    } else {
        measure_all(&cx, &todo, &mosaic_ids, &spill_dir, budget, &mut state)?
    };
    progress::set_context("");
    progress::set_stage("summary");
    // A run that measured nothing leaves state.json as it was (byte for byte).
    if measured > 0 {
        state.save(&a.out)?;
    }
    let summary = summarise(a, &plans, &state, &mosaic_ids, srs, start);
    write_summary(&a.out, &summary, &a.catalog.display().to_string())?;
    finish(&log, &summary, measured, &a.out)
}

/// The bytes routing may hold: an eighth of --memory. The command line's own parameters are
/// checked first, so a bad option is a usage error (exit 2) before anything is touched.
fn routing_budget(a: &SurveyArgs) -> Result<usize> {
    let (given, _) = run_params(
        &a.clean,
        &a.volume,
        Overrides::default(),
        a.tolerance,
        &CloudUnits::metres(),
    )?;
    super::run::view_points_option(a.view_points)?;
    Ok((given.clean.memory_bytes / 8) as usize)
}

/// The plans of the catalog's sites in this shard, in catalog order.
fn plan_sites(
    a: &SurveyArgs,
    catalog: &Catalog,
    shard: Option<(usize, usize)>,
    mosaic_ids: &[String],
) -> Result<Vec<Planned>> {
    let mut plans = Vec::new();
    for site in catalog.sites.iter() {
        if let Some((i, n)) = shard {
            if shard_of(&site.id, n) != i {
                continue;
            }
        }
        plans.push(
            plan(a, site, mosaic_ids)
                .with_context(|| format!("{}: site '{}'", catalog.path.display(), site.id))?,
        );
    }
    Ok(plans)
}

/// The opening log line: how many sites of the catalog, which shard, how many mosaics.
fn log_start(cx: &Ctx, catalog: &Catalog, sites: usize, shard: Option<(usize, usize)>) {
    let a = cx.a;
    cx.log.event(
        "info",
        "start",
        None,
        &format!(
            "{} of {} sites{}, {} mosaics → {}",
            sites,
            catalog.sites.len(),
            shard.map_or(String::new(), |(i, n)| format!(" (shard {}/{n})", i + 1)),
            a.mosaics.len(),
            a.out.display()
        ),
        json!({"sites": sites, "catalog_sites": catalog.sites.len(), "mosaics": a.mosaics.len()}),
    );
}

/// DIR/.spill, emptied of what an interrupted run left there.
fn clear_spill(out: &Path) -> Result<PathBuf> {
    let spill_dir = out.join(".spill");
    if spill_dir.exists() {
        std::fs::remove_dir_all(&spill_dir)
            .with_context(|| format!("{}: cannot clear", spill_dir.display()))?;
    }
    Ok(spill_dir)
}

/// The sites to measure: all with --force, else those whose entry or report is not current
/// (each skipped one is logged).
fn to_measure<'p>(cx: &Ctx, plans: &'p [Planned], state: &State) -> Vec<&'p Planned> {
    let a = cx.a;
    plans
        .iter()
        .filter(|p| {
            let current = state.sites.get(&p.site.id).is_some_and(|e| {
                e.is_current(&p.key, p.params.volume.memory_bytes)
                    && ReportFiles::in_dir(&a.out.join(&p.site.id)).json.is_file()
            });
            if current && !a.force {
                cx.log.event(
                    "info",
                    "skip",
                    Some(&p.site.id),
                    "up to date",
                    json!({"key": p.key}),
                );
            }
            a.force || !current
        })
        .collect()
}

/// One pass over the mosaics, then each site of `todo` measured in turn and recorded in
/// `state` (saved after each). Returns the sites measured and the mosaics' CRS (the first that
/// states one), for the reports and the map.
fn measure_all(
    cx: &Ctx,
    todo: &[&Planned],
    mosaic_ids: &[String],
    spill_dir: &Path,
    budget: usize,
    state: &mut State,
) -> Result<(usize, Option<Srs>)> {
    let t = Instant::now();
    let (routed, mosaic_srs) = route_mosaics(cx, todo, spill_dir, budget)?;
    let srs = mosaic_srs.iter().flatten().next().cloned();
    for (id, b) in mosaic_ids.iter().zip(&routed.bounds) {
        if let Some(b) = b {
            state
                .mosaic_bounds
                .insert(format!("{:016x}", Fnv::of(id)), *b);
        }
    }
    log_routed(cx, &routed, todo.len(), t);
    // The units notes told so far (each once per run).
    let mut told: Vec<String> = Vec::new();
    let mut measured = 0;
    for (k, (p, file)) in todo.iter().zip(routed.files).enumerate() {
        let here = Here {
            srs: srs.as_ref(),
            mosaic_srs: &mosaic_srs,
            told: &mut told,
        };
        let entry = measure_site(cx, p, file, (k, todo.len()), here);
        state.sites.insert(p.site.id.clone(), entry);
        state.save(&cx.a.out)?;
        measured += 1;
        if cx.a.abort_after == Some(measured) {
            // Testing: end as abruptly as a kill, with no cleanup.
            std::process::abort();
        }
    }
    Ok((measured, srs))
}

/// Streams every mosaic once into the spill files of `todo`'s sites. With the routing, each
/// mosaic's CRS, for the units under `--units auto`.
fn route_mosaics(
    cx: &Ctx,
    todo: &[&Planned],
    spill_dir: &Path,
    budget: usize,
) -> Result<(Routed, Vec<Option<Srs>>)> {
    let sources =
        cx.a.mosaics
            .iter()
            .map(|m| zedi::io::open(m))
            .collect::<zedi::Result<Vec<_>>>()?;
    for s in &sources {
        s.meta()
            .warnings
            .iter()
            .for_each(|w| cx.log.event("warn", "warning", None, w, json!({})));
    }
    let mosaic_srs = sources.iter().map(|s| s.meta().srs.clone()).collect();
    let areas: Vec<_> = todo.iter().map(|p| p.site.area.clone()).collect();
    // One pass over each mosaic, then two over each site's points.
    progress::plan_passes(sources.len() as u32);
    let routed = route(&sources, &areas, spill_dir, &cx.g.stream, budget)?;
    Ok((routed, mosaic_srs))
}

/// The log line after routing: points read, mosaics, sites to measure, time since `t`.
fn log_routed(cx: &Ctx, routed: &Routed, sites: usize, t: Instant) {
    cx.log.event(
        "info",
        "routed",
        None,
        &format!(
            "read {} points of {} mosaics once, {} sites to measure, in {:.1} s",
            routed.points_read,
            cx.a.mosaics.len(),
            sites,
            t.elapsed().as_secs_f64()
        ),
        json!({"points": routed.points_read, "points_decoded": routed.points_decoded, "seconds": t.elapsed().as_secs_f64()}),
    );
}

/// Measures the `k`-th of `n` sites from its spill file (then removed) and logs the outcome:
/// its state entry, a failure's included.
fn measure_site(
    cx: &Ctx,
    p: &Planned,
    file: Option<(PathBuf, u64)>,
    (k, n): (usize, usize),
    here: Here,
) -> Entry {
    let t = Instant::now();
    progress::set_context(&format!("site {} ({}/{})", p.site.id, k + 1, n));
    progress::plan_passes(2);
    let outcome = match &file {
        None => Err(anyhow::anyhow!(
            "no point of any mosaic falls inside its area"
        )),
        // A site fails alone, even by a bug: the others are still measured.
        Some((path, _)) => std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            measure(cx.g, cx.a, p, path, here, cx.log)
        }))
        .unwrap_or_else(|payload| {
            Err(anyhow::anyhow!(
                "internal error (a bug, please report it): {}",
                super::panic_message(payload.as_ref())
            ))
        }),
    };
    if let Some((path, _)) = &file {
        let _ = std::fs::remove_file(path);
    }
    let seconds = t.elapsed().as_secs_f64();
    let (result, memory_bound) = match outcome {
        Ok((mut r, bound)) => {
            r.seconds = seconds;
            log_done(cx.log, &p.site.id, &r, seconds);
            (r, bound)
        }
        Err(e) => {
            let msg = super::one_line(&e);
            cx.log
                .event("error", "failed", Some(&p.site.id), &msg, json!({}));
            (failed(&p.site.id, msg, seconds), None)
        }
    };
    Entry {
        key: p.key.clone(),
        result,
        memory_bound,
    }
}

/// The log line of a site measured: its damage and interval.
fn log_done(log: &Log, id: &str, r: &SiteResult, seconds: f64) {
    log.event(
        "info",
        "done",
        Some(id),
        &format!(
            "damage {:.2} % [{:.2}, {:.2}] in {seconds:.1} s",
            r.damage_percent.unwrap_or(f64::NAN),
            r.damage_percent_interval.map_or(f64::NAN, |i| i[0]),
            r.damage_percent_interval.map_or(f64::NAN, |i| i[1]),
        ),
        json!({"damage_percent": r.damage_percent, "seconds": seconds}),
    );
}

/// The summary of every planned site as `state` records it, sorted by id.
fn summarise(
    a: &SurveyArgs,
    plans: &[Planned],
    state: &State,
    mosaic_ids: &[String],
    srs: Option<Srs>,
    start: Instant,
) -> Summary {
    let mut sites: Vec<SummarySite> = plans
        .iter()
        .map(|p| SummarySite {
            result: state.sites[&p.site.id].result.clone(),
            name: p.site.name.clone(),
            area: p.site.area.clone(),
        })
        .collect();
    sites.sort_by(|x, y| x.result.id.cmp(&y.result.id));
    Summary {
        sites,
        seconds: start.elapsed().as_secs_f64(),
        mosaics: mosaic_ids
            .iter()
            .filter_map(|id| state.mosaic_bounds.get(&format!("{:016x}", Fnv::of(id))))
            .copied()
            .collect(),
        zedi_version: env!("CARGO_PKG_VERSION").into(),
        // The mosaics' CRS: as read for this run, else from their headers.
        srs: srs
            .or_else(|| {
                a.mosaics
                    .iter()
                    .find_map(|m| zedi::io::open(m).ok()?.meta().srs.clone())
            })
            .and_then(|x| serde_json::to_value(x).ok()),
    }
}

/// Fails when one file is given twice among `mosaics` (the same path, a symlink, a hard link):
/// each of its points would be counted twice.
fn refuse_repeated_mosaics(mosaics: &[PathBuf]) -> Result<()> {
    let mut seen: Vec<(FileId, &PathBuf)> = Vec::new();
    for m in mosaics {
        let Some(id) = FileId::of(m) else { continue };
        if let Some((_, first)) = seen.iter().find(|(i, _)| *i == id) {
            anyhow::bail!(
                "{}: the same file as the mosaic {} given before it; each of its points would count twice",
                m.display(),
                first.display()
            );
        }
        seen.push((id, m));
    }
    Ok(())
}

/// Locks `dir` (a stale lock is taken over with a warning), or fails with the busy code.
fn lock(dir: &Path, log: &Log) -> Result<Lock> {
    match Lock::acquire(dir)? {
        Locked::Busy { pid } => Err(Exit {
            code: EXIT_BUSY,
            msg: format!(
                "{}: busy: another zedi run ({}) is working in it (lock {})",
                dir.display(),
                if pid == 0 {
                    "one starting just now, its pid not yet written".to_string()
                } else {
                    format!("pid {pid}")
                },
                dir.join(".lock").display()
            ),
        }
        .into()),
        Locked::Acquired { lock, stale } => {
            if let Some(pid) = stale {
                log.event(
                    "warn",
                    "stale_lock",
                    None,
                    &format!("took over the lock of pid {pid}, which is no longer running"),
                    json!({"pid": pid}),
                );
            }
            Ok(lock)
        }
    }
}

/// The site's parameters, reference and content key.
fn plan(a: &SurveyArgs, site: &Site, mosaic_ids: &[String]) -> Result<Planned> {
    let p = &site.params;
    let mut clean = a.clean.clone();
    let mut volume = a.volume.clone();
    macro_rules! set {
        ($($from:ident => $to:expr),* $(,)?) => {
            $(if let Some(v) = p.$from { $to = v; })*
        };
    }
    if p.plane_distance.is_some() {
        clean.plane_distance = p.plane_distance;
    }
    if p.sor_std_ratio.is_some() {
        clean.sor_std_ratio = p.sor_std_ratio;
    }
    if p.cluster_distance.is_some() {
        clean.cluster_distance = p.cluster_distance;
    }
    set!(
        plane_max_angle => clean.plane_max_angle,
        sor_k => clean.sor_k,
        min_cluster_points => clean.min_cluster_points,
        seed => clean.seed,
        closing => volume.closing,
    );
    clean.roi_margin = p.roi_margin.or(clean.roi_margin);
    clean.voxel = p.voxel.or(clean.voxel);
    if let Some(u) = &p.units {
        clean.units = u.clone();
    }
    volume.slice = p.slice.or(volume.slice);
    volume.cell = p.cell.or(volume.cell);
    let overrides = Overrides {
        base_z: p.base_z,
        center: None,
        yaw_deg: p.yaw,
    };
    let options = SiteOptions {
        clean,
        volume,
        overrides,
        tolerance: p.tolerance.or(a.tolerance),
    };
    // As given: the key does not depend on what the mosaics' CRS says (their identity is in
    // it already).
    let (params, parameters) = options.params(&CloudUnits::metres(), a.view_points)?;
    let reference = std::fs::read(&site.reference_path)
        .with_context(|| format!("{}", site.reference_path.display()))?;
    let profile = Profile::load(&site.reference_path)?;
    let key = content_key(
        mosaic_ids,
        site,
        &reference,
        &profile.to_toml(),
        &pipeline::figure_parameters(&parameters).to_string(),
    );
    Ok(Planned {
        site: site.clone(),
        params,
        options,
        profile,
        key,
    })
}

/// What the mosaics say about the sites' coordinates.
struct Here<'a> {
    /// The mosaics' CRS (the first that states one).
    srs: Option<&'a Srs>,
    /// Each mosaic's.
    mosaic_srs: &'a [Option<Srs>],
    /// The units notes told so far.
    told: &'a mut Vec<String>,
}

/// Measures one site from its spill file and writes its report into DIR/<id>/; with the result,
/// the memory budget it depends on (see [`Entry::memory_bound`]).
fn measure(
    g: &Global,
    a: &SurveyArgs,
    p: &Planned,
    spill: &Path,
    here: Here,
    log: &Log,
) -> Result<(SiteResult, Option<u64>)> {
    let srs = here.srs;
    let option = super::clean::units_option(&p.options.clean.units)?;
    let units = CloudUnits::resolve_all(&option, here.mosaic_srs).map_err(anyhow::Error::msg)?;
    let notes = here.mosaic_srs.iter().flat_map(|s| {
        [units.contradiction(s.as_ref()), units.note(s.as_ref())]
            .into_iter()
            .flatten()
    });
    for w in notes.collect::<Vec<_>>() {
        if !here.told.contains(&w) {
            log.event("warn", "units", None, &w, json!({"units": units}));
            here.told.push(w);
        }
    }
    let (mut params, parameters) = p.options.params(&units, a.view_points)?;
    // The cleaning's own spill goes beside the mosaics' (in --out), not to TMPDIR.
    params.clean.spill_dir = spill.parent().map(Path::to_path_buf);
    // The spill file's name means nothing to the user.
    let name = spill.display().to_string();
    let source = zedi::io::open(spill)?;
    let result = pipeline::run(source.as_ref(), &g.stream, &p.profile, &params)
        .map_err(|e| anyhow::anyhow!(e.to_string().replace(&name, "its points")))?;
    let sample = result.view.clone();
    if g.verbose > 0 {
        for line in super::explain::run_lines(&result) {
            let line = line.replace(&name, "its points");
            log.event("debug", "decided", Some(&p.site.id), &line, json!({}));
        }
    }
    for w in &result.warnings {
        let w = w.replace(&name, "its points");
        log.event("warn", "warning", Some(&p.site.id), &w, json!({}));
    }
    let input = format!(
        "{} (site {})",
        a.mosaics
            .iter()
            .map(|m| m.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        p.site.id
    );
    let mut json = report::to_json(&result, &input, &p.site.reference, parameters);
    json["site"] = json!({"id": p.site.id, "name": p.site.name, "area": p.site.area});
    let dir = a.out.join(&p.site.id);
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    json["srs"] = serde_json::to_value(srs)?;
    let title = format!("{} ({}) — {}", p.site.name, p.site.id, p.profile.name);
    let page = report::html::Page {
        title: &title,
        input: &input,
        reference: &p.site.reference,
        profile: &p.profile,
        srs,
        sample: sample.as_ref(),
    };
    progress::set_stage("writing the report");
    write_report(&ReportFiles::in_dir(&dir), &result, &json, &page)?;
    let d = &result.damage;
    let memory_bound = result
        .volume
        .fitted_to_memory
        .then_some(params.volume.memory_bytes);
    let site = SiteResult {
        id: p.site.id.clone(),
        status: serde_json::to_value(result.verdict.status)?
            .as_str()
            .unwrap_or("ok")
            .into(),
        damage_percent: Some(d.damage_percent),
        damage_percent_interval: Some(result.interval),
        volume_m3: Some(d.remaining_volume_m3),
        reference_volume_m3: Some(d.reference_volume_m3),
        report: Some(format!("{}/report.json", p.site.id)),
        error: None,
        seconds: 0.0,
    };
    Ok((site, memory_bound))
}

fn failed(id: &str, error: String, seconds: f64) -> SiteResult {
    SiteResult {
        id: id.into(),
        status: "failed".into(),
        damage_percent: None,
        damage_percent_interval: None,
        volume_m3: None,
        reference_volume_m3: None,
        report: None,
        error: Some(error),
        seconds,
    }
}

/// `I/N` (1-based) → (I − 1, N).
fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let parsed = s.split_once('/').and_then(|(i, n)| {
        Some((
            i.trim().parse::<usize>().ok()?,
            n.trim().parse::<usize>().ok()?,
        ))
    });
    match parsed {
        Some((i, n)) if n >= 1 && (1..=n).contains(&i) => Ok((i - 1, n)),
        _ => Err(Usage(format!(
            "--shard '{s}': expected I/N with 1 ≤ I ≤ N, e.g. 2/8"
        ))
        .into()),
    }
}

/// Writes summary.json, summary.csv and index.html into `dir`.
fn write_summary(dir: &Path, summary: &Summary, title: &str) -> Result<()> {
    write_file_atomic(&dir.join("summary.csv"), summary.to_csv().as_bytes())?;
    write_file_atomic(&dir.join("index.html"), summary.to_html(title).as_bytes())?;
    let geojson = serde_json::to_string_pretty(&summary.to_geojson())? + "\n";
    write_file_atomic(&dir.join("summary.geojson"), geojson.as_bytes())?;
    let json = serde_json::to_string_pretty(summary)? + "\n";
    write_file_atomic(&dir.join("summary.json"), json.as_bytes())?;
    Ok(())
}

/// The closing log line and the exit code.
fn finish(log: &Log, summary: &Summary, measured: usize, dir: &Path) -> Result<()> {
    let failed = summary.failed();
    let unreliable = summary.unreliable();
    let n = summary.sites.len();
    let level = if failed > 0 { "error" } else { "info" };
    log.event(
        level,
        "finished",
        None,
        &format!(
            "{} of {n} sites ok, {unreliable} unreliable, {failed} failed, {measured} measured in this run; {:.1} s; summary in {}",
            n - failed - unreliable,
            log.start.elapsed().as_secs_f64(),
            dir.join("summary.json").display()
        ),
        json!({"sites": n, "failed": failed, "unreliable": unreliable, "measured": measured}),
    );
    if failed > 0 {
        return Err(Exit {
            code: EXIT_FAILED,
            msg: format!(
                "{failed} of {n} sites failed (see {})",
                dir.join("summary.json").display()
            ),
        }
        .into());
    }
    if unreliable > 0 {
        return Err(Exit {
            code: super::run::EXIT_UNRELIABLE,
            msg: format!(
                "{unreliable} of {n} sites are unreliable (reasons in their report.json; see {})",
                dir.join("summary.json").display()
            ),
        }
        .into());
    }
    Ok(())
}

/// `zedi survey-merge`.
pub(crate) fn merge(g: &Global, a: &SurveyMergeArgs) -> Result<()> {
    let start = Instant::now();
    let log = Log {
        json: false,
        quiet: g.quiet,
        start,
    };
    // A run that fails before writing anything leaves no empty folder behind.
    let _created = Cleanup::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create", a.out.display()))?;
    let _lock = lock(&a.out, &log)?;
    let mut sites: Vec<SummarySite> = Vec::new();
    let mut from: std::collections::HashMap<String, PathBuf> = Default::default();
    let mut mosaics: Vec<[f64; 4]> = Vec::new();
    let mut seconds = 0.0;
    let mut srs = None;
    let out_canon = std::fs::canonicalize(&a.out)?;
    for dir in &a.dirs {
        // Checked whole before anything is read or written through its ids.
        let s = Summary::load(dir)?;
        seconds += s.seconds;
        srs = srs.or(s.srs);
        for m in s.mosaics {
            if !mosaics.contains(&m) {
                mosaics.push(m);
            }
        }
        let same = std::fs::canonicalize(dir).is_ok_and(|d| d == out_canon);
        for site in s.sites {
            if let Some(prev) = from.insert(site.result.id.clone(), dir.clone()) {
                anyhow::bail!(
                    "site '{}' is in both {} and {}: were the shards of one --shard N?",
                    site.result.id,
                    prev.display(),
                    dir.display()
                );
            }
            if !same && site.result.report.is_some() {
                copy_report(dir, &a.out, &site.result.id)?;
            }
            sites.push(site);
        }
    }
    sites.sort_by(|x, y| x.result.id.cmp(&y.result.id));
    let summary = Summary {
        sites,
        seconds,
        mosaics,
        zedi_version: env!("CARGO_PKG_VERSION").into(),
        srs,
    };
    let title = format!("{} shards merged", a.dirs.len());
    write_summary(&a.out, &summary, &title)?;
    finish(&log, &summary, 0, &a.out)
}

/// Copies a site's report files from `from/<id>/` to `to/<id>/`.
fn copy_report(from: &Path, to: &Path, id: &str) -> Result<()> {
    let (src, dst) = (ReportFiles::in_dir(&from.join(id)), to.join(id));
    std::fs::create_dir_all(&dst).with_context(|| format!("{}: cannot create", dst.display()))?;
    let dst = ReportFiles::in_dir(&dst);
    // report.json last, as when it was written.
    for (s, d) in [
        (&src.csv, &dst.csv),
        (&src.html, &dst.html),
        (&src.json, &dst.json),
    ] {
        let bytes = std::fs::read(s).with_context(|| s.display().to_string())?;
        write_file_atomic(d, &bytes)?;
    }
    Ok(())
}

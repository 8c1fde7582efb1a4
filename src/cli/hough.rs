//! `zedi hough`: the points streamed into a bounded uniform sample, then the Hough baseline.
//! With `--clean` the input is a raw survey cloud, cleaned first as `zedi clean` does; the
//! sample is then the monument's points and the base the ground plane under it.

use anyhow::{Context, Result};
use clap::{parser::ValueSource, ArgMatches, Args};

use super::args::{CleanOptions, HoughArgs};
use super::clean::{clean_params, cloud_units, memory_option, summary, tell, units_option};
use super::{print, Global, Usage};
use zedi::clean::{clean, CleanParams, CleanReport, PlaneReport};
use zedi::cloud::Bounds;
use zedi::hough::{hough, HoughParams, HoughResult};
use zedi::io::units::{in_metres, CloudUnits};
use zedi::io::{Meta, Source};
use zedi::limits as l;
use zedi::pipeline::{ground_under, sample_points};
use zedi::reservoir::Reservoir;
use zedi::stream::progress;

pub(crate) fn run(g: &Global, a: &HoughArgs, m: &ArgMatches) -> Result<()> {
    refuse_cleaning_options(a, m)?;
    let (mut params, memory) = checked_params(a)?;
    let name = a.input.display().to_string();
    let file = zedi::io::open(&a.input)?;
    file.meta().warnings.iter().for_each(|w| g.warn(w));
    let units = cloud_units(g, &a.opts.units, file.meta().srs.as_ref())?;
    let clean_params = a.clean.then(|| clean_params(&a.opts, &units)).transpose()?;
    // The lengths given are in the cloud's units; the transform runs in metres.
    params.dx = units.h(params.dx);
    params.base_z = params.base_z.map(|z| units.v(z));
    if let Some(p) = a.pixel {
        params.pixel_m = units.h(p);
    }
    let source = in_metres(file.as_ref(), &units);
    check_sample_fits(a, source.meta(), memory)?;
    let (sample, cleaned) = sample(g, a, source.as_ref(), clean_params.as_ref(), &name)?;
    let seen = sample.seen();
    let points = sample.into_points();
    let base_from = base(g, a, &name, &points, cleaned.as_ref(), &mut params);
    progress::set_stage("hough transform: lines and apex");
    let r = hough(&points, &params).with_context(|| name.clone())?;
    r.notes.iter().for_each(|n| g.warn(&format!("{name}: {n}")));
    g.debug(&super::explain::hough_line(&r));
    if a.json {
        let json = json(&r, seen, base_from, cleaned.as_ref(), &units)?;
        print(&(serde_json::to_string_pretty(&json)? + "\n"))
    } else {
        print(&text(&r, seen, base_from, cleaned.as_ref()))
    }
}

fn usage(m: String) -> anyhow::Error {
    anyhow::Error::from(Usage(m))
}

/// Without --clean, a cleaning option is a usage error: the input is taken as cleaned.
fn refuse_cleaning_options(a: &HoughArgs, m: &ArgMatches) -> Result<()> {
    let given = cleaning_options_given(m);
    if !a.clean && !given.is_empty() {
        let (what, are) = match given.len() {
            1 => ("a cleaning option", "is"),
            _ => ("cleaning options", "are"),
        };
        return Err(usage(format!(
            "{} {are} {what}: add --clean (without it the input is taken as cleaned)",
            given.join(", ")
        )));
    }
    Ok(())
}

/// The transform's parameters as given (lengths in the cloud's units) and the memory budget,
/// every option checked before anything is read, as every usage error is.
fn checked_params(a: &HoughArgs) -> Result<(HoughParams, u64)> {
    // Made again in metres once the units are known.
    let asked = a
        .clean
        .then(|| clean_params(&a.opts, &CloudUnits::metres()))
        .transpose()?;
    units_option(&a.opts.units)?;
    let memory = match &asked {
        Some(c) => c.memory_bytes,
        None => memory_option(&a.opts.memory)?,
    };
    for (r, v) in [
        (l::MAX_POINTS, Some(a.max_points as f64)),
        (l::MIN_VOTES, Some(a.min_votes as f64)),
        (l::LINES, Some(a.lines as f64)),
        (l::DX, a.dx),
        (l::BASE_Z, a.base_z),
        (l::APEX_BAND, Some(a.apex_band)),
        (l::PIXEL, a.pixel),
    ] {
        if let Some(v) = v {
            r.check_option(v).map_err(usage)?;
        }
    }
    let mut params = HoughParams {
        granularity: a.granularity,
        dx: a.dx.unwrap_or(0.0),
        min_votes: a.min_votes,
        max_lines: a.lines,
        base_z: a.base_z,
        memory_bytes: memory,
        apex_band: a.apex_band,
        ..HoughParams::default()
    };
    if let Some(p) = a.pixel {
        params.pixel_m = p;
    }
    // Settings the library would refuse are usage errors (exit 2): check before reading.
    params
        .validate()
        .map_err(|m| usage(format!("{m} (see zedi hough --help)")))?;
    if a.dx == Some(0.0) {
        return Err(usage(
            "--dx must be positive (omit it for diagonal / 64)".into(),
        ));
    }
    Ok((params, memory))
}

/// The sample is held whole (24 bytes a point, at most the cloud's) beside the transform's own
/// memory: it may take at most half of the budget.
fn check_sample_fits(a: &HoughArgs, meta: &Meta, memory: u64) -> Result<()> {
    // A text cloud declares no count: a point takes at least 6 bytes (`0 0 0\n`).
    let most = meta.declared_points.unwrap_or(meta.file_bytes / 6);
    let held = (a.max_points as u64).min(most);
    if held * 24 > memory / 2 {
        return Err(usage(format!(
            "--max-points {} holds a sample of {} of this cloud, over half of --memory ({}): give fewer points or more memory",
            a.max_points,
            l::size(held * 24),
            l::size(memory)
        )));
    }
    Ok(())
}

/// The uniform sample the transform runs on: of the whole cloud, or with --clean of the
/// monument the cleaning kept (and its report).
fn sample(
    g: &Global,
    a: &HoughArgs,
    source: &dyn Source,
    clean_params: Option<&CleanParams>,
    name: &str,
) -> Result<(Reservoir, Option<CleanReport>)> {
    let (sample, cleaned) = match clean_params {
        None => {
            let all = zedi::stream::Streamed {
                source,
                opts: &g.stream,
            };
            progress::plan_passes(1);
            progress::reading("sample");
            (sample_points(&all, a.max_points)?, None)
        }
        Some(cp) => {
            let (s, report) = sample_cleaned(g, a, source, cp, name)?;
            (s, Some(report))
        }
    };
    if sample.seen() == 0 {
        anyhow::bail!("{name}: the cloud holds no point");
    }
    if sample.sampled() {
        g.warn(&format!(
            "{name}: {} points; the transform runs on a uniform sample of {} (--max-points)",
            sample.seen(),
            a.max_points
        ));
    }
    Ok((sample, cleaned))
}

/// Cleans `source` as `zedi clean` does and samples the monument from what the cleaning kept,
/// not from the file again.
fn sample_cleaned(
    g: &Global,
    a: &HoughArgs,
    source: &dyn Source,
    cp: &CleanParams,
    name: &str,
) -> Result<(Reservoir, CleanReport)> {
    let mut cp = cp.clone();
    cp.outputs = zedi::clean::Outputs {
        classes: false,
        kept: true,
        attributes: false,
        cluster_variants: false,
    };
    progress::plan_passes(2);
    let done = clean(source, &g.stream, &cp)?;
    tell(g, &done);
    g.explain(&super::explain::clean_lines(&done.report));
    if done.report.points_kept == 0 {
        anyhow::bail!("{name}: no monument left after cleaning");
    }
    let monument = done
        .kept
        .as_ref()
        .expect("invariant: the cleaning was asked to keep the monument");
    let s = sample_points(monument, a.max_points)?;
    Ok((s, done.report))
}

/// Where the base comes from (`--base-z`, the ground plane under the monument, or its lowest
/// point), setting `params.base_z` to the plane's height when that is the source.
fn base(
    g: &Global,
    a: &HoughArgs,
    name: &str,
    points: &[[f64; 3]],
    cleaned: Option<&CleanReport>,
    params: &mut HoughParams,
) -> &'static str {
    match (a.base_z, cleaned) {
        (Some(_), _) => "--base-z",
        (None, None) => "lowest point",
        (None, Some(r)) => {
            let mut b = Bounds::default();
            points.iter().for_each(|p| b.add_point(*p));
            params.base_z = ground_under(r.plane.as_ref().map(PlaneReport::plane).as_ref(), &b);
            if params.base_z.is_some() {
                "plane"
            } else {
                g.warn(&format!(
                    "{name}: no ground plane was found; the base is the monument's lowest point \
                     (give --base-z)"
                ));
                "lowest point"
            }
        }
    }
}

/// The `--json` object: the result with the input, the base's source, the cleaning, the units.
fn json(
    r: &HoughResult,
    seen: u64,
    base_from: &str,
    cleaned: Option<&CleanReport>,
    units: &CloudUnits,
) -> Result<serde_json::Value> {
    let mut json = serde_json::to_value(r)?;
    json["input_points"] = serde_json::json!(seen);
    json["base_from"] = serde_json::json!(base_from);
    if let Some(c) = cleaned {
        json["clean"] = serde_json::to_value(c)?;
    }
    json["units"] = serde_json::to_value(units)?;
    json["peak_rss_bytes"] = serde_json::json!(zedi::memory::peak_rss_bytes());
    json["zedi_version"] = serde_json::json!(env!("CARGO_PKG_VERSION"));
    Ok(json)
}

/// The long names of the cleaning options given on the command line, `--memory` and `--units`
/// aside (the transforms' budget and the cloud's units apply without `--clean` too).
fn cleaning_options_given(m: &ArgMatches) -> Vec<String> {
    CleanOptions::augment_args(clap::Command::new("cleaning"))
        .get_arguments()
        .filter(|arg| {
            let id = arg.get_id().as_str();
            id != "memory" && id != "units" && m.value_source(id) == Some(ValueSource::CommandLine)
        })
        .map(|arg| format!("--{}", arg.get_long().unwrap_or(arg.get_id().as_str())))
        .collect()
}

/// The human-readable summary.
fn text(r: &HoughResult, seen: u64, base_from: &str, cleaned: Option<&CleanReport>) -> String {
    let v = |p: [f64; 3]| format!("({:.3}, {:.3}, {:.3})", p[0], p[1], p[2]);
    let opt = |x: Option<f64>, unit: &str| x.map_or("–".into(), |x| format!("{x:.3}{unit}"));
    let mut s = cleaned.map_or(String::new(), |c| format!("clean: {}\n", summary(c)));
    s += &format!(
        "{} points ({} used); {} lines at dx {:.3} over {} directions ({:.1} s)\n",
        seen,
        r.points,
        r.lines.len(),
        r.dx_m,
        r.directions,
        r.seconds
    );
    for (i, l) in r.lines.iter().take(10).enumerate() {
        s += &format!(
            "  line {:>3}: {:>7} points  a {}  b ({:.4}, {:.4}, {:.4})\n",
            i + 1,
            l.npoints,
            v(l.a),
            l.b[0],
            l.b[1],
            l.b[2]
        );
    }
    if r.lines.len() > 10 {
        s += &format!("  … {} more (--json lists all)\n", r.lines.len() - 10);
    }
    s += &format!(
        "apex {} from {} flank lines (residual {}); base {:.3} ({base_from}), top {:.3}\n",
        r.apex.map_or("none".into(), v),
        r.apex_lines.len(),
        opt(r.apex_residual_m, " m"),
        r.base_z,
        r.top_z
    );
    s += &format!(
        "height: measured {:.3} m, intact {}, missing {}; silhouette damage {}\n",
        r.measured_height_m,
        opt(r.intact_height_m, " m"),
        opt(r.missing_height_m, " m"),
        opt(r.damage_percent, " %")
    );
    s
}

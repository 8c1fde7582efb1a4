//! `zedi hough`: the points streamed into a bounded uniform sample, then the Hough baseline.

use anyhow::{Context, Result};

use super::{args::HoughArgs, clean::parse_size, print, Global, Usage};
use zedi::hough::{hough, HoughParams, HoughResult};
use zedi::pipeline::sample_points;
use zedi::volume::Selection;

pub(crate) fn run(g: &Global, a: &HoughArgs) -> Result<()> {
    let usage = |m: String| anyhow::Error::from(Usage(m));
    let memory = parse_size(&a.memory).ok_or_else(|| {
        usage(format!(
            "--memory '{}': expected a size such as 256M or 1G",
            a.memory
        ))
    })?;
    if a.max_points < 2 {
        return Err(usage("--max-points must be at least 2".into()));
    }
    let params = HoughParams {
        granularity: a.granularity,
        dx: a.dx.unwrap_or(0.0),
        min_votes: a.min_votes,
        max_lines: a.lines,
        base_z: a.base_z,
        memory_bytes: memory,
        apex_band: a.apex_band,
        pixel_m: a.pixel,
        ..HoughParams::default()
    };
    // Settings the library would refuse are usage errors (exit 2): check before reading.
    params
        .validate()
        .map_err(|m| usage(format!("{m} (see zedi hough --help)")))?;
    if a.dx == Some(0.0) {
        return Err(usage(
            "--dx must be positive (omit it for diagonal / 64)".into(),
        ));
    }
    let path = &a.input;
    let name = path.display().to_string();
    let source = zedi::io::open(path)?;
    source.meta().warnings.iter().for_each(|w| g.warn(w));
    let sample = sample_points(source.as_ref(), &g.stream, Selection::ALL, a.max_points)?;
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
    let seen = sample.seen();
    let points = sample.into_points();
    let r = hough(&points, &params).with_context(|| name.clone())?;
    r.notes.iter().for_each(|n| g.warn(&format!("{name}: {n}")));
    if a.json {
        let mut json = serde_json::to_value(&r)?;
        json["input_points"] = serde_json::json!(seen);
        json["peak_rss_bytes"] = serde_json::json!(zedi::memory::peak_rss_bytes());
        json["zedi_version"] = serde_json::json!(env!("CARGO_PKG_VERSION"));
        print(&(serde_json::to_string_pretty(&json)? + "\n"))
    } else {
        print(&text(&r, seen))
    }
}

/// The human-readable summary.
fn text(r: &HoughResult, seen: u64) -> String {
    let v = |p: [f64; 3]| format!("({:.3}, {:.3}, {:.3})", p[0], p[1], p[2]);
    let opt = |x: Option<f64>, unit: &str| x.map_or("–".into(), |x| format!("{x:.3}{unit}"));
    let mut s = format!(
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
        "apex {} from {} flank lines (residual {}); base {:.3}, top {:.3}\n",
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

//! `-v`: what each stage decided, one line per stage on stderr, so that a person can follow why
//! zedi measured what it did without opening the report.
//!
//! The lines are made from the results the stages return, the same values report.json records
//! (a plane's inliers here are `clean.plane.inliers` there), and printed once the stages are
//! done: the library never prints.

use zedi::clean::CleanReport;
use zedi::pipeline::RunResult;
use zedi::volume::VolumeReport;

/// `[a, b]` of an ROI's bound, with ±∞ for an open side.
fn span(min: Option<f64>, max: Option<f64>) -> String {
    let f = |v: Option<f64>, inf: &str| v.map_or(inf.to_string(), |v| format!("{v:.2}"));
    format!("[{}, {}]", f(min, "−∞"), f(max, "∞"))
}

/// The cleaning's decisions: ROI, ground plane, what was measured, tiles, outliers, clusters.
pub(crate) fn clean_lines(r: &CleanReport) -> Vec<String> {
    let p = &r.params;
    let b = &r.bounds;
    let mut v = vec![format!(
        "read: {} points in x [{:.2}, {:.2}], y [{:.2}, {:.2}], z [{:.2}, {:.2}]",
        r.points_in, b.min[0], b.max[0], b.min[1], b.max[1], b.min[2], b.max[2]
    )];
    v.push(format!(
        "roi: {}: x {}, y {}, z {}; {} of {} points inside",
        r.roi.how,
        span(r.roi.min[0], r.roi.max[0]),
        span(r.roi.min[1], r.roi.max[1]),
        span(r.roi.min[2], r.roi.max[2]),
        r.points_roi,
        r.points_in
    ));
    let distance = p.ground_distance_m.unwrap_or(p.plane.max_distance);
    v.push(match &r.plane {
        Some(pl) => format!(
            "ground plane: normal ({:.4}, {:.4}, {:.4}), offset {:.3} (normal · p + offset = 0), tilt {:.2}°, {} inliers (on or below it within {distance:.3}, removed as ground), rms {:.4}",
            pl.normal[0], pl.normal[1], pl.normal[2], pl.offset, pl.tilt_deg, pl.inliers, pl.rms_m
        ),
        None => format!(
            "ground plane: none within {}° of the reference: nothing removed as ground",
            p.plane.max_angle_deg
        ),
    });
    if let Some(a) = &r.auto_params {
        let m = |v: Option<f64>| v.map_or("unmeasured".into(), |v| format!("{v:.4}"));
        v.push(format!(
            "measured: plane noise σ {}, point spacing {} (the parameters derived from them follow the `zedi: <name> = …` lines)",
            m(a.noise_m),
            m(a.spacing_m)
        ));
    }
    let mem = &r.memory;
    v.push(format!(
        "tiles: {} of {:.1} m, largest {} candidates, {}; planned {} of a {} budget",
        r.tiles,
        mem.tile_m,
        mem.largest_tile,
        if mem.spilled {
            "spilled to disk"
        } else {
            "in memory"
        },
        zedi::limits::size(mem.estimate_bytes),
        zedi::limits::size(mem.budget_bytes)
    ));
    let candidates = r.points_roi.saturating_sub(r.ground);
    let radius = match p.radius_outliers {
        Some((rad, min)) => format!(
            ", of them {} with fewer than {min} others within {rad}",
            r.radius_outliers
        ),
        None => String::new(),
    };
    v.push(format!(
        "outliers: {} removed of {candidates} candidates (SOR k {}, std ratio {:.3}){radius}",
        r.outliers, p.sor_k, p.sor_std_ratio
    ));
    let others: Vec<String> = r
        .largest_clusters
        .iter()
        .skip(1)
        .take(3)
        .map(u32::to_string)
        .collect();
    v.push(format!(
        "clusters: {} at distance {:.3} (of {} points or more); kept the largest, {} points, as the monument{}",
        r.clusters,
        p.cluster_distance_m,
        p.min_cluster_points,
        r.points_kept,
        if others.is_empty() {
            String::new()
        } else {
            format!("; next largest {}", others.join(", "))
        }
    ));
    v
}

/// The slicing lattice a volume was measured on.
pub(crate) fn lattice_line(r: &VolumeReport) -> String {
    format!(
        "lattice: cell {:.4}, slice {:.4} ({} slabs), point spacing {}; openings up to {:.3} bridged ({})",
        r.cell_m,
        r.slice_m,
        r.slices,
        r.spacing_m
            .map_or("unmeasured".into(), |s| format!("{s:.4}")),
        r.bridge_m,
        r.bridge_why
    )
}

/// A run's decisions: the cleaning's, then the lattice, the parameters the later stages derived,
/// the placement, the figure, its interval and the status.
pub(crate) fn run_lines(r: &RunResult) -> Vec<String> {
    let mut v = clean_lines(&r.clean);
    v.push(lattice_line(&r.volume));
    // The cleaning's own choices are told already (`tell_choices`); these are the later ones.
    let used = zedi::report::parameters_used(r);
    for row in used
        .as_array()
        .into_iter()
        .flatten()
        .skip(r.clean.choices.len())
    {
        v.push(format!(
            "parameter {} = {:.4} ({}): {}",
            row["name"].as_str().unwrap_or(""),
            row["value"].as_f64().unwrap_or(f64::NAN),
            row["from"].as_str().unwrap_or(""),
            row["why"].as_str().unwrap_or("")
        ));
    }
    let d = &r.damage;
    let pl = &d.placement;
    // Each value with whether it was fitted or given.
    let how = |value: String, how: &str| format!("{value} ({how})");
    v.push(format!(
        "placement: centre {}, base z {}, yaw {}; width residual {:.3} in the band {:.2}–{:.2} above the base",
        how(format!("({:.2}, {:.2})", pl.center[0], pl.center[1]), pl.how.center),
        how(format!("{:.3}", pl.base_z), pl.how.base_z),
        how(format!("{:.2}°", pl.yaw_deg), pl.how.yaw_deg),
        pl.width_residual_m,
        pl.fit_band_m[0],
        pl.fit_band_m[1]
    ));
    v.push(format!(
        "damage: {:.2} % missing: remaining {:.1} of {:.1} m³ (missing {:.1} m³; {:.1} m³ unseen, closed along the reference), tolerance {:.3}, guard {:.3}",
        d.damage_percent,
        d.remaining_volume_m3,
        d.reference_volume_m3,
        d.damaged_volume_m3,
        d.along_m3,
        d.params.tolerance_m,
        d.params.guard_m
    ));
    let parts: Vec<String> = r
        .sensitivities
        .iter()
        .map(|s| format!("{} {:.2}", s.varied, s.change_pp))
        .collect();
    v.push(format!(
        "uncertainty: [{:.2}, {:.2}] %: ± the root sum of squares of ({}) + {} points",
        r.interval[0],
        r.interval[1],
        parts.join("; "),
        zedi::pipeline::INTERVAL_FLOOR_PP
    ));
    if let Some(h) = &r.hough {
        v.push(hough_line(h));
    }
    v.push(status_line(r));
    v
}

/// The Hough baseline's lines and apex.
pub(crate) fn hough_line(h: &zedi::hough::HoughResult) -> String {
    let apex = match (h.apex, h.damage_percent) {
        (Some(a), Some(d)) => format!(
            "apex ({:.2}, {:.2}, {:.2}) from {} flank lines, damage {d:.2} %",
            a[0],
            a[1],
            a[2],
            h.apex_lines.len()
        ),
        (Some(a), None) => format!("apex ({:.2}, {:.2}, {:.2})", a[0], a[1], a[2]),
        _ => "no apex".into(),
    };
    format!(
        "hough: {} lines at dx {:.3} from {} points; {apex}",
        h.lines.len(),
        h.dx_m,
        h.points
    )
}

/// `status: ok`, or the status and the codes of its reasons.
fn status_line(r: &RunResult) -> String {
    let status = serde_json::to_value(r.verdict.status)
        .ok()
        .and_then(|s| s.as_str().map(str::to_string))
        .unwrap_or_default();
    let codes: Vec<&str> = r.verdict.reasons.iter().map(|x| x.code).collect();
    if codes.is_empty() {
        format!("status: {status}")
    } else {
        format!("status: {status} ({})", codes.join(", "))
    }
}

//! `zedi clean`: the cleaning pipeline, then the monument's points written.

use std::time::Instant;

use anyhow::Result;

use super::{
    args::{CleanArgs, CleanOptions, GroundArg, ParamsArg},
    print, Global, Usage,
};
use zedi::clean::{
    clean, CleanParams, CleanReport, Cleaned, Derive, GroundModel, Provenance, Stage,
    CLASS_MONUMENT,
};
use zedi::cloud::{Columns, PointChunk};
use zedi::filter::{parse_roi, RoiSpec};
use zedi::fit::MsacParams;
use zedi::io::units::{in_metres, CloudUnits, UnitsOption};
use zedi::io::write::{self, OutFormat, WriteOptions};
use zedi::stream::{for_each_chunk, progress};

pub(crate) fn run(g: &Global, a: &CleanArgs) -> Result<()> {
    let usage = |m: String| anyhow::Error::from(Usage(m));
    let format = OutFormat::from_path(&a.out).ok_or_else(|| {
        usage(format!(
            "{}: give the extension .ply, .las, .laz or .xyz",
            a.out.display()
        ))
    })?;
    if a.keep_classes && !matches!(format, OutFormat::Las | OutFormat::Laz) {
        return Err(usage(
            "--keep-classes writes LAS: give --out a .las or .laz name".into(),
        ));
    }
    if a.out.exists() && !a.force {
        anyhow::bail!(
            "{}: already exists; pass --force to replace it",
            a.out.display()
        );
    }
    // The options as given, in the cloud's units (and checked before anything is read).
    let asked = clean_params(&a.opts, &CloudUnits::metres())?;
    zedi::io::guard::note_input(&a.input);
    zedi::io::guard::check_output(&a.out)?;
    let source = zedi::io::open(&a.input)?;
    source.meta().warnings.iter().for_each(|w| g.warn(w));
    let units = cloud_units(g, &a.opts.units, source.meta().srs.as_ref())?;
    let mut params = clean_params(&a.opts, &units)?;
    // Spilled tiles and kept points go beside the output: nothing outside its folder.
    params.spill_dir = Some(folder_of(&a.out));
    // Two passes to clean, a third to write.
    progress::plan_passes(3);
    let copc = within_roi(g, source.as_ref(), &asked)?;
    let source: &dyn zedi::io::Source = match &copc {
        Some(b) => b,
        None => source.as_ref(),
    };
    // Cleaned in metres; the points are written in the cloud's units, from the file.
    let mut done = clean(in_metres(source, &units).as_ref(), &g.stream, &params)?;
    tell(g, &done);
    g.explain(&super::explain::clean_lines(&done.report));

    // Pass 4: the kept points (or all, classified), in input order.
    let t = Instant::now();
    let written = write_points(g, source, &done.classes, a.keep_classes, &a.out, format)?;
    let r = &mut done.report;
    r.stages
        .push(Stage::since("write", t, r.points_in, written));
    let mut json = serde_json::to_value(&*r)?;
    json["peak_rss_bytes"] = serde_json::json!(zedi::memory::peak_rss_bytes());
    if let Some(c) = &copc {
        json["copc_read"] = copc_read_json(c);
    }
    json["units"] = serde_json::to_value(&units)?;
    json["zedi_version"] = serde_json::json!(env!("CARGO_PKG_VERSION"));
    if a.json {
        print(&(serde_json::to_string_pretty(&json)? + "\n"))
    } else {
        let mut s = format!("{} → {}\n", summary(r), a.out.display());
        for st in &r.stages {
            s += &format!(
                "  {:<11} {:>8.3} s  {:>11} → {:>11}\n",
                st.name, st.seconds, st.points_in, st.points_out
            );
        }
        print(&s)
    }
}

/// What a bounded COPC read decoded, for the JSON reports (`copc_read`): nodes and points
/// decoded (summed over every read of the source) against the file's.
pub(crate) fn copc_read_json(c: &zedi::io::copc::CopcSource) -> serde_json::Value {
    let sel = c.selection();
    serde_json::json!({
        "nodes": sel.nodes, "of_nodes": sel.of_nodes,
        "points_decoded": c.decoded_points(), "of_points": sel.of_points,
    })
}

/// A COPC input with an absolute `--roi` box is read within the box grown to twice its size in
/// x and y, every z (where the cleaning fits the box's ground): only the nodes meeting that
/// region are decoded, and only its points are cleaned. Other inputs and ROIs: `None`, the full
/// read.
pub(crate) fn within_roi(
    g: &Global,
    source: &dyn zedi::io::Source,
    p: &CleanParams,
) -> Result<Option<zedi::io::copc::CopcSource>> {
    use zedi::io::copc::{within, Region};
    let zedi::filter::RoiSpec::Box {
        x,
        y,
        relative: false,
        ..
    } = p.roi
    else {
        return Ok(None);
    };
    let (hx, hy) = (x[1] - x[0], y[1] - y[0]);
    let (cx, cy) = ((x[0] + x[1]) / 2.0, (y[0] + y[1]) / 2.0);
    let region = Region::xy([cx - hx, cy - hy, cx + hx, cy + hy]);
    let bounded = within(source, region)?;
    if let Some(s) = bounded.as_ref().map(|b| b.selection()) {
        g.note(&format!(
            "{}: COPC: reading the {} of {} nodes ({} of {} points) that meet the --roi box grown to twice its size",
            source.meta().path.display(),
            s.nodes,
            s.of_nodes,
            s.points,
            s.of_points
        ));
    }
    Ok(bounded)
}

/// The units of a source whose CRS is `srs` under `--units OPTION`, told once on stderr when
/// they are not metres (and when the option contradicts the CRS).
pub(crate) fn cloud_units(
    g: &Global,
    option: &str,
    srs: Option<&zedi::io::srs::Srs>,
) -> Result<CloudUnits> {
    let units = CloudUnits::resolve(&units_option(option)?, srs);
    for w in [units.contradiction(srs), units.note(srs)]
        .into_iter()
        .flatten()
    {
        g.warn(&w);
    }
    Ok(units)
}

/// Prints the cleaning's warnings, and what was chosen and why.
pub(crate) fn tell(g: &Global, done: &Cleaned) {
    done.warnings.iter().for_each(|w| g.warn(w));
    tell_choices(g, &done.report);
}

/// Prints each data-dependent parameter as used and where it came from.
pub(crate) fn tell_choices(g: &Global, r: &CleanReport) {
    for c in &r.choices {
        g.note(&format!(
            "{} = {:.4} ({:?}): {}",
            c.name, c.value, c.from, c.why
        ));
    }
}

/// The cleaning's summary in two lines (without a final newline): points read, ROI, ground,
/// outliers, clusters, points kept.
pub(crate) fn summary(r: &CleanReport) -> String {
    let plane = r.plane.as_ref().map_or("none".to_string(), |p| {
        format!(
            "tilt {:.2}°, {} ground points, rms {:.3}",
            p.tilt_deg, p.inliers, p.rms_m
        )
    });
    format!(
        "read {} points; ROI {} ({}); ground: {plane}\noutliers {}; clusters {} (largest {:?}); kept {} points",
        r.points_in,
        r.points_roi,
        r.roi.how,
        r.outliers,
        r.clusters,
        r.largest_clusters.iter().take(3).collect::<Vec<_>>(),
        r.points_kept,
    )
}

/// Streams `source` again and writes the monument's points to `out` (with `keep_classes`,
/// every point with its class); returns how many were written.
pub(crate) fn write_points(
    g: &Global,
    source: &dyn zedi::io::Source,
    classes: &[u8],
    keep_classes: bool,
    out: &std::path::Path,
    format: OutFormat,
) -> Result<u64> {
    let mut meta = source.meta().clone();
    if keep_classes {
        meta.schema.classification = true;
    }
    let mut writer = write::create(out, format, &meta, &WriteOptions::default())?;
    let mut opts = g.stream.clone();
    opts.columns = Columns::ALL;
    opts.columns.las_records = matches!(format, OutFormat::Las | OutFormat::Laz);
    let mut pid = 0usize;
    let mut chunk = PointChunk::default();
    let mut written = 0u64;
    progress::reading(if keep_classes {
        "every point written with its class"
    } else {
        "the monument written"
    });
    for_each_chunk(source, &opts, |c| {
        chunk.clear();
        chunk.origin = c.origin;
        for i in 0..c.len() {
            let class = classes[pid + i];
            if keep_classes || class == CLASS_MONUMENT {
                chunk.x.push(c.x[i]);
                chunk.y.push(c.y[i]);
                chunk.z.push(c.z[i]);
                if let Some(v) = c.rgb.get(i) {
                    chunk.rgb.push(*v);
                }
                if let Some(v) = c.intensity.get(i) {
                    chunk.intensity.push(*v);
                }
                if let Some(r) = c.las_record(i) {
                    chunk.las.extend_from_slice(r);
                    chunk.las_record_len = c.las_record_len;
                }
                if keep_classes {
                    chunk.classification.push(class);
                } else if let Some(v) = c.classification.get(i) {
                    chunk.classification.push(*v);
                }
            }
        }
        pid += c.len();
        written += chunk.len() as u64;
        writer.write(&chunk)
    })?;
    writer.warnings().iter().for_each(|w| g.warn(w));
    writer.finish()?;
    Ok(written)
}

/// `--units`, checked.
pub(crate) fn units_option(s: &str) -> Result<UnitsOption> {
    UnitsOption::parse(s).map_err(|m| Usage(m).into())
}

/// The cleaning parameters of the command line, checked, in metres: the lengths and coordinates
/// given are in the cloud's `units` (the defaults are metres).
pub(crate) fn clean_params(o: &CleanOptions, u: &CloudUnits) -> Result<CleanParams> {
    let usage = |m: String| anyhow::Error::from(Usage(m));
    let reference = parse_vector(&o.plane_reference).ok_or_else(|| {
        usage(format!(
            "--plane-reference '{}': expected x,y,z",
            o.plane_reference
        ))
    })?;
    let memory = memory_option(&o.memory)?;
    use zedi::limits::{self as l, Range};
    let check = |r: Range, v: f64| r.check_option(v).map_err(usage);
    for (r, v) in [
        (l::PLANE_DISTANCE, o.plane_distance),
        (l::CLUSTER_DISTANCE, o.cluster_distance),
        (l::SOR_STD_RATIO, o.sor_std_ratio),
        (l::TILE, o.tile),
        (l::VOXEL, o.voxel),
        (l::ROI_MARGIN, o.roi_margin),
        (l::PLANE_MAX_ANGLE, Some(o.plane_max_angle)),
        (l::SOR_K, Some(o.sor_k as f64)),
        (l::MIN_CLUSTER_POINTS, Some(o.min_cluster_points as f64)),
    ] {
        if let Some(v) = v {
            check(r, v)?;
        }
    }
    if o.auto_params && o.params == ParamsArg::Published {
        return Err(usage(
            "--auto-params and --params published contradict each other".into(),
        ));
    }
    let published = CleanParams::default();
    // A value given wins; otherwise the published one, measured on the cloud under `auto`.
    let source = |given: bool| match (given, o.params) {
        (true, _) => Provenance::Given,
        (false, ParamsArg::Auto) => Provenance::Measured,
        (false, ParamsArg::Published) => Provenance::Published,
    };
    let derive = Derive {
        plane_distance: source(o.plane_distance.is_some()),
        sor_std_ratio: source(o.sor_std_ratio.is_some()),
        cluster_distance: source(o.cluster_distance.is_some()),
    };
    let radius = match &o.radius_outliers {
        None => None,
        Some(v) => Some(parse_radius(v).ok_or_else(|| {
            usage(format!(
                "--radius-outliers '{v}': expected R,MIN with 0 < R ≤ 10000 and MIN ≤ 1000, e.g. 0.1,4"
            ))
        })?),
    };
    units_option(&o.units)?;
    let h = |v: Option<f64>| v.map(|v| u.h(v));
    Ok(CleanParams {
        roi: roi_in_metres(parse_roi(&o.roi, o.roi_relative).map_err(usage)?, u),
        roi_margin_m: h(o.roi_margin).unwrap_or(published.roi_margin_m),
        plane: MsacParams {
            max_distance: o
                .plane_distance
                .map(|v| u.v(v))
                .unwrap_or(published.plane.max_distance),
            reference: Some(reference),
            max_angle_deg: o.plane_max_angle,
            seed: o.seed,
            ..MsacParams::default()
        },
        sor_k: o.sor_k,
        sor_std_ratio: o.sor_std_ratio.unwrap_or(published.sor_std_ratio),
        cluster_distance_m: h(o.cluster_distance).unwrap_or(published.cluster_distance_m),
        min_cluster_points: o.min_cluster_points,
        voxel_m: h(o.voxel).unwrap_or(published.voxel_m),
        tile_m: h(o.tile),
        memory_bytes: memory,
        radius_outliers: radius.map(|(r, n)| (u.h(r), n)),
        force_spill: o.spill,
        derive,
        ground_model: match o.ground {
            GroundArg::Plane => GroundModel::Plane,
            GroundArg::Local => GroundModel::Local,
        },
        ..CleanParams::default()
    })
}

/// An explicit ROI box in the cloud's units, in metres.
fn roi_in_metres(roi: RoiSpec, u: &CloudUnits) -> RoiSpec {
    match roi {
        RoiSpec::Box { x, y, z, relative } => RoiSpec::Box {
            x: x.map(|v| u.h(v)),
            y: y.map(|v| u.h(v)),
            z: z.map(|z| z.map(|v| u.v(v))),
            relative,
        },
        other => other,
    }
}

fn parse_radius(s: &str) -> Option<(f64, usize)> {
    let (r, m) = s.split_once(',')?;
    let r: f64 = r.trim().parse().ok()?;
    let m: usize = m.trim().parse().ok()?;
    (zedi::limits::RADIUS.holds(r) && zedi::limits::RADIUS_MIN.holds(m as f64)).then_some((r, m))
}

pub(crate) fn parse_vector(s: &str) -> Option<[f64; 3]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse().ok())
        .collect::<Option<_>>()?;
    let v: [f64; 3] = v.try_into().ok()?;
    (v.iter().all(|x| x.is_finite()) && v.iter().any(|x| *x != 0.0)).then_some(v)
}

/// The bytes of `--memory SIZE` (every command's, parsed by [`zedi::limits::memory_bytes`]);
/// a usage error when SIZE is not a size in range.
pub(crate) fn memory_option(size: &str) -> Result<u64> {
    zedi::limits::memory_bytes(size).map_err(|m| Usage(m).into())
}

/// The folder a file `path` is written in (`.` for a bare name).
pub(crate) fn folder_of(path: &std::path::Path) -> std::path::PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    }
}

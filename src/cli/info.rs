//! `zedi info`: what a file is, read end to end.

use std::time::Instant;

use anyhow::Result;
use serde::Serialize;

use super::{args::InfoArgs, print, Global};
use zedi::cloud::{Bounds, Columns, CoordKind};
use zedi::stream::{for_each_chunk, progress, StreamOptions, StreamSummary};

/// The JSON document `zedi info --json` prints. Field names are a stable interface.
#[derive(Debug, Serialize)]
struct Report {
    path: String,
    format: &'static str,
    version: String,
    points: u64,
    declared_points: Option<u64>,
    nonfinite_skipped: u64,
    properties: Vec<String>,
    /// The data's bounds; with --summary, the header's (LAS), or null.
    bounds: Option<JsonBounds>,
    /// True when the points were not read (--summary): counts and bounds are the header's.
    summary: bool,
    origin: [f64; 3],
    coordinates: &'static str,
    las_point_format: Option<u8>,
    scale: Option<[f64; 3]>,
    offset: Option<[f64; 3]>,
    rgb_bits: Option<u8>,
    file_bytes: u64,
    seconds: f64,
    points_per_second: f64,
    bytes_per_second: f64,
    peak_rss_bytes: Option<u64>,
    zedi_version: &'static str,
    /// The coordinate reference system the file declares (null when none).
    srs: Option<zedi::io::srs::Srs>,
    /// The units the measuring commands take the coordinates in by default (`--units auto`).
    units: zedi::io::units::CloudUnits,
    #[serde(skip_serializing_if = "Option::is_none")]
    tiles: Option<zedi::voxels::GridSummary>,
    /// Whether the file is COPC (a LAZ 1.4 octree), and its hierarchy's facts when it is.
    copc: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    copc_hierarchy: Option<zedi::io::copc::Facts>,
    /// E57: the scans in stream order, each with its record count and pose (absent for
    /// single-cloud formats).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    scans: Vec<zedi::io::ScanInfo>,
    /// E57, full read: records skipped for having no position (cartesianInvalidState 1 or 2, or a
    /// spherical point without range): the declared records minus those read.
    #[serde(skip_serializing_if = "Option::is_none")]
    invalid_skipped: Option<u64>,
    /// Records this run decoded: the origin's sample (up to 1024) and the full read; 0 with
    /// --summary, which answers from the header alone.
    decoded_points: u64,
    /// Points per classification value, full read of a source with classes (null otherwise).
    classification_counts: Option<std::collections::BTreeMap<u8, u64>>,
    /// LAS/LAZ: points per return number and per number of returns; with --summary the
    /// header's points by return.
    returns: Option<Returns>,
}

/// Return counts of a LAS/LAZ cloud.
#[derive(Debug, Serialize)]
struct Returns {
    /// Index i: points whose return number is i + 1: 7 entries for formats 0–5 (3 bits), 15 for
    /// 6–10 (4 bits); with --summary the header's 5 (LAS ≤ 1.3) or 15 (1.4).
    by_return: Vec<u64>,
    /// Index i: points whose pulse had i + 1 returns (null with --summary: the header lacks it).
    by_number_of_returns: Option<Vec<u64>>,
    /// Points with return number 0, which the LAS standard does not allow (null with --summary).
    return_number_zero: Option<u64>,
}

/// Class and return histograms folded over a stream.
#[derive(Debug)]
struct Counts {
    classes: [u64; 256],
    by_return: [u64; 16],
    by_number: [u64; 16],
}

impl Default for Counts {
    fn default() -> Self {
        Counts {
            classes: [0; 256],
            by_return: [0; 16],
            by_number: [0; 16],
        }
    }
}

impl Counts {
    fn add(&mut self, c: &zedi::cloud::PointChunk, las_format: Option<u8>) {
        for &k in &c.classification {
            self.classes[usize::from(k)] += 1;
        }
        let (Some(f), len) = (las_format, c.las_record_len) else {
            return;
        };
        if len < 15 {
            return;
        }
        // Byte 14: return number and number of returns, 3 + 3 bits (formats 0–5) or 4 + 4 bits
        // (6–10).
        for rec in c.las.chunks_exact(len) {
            let b = rec[14];
            let (r, n) = if f >= 6 {
                (b & 0x0F, b >> 4)
            } else {
                (b & 0x07, (b >> 3) & 0x07)
            };
            self.by_return[usize::from(r)] += 1;
            self.by_number[usize::from(n)] += 1;
        }
    }

    fn classes(&self) -> std::collections::BTreeMap<u8, u64> {
        (0..=255u8)
            .zip(self.classes)
            .filter(|&(_, n)| n > 0)
            .collect()
    }

    fn returns(&self, las_format: u8) -> Returns {
        let max = if las_format >= 6 { 15 } else { 7 };
        Returns {
            by_return: self.by_return[1..=max].to_vec(),
            by_number_of_returns: Some(self.by_number[1..=max].to_vec()),
            return_number_zero: Some(self.by_return[0]),
        }
    }
}

#[derive(Debug, Serialize)]
struct JsonBounds {
    min: [f64; 3],
    max: [f64; 3],
}

pub(crate) fn run(g: &Global, a: &InfoArgs) -> Result<()> {
    // Before anything is read, as every usage error.
    zedi::limits::VOXEL
        .check_option(a.voxel)
        .map_err(super::Usage)?;
    let started = Instant::now();
    // --summary decodes no point, not even the sample that chooses the origin.
    let source = if a.summary {
        zedi::io::open_header(&a.file)?
    } else {
        zedi::io::open(&a.file)?
    };
    let meta = source.meta().clone();
    meta.warnings.iter().for_each(|w| g.warn(w));
    let r = if a.summary {
        header_report(&meta, source.scans(), started.elapsed().as_secs_f64())?
    } else {
        read_report(g, a, source.as_ref(), &meta, started)?
    };
    if a.json {
        print(&(serde_json::to_string_pretty(&r)? + "\n"))
    } else {
        print(&text(&r))
    }
}

/// The report of a full read: every point decoded for the bounds, classes and returns (and,
/// with --tiles, a second pass for the voxel grid).
fn read_report(
    g: &Global,
    a: &InfoArgs,
    source: &dyn zedi::io::Source,
    meta: &zedi::io::Meta,
    started: Instant,
) -> Result<Report> {
    let las_format = meta.las_point_format;
    let mut opts = scan_options(g, a, las_format);
    let mut bounds = Bounds::default();
    progress::plan_passes(if a.tiles { 2 } else { 1 });
    progress::reading("bounds");
    let mut counts = Counts::default();
    let summary = for_each_chunk(source, &opts, |c| {
        bounds.add_chunk(c);
        counts.add(c, las_format);
        Ok(())
    })?;
    opts.columns = Columns::XYZ;
    let seconds = started.elapsed().as_secs_f64();
    let tiles = if a.tiles && summary.points > 0 {
        Some(tile_summary(source, &opts, &bounds, a.voxel)?)
    } else {
        None
    };
    if summary.points == 0 {
        return Err(zedi::Error::NoPoints {
            path: a.file.clone(),
        }
        .into());
    }
    let invalid_skipped = warn_skipped(g, a, meta, &summary);
    Ok(Report {
        points: summary.points,
        invalid_skipped,
        decoded_points: zedi::io::sampled_records() + summary.records,
        classification_counts: meta.schema.classification.then(|| counts.classes()),
        returns: las_format.map(|f| counts.returns(f)),
        nonfinite_skipped: summary.nonfinite,
        bounds: Some(JsonBounds {
            min: [0, 1, 2].map(|i| meta.schema.coords.canonical(bounds.min[i], i)),
            max: [0, 1, 2].map(|i| meta.schema.coords.canonical(bounds.max[i], i)),
        }),
        summary: false,
        points_per_second: summary.records as f64 / seconds.max(1e-9),
        bytes_per_second: meta.file_bytes as f64 / seconds.max(1e-9),
        tiles,
        ..header_fields(meta, source.scans(), seconds)
    })
}

/// The stream options of the counting pass: coordinates, classes and (LAS) the records' return
/// bytes; no colour or intensity, which makes the scan faster and lighter.
fn scan_options(g: &Global, a: &InfoArgs, las_format: Option<u8>) -> StreamOptions {
    let mut opts = g.stream.clone();
    opts.columns = Columns {
        classification: true,
        las_records: las_format.is_some(),
        ..Columns::XYZ
    };
    g.debug(&format!(
        "{}: {} threads, {} points per chunk, at most {} MiB of chunks in flight",
        a.file.display(),
        opts.threads,
        opts.chunk_points,
        opts.memory_bound_bytes() >> 20
    ));
    opts
}

/// The occupied voxels of `voxel`-sized cells over `bounds`: a second read of the points.
fn tile_summary(
    source: &dyn zedi::io::Source,
    opts: &StreamOptions,
    bounds: &Bounds,
    voxel: f64,
) -> Result<zedi::voxels::GridSummary> {
    let mut grid = zedi::voxels::VoxelGrid::new(bounds, voxel);
    progress::reading("tiles");
    for_each_chunk(source, opts, |c| {
        grid.add_chunk(c);
        Ok(())
    })?;
    Ok(grid.summary())
}

/// Warns of the points the read skipped: non-finite coordinates, and E57 records without a
/// position, whose count (E57 only) it returns.
fn warn_skipped(
    g: &Global,
    a: &InfoArgs,
    meta: &zedi::io::Meta,
    summary: &StreamSummary,
) -> Option<u64> {
    if summary.nonfinite > 0 {
        g.warn(&format!(
            "{}: skipped {} points with non-finite coordinates",
            a.file.display(),
            summary.nonfinite
        ));
    }
    let invalid_skipped = (meta.format == zedi::io::Format::E57).then(|| {
        meta.declared_points
            .unwrap_or(0)
            .saturating_sub(summary.records)
    });
    if let Some(n) = invalid_skipped.filter(|&n| n > 0) {
        g.warn(&format!(
            "{}: skipped {n} E57 records without a position (invalid or direction only)",
            a.file.display()
        ));
    }
    invalid_skipped
}

/// How the coordinates are stored, and the LAS scale and offset.
fn coordinates(meta: &zedi::io::Meta) -> (&'static str, Option<[f64; 3]>, Option<[f64; 3]>) {
    match meta.schema.coords {
        CoordKind::F32 => ("f32", None, None),
        CoordKind::F64 => ("f64", None, None),
        CoordKind::Scaled { scale, offset } => ("scaled-i32", Some(scale), Some(offset)),
        CoordKind::Text { .. } => ("text", None, None),
    }
}

/// The report of `--summary`: what the header says, no point decoded.
fn header_report(
    meta: &zedi::io::Meta,
    scans: &[zedi::io::ScanInfo],
    seconds: f64,
) -> Result<Report> {
    let Some(points) = meta.declared_points else {
        return Err(super::Usage(format!(
            "{}: --summary needs a header that declares the point count; {} has none (drop --summary to count the points)",
            meta.path.display(),
            meta.format.name()
        ))
        .into());
    };
    let bounds = meta.las_header.as_ref().map(|h| {
        let b = h.bounds();
        JsonBounds {
            min: [b.min.x, b.min.y, b.min.z],
            max: [b.max.x, b.max.y, b.max.z],
        }
    });
    let returns = meta.las_header.as_ref().map(|h| {
        let max = if h.version().minor >= 4 { 15 } else { 5 };
        Returns {
            by_return: (1..=max)
                .map(|r| h.number_of_points_by_return(r).unwrap_or(0))
                .collect(),
            by_number_of_returns: None,
            return_number_zero: None,
        }
    });
    Ok(Report {
        points,
        declared_points: Some(points),
        bounds,
        summary: true,
        decoded_points: zedi::io::sampled_records(),
        returns,
        ..header_fields(meta, scans, seconds)
    })
}

/// The report's fields that come from the metadata; the counts, bounds and rates are zero.
fn header_fields(meta: &zedi::io::Meta, scans: &[zedi::io::ScanInfo], seconds: f64) -> Report {
    let (coordinates, scale, offset) = coordinates(meta);
    // Checked when the file was opened: an error here cannot happen.
    let copc = meta.las_header.as_ref().and_then(|h| {
        zedi::io::copc::Hierarchy::of(h, meta.file_bytes, &meta.path)
            .ok()
            .flatten()
            .map(|h| h.facts())
    });
    Report {
        path: meta.path.display().to_string(),
        format: meta.format.name(),
        version: meta.version.clone(),
        points: 0,
        declared_points: meta.declared_points,
        nonfinite_skipped: 0,
        properties: meta.properties.clone(),
        bounds: None,
        summary: false,
        origin: meta.origin,
        coordinates,
        las_point_format: meta.las_point_format,
        scale,
        offset,
        rgb_bits: meta.schema.rgb_bits,
        file_bytes: meta.file_bytes,
        seconds,
        points_per_second: 0.0,
        bytes_per_second: 0.0,
        peak_rss_bytes: zedi::memory::peak_rss_bytes(),
        zedi_version: env!("CARGO_PKG_VERSION"),
        srs: meta.srs.clone(),
        units: zedi::io::units::CloudUnits::resolve(
            &zedi::io::units::UnitsOption::Auto,
            meta.srs.as_ref(),
        ),
        tiles: None,
        copc: copc.is_some(),
        copc_hierarchy: copc,
        scans: scans.to_vec(),
        invalid_skipped: None,
        decoded_points: 0,
        classification_counts: None,
        returns: None,
    }
}

/// The text report: what the JSON one says, a line a fact.
fn text(r: &Report) -> String {
    let mut s = identity_text(r);
    s += &scans_text(&r.scans);
    s += &coordinates_text(r);
    s += &crs_text(r);
    if let Some(c) = &r.copc_hierarchy {
        s += &format!(
            "copc        {} nodes on {} levels (root side {:.2}, spacing {:.3}, at most {} points a node)\n",
            c.nodes, c.levels, c.root_side, c.spacing, c.max_node_points
        );
    }
    s += &counts_text(r);
    s += &format!("size        {:.1} MB\n", r.file_bytes as f64 / 1e6);
    if let Some(t) = &r.tiles {
        s += &voxels_text(t);
    }
    s + &timing_text(r)
}

/// The file, its format, its points (and what was skipped) and its properties.
fn identity_text(r: &Report) -> String {
    let version = if r.version.is_empty() {
        String::new()
    } else {
        format!(" (version {})", r.version)
    };
    let declared = match r.declared_points {
        Some(d) if d != r.points => format!(" (header declares {d})"),
        _ => String::new(),
    };
    let mut s = format!(
        "file        {}\nformat      {}{version}\n",
        r.path, r.format
    );
    s += &format!("points      {}{declared}\n", r.points);
    if r.nonfinite_skipped > 0 {
        s += &format!(
            "skipped     {} with non-finite coordinates\n",
            r.nonfinite_skipped
        );
    }
    if let Some(n) = r.invalid_skipped.filter(|&n| n > 0) {
        s += &format!("skipped     {n} records without a position (E57 invalid state)\n");
    }
    s += &format!("properties  {}\n", r.properties.join(" "));
    s
}

/// E57: the number of scans, then a line a scan.
fn scans_text(scans: &[zedi::io::ScanInfo]) -> String {
    let mut s = String::new();
    if !scans.is_empty() {
        s += &format!("scans       {}\n", scans.len());
    }
    for (i, sc) in scans.iter().enumerate() {
        s += &scan_line(i, sc);
    }
    s
}

/// Scan `i`: its name, records, columns and pose.
fn scan_line(i: usize, sc: &zedi::io::ScanInfo) -> String {
    let name = sc
        .name
        .as_deref()
        .map_or(String::new(), |n| format!(" '{n}'"));
    let mut with = vec![sc.coordinates];
    if sc.color {
        with.push("colour");
    }
    if sc.intensity {
        with.push("intensity");
    }
    let pose = match &sc.pose {
        Some(p) => format!(
            "pose q = ({} {} {} {}), t = ({} {} {})",
            p.rotation[0],
            p.rotation[1],
            p.rotation[2],
            p.rotation[3],
            p.translation[0],
            p.translation[1],
            p.translation[2]
        ),
        None => "no pose".into(),
    };
    format!(
        "  scan {i}{name}: {} records, {}; {pose}\n",
        sc.records,
        with.join(", ")
    )
}

/// How the coordinates are stored, then the bounds along x, y and z.
fn coordinates_text(r: &Report) -> String {
    let mut s = format!("coordinates {}", r.coordinates);
    if let (Some(sc), Some(of)) = (r.scale, r.offset) {
        s += &format!(
            " (scale {} {} {}, offset {} {} {})",
            sc[0], sc[1], sc[2], of[0], of[1], of[2]
        );
    }
    s += "\n";
    for (a, name) in ["x", "y", "z"].iter().enumerate() {
        let Some(b) = &r.bounds else { break };
        s += &format!(
            "{name}           {:.4} .. {:.4} (extent {:.4}){}\n",
            b.min[a],
            b.max[a],
            b.max[a] - b.min[a],
            if r.summary { " (header)" } else { "" }
        );
    }
    s
}

/// The CRS the file declares, and the units the measuring commands take from it when they are
/// not metres.
fn crs_text(r: &Report) -> String {
    let mut s = String::new();
    if let Some(srs) = &r.srs {
        s += &format!("crs         {}{}\n", srs.label(), units_text(srs));
    }
    if !r.units.is_metres() {
        s += &format!(
            "units       {}, from the CRS: measured in metres (--units)\n",
            r.units.describe()
        );
    }
    s
}

/// The points per class and per return number, when the source has them.
fn counts_text(r: &Report) -> String {
    let mut s = String::new();
    if let Some(c) = &r.classification_counts {
        let list: Vec<String> = c.iter().map(|(k, n)| format!("{k}: {n}")).collect();
        s += &format!("classes     {}\n", list.join(", "));
    }
    if let Some(ret) = &r.returns {
        let list: Vec<String> = ret
            .by_return
            .iter()
            .enumerate()
            .filter(|&(_, &n)| n > 0)
            .map(|(i, n)| format!("{}: {n}", i + 1))
            .collect();
        s += &format!(
            "returns     {}{}\n",
            list.join(", "),
            if r.summary { " (header)" } else { "" }
        );
    }
    s
}

/// `--tiles`: the voxel columns' grid, occupancy, points per column and density.
fn voxels_text(t: &zedi::voxels::GridSummary) -> String {
    format!(
        "voxels      {}×{} columns of {:.2}, {} occupied; points per column min {} median {} max {}; density {:.1} per unit²; {} columns with z spread > 2\n",
        t.size[0], t.size[1], t.cell_m, t.occupied, t.points_per_cell[0], t.points_per_cell[1], t.points_per_cell[2], t.density, t.tall_cells
    )
}

/// How long the header or the read took, and the read's rates.
fn timing_text(r: &Report) -> String {
    if r.summary {
        return format!(
            "header      {:.3} s, points not read (--summary)\n",
            r.seconds
        );
    }
    format!(
        "read        {:.3} s, {:.1} M points/s, {:.0} MB/s\n",
        r.seconds,
        r.points_per_second / 1e6,
        r.bytes_per_second / 1e6
    )
}

/// ", units US survey foot / metre" for the text report.
fn units_text(srs: &zedi::io::srs::Srs) -> String {
    let name =
        |u: &Option<zedi::io::srs::Unit>| u.as_ref().map_or("?".to_string(), |u| u.name.clone());
    format!(
        ", units {} (horizontal) / {} (vertical)",
        name(&srs.units.horizontal),
        name(&srs.units.vertical)
    )
}

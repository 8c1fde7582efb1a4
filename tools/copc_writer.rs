//! A small COPC writer, for test fixtures and measurements: zedi reads COPC but does not write
//! it, and neither the `las` crate (0.11) nor this machine's tools (no PDAL, no untwine) write one.
//! Shared by `tools/make_copc.rs` and the tests (`#[path]`), so it is not part of the library.
//!
//! What it writes follows the COPC 1.0 specification (<https://copc.io>):
//!
//! ```text
//! 0    LAS 1.4 header (375 bytes), point format 6 or 7, LAZ (layered, variable-size chunks)
//! 375  VLR "copc"/1: the info (octree centre, half size, spacing, root hierarchy page)
//!      VLR "laszip encoded"/22204
//!      point data: chunk-table offset, then one LAZ chunk per octree node, then the chunk table
//!      EVLR "copc"/1000: one hierarchy page, 32 bytes per node (key, offset, bytes, points)
//! ```
//!
//! The octree: a node keeps the first point of each cell of a `grid`³ lattice over its cube and
//! hands the others to its eight children, until a node holds at most `max_node_points` or sits
//! at `max_depth`. Every node on the way to a populated node holds points, so a reader that
//! walks the tree from the root (as `las::CopcReader` does) finds every node.

use std::collections::HashSet;
use std::io::{Cursor, Seek, SeekFrom};
use std::path::Path;

/// How the octree is cut.
#[derive(Debug, Clone, Copy)]
pub struct CopcOptions {
    /// A node with at most this many points is a leaf.
    pub max_node_points: usize,
    /// Cells per axis of the lattice each node samples its cube with.
    pub grid: u32,
    /// Deepest level (the root is level 0).
    pub max_depth: i32,
}

impl Default for CopcOptions {
    fn default() -> Self {
        CopcOptions {
            max_node_points: 20_000,
            grid: 64,
            max_depth: 12,
        }
    }
}

/// Facts about a written file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Written {
    /// Nodes holding points.
    pub nodes: usize,
    /// Deepest level of a node.
    pub depth: i32,
    /// Points.
    pub points: u64,
}

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// Writes `records` (point records of `format`, 6 or 7, in the layout of a LAS file) as a COPC
/// file at `path`, with the scales and offsets of `transforms`.
pub fn write_copc(
    path: &Path,
    records: &[u8],
    format: u8,
    transforms: las::Vector<las::Transform>,
    opts: &CopcOptions,
) -> Res<Written> {
    let bytes = copc_bytes(records, format, transforms, opts)?;
    std::fs::write(path, &bytes.0)?;
    Ok(bytes.1)
}

/// The bytes of the COPC file `write_copc` writes.
pub fn copc_bytes(
    records: &[u8],
    format: u8,
    transforms: las::Vector<las::Transform>,
    opts: &CopcOptions,
) -> Res<(Vec<u8>, Written)> {
    if format != 6 && format != 7 {
        return Err("COPC holds point formats 6, 7 or 8; give 6 or 7".into());
    }
    let mut point_format = las::point::Format::new(format)?;
    let len = usize::from(point_format.len());
    if records.is_empty() || !records.len().is_multiple_of(len) {
        return Err(format!("{} bytes are not whole {len}-byte records", records.len()).into());
    }
    let n = records.len() / len;
    let t = [transforms.x, transforms.y, transforms.z];
    let xyz = |i: usize| -> [f64; 3] {
        let r = &records[i * len..];
        [0, 1, 2].map(|a| {
            let v = i32::from_le_bytes(r[4 * a..4 * a + 4].try_into().expect("4 bytes"));
            t[a].direct(v)
        })
    };
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for i in 0..n {
        let p = xyz(i);
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let center = [0, 1, 2].map(|a| (lo[a] + hi[a]) / 2.0);
    let half = (0..3).map(|a| (hi[a] - lo[a]) / 2.0).fold(0.0, f64::max);
    // A margin so that the points on the bounds are inside the cube, not on its faces.
    let halfsize = half * 1.001 + 1.0;

    // The octree, depth first: each node's point indices, in input order.
    let mut nodes: Vec<(las::copc::VoxelKey, Vec<u32>)> = Vec::new();
    let mut stack = vec![(
        las::copc::VoxelKey::ROOT,
        (0..n as u32).collect::<Vec<u32>>(),
    )];
    let g = opts.grid.max(1);
    while let Some((key, idx)) = stack.pop() {
        let size = 2.0 * halfsize / f64::from(1u32 << key.l);
        let min = [
            center[0] - halfsize + size * f64::from(key.x),
            center[1] - halfsize + size * f64::from(key.y),
            center[2] - halfsize + size * f64::from(key.z),
        ];
        if idx.len() <= opts.max_node_points || key.l >= opts.max_depth {
            nodes.push((key, idx));
            continue;
        }
        let mut taken = HashSet::new();
        let mut mine = Vec::new();
        let mut kids: [Vec<u32>; 8] = Default::default();
        let cell = size / f64::from(g);
        for &i in &idx {
            let p = xyz(i as usize);
            let c = [0, 1, 2].map(|a| (((p[a] - min[a]) / cell) as u32).min(g - 1));
            if taken.insert(c) {
                mine.push(i);
            } else {
                let d = [0, 1, 2]
                    .iter()
                    .map(|&a| usize::from(p[a] >= min[a] + size / 2.0) << a)
                    .sum::<usize>();
                kids[d].push(i);
            }
        }
        nodes.push((key, mine));
        // Pushed in reverse so that child 0 is written first.
        for (d, k) in kids.into_iter().enumerate().rev() {
            if !k.is_empty() {
                stack.push((key.child(d as i32)?, k));
            }
        }
    }

    // Header and VLRs, written again at the end once the offsets are known.
    point_format.is_compressed = true;
    let laz_vlr = laz::LazVlrBuilder::default()
        .with_point_format(format, 0)?
        .with_variable_chunk_size()
        .build();
    let mut laz_data = Vec::new();
    laz_vlr.write_to(&mut laz_data)?;
    let vlr = |user_id: &str, record_id: u16, data: Vec<u8>| las::Vlr {
        user_id: user_id.into(),
        record_id,
        description: String::new(),
        data,
    };
    let vlrs = vec![
        vlr("copc", 1, vec![0; 160]),
        vlr("laszip encoded", 22204, laz_data),
    ];
    let mut builder = las::Builder::from((1, 4));
    builder.point_format = point_format;
    builder.transforms = transforms;
    builder.generating_software = "zedi tools/copc_writer.rs".into();
    builder.vlrs = vlrs.clone();
    let header = builder.into_header()?;
    let mut raw = header.clone().into_raw()?;
    let data_start = u64::from(raw.offset_to_point_data);

    let mut out = Cursor::new(Vec::new());
    out.seek(SeekFrom::Start(data_start))?;
    let mut compressor = laz::LasZipCompressor::new(&mut out, laz_vlr)?;
    compressor.reserve_offset_to_chunk_table()?;
    let mut entries = Vec::with_capacity(nodes.len());
    let mut by_return = [0u64; 15];
    let mut buf = Vec::new();
    for (k, (key, idx)) in nodes.iter().enumerate() {
        buf.clear();
        for &i in idx {
            let r = &records[i as usize * len..(i as usize + 1) * len];
            let ret = usize::from(r[14] & 0x0f);
            if (1..=15).contains(&ret) {
                by_return[ret - 1] += 1;
            }
            buf.extend_from_slice(r);
        }
        let at = compressor.get_mut().stream_position()?;
        compressor.compress_many(&buf)?;
        // The last chunk is closed by `done`, which would otherwise add an empty one.
        if k + 1 < nodes.len() {
            compressor.finish_current_chunk()?;
        }
        entries.push((*key, at, idx.len()));
    }
    compressor.done()?;
    drop(compressor);
    // The chunk table starts where the last chunk ends; its offset leads the point data.
    let bytes = out.get_ref();
    let s = data_start as usize;
    let table_at = u64::from_le_bytes(bytes[s..s + 8].try_into().expect("8 bytes"));
    let evlr_at = out.seek(SeekFrom::End(0))?;

    let mut page = Vec::with_capacity(entries.len() * 32);
    for (k, &(key, at, points)) in entries.iter().enumerate() {
        let end = entries.get(k + 1).map_or(table_at, |e| e.1);
        for v in [key.l, key.x, key.y, key.z] {
            page.extend_from_slice(&v.to_le_bytes());
        }
        page.extend_from_slice(&at.to_le_bytes());
        page.extend_from_slice(&i32::try_from(end - at)?.to_le_bytes());
        page.extend_from_slice(&i32::try_from(points)?.to_le_bytes());
    }
    let page_len = page.len() as u64;
    vlr("copc", 1000, page).into_raw(true)?.write_to(&mut out)?;

    // The header, now with counts, bounds and the EVLR's place.
    raw.number_of_point_records = 0;
    raw.number_of_points_by_return = [0; 5];
    raw.large_file = Some(las::raw::header::LargeFile {
        number_of_point_records: n as u64,
        number_of_points_by_return: by_return,
    });
    raw.evlr = Some(las::raw::header::Evlr {
        start_of_first_evlr: evlr_at,
        number_of_evlrs: 1,
    });
    (raw.min_x, raw.min_y, raw.min_z) = (lo[0], lo[1], lo[2]);
    (raw.max_x, raw.max_y, raw.max_z) = (hi[0], hi[1], hi[2]);
    out.seek(SeekFrom::Start(0))?;
    raw.write_to(&mut out)?;
    let mut info = Vec::with_capacity(160);
    for v in [
        center[0],
        center[1],
        center[2],
        halfsize,
        2.0 * halfsize / f64::from(g),
    ] {
        info.extend_from_slice(&v.to_le_bytes());
    }
    for v in [evlr_at + 60, page_len] {
        info.extend_from_slice(&v.to_le_bytes());
    }
    info.resize(160, 0);
    let mut vlrs = vlrs;
    vlrs[0].data = info;
    for v in vlrs {
        v.into_raw(false)?.write_to(&mut out)?;
    }
    let depth = nodes.iter().map(|(k, _)| k.l).max().unwrap_or(0);
    let written = Written {
        nodes: nodes.len(),
        depth,
        points: n as u64,
    };
    Ok((out.into_inner(), written))
}

/// Point records of format 6 (7 with `rgb`) for `points`, as `write_copc` takes them.
pub fn records_of(
    points: impl IntoIterator<Item = las::Result<las::Point>>,
    rgb: bool,
    transforms: &las::Vector<las::Transform>,
) -> Res<Vec<u8>> {
    let format = las::point::Format::new(if rgb { 7 } else { 6 })?;
    let mut out = Vec::new();
    for p in points {
        let mut p = p?;
        if rgb && p.color.is_none() {
            p.color = Some(las::Color::default());
        }
        if !rgb {
            p.color = None;
        }
        p.gps_time = Some(p.gps_time.unwrap_or(0.0));
        p.into_raw(transforms)?.write_to(&mut out, &format)?;
    }
    Ok(out)
}

//! COPC (<https://copc.io>): a LAZ 1.4 file whose LAZ chunks are the nodes of an octree, each
//! listed with its key, file offset, size and point count in a hierarchy EVLR. Read in full, it is
//! plain LAZ ([`super::las`]); this module recognises it, checks its hierarchy, and reads only
//! the nodes whose cubes meet a [`Region`] through `las::CopcReader`.
//!
//! ```text
//! VLR copc/1       centre, half size of the root cube, spacing at the root, root page
//! EVLR copc/1000   pages of 32-byte entries: key (level, x, y, z), offset, bytes, points
//!
//! node (l, x, y, z): the cube of side 2·halfsize / 2^l whose lower corner is
//!                    centre − halfsize + side · (x, y, z)
//! ```
//!
//! A bounded read ([`within`]) decodes the nodes that meet the region, in file order, and hands
//! the stream the points inside the region only, in file order too: the same points, in the same
//! order and with the same coordinates, as the full read followed by a region test. Its memory is
//! one node's records (what the writer put in a node, 10⁴–10⁵ points for PDAL and untwine) plus
//! the stream's chunks.

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use las::copc::{CopcHierarchyVlr, CopcInfoVlr, Entry, VoxelKey};
use las::{CopcReader, PointData};

use super::las::{ends_early, LasSource, Records};
use super::mmap::{Map, MapCursor};
use super::{Access, Meta, SequentialDecoder, Source};
use crate::cloud::{Columns, PointChunk};
use crate::error::{Error, Result};

/// Deepest octree level accepted (a node's side is the root's / 2^level; at 30 levels a 10 km
/// root has 10 µm nodes, far finer than any scan).
const MAX_LEVEL: i32 = 30;

/// One octree node that holds points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Node {
    /// Level, then position along x, y, z at that level.
    pub key: [i32; 4],
    /// Offset of its LAZ chunk in the file.
    pub offset: u64,
    /// Bytes of its LAZ chunk.
    pub bytes: u64,
    /// Points in it.
    pub points: u64,
}

/// A COPC file's octree, checked against its file.
#[derive(Debug, Clone)]
pub struct Hierarchy {
    /// Centre of the root cube.
    pub center: [f64; 3],
    /// Half the side of the root cube.
    pub halfsize: f64,
    /// Spacing of the points at the root (halved at each level).
    pub spacing: f64,
    /// The nodes holding points, in file order.
    pub nodes: Vec<Node>,
}

/// What `zedi info` reports of a COPC file's hierarchy.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Facts {
    /// Nodes holding points.
    pub nodes: usize,
    /// Octree levels in use (the root's is 1).
    pub levels: u32,
    /// Spacing of the points at the root, the file's units.
    pub spacing: f64,
    /// Side of the root cube.
    pub root_side: f64,
    /// Most points in one node.
    pub max_node_points: u64,
}

impl Hierarchy {
    /// The hierarchy of a LAS/LAZ file with `header`, `file_bytes` long: `None` when it is not
    /// COPC (no COPC info VLR, or not compressed); an error naming `path` when the hierarchy is
    /// missing, unreadable or lies about the file (nodes beyond its end, overlapping, outside the
    /// octree, or a point count other than the header's).
    pub fn of(header: &las::Header, file_bytes: u64, path: &Path) -> Result<Option<Hierarchy>> {
        let Some(info) = header.vlrs().iter().find(|v| v.is_copc_info()) else {
            return Ok(None);
        };
        if !header.point_format().is_compressed {
            return Ok(None);
        }
        let bad = |m: String| Error::malformed(path, format!("COPC: {m}"));
        let info = CopcInfoVlr::try_from(info).map_err(|_| {
            bad(format!(
                "the info VLR holds {} bytes, not 160",
                info.data.len()
            ))
        })?;
        let center = [info.center_x, info.center_y, info.center_z];
        if !(center.iter().all(|v| v.is_finite())
            && info.halfsize.is_finite()
            && info.halfsize > 0.0)
        {
            return Err(bad(format!(
                "the octree's centre {center:?} or half size {} is not a finite positive size",
                info.halfsize
            )));
        }
        let evlr = header
            .evlrs()
            .iter()
            .find(|v| v.is_copc_hierarchy())
            .ok_or_else(|| bad("no hierarchy EVLR (copc/1000)".into()))?;
        let pages = CopcHierarchyVlr::read_from_with(evlr, &info).map_err(|e| {
            bad(format!(
                "a hierarchy page lies outside the hierarchy EVLR ({e})"
            ))
        })?;
        let mut nodes = Vec::new();
        for e in pages.iter_entries() {
            let e = e.map_err(|e| bad(format!("the hierarchy is incomplete ({e})")))?;
            let k = e.key;
            let name = format!("node {}-{}-{}-{}", k.l, k.x, k.y, k.z);
            if e.point_count == 0 {
                continue;
            }
            if e.point_count < 0 {
                return Err(bad(format!("{name} declares {} points", e.point_count)));
            }
            let side = 1i64 << k.l.clamp(0, MAX_LEVEL);
            if !(0..=MAX_LEVEL).contains(&k.l)
                || [k.x, k.y, k.z]
                    .iter()
                    .any(|&c| !(0..side).contains(&i64::from(c)))
            {
                return Err(bad(format!("{name} lies outside the octree")));
            }
            let bytes = u64::try_from(e.byte_size).unwrap_or(0);
            if bytes == 0 {
                return Err(bad(format!(
                    "{name} holds {} points in {} bytes",
                    e.point_count, e.byte_size
                )));
            }
            if e.offset
                .checked_add(bytes)
                .is_none_or(|end| end > file_bytes)
                || e.offset < 375
            {
                return Err(bad(format!(
                    "{name}: its {bytes} bytes at offset {} lie outside the file ({file_bytes} bytes): a damaged hierarchy or a truncated file",
                    e.offset
                )));
            }
            nodes.push(Node {
                key: [k.l, k.x, k.y, k.z],
                offset: e.offset,
                bytes,
                points: e.point_count as u64,
            });
        }
        nodes.sort_by_key(|n| n.offset);
        if let Some(w) = nodes
            .windows(2)
            .find(|w| w[0].offset + w[0].bytes > w[1].offset)
        {
            return Err(bad(format!(
                "nodes at offsets {} and {} overlap",
                w[0].offset, w[1].offset
            )));
        }
        let listed: u64 = nodes.iter().map(|n| n.points).sum();
        if listed != header.number_of_points() {
            return Err(bad(format!(
                "the hierarchy lists {listed} points, the header {}",
                header.number_of_points()
            )));
        }
        Ok(Some(Hierarchy {
            center,
            halfsize: info.halfsize,
            spacing: info.spacing,
            nodes,
        }))
    }

    /// The facts `zedi info` prints.
    pub fn facts(&self) -> Facts {
        Facts {
            nodes: self.nodes.len(),
            levels: self
                .nodes
                .iter()
                .map(|n| n.key[0] as u32 + 1)
                .max()
                .unwrap_or(0),
            spacing: self.spacing,
            root_side: 2.0 * self.halfsize,
            max_node_points: self.nodes.iter().map(|n| n.points).max().unwrap_or(0),
        }
    }

    /// The cube of node `key`: lower and upper corners.
    pub fn cube(&self, key: [i32; 4]) -> ([f64; 3], [f64; 3]) {
        let side = 2.0 * self.halfsize / f64::from(1u32 << key[0]);
        let lo = [0, 1, 2].map(|a| self.center[a] - self.halfsize + side * f64::from(key[a + 1]));
        (lo, lo.map(|v| v + side))
    }

    /// The nodes whose cube, widened by `slack` on every side, meets `region`, in file order.
    pub fn select(&self, region: &Region, slack: f64) -> Vec<Node> {
        self.nodes
            .iter()
            .filter(|n| {
                let (lo, hi) = self.cube(n.key);
                (0..3).all(|a| lo[a] - slack <= region.max[a] && hi[a] + slack >= region.min[a])
            })
            .copied()
            .collect()
    }
}

/// A box in the file's coordinates (bounds inclusive; a bound may be infinite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Lower corner.
    pub min: [f64; 3],
    /// Upper corner.
    pub max: [f64; 3],
}

impl Region {
    /// The region over `[xmin, ymin, xmax, ymax]`, every z.
    pub fn xy(b: [f64; 4]) -> Region {
        Region {
            min: [b[0], b[1], f64::NEG_INFINITY],
            max: [b[2], b[3], f64::INFINITY],
        }
    }

    /// Whether `p` lies in the region.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|a| p[a] >= self.min[a] && p[a] <= self.max[a])
    }
}

/// How much of a COPC file a bounded read decodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Selection {
    /// Nodes decoded.
    pub nodes: usize,
    /// Points in them.
    pub points: u64,
    /// Nodes in the file.
    pub of_nodes: usize,
    /// Points in the file.
    pub of_points: u64,
}

/// A COPC file read within a region: only the nodes that meet it are decoded, only the points
/// inside it are streamed.
pub struct CopcSource {
    las: LasSource,
    map: Arc<Map>,
    meta: Meta,
    nodes: Vec<Node>,
    region: Region,
    selection: Selection,
    /// Points decoded so far, over every read.
    decoded: AtomicU64,
}

/// A bounded read of `source` within `region` when it is a COPC file (`None` otherwise). The
/// file is opened again; its points get the origin of `source`, so they carry the same
/// coordinates as in the full read.
pub fn within(source: &dyn Source, region: Region) -> Result<Option<CopcSource>> {
    let given = source.meta();
    let is_copc = given
        .las_header
        .as_ref()
        .is_some_and(|h| h.vlrs().iter().any(|v| v.is_copc_info()));
    if !is_copc {
        return Ok(None);
    }
    let map = Arc::new(Map::open(&given.path)?);
    let las = LasSource::open(map.clone())?.with_origin(given.origin);
    let mut meta = las.meta().clone();
    let header = meta
        .las_header
        .as_deref()
        .expect("invariant: a LAS source keeps its header");
    let Some(h) = Hierarchy::of(header, meta.file_bytes, &meta.path)? else {
        return Ok(None);
    };
    // A point inside the region may sit, by its quantisation and by the f32 rounding of the
    // stream's coordinates (relative to an origin within about the root cube), just outside the
    // cube of the node that holds it: the cubes are widened by that much.
    let t = header.transforms();
    let step = t.x.scale.abs().max(t.y.scale.abs()).max(t.z.scale.abs());
    let slack = step + 4.0 * f64::from(f32::EPSILON) * (4.0 * h.halfsize + 2048.0);
    let nodes = h.select(&region, slack);
    check_node_layers(header, map.bytes(), &nodes, &meta.path)?;
    let selection = Selection {
        nodes: nodes.len(),
        points: nodes.iter().map(|n| n.points).sum(),
        of_nodes: h.nodes.len(),
        of_points: header.number_of_points(),
    };
    meta.declared_points = Some(selection.points);
    Ok(Some(CopcSource {
        las,
        map,
        meta,
        nodes,
        region,
        selection,
        decoded: AtomicU64::new(0),
    }))
}

/// Checks each of `nodes`' LAZ layer sizes against its bytes (`las::check_layers`): the `copc`
/// reader hands a node to the decompressor, which sizes its buffers from them.
fn check_node_layers(
    header: &las::Header,
    bytes: &[u8],
    nodes: &[Node],
    path: &Path,
) -> Result<()> {
    let Some(vlr) =
        super::las::laszip_vlr(header).and_then(|v| laz::LazVlr::from_buffer(&v.data).ok())
    else {
        return Ok(());
    };
    for n in nodes {
        let chunk = usize::try_from(n.offset)
            .ok()
            .zip(usize::try_from(n.bytes).ok())
            .and_then(|(o, b)| bytes.get(o..o.checked_add(b)?));
        if let Some(Err(why)) = chunk.map(|c| super::las::check_layers(c, vlr.items())) {
            let [l, x, y, z] = n.key;
            let at = n.offset;
            return Err(Error::malformed(
                path,
                format!("COPC node {l}-{x}-{y}-{z} (at offset {at}): {why}"),
            ));
        }
    }
    Ok(())
}

impl CopcSource {
    /// The nodes and points a read decodes, against the whole file's.
    pub fn selection(&self) -> Selection {
        self.selection
    }

    /// Points decoded so far, over every read of this source.
    pub fn decoded_points(&self) -> u64 {
        self.decoded.load(Ordering::Relaxed)
    }

    /// The region.
    pub fn region(&self) -> Region {
        self.region
    }
}

impl Source for CopcSource {
    fn meta(&self) -> &Meta {
        &self.meta
    }

    fn access(&self, columns: Columns) -> Result<Access<'_>> {
        Ok(Access::Sequential(Box::new(move || {
            let reader = CopcReader::new(MapCursor::new(self.map.clone()))
                .map_err(|e| Error::malformed(&self.meta.path, format!("COPC: {e}")))?;
            let fmt = *reader.header().point_format();
            let layout = Records::for_format(&fmt, 0, usize::from(fmt.len()));
            Ok(Box::new(NodeDecoder {
                src: self,
                reader,
                columns,
                layout,
                next: 0,
                data: None,
                at: 0,
                delivered: 0,
                kept: Vec::new(),
            }) as _)
        })))
    }
}

/// Decodes the selected nodes in file order and keeps the records inside the region.
struct NodeDecoder<'a> {
    src: &'a CopcSource,
    reader: CopcReader<'static, MapCursor>,
    columns: Columns,
    layout: Records,
    /// The next node to decode.
    next: usize,
    /// The current node's records, and how many of them were handed on.
    data: Option<PointData>,
    at: usize,
    /// Points streamed so far.
    delivered: u64,
    /// The records of one step that lie in the region.
    kept: Vec<u8>,
}

impl SequentialDecoder for NodeDecoder<'_> {
    fn next_chunk(&mut self, n: usize, chunk: &mut PointChunk) -> Result<bool> {
        let src = self.src;
        let len = self.layout.len;
        chunk.first_record = self.delivered;
        let mut any = false;
        while chunk.len() < n {
            if self.data.as_ref().is_none_or(|d| self.at >= d.len()) {
                let Some(node) = src.nodes.get(self.next) else {
                    break;
                };
                self.next += 1;
                self.data = Some(self.read(node)?);
                self.at = 0;
            }
            let data = self.data.as_ref().expect("invariant: a node is loaded");
            any = true;
            let take = (n - chunk.len()).min(data.len() - self.at);
            let recs = &data.raw_bytes()[self.at * len..(self.at + take) * len];
            self.at += take;
            // The region test on the coordinates the stream will carry (see `LasSource::coord`).
            self.kept.clear();
            for rec in recs.chunks_exact(len) {
                let p = [0, 1, 2].map(|a| {
                    let v = i32::from_le_bytes(
                        rec[4 * a..4 * a + 4]
                            .try_into()
                            .expect("invariant: 4 bytes"),
                    );
                    chunk.origin[a] + f64::from(src.las.coord(v, a, chunk.origin[a]))
                });
                if src.region.contains(p) {
                    self.kept.extend_from_slice(rec);
                }
            }
            src.las
                .decode_records(&self.kept, &self.layout, self.columns, chunk);
        }
        chunk.records = chunk.len() as u64;
        self.delivered += chunk.records;
        Ok(any)
    }
}

impl NodeDecoder<'_> {
    /// Decodes one node's records.
    fn read(&mut self, node: &Node) -> Result<PointData> {
        let path = &self.src.meta.path;
        let [l, x, y, z] = node.key;
        let what = format!(
            "COPC node {l}-{x}-{y}-{z} ({} points at offset {})",
            node.points, node.offset
        );
        let entry = Entry {
            key: VoxelKey { l, x, y, z },
            offset: node.offset,
            byte_size: i32::try_from(node.bytes).unwrap_or(i32::MAX),
            point_count: i32::try_from(node.points)
                .map_err(|_| Error::malformed(path, format!("{what}: too many points")))?,
        };
        let data = self.reader.read_entry(&entry).map_err(|e| {
            let how = if ends_early(&e) {
                "truncated or corrupt: the decompressor ran out of bytes"
            } else {
                "corrupt"
            };
            Error::malformed(path, format!("{what} is {how} ({e})"))
        })?;
        self.src.decoded.fetch_add(node.points, Ordering::Relaxed);
        Ok(data)
    }
}

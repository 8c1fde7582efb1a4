//! Reading and writing point-cloud files.
//!
//! A file is opened as a [`Source`]: its metadata (format, declared count, properties) plus a way
//! to decode its records. Sources whose records have a fixed size (binary PLY, uncompressed LAS)
//! decode any range of records independently, so the stream decodes them on several threads;
//! the others (text, LAZ) decode front to back. Either way, the stream in [`crate::stream`] owns
//! the buffers and the threads; a source only fills the chunk it is handed.

pub mod copc;
pub mod e57;
mod e57_bound;
pub mod guard;
pub mod las;
pub mod mmap;
pub mod ply;
pub mod ptx;
pub mod srs;
pub mod units;
pub mod write;
pub mod xyz;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::cloud::{Columns, PointChunk, Schema};
use crate::error::{Error, Result};
use mmap::Map;

/// The file formats zedi reads and writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// PLY with an ASCII payload.
    PlyAscii,
    /// PLY with a binary little-endian payload.
    PlyBinaryLe,
    /// PLY with a binary big-endian payload.
    PlyBinaryBe,
    /// ASPRS LAS 1.0–1.4, uncompressed.
    Las,
    /// LAZ (LASzip-compressed LAS).
    Laz,
    /// Whitespace- or comma-separated text, `x y z [r g b]` per line.
    Xyz,
    /// Leica PTS: count lines, then `x y z intensity [r g b]` per line.
    Pts,
    /// Leica PTX: per scan a header (grid size, scanner pose, transform), then its points.
    Ptx,
    /// ASTM E57: scans with poses, in a paged binary file described by XML.
    E57,
}

impl Format {
    /// The stable name printed by `zedi info --json`.
    pub fn name(self) -> &'static str {
        match self {
            Format::PlyAscii => "ply-ascii",
            Format::PlyBinaryLe => "ply-binary-le",
            Format::PlyBinaryBe => "ply-binary-be",
            Format::Las => "las",
            Format::Laz => "laz",
            Format::Xyz => "xyz",
            Format::Pts => "pts",
            Format::Ptx => "ptx",
            Format::E57 => "e57",
        }
    }
}

/// What is known about a source before its points are read.
#[derive(Debug, Clone)]
pub struct Meta {
    /// The file.
    pub path: PathBuf,
    /// Its format, from its content.
    pub format: Format,
    /// Format version ("1.0" for PLY, "1.2" for LAS); empty for XYZ.
    pub version: String,
    /// Point count the header declares (none for XYZ).
    pub declared_points: Option<u64>,
    /// Names of the per-point properties in the file, in file order.
    pub properties: Vec<String>,
    /// Optional columns and coordinate storage.
    pub schema: Schema,
    /// Origin of the relative f32 coordinates in every chunk of this source.
    pub origin: [f64; 3],
    /// File size in bytes.
    pub file_bytes: u64,
    /// LAS point data record format, for LAS and LAZ.
    pub las_point_format: Option<u8>,
    /// Things about the file a user should hear (the file is still read).
    pub warnings: Vec<String>,
    /// The coordinate reference system the file declares, if any.
    pub srs: Option<srs::Srs>,
    /// The LAS header of a LAS/LAZ source (VLRs and EVLRs included), which the LAS writer starts
    /// from so that what it writes keeps the source's version, format, fields and CRS.
    pub las_header: Option<Box<::las::Header>>,
    /// Set when the source is streamed in other units than the file's ([`units::InMetres`]):
    /// chunks are decoded relative to its `decode_origin` and then scaled; `origin` above is
    /// then the scaled one, which every chunk carries.
    pub scale: Option<units::Scale>,
}

/// Decodes any run of records on its own: the stream calls it from several threads at once.
pub trait RangeDecoder: Send + Sync {
    /// Decodes records `start..start + n` into `chunk` (handed over empty, with `origin` set),
    /// setting `first_record` and `records`.
    fn decode(&self, start: u64, n: usize, columns: Columns, chunk: &mut PointChunk) -> Result<()>;
}

/// Decodes records front to back, on the one thread that opened it.
pub trait SequentialDecoder {
    /// Decodes up to `n` further points into `chunk` (handed over empty, with `origin` set),
    /// setting `first_record` and `records`. Returns false once the file is exhausted.
    fn next_chunk(&mut self, n: usize, chunk: &mut PointChunk) -> Result<bool>;
}

/// How the stream may read a source.
pub enum Access<'a> {
    /// `records` fixed-size records, any range decodable independently.
    Ranges {
        /// Number of records in the file.
        records: u64,
        /// The decoder, shared by the decoding threads.
        decoder: &'a dyn RangeDecoder,
    },
    /// One decoder that must run front to back, opened by this function on the decoding thread
    /// (some decoders, such as the LAZ one, cannot move between threads).
    Sequential(OpenSequential<'a>),
}

/// Opens a sequential decoder.
pub type OpenSequential<'a> =
    Box<dyn FnOnce() -> Result<Box<dyn SequentialDecoder + 'a>> + Send + 'a>;

/// One scan of a multi-scan file (E57), as its header describes it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ScanInfo {
    /// The scan's name, if it has one.
    pub name: Option<String>,
    /// The scan's GUID, if it has one.
    pub guid: Option<String>,
    /// Records the scan declares (invalid ones included).
    pub records: u64,
    /// How its positions are stored: "cartesian" or "spherical".
    pub coordinates: &'static str,
    /// It has colour.
    pub color: bool,
    /// It has intensity.
    pub intensity: bool,
    /// Its pose in the file's frame, when it has one (else the identity).
    pub pose: Option<Pose>,
}

/// A rigid pose: a rotation then a translation, p' = R(q) p + t.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Pose {
    /// Unit quaternion, `[w, x, y, z]`.
    pub rotation: [f64; 4],
    /// Translation `[x, y, z]`.
    pub translation: [f64; 3],
}

/// An opened point-cloud file.
pub trait Source: Send + Sync {
    /// What the header says.
    fn meta(&self) -> &Meta;
    /// The scans of a multi-scan file, in stream order (empty for single-cloud formats).
    fn scans(&self) -> &[ScanInfo] {
        &[]
    }
    /// Starts a read of the given columns.
    fn access(&self, columns: Columns) -> Result<Access<'_>>;
}

thread_local! {
    /// Set by [`open_header`] while it opens: [`sample_point`] then decodes nothing.
    static HEADER_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// The bytes a reader may hold for its own working set (beside the stream's chunks): a quarter
/// of the command's `--memory`, as the stream's chunks get ([`set_read_budget`]).
static READ_BUDGET: std::sync::atomic::AtomicU64 =
    std::sync::atomic::AtomicU64::new(crate::limits::DEFAULT_MEMORY / 4);

/// Sets the bytes a reader may hold for its own working set: what a file's header or structure
/// would make a reader allocate beyond it is refused before it is allocated (E57: its XML and
/// its packets' value queues).
pub fn set_read_budget(bytes: u64) {
    READ_BUDGET.store(bytes, std::sync::atomic::Ordering::Relaxed);
}

/// The bytes a reader may hold for its own working set ([`set_read_budget`]).
pub fn read_budget() -> u64 {
    READ_BUDGET.load(std::sync::atomic::Ordering::Relaxed)
}

/// Records decoded by [`sample_point`] in this process (to choose origins), for reports that
/// say how much of a file was decoded.
static SAMPLED: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Records this process has decoded to choose origins ([`sample_point`]); the stream's records
/// come on top (`StreamSummary::records`).
pub fn sampled_records() -> u64 {
    SAMPLED.load(std::sync::atomic::Ordering::Relaxed)
}

/// Opens `path` reading its header only: no point is decoded, so the origin comes from the
/// header (a LAS file's minimum) or is 0. For answers the header alone gives (`zedi info
/// --summary`); a source opened so reads correctly, only its f32 coordinates may be coarser.
pub fn open_header(path: &Path) -> Result<Box<dyn Source>> {
    struct Reset;
    impl Drop for Reset {
        fn drop(&mut self) {
            HEADER_ONLY.set(false);
        }
    }
    HEADER_ONLY.set(true);
    let _reset = Reset;
    open(path)
}

/// Opens `path`, recognising its format from its first bytes (not its extension).
pub fn open(path: &Path) -> Result<Box<dyn Source>> {
    guard::note_input(path);
    let map = Arc::new(Map::open(path)?);
    let head = &map.bytes()[..map.bytes().len().min(4096)];
    if head.starts_with(b"ply\n") || head.starts_with(b"ply\r\n") {
        Ok(Box::new(ply::PlySource::open(map)?))
    } else if head.starts_with(b"LASF") {
        Ok(Box::new(las::LasSource::open(map)?))
    } else if head.starts_with(b"ply") {
        Err(Error::malformed(
            path,
            "PLY magic 'ply' is not followed by a line break",
        ))
    } else if let Some(kind) = mesh_kind(map.bytes()) {
        Err(Error::malformed(
            path,
            format!(
                "{kind} is a mesh format; zedi reads point clouds (PLY, LAS/LAZ, E57, XYZ, PTS, PTX): \
                 export the mesh's vertices as PLY or XYZ, or sample its surface"
            ),
        ))
    } else if head.starts_with(b"ASTM-E57") {
        Ok(Box::new(e57::E57Source::open(map)?))
    } else if xyz::looks_like_text(head) {
        match text_kind(head) {
            TextKind::Ptx => Ok(Box::new(ptx::PtxSource::open(map)?)),
            TextKind::Pts => Ok(Box::new(xyz::XyzSource::open(map, true)?)),
            TextKind::Xyz => Ok(Box::new(xyz::XyzSource::open(map, false)?)),
        }
    } else {
        Err(Error::UnknownFormat {
            path: path.into(),
            reason: "not PLY (no 'ply' magic), not LAS/LAZ (no 'LASF' signature) and not text"
                .into(),
        })
    }
}

/// Which text format: PTX starts with two count lines (columns, rows), PTS with one.
enum TextKind {
    Xyz,
    Pts,
    Ptx,
}

fn text_kind(head: &[u8]) -> TextKind {
    let mut lines = head
        .split(|&b| b == b'\n')
        .map(|l| l.strip_suffix(b"\r").unwrap_or(l))
        .filter(|l| !l.trim_ascii().is_empty());
    let first = lines.next().unwrap_or_default();
    let first = first.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(first);
    if !xyz::is_count_line(first) {
        return TextKind::Xyz;
    }
    match lines.next() {
        Some(l) if xyz::is_count_line(l) => TextKind::Ptx,
        _ => TextKind::Pts,
    }
}

/// "OBJ" or "STL" when the file is a Wavefront OBJ or an STL (ASCII or binary) mesh.
fn mesh_kind(bytes: &[u8]) -> Option<&'static str> {
    // Binary STL: an 80-byte header, a triangle count, 50 bytes per triangle.
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        if n > 0 && 84 + 50 * n == bytes.len() as u64 {
            return Some("STL");
        }
    }
    let head = &bytes[..bytes.len().min(4096)];
    if head.starts_with(b"solid") && head.windows(5).any(|w| w == b"facet") {
        return Some("STL");
    }
    let mut obj = 0;
    for line in head.split(|&b| b == b'\n').take(200) {
        let t = line.trim_ascii();
        let word = t
            .split(|b| b.is_ascii_whitespace())
            .next()
            .unwrap_or_default();
        match word {
            b"v" | b"vn" | b"vt" | b"f" | b"o" | b"g" | b"mtllib" | b"usemtl" | b"s" => obj += 1,
            b"" => {}
            w if w.starts_with(b"#") => {}
            _ => return None,
        }
    }
    (obj > 0).then_some("OBJ")
}

/// Records sampled to choose the origin: the first 1024, whatever the access, so that a LAS file
/// and its LAZ twin get the same origin and decode to the same coordinates.
const SAMPLE_RECORDS: u64 = 1024;

/// A point no single stray point can move, to choose the origin from: the coordinate-wise median
/// of the finite points among the first records of `source` (decoded with the source's current
/// origin). Neither a NaN first record nor a (0, 0, 0) or a far outlier may decide the origin:
/// an absolute f32 at UTM magnitudes is off by centimetres.
pub(crate) fn sample_point(source: &dyn Source, records: u64) -> Option<[f64; 3]> {
    let n = records.min(SAMPLE_RECORDS) as usize;
    if n == 0 || HEADER_ONLY.get() {
        return None;
    }
    // A decoder may panic on corrupt data (the laz crate asserts); here that only means "no
    // origin from the data": the stream meets the same records later and reports them, guarded.
    let decode = || {
        let mut chunk = PointChunk::default();
        match source.access(Columns::XYZ).ok()? {
            Access::Ranges { decoder, .. } => {
                decoder.decode(0, n, Columns::XYZ, &mut chunk).ok()?
            }
            Access::Sequential(open) => {
                open().ok()?.next_chunk(n, &mut chunk).ok()?;
            }
        }
        Some(chunk)
    };
    let chunk = std::panic::catch_unwind(std::panic::AssertUnwindSafe(decode)).ok()??;
    SAMPLED.fetch_add(chunk.records, std::sync::atomic::Ordering::Relaxed);
    median_point((0..chunk.len()).map(|i| chunk.absolute(i)))
}

/// The coordinate-wise median of the finite points of `pts`, or `None` when there is none.
pub(crate) fn median_point(pts: impl IntoIterator<Item = [f64; 3]>) -> Option<[f64; 3]> {
    let pts: Vec<[f64; 3]> = pts
        .into_iter()
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .collect();
    if pts.is_empty() {
        return None;
    }
    Some([0, 1, 2].map(|a| {
        let mut v: Vec<f64> = pts.iter().map(|p| p[a]).collect();
        let mid = v.len() / 2;
        *v.select_nth_unstable_by(mid, f64::total_cmp).1
    }))
}

/// The origin for a source whose typical point is `p` ([`sample_point`]): each coordinate rounded down to a multiple
/// of 1024 (see [`PointChunk`] for why); 0 where the coordinate is below 1024 in magnitude (an f32
/// is then as fine as the input) or not finite.
pub fn origin_near(p: [f64; 3]) -> [f64; 3] {
    p.map(|v| {
        if v.is_finite() && (1024.0..1e15).contains(&v.abs()) {
            (v / 1024.0).floor() * 1024.0
        } else {
            0.0
        }
    })
}

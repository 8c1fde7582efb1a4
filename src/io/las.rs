//! LAS 1.0–1.4 and LAZ, through the `las` crate (0.11: reads go through `PointData` and
//! `fill_points`).
//!
//! The crate parses and validates every header. Uncompressed point records have a fixed size, so
//! they are decoded straight from the map, in parallel, reading only the columns asked for:
//!
//! ```text
//! record (len from the header, ≥ the format's size, extra bytes after):
//! | X i32 | Y i32 | Z i32 | intensity u16 | flags … | classification | … | R G B u16 | …
//!   0       4       8       12                        15 (legacy, low 5 bits) or 16 (1.4)
//! ```
//!
//! LAZ is decompressed by the crate (`laz-parallel` decompresses its chunks on several threads)
//! from a cursor over the map that releases pages behind it.

use std::path::Path;
use std::sync::Arc;

use las::{PointData, PointDataBuilder, Reader};

use super::mmap::{Map, MapCursor, RELEASE_STEP};

/// Records per block of the uncompressed decoder: a block (≤ 256 KiB) stays in cache while its
/// columns are extracted.
const BLOCK: usize = 4096;

/// Most points decompressed per call into the crate's record buffer (see `laz_batch`).
const LAZ_BATCH: u64 = 1 << 18;
use super::{Access, Format, Meta, RangeDecoder, SequentialDecoder, Source};
use crate::cloud::{Columns, CoordKind, PointChunk, Schema};
use crate::error::{Error, Result};

/// Record layout of uncompressed point data.
#[derive(Debug, Clone, Copy)]
pub(super) struct Records {
    start: usize,
    /// Bytes per record.
    pub(super) len: usize,
    rgb_at: Option<usize>,
    class_at: usize,
}

impl Records {
    /// The layout of point format `fmt` in records of `len` bytes starting at `start`.
    pub(super) fn for_format(fmt: &las::point::Format, start: usize, len: usize) -> Records {
        // Colour follows the 20-byte legacy core (plus 8 bytes of GPS time), or the 30-byte
        // core of the 1.4 formats.
        let base = if fmt.is_extended {
            30
        } else {
            20 + if fmt.has_gps_time { 8 } else { 0 }
        };
        Records {
            start,
            len,
            rgb_at: fmt.has_color.then_some(base),
            class_at: if fmt.is_extended { 16 } else { 15 },
        }
    }
}

/// An opened LAS or LAZ file.
#[derive(Debug)]
pub struct LasSource {
    map: Arc<Map>,
    meta: Meta,
    scale: [f64; 3],
    offset: [f64; 3],
    points: u64,
    /// Uncompressed only.
    records: Option<Records>,
}

impl LasSource {
    /// Reads and checks the header of the mapped file.
    pub fn open(map: Arc<Map>) -> Result<LasSource> {
        let path = map.path().to_path_buf();
        // The raw header once, for the checks made before the `las` crate trusts it.
        let raw = las::raw::Header::read_from(map.bytes())
            .map_err(|e| Error::malformed(&path, format!("bad LAS header: {e}")))?;
        check_chunk_table(&raw, map.bytes(), &path)?;
        check_evlrs(&raw, map.bytes(), &path)?;
        check_point_extent(&raw, map.bytes(), &path)?;
        check_compression(&map, &path)?;
        let reader = read_header(&map, &path)?;
        let every = every_evlr(reader.header(), map.bytes(), &path)?;
        let header = every.as_ref().unwrap_or(reader.header());
        let fmt = *header.point_format();
        let (scale, offset) = transforms(header, &path)?;
        let points = header.number_of_points();
        let b = header.bounds();
        // Until a sample of points is read: the header's minimum, which some writers leave at 0.
        let header_min = [b.min.x, b.min.y, b.min.z];
        let fallback = if header_min.iter().all(|v| v.is_finite()) {
            header_min
        } else {
            offset
        };
        let mut warnings = Vec::new();
        let srs = srs(header, &path, fallback[0], &mut warnings);
        let records = if fmt.is_compressed {
            // A COPC file whose hierarchy lies is refused here, before any read trusts it.
            super::copc::Hierarchy::of(header, map.bytes().len() as u64, &path)?;
            None
        } else {
            Some(records(&map, header, points, &path, &mut warnings)?)
        };
        let v = header.version();
        let meta = Meta {
            format: if fmt.is_compressed {
                Format::Laz
            } else {
                Format::Las
            },
            version: format!("{}.{}", v.major, v.minor),
            declared_points: Some(points),
            properties: properties(header),
            schema: Schema {
                rgb_bits: fmt.has_color.then_some(16),
                intensity: true,
                classification: true,
                coords: CoordKind::Scaled { scale, offset },
            },
            origin: [0.0; 3],
            file_bytes: map.bytes().len() as u64,
            las_point_format: Some(fmt.to_u8().unwrap_or(0)),
            warnings,
            srs,
            las_header: Some(Box::new(header.clone())),
            scale: None,
            path,
        };
        let mut src = LasSource {
            map,
            meta,
            scale,
            offset,
            points,
            records,
        };
        src.meta.origin = super::origin_near(src.typical_point().unwrap_or(fallback));
        Ok(src)
    }
}

/// The header read by the `las` crate, its failures said as a truncation or a bad header.
fn read_header(map: &Arc<Map>, path: &Path) -> Result<Reader> {
    Reader::new(MapCursor::new(map.clone())).map_err(|e| header_error(path, &e))
}

/// A failure of the `las` crate reading a header, said as a truncation or a bad header.
fn header_error(path: &Path, e: &las::Error) -> Error {
    let msg = if ends_early(e) {
        format!(
            "truncated: the file ends inside its header, its VLRs or (LAZ) its chunk table ({e})"
        )
    } else {
        format!("bad LAS header: {e}")
    };
    Error::malformed(path, msg)
}

/// For LAZ, the LASzip items and the chunk table checked before the reader is made: making it
/// sizes the decompressor's buffer from the largest chunk's point count, and a count read as a
/// negative number (found by fuzzing) asked for 2^64 bytes, a panic.
fn check_compression(map: &Arc<Map>, path: &Path) -> Result<()> {
    let header =
        las::Header::new(MapCursor::new(map.clone())).map_err(|e| header_error(path, &e))?;
    if !header.point_format().is_compressed {
        return Ok(());
    }
    check_laszip_items(&header, path)?;
    check_chunk_entries(map.bytes(), &header, path)
}

/// The header's scale and offset per axis; a scale that is 0 or not a number is refused.
fn transforms(header: &las::Header, path: &Path) -> Result<([f64; 3], [f64; 3])> {
    let t = header.transforms();
    let scale = [t.x.scale, t.y.scale, t.z.scale];
    let offset = [t.x.offset, t.y.offset, t.z.offset];
    for (s, a) in scale.iter().zip(["x", "y", "z"]) {
        // A scale of 0 puts every point at the offset.
        if !(s.is_finite() && *s != 0.0) {
            return Err(Error::malformed(
                path,
                format!("bad LAS header: the {a} scale is {s}; it must be a non-zero number"),
            ));
        }
    }
    Ok((scale, offset))
}

/// The properties of the header's point format, its extra bytes' names last.
fn properties(header: &las::Header) -> Vec<String> {
    let fmt = header.point_format();
    let mut properties: Vec<String> = [
        "x",
        "y",
        "z",
        "intensity",
        "return_number",
        "number_of_returns",
        "classification",
        "scan_angle",
        "user_data",
        "point_source_id",
    ]
    .map(String::from)
    .into();
    if fmt.has_gps_time {
        properties.push("gps_time".into());
    }
    if fmt.has_color {
        properties.extend(["red", "green", "blue"].map(String::from));
    }
    if fmt.has_nir {
        properties.push("nir".into());
    }
    properties.extend(extra_byte_names(header, fmt.extra_bytes));
    properties
}

/// The header's CRS; one it cannot state, or whose units look wrong for an x of `x`, adds a
/// warning.
fn srs(
    header: &las::Header,
    path: &Path,
    x: f64,
    warnings: &mut Vec<String>,
) -> Option<super::srs::Srs> {
    let srs = match super::srs::Srs::from_las(header) {
        Ok(srs) => srs,
        Err(e) => {
            warnings.push(format!("{}: {e}; no CRS reported", path.display()));
            None
        }
    };
    if let Some(w) = srs.as_ref().and_then(|s| s.units_warning(Some(x))) {
        warnings.push(format!("{}: {w}", path.display()));
    }
    srs
}

/// Where an uncompressed file's point records are, checked against its length: too few for
/// the header's count is a truncation, more a warning.
fn records(
    map: &Map,
    header: &las::Header,
    points: u64,
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Records> {
    let fmt = header.point_format();
    let raw = las::raw::Header::read_from(map.bytes())
        .map_err(|e| Error::malformed(path, format!("bad LAS header: {e}")))?;
    let len = usize::from(raw.point_data_record_length);
    if len < usize::from(fmt.len()) || len == 0 {
        return Err(Error::malformed(
            path,
            format!(
                "point record length {len} is shorter than point format {} needs ({})",
                fmt.to_u8().unwrap_or(0),
                fmt.len()
            ),
        ));
    }
    let start = raw.offset_to_point_data as usize;
    let available = (map.bytes().len().saturating_sub(start) / len) as u64;
    if available < points {
        return Err(Error::Truncated {
            path: path.to_path_buf(),
            what: "points",
            expected: points,
            actual: available,
        });
    }
    if available > points && header.evlrs().is_empty() {
        warnings.push(format!(
            "{}: the file holds {available} point records but its header declares {points}; reading {points}",
            path.display()
        ));
    }
    Ok(Records::for_format(fmt, start, len))
}

impl LasSource {
    /// The same source with its points relative to `origin` (a second opening of a file takes
    /// the first's, so both decode to the same coordinates).
    pub(super) fn with_origin(mut self, origin: [f64; 3]) -> LasSource {
        self.meta.origin = origin;
        self
    }

    /// Stored coordinate `v` of axis `a` as the stream carries it: relative to `origin`, f32,
    /// by the arithmetic of `decode_records` (a bounded COPC read tests its region on it).
    #[inline]
    pub(super) fn coord(&self, v: i32, a: usize, origin: f64) -> f32 {
        (f64::from(v) * self.scale[a] + (self.offset[a] - origin)) as f32
    }

    /// A typical point of a sample of the records (decoded with origin 0: only its rounded
    /// position matters).
    fn typical_point(&self) -> Option<[f64; 3]> {
        super::sample_point(self, self.points)
    }
}

impl Source for LasSource {
    fn meta(&self) -> &Meta {
        &self.meta
    }

    fn access(&self, columns: Columns) -> Result<Access<'_>> {
        if self.records.is_some() {
            return Ok(Access::Ranges {
                records: self.points,
                decoder: self,
            });
        }
        Ok(Access::Sequential(Box::new(move || {
            let reader = Reader::new(MapCursor::new(self.map.clone()))
                .map_err(|e| Error::malformed(&self.meta.path, format!("bad LAZ header: {e}")))?;
            let data = PointDataBuilder::new().for_header(reader.header()).build();
            let layout = Records::for_format(reader.header().point_format(), 0, data.record_len());
            let batch = laz_batch(reader.header(), LAZ_BATCH);
            Ok(Box::new(LazDecoder {
                src: self,
                reader,
                data,
                done: 0,
                columns,
                layout,
                batch,
            }) as _)
        })))
    }
}

impl RangeDecoder for LasSource {
    fn decode(&self, start: u64, n: usize, columns: Columns, chunk: &mut PointChunk) -> Result<()> {
        let r = self
            .records
            .expect("invariant: ranges only for uncompressed LAS");
        let lo = r.start + start as usize * r.len;
        let all = &self.map.bytes()[lo..lo + n * r.len];
        chunk.first_record = start;
        chunk.records = n as u64;
        crate::cloud::reserve(chunk, n, columns);
        let per_step = (RELEASE_STEP / r.len).max(1);
        for (k, part) in all.chunks(per_step * r.len).enumerate() {
            self.decode_records(part, &r, columns, chunk);
            let off = lo + k * per_step * r.len;
            self.map.release(off, off + part.len());
        }
        Ok(())
    }
}

impl LasSource {
    /// Appends the points of whole point records (`recs`, laid out as `r` says) to `chunk`.
    /// Shared by the map decoder and the LAZ decoder, whose records are the same bytes.
    pub(super) fn decode_records(
        &self,
        recs: &[u8],
        r: &Records,
        columns: Columns,
        chunk: &mut PointChunk,
    ) {
        // `value = X * scale + offset`, relative to the origin: fold the origin into the offset.
        let rel = [0, 1, 2].map(|a| self.offset[a] - chunk.origin[a]);
        let s = self.scale;
        // Column by column over cache-sized blocks (see `ply::xyz_loop`).
        for block in recs.chunks(BLOCK * r.len) {
            let coord = |o: usize, a: usize| {
                block.chunks_exact(r.len).map(move |rec| {
                    let v =
                        i32::from_le_bytes(rec[o..o + 4].try_into().expect("invariant: 4 bytes"));
                    (f64::from(v) * s[a] + rel[a]) as f32
                })
            };
            chunk.x.extend(coord(0, 0));
            chunk.y.extend(coord(4, 1));
            chunk.z.extend(coord(8, 2));
        }
        let u16_at = |rec: &[u8], o: usize| u16::from_le_bytes([rec[o], rec[o + 1]]);
        let each = || recs.chunks_exact(r.len);
        if columns.intensity {
            chunk.intensity.extend(each().map(|rec| u16_at(rec, 12)));
        }
        if columns.classification {
            let legacy = r.class_at == 15;
            chunk
                .classification
                .extend(each().map(|rec| if legacy { rec[15] & 0x1f } else { rec[16] }));
        }
        if let (true, Some(at)) = (columns.rgb, r.rgb_at) {
            chunk.rgb.extend(
                each().map(|rec| [u16_at(rec, at), u16_at(rec, at + 2), u16_at(rec, at + 4)]),
            );
        }
        if columns.las_records {
            chunk.las_record_len = r.len;
            chunk
                .las
                .extend_from_slice(&recs[..recs.len() / r.len * r.len]);
        }
    }
}

/// LAZ, decompressed by the `las` crate into a reused `PointData`.
struct LazDecoder<'a> {
    src: &'a LasSource,
    reader: Reader,
    data: PointData,
    done: u64,
    columns: Columns,
    /// Where the fields are in a decompressed record.
    layout: Records,
    /// Points per decompression call.
    batch: u64,
}

impl SequentialDecoder for LazDecoder<'_> {
    fn next_chunk(&mut self, n: usize, chunk: &mut PointChunk) -> Result<bool> {
        // One decompression call per chunk, of a whole number of LAZ chunks that the rayon
        // threads share evenly (see `laz_batch`): a call of 5 LAZ chunks on 2 threads leaves one
        // thread idle a fifth of the time. Fewer points than `n` per chunk are allowed.
        let want = (n as u64).min(self.batch).min(self.src.points - self.done);
        if want == 0 {
            return Ok(false);
        }
        chunk.first_record = self.done;
        crate::cloud::reserve(chunk, want as usize, self.columns);
        let got = self.reader.fill_points(want, &mut self.data).map_err(|e| {
            let what = if ends_early(&e) {
                "truncated or corrupt: the decompressor ran out of bytes"
            } else {
                "corrupt"
            };
            Error::malformed(
                &self.src.meta.path,
                format!(
                    "LAZ data of points {}–{} (of {}) is {what} ({e})",
                    self.done + 1,
                    self.done + want,
                    self.src.points
                ),
            )
        })?;
        if got < want {
            return Err(Error::Truncated {
                path: self.src.meta.path.clone(),
                what: "points",
                expected: self.src.points,
                actual: self.done + got,
            });
        }
        self.src
            .decode_records(self.data.raw_bytes(), &self.layout, self.columns, chunk);
        self.done += got;
        chunk.records = got;
        Ok(true)
    }
}

/// True when the `las` crate failed because the bytes ended early.
pub(super) fn ends_early(e: &las::Error) -> bool {
    matches!(e, las::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof)
        // The LAZ decompressor's own I/O error, whose type the crate does not re-export.
        || e.to_string().contains("failed to fill whole buffer")
}

/// The header's LASzip VLR (user id `laszip encoded`, record 22204), if it has one.
pub(crate) fn laszip_vlr(header: &las::Header) -> Option<&las::Vlr> {
    header
        .all_vlrs()
        .find(|v| v.user_id == "laszip encoded" && v.record_id == 22204)
}

/// Checks that the LASzip VLR describes records of the header's length. The decompressor asserts
/// this (and panics) rather than returning an error, so a damaged header must be caught here.
fn check_laszip_items(header: &las::Header, path: &std::path::Path) -> Result<()> {
    let vlr =
        laszip_vlr(header).ok_or_else(|| Error::malformed(path, "LAZ file has no LASzip VLR"))?;
    // compressor, coder, version (4 bytes), revision, options, chunk size, two EVLR fields, then
    // the item count at byte 32 and 6 bytes per item (type, size, version).
    let d = &vlr.data;
    let u16_at = |o: usize| {
        d.get(o..o + 2)
            .map(|b| usize::from(u16::from_le_bytes([b[0], b[1]])))
    };
    let items = u16_at(32).ok_or_else(|| Error::malformed(path, "LASzip VLR is too short"))?;
    let size: Option<usize> = (0..items).map(|i| u16_at(34 + 6 * i + 2)).sum();
    let size =
        size.ok_or_else(|| Error::malformed(path, "LASzip VLR is too short for its items"))?;
    for i in 0..items {
        let (Some(kind), Some(declared)) = (u16_at(34 + 6 * i), u16_at(34 + 6 * i + 2)) else {
            break;
        };
        if let Some(fixed) = laszip_item_size(kind).filter(|f| *f != declared) {
            return Err(Error::malformed(
                path,
                format!("LASzip item {} (type {kind}) declares {declared} bytes; that type has {fixed}: a damaged VLR", i + 1),
            ));
        }
    }
    let record = usize::from(header.point_format().len());
    if size != record {
        return Err(Error::malformed(
            path,
            format!("LASzip items describe {size}-byte points but the header's point format has {record} bytes"),
        ));
    }
    // The decompressor holds a whole chunk of its declared size, whatever the file holds (a
    // 300-point file declaring chunks of 16.8 M points took 437 MB and 3 s; u32::MAX / 2 would
    // ask for 56 GB). Variable-size chunking stores u32::MAX.
    let chunk = d
        .get(12..16)
        .map_or(0, |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    if chunk != u32::MAX && chunk > MAX_LAZ_CHUNK {
        return Err(Error::malformed(
            path,
            format!(
                "LASzip chunks of {chunk} points ({} a chunk); at most {MAX_LAZ_CHUNK} (writers use 50000): a damaged header",
                crate::limits::size(u64::from(chunk) * record as u64)
            ),
        ));
    }
    Ok(())
}

/// The bytes of a LASzip item of type `kind` as the decompressor reads it, whatever the VLR
/// declares (a VLR whose first item was a 30-byte RGB made it read the chunk's layer sizes from
/// inside its first point, and size a 2 GB buffer from a 31 KB file). Extra bytes (types 0
/// and 14) take the declared size; an unknown type is the decompressor's to refuse.
fn laszip_item_size(kind: usize) -> Option<usize> {
    match kind {
        6 => Some(20),
        7 | 12 => Some(8),
        8 | 11 => Some(6),
        9 | 13 => Some(29),
        10 => Some(30),
        _ => None,
    }
}

/// Checks the LAZ chunk table's entries, which the decompressor allocates from before it reads
/// a chunk: chunks that together hold more bytes than the file (a damaged table asked for
/// more than `usize` can hold, or aborted the process), or, when chunks vary in size, a chunk
/// of more points than the file declares. A table missing or unreadable as such is left to the
/// decompressor, which reads on or reports it; one whose decoding panics is refused.
fn check_chunk_entries(bytes: &[u8], header: &las::Header, path: &std::path::Path) -> Result<()> {
    let Some(vlr) = laszip_vlr(header) else {
        return Ok(());
    };
    let Ok(vlr) = laz::LazVlr::from_buffer(&vlr.data) else {
        return Ok(());
    };
    let Ok(raw) = las::raw::Header::read_from(bytes) else {
        return Ok(());
    };
    let mut src = std::io::Cursor::new(bytes);
    src.set_position(u64::from(raw.offset_to_point_data));
    let read = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        laz::laszip::ChunkTable::read_from(&mut src, &vlr)
    }));
    let table = match read {
        Ok(Ok(t)) => t,
        Ok(Err(_)) => return Ok(()),
        Err(_) => return Err(Error::malformed(path, "the LAZ chunk table is corrupt")),
    };
    let entries = table.as_ref();
    let bytes_held = entries
        .iter()
        .fold(0u64, |a, e| a.saturating_add(e.byte_count));
    if bytes_held > bytes.len() as u64 {
        return Err(Error::malformed(
            path,
            format!(
                "the LAZ chunk table's {} chunks hold {bytes_held} bytes, more than the file's {}: a damaged table",
                entries.len(),
                bytes.len()
            ),
        ));
    }
    let mut at = u64::from(raw.offset_to_point_data) + 8;
    for (i, e) in entries.iter().enumerate() {
        let chunk = usize::try_from(at)
            .ok()
            .and_then(|a| bytes.get(a..a.saturating_add(e.byte_count as usize)));
        if let Some(Err(why)) = chunk.map(|c| check_layers(c, vlr.items())) {
            return Err(Error::malformed(
                path,
                format!("LAZ chunk {}: {why}", i + 1),
            ));
        }
        at = at.saturating_add(e.byte_count);
    }
    let points = header.number_of_points();
    if vlr.uses_variable_size_chunks() {
        if let Some((i, e)) = entries
            .iter()
            .enumerate()
            .find(|(_, e)| e.point_count > points.max(1))
        {
            return Err(Error::malformed(
                path,
                format!(
                    "LAZ chunk {} declares {} points, more than the file's {points}: a damaged table",
                    i + 1,
                    e.point_count
                ),
            ));
        }
    }
    Ok(())
}

/// Checks the layer sizes at the head of a LAS 1.4 LASzip chunk (point formats 6–10: the first
/// point raw, its count, then one size per layer), which the decompressor allocates before it
/// reads a layer: a damaged size asked a 31 KB file for 4.2 GB. Together they must fit in the
/// chunk. Chunks of older items have no layers; a chunk too short to hold its head is left to
/// the decompressor, which reports it.
pub(crate) fn check_layers(
    chunk: &[u8],
    items: &[laz::LazItem],
) -> std::result::Result<(), String> {
    use laz::LazItemType as T;
    let mut layers = 0usize;
    for item in items {
        layers += match item.item_type() {
            T::Point14 => 9,
            T::RGBNIR14 => 2,
            T::RGB14 | T::WavePacket14 => 1,
            T::Byte14(n) => usize::from(n),
            _ => return Ok(()),
        };
    }
    let first: usize = items.iter().map(|i| usize::from(i.size())).sum();
    let head = first + 4 + 4 * layers;
    let Some(sizes) = chunk.get(first + 4..head) else {
        return Ok(());
    };
    let held: u64 = sizes
        .chunks_exact(4)
        .map(|b| u64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])))
        .sum();
    let room = (chunk.len() - head) as u64;
    if held > room {
        return Err(format!(
            "its layers declare {held} bytes, more than the {room} the chunk holds: a damaged chunk"
        ));
    }
    Ok(())
}

/// The largest fixed LASzip chunk, points (LAStools and PDAL write 50 000).
const MAX_LAZ_CHUNK: u32 = 1 << 22;

/// Checks the LAZ chunk table's declared number of chunks: the decompressor allocates its table
/// from that count before reading it, so a damaged one (0xA5A5A5A5 chunks) asks for tens of GB
/// and aborts the process. A chunk holds at least one point.
/// Runs before the crate opens the file (its LAZ reader reads the table when it opens).
fn check_chunk_table(raw: &las::raw::Header, bytes: &[u8], path: &std::path::Path) -> Result<()> {
    // Bits 6 and 7 of the point format mark LAZ.
    if raw.point_data_record_format & 0xc0 == 0 {
        return Ok(());
    }
    let points = declared_points(raw);
    let start = raw.offset_to_point_data as usize;
    let Some(off) = bytes.get(start..start + 8) else {
        return Err(Error::malformed(
            path,
            "LAZ point data ends before its chunk-table offset",
        ));
    };
    let mut off = i64::from_le_bytes(off.try_into().expect("invariant: 8 bytes"));
    // An offset not past the point data's start (-1: a writer that could not go back to it) is
    // looked up in the file's last 8 bytes, as the decompressor does; none there either: no
    // table, and the decompressor reads on.
    if off <= start as i64 {
        let tail = bytes.len().checked_sub(8).and_then(|t| bytes.get(t..));
        off = tail.map_or(-1, |t| {
            i64::from_le_bytes(t.try_into().expect("invariant: 8 bytes"))
        });
        if off <= start as i64 {
            return Ok(());
        }
    }
    let Some(head) = usize::try_from(off).ok().and_then(|o| bytes.get(o..o + 8)) else {
        return Err(Error::malformed(
            path,
            format!(
                "truncated: the LAZ chunk table at offset {off} is beyond the end of the file ({} bytes)",
                bytes.len()
            ),
        ));
    };
    let chunks = u64::from(u32::from_le_bytes([head[4], head[5], head[6], head[7]]));
    // A chunk holds at least one point and one byte.
    if chunks > points.max(1) || chunks > bytes.len() as u64 {
        return Err(Error::malformed(
            path,
            format!("LAZ chunk table declares {chunks} chunks for {points} points"),
        ));
    }
    Ok(())
}

/// The header with every EVLR the file declares, when the `las` crate's has fewer: its 0.11
/// reads only the first (`Header::new` reads one EVLR whatever `number_of_evlrs` says), so a
/// CRS in a second EVLR went unseen and a copy lost every EVLR after the first (a COPC file of
/// copc-lib: the hierarchy, then the WKT). `None` when the crate's header has them all. The
/// EVLRs lie within the file (`check_evlrs` ran first).
fn every_evlr(
    header: &las::Header,
    bytes: &[u8],
    path: &std::path::Path,
) -> Result<Option<las::Header>> {
    let Some(e) = las::raw::Header::read_from(bytes).ok().and_then(|h| h.evlr) else {
        return Ok(None);
    };
    if e.number_of_evlrs as usize <= header.evlrs().len() {
        return Ok(None);
    }
    let mut read = &bytes[e.start_of_first_evlr as usize..];
    let mut evlrs = Vec::with_capacity(e.number_of_evlrs as usize);
    for i in 1..=e.number_of_evlrs {
        let raw = las::raw::Vlr::read_from(&mut read, true)
            .map_err(|err| Error::malformed(path, format!("bad LAS file: EVLR {i}: {err}")))?;
        evlrs.push(las::Vlr::new(raw));
    }
    let mut b = las::Builder::from(header.clone());
    b.evlrs = evlrs;
    b.into_header()
        .map(Some)
        .map_err(|err| Error::malformed(path, format!("bad LAS header: {err}")))
}

/// Checks that the EVLRs the header declares (LAS 1.4) lie within the file. The `las` crate
/// allocates each one's declared length before reading it: a damaged length (5·10^18 bytes, found
/// by `tests/copc.rs`'s mutations of a COPC header) aborted the process.
fn check_evlrs(raw: &las::raw::Header, bytes: &[u8], path: &std::path::Path) -> Result<()> {
    let Some(e) = raw.evlr else {
        return Ok(());
    };
    let len = bytes.len() as u64;
    let mut at = e.start_of_first_evlr;
    for i in 1..=e.number_of_evlrs {
        // reserved u16, user id [u8; 16], record id u16, length u64, description [u8; 32].
        let record = at
            .checked_add(60)
            .filter(|&end| end <= len)
            .and_then(|end| {
                let l = bytes.get(at as usize + 20..at as usize + 28)?;
                end.checked_add(u64::from_le_bytes(l.try_into().ok()?))
            });
        match record {
            Some(end) if end <= len => at = end,
            _ => {
                return Err(Error::malformed(
                    path,
                    format!(
                        "truncated or damaged: EVLR {i} of {} (at offset {at}) runs beyond the end of the file ({len} bytes)",
                        e.number_of_evlrs
                    ),
                ))
            }
        }
    }
    Ok(())
}

/// The points a raw header declares, as the `las` crate counts them: the legacy field, or LAS
/// 1.4's when that is 0.
fn declared_points(h: &las::raw::Header) -> u64 {
    match h.large_file {
        Some(l) if h.number_of_point_records == 0 => l.number_of_point_records,
        _ => u64::from(h.number_of_point_records),
    }
}

/// Checks that the records the header declares end at an offset a file can have. The `las`
/// crate multiplies the point count by the record length unchecked: a count of 9·10^18 (found
/// by fuzzing) overflowed, a panic in a build with overflow checks and a wrapped extent in one
/// without.
fn check_point_extent(h: &las::raw::Header, bytes: &[u8], path: &std::path::Path) -> Result<()> {
    let (n, len) = (declared_points(h), h.point_data_record_length);
    match n
        .checked_mul(u64::from(len))
        .and_then(|b| b.checked_add(u64::from(h.offset_to_point_data)))
    {
        Some(_) => Ok(()),
        None => Err(Error::malformed(
            path,
            format!(
                "bad LAS header: {n} points of {len} bytes each cannot fit in any file ({} bytes here)",
                bytes.len()
            ),
        )),
    }
}

/// Points per decompression call: the largest multiple of (LAZ chunk size × threads) that fits
/// in `limit`, else a multiple of the LAZ chunk size, else `limit`. The crate's record buffer
/// holds one call's points (20–67 bytes each), so `limit` also bounds that memory.
fn laz_batch(header: &las::Header, limit: u64) -> u64 {
    let chunk_size = laszip_vlr(header)
        .and_then(|v| {
            v.data
                .get(12..16)
                .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        })
        .map_or(0, u64::from);
    // Variable-size chunking (LAZ 1.4) stores u32::MAX here.
    if chunk_size == 0 || chunk_size > limit {
        return limit;
    }
    let chunks = limit / chunk_size;
    let threads = rayon::current_num_threads() as u64;
    let even = chunks / threads * threads;
    chunk_size * if even > 0 { even } else { chunks }
}

/// The names of the extra-byte dimensions, from the extra-bytes VLR (LASF_Spec 4: 192 bytes per
/// dimension, its name at byte 4, its data type at byte 2); unnamed bytes as `extra_bytes[N]`.
pub fn extra_byte_names(header: &las::Header, extra: u16) -> Vec<String> {
    let mut names = Vec::new();
    let mut used = 0usize;
    if let Some(v) = header
        .all_vlrs()
        .find(|v| v.user_id == "LASF_Spec" && v.record_id == 4)
    {
        for d in v.data.chunks_exact(192) {
            let size = extra_bytes_size(d);
            let raw = &d[4..36];
            let end = raw.iter().position(|&b| b == 0).unwrap_or(raw.len());
            let name = String::from_utf8_lossy(&raw[..end]).trim().to_string();
            if size == 0 || used + size > usize::from(extra) {
                break;
            }
            names.push(if name.is_empty() {
                format!("extra_bytes@{used}")
            } else {
                name
            });
            used += size;
        }
    }
    if used < usize::from(extra) {
        names.push(format!("extra_bytes[{}]", usize::from(extra) - used));
    }
    names
}

/// Bytes of one extra-bytes dimension described by `d` (its data type at byte 2: LAS 1.4 R15
/// table 24; type 0 = undocumented bytes, `options` at byte 3 holds how many; 11–30 are the
/// deprecated 2- and 3-element arrays).
fn extra_bytes_size(d: &[u8]) -> usize {
    const BASE: [usize; 10] = [1, 1, 2, 2, 4, 4, 8, 8, 4, 8];
    let data_type = d[2];
    match data_type {
        0 => usize::from(d[3]),
        1..=10 => BASE[usize::from(data_type) - 1],
        11..=20 => 2 * BASE[usize::from(data_type) - 11],
        21..=30 => 3 * BASE[usize::from(data_type) - 21],
        _ => 0,
    }
}

//! ASTM E57 (terrestrial laser scanners), through the `e57` crate: every scan of the file, its
//! pose applied, read as one stream of points in scan order.
//!
//! ```text
//! E57 file (pages of 1020 bytes + CRC)     what zedi takes from it
//! ├ header: signature, length, XML offset  length checked against the file (truncation)
//! ├ binary sections, one per scan          points: cartesian or spherical (converted), colour,
//! │                                        intensity, cartesianInvalidState
//! └ XML: data3D[] = scans                  per scan: guid, name, record count, pose
//!                                          (rotation quaternion + translation), limits;
//!                                          root: coordinateMetadata (WKT)
//! ```
//!
//! A point is kept when it has a position: cartesian with state 0, or spherical with a range
//! (the crate converts it). Directions and invalid points are skipped, and not counted as records,
//! so a read's `records` falls short of the declared count by exactly the invalid points.
//! Colour and intensity arrive normalised to 0…1 by the scan's limits and are stored as 16 bits
//! (× 65535: an 8-bit value v becomes v × 257). A scan without colour or intensity in a file
//! where another has them reads 0.
//!
//! The crate's scan reader borrows its file reader, so it cannot live in a decoder the stream
//! holds between calls; it runs on a thread of its own that sends batches of decoded points over
//! a channel of one, and takes the consumed batches back: memory is three batches whatever the
//! file's size, and the map's pages are released behind the cursor as it advances. A read of at
//! most one first batch of points (every scan together) is decoded by the same code on the
//! thread that opens it, before its first chunk: no thread, no hand-over.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::thread::JoinHandle;

use crossbeam_channel::{bounded, Receiver, Sender};
use e57::{CartesianCoordinate, E57Reader, PointCloud, RecordDataType, RecordName, RecordValue};

use super::mmap::{Map, MapCursor};
use super::{Access, Format, Meta, ScanInfo, SequentialDecoder, Source};
use crate::cloud::{Columns, CoordKind, PointChunk, Schema};
use crate::error::{Error, Result};

/// Points per batch sent by the scan thread (≈ 2 MiB with every column), fewer when three
/// batches would not fit in a quarter of the reader's budget.
const BATCH: usize = 1 << 16;

/// Bytes of a batch's point: f64 x, y, z, 16-bit colour and intensity.
const BATCH_POINT_BYTES: u64 = 32;

/// The points of a batch within `budget`.
fn batch_points(budget: u64) -> usize {
    (budget / (12 * BATCH_POINT_BYTES)).clamp(FIRST_BATCH as u64, BATCH as u64) as usize
}

/// The first batch is small: the origin is chosen from the first points (see
/// [`super::sample_point`]), and that read should not decode a full batch for nothing.
const FIRST_BATCH: usize = 1024;

/// An opened E57 file.
#[derive(Debug)]
pub struct E57Source {
    map: Arc<Map>,
    meta: Meta,
    clouds: Vec<PointCloud>,
    scans: Vec<ScanInfo>,
}

/// A one-line error for what the crate reported.
fn bad(path: &Path, e: &e57::Error) -> Error {
    Error::malformed(path, format!("bad E57 file: {e}"))
}

impl E57Source {
    /// Reads and checks the header and the XML section; decodes the first points to choose the
    /// origin.
    pub fn open(map: Arc<Map>) -> Result<E57Source> {
        let path = map.path().to_path_buf();
        let bytes = map.bytes();
        check_length(&path, bytes)?;
        let budget = super::read_budget();
        check_xml_cost(&path, bytes, budget)?;
        let Xml {
            clouds,
            version,
            srs,
            mut warnings,
        } = read_xml(&map, &path)?;
        let (declared, scans) = scan_infos(&path, &clouds, &mut warnings)?;
        if declared == 0 {
            return Err(Error::NoPoints { path });
        }
        // What the crate's packet decoding would hold, scan by scan, before a point is decoded
        // (`zedi info --summary` decodes none, and answers from the XML alone).
        if !super::HEADER_ONLY.get() {
            check_decode_cost(&path, bytes, &clouds, budget)?;
        }
        let schema = schema(&clouds);
        let meta = Meta {
            path,
            format: Format::E57,
            version,
            declared_points: Some(declared),
            properties: properties(&schema),
            schema,
            origin: [0.0; 3],
            file_bytes: bytes.len() as u64,
            las_point_format: None,
            warnings,
            srs,
            las_header: None,
            scale: None,
        };
        let mut src = E57Source {
            map,
            meta,
            clouds,
            scans,
        };
        src.meta.origin = super::sample_point(&src, declared).map_or([0.0; 3], super::origin_near);
        Ok(src)
    }
}

/// The header's length (offset 16) against the file's: the plain answer for a cut file, before
/// the crate meets the cut somewhere in its pages.
fn check_length(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(b) = bytes.get(16..24) {
        let declared = u64::from_le_bytes(b.try_into().expect("invariant: 8 bytes"));
        if declared > bytes.len() as u64 {
            return Err(Error::Truncated {
                path: path.into(),
                what: "bytes",
                expected: declared,
                actual: bytes.len() as u64,
            });
        }
    }
    Ok(())
}

/// What the crate would allocate for the XML, against `budget`, before it does.
fn check_xml_cost(path: &Path, bytes: &[u8], budget: u64) -> Result<()> {
    match super::e57_bound::xml_cost(bytes) {
        Some(Err(m)) => Err(Error::malformed(path, format!("bad E57 file: {m}"))),
        Some(Ok(x)) if x.cost > budget => Err(Error::malformed(
            path,
            format!(
                "E57: parsing its XML section ({} bytes, up to {} elements) takes about {}, over the reader's share of the memory budget ({}: a quarter of --memory, or of 1 GiB without it): raise --memory",
                x.bytes,
                x.elements,
                crate::limits::size(x.cost),
                crate::limits::size(budget)
            ),
        )),
        _ => Ok(()),
    }
}

/// What the XML section says of the file as a whole.
struct Xml {
    clouds: Vec<PointCloud>,
    /// The format's version, `major.minor`.
    version: String,
    srs: Option<super::srs::Srs>,
    warnings: Vec<String>,
}

/// Parses the XML section (guarded: the crate may panic on a malformed file).
fn read_xml(map: &Arc<Map>, path: &Path) -> Result<Xml> {
    let (reader, version) = crate::stream::guard(path, || {
        let r = E57Reader::new(MapCursor::new(map.clone())).map_err(|e| bad(path, &e))?;
        let h = r.header();
        Ok((r, format!("{}.{}", h.major, h.minor)))
    })?;
    let mut warnings = Vec::new();
    let srs = reader.coordinate_metadata().and_then(|w| {
        let s = super::srs::Srs::from_wkt(w);
        if s.is_none() && !w.trim().is_empty() {
            warnings.push(format!(
                "{}: the E57 coordinate metadata is not a WKT CRS zedi can read; no CRS reported",
                path.display()
            ));
        }
        s
    });
    Ok(Xml {
        clouds: reader.pointclouds(),
        version,
        srs,
        warnings,
    })
}

/// Each scan as `zedi info` reports it, and the records of all together; warns of a scan that
/// has no coordinates to read.
fn scan_infos(
    path: &Path,
    clouds: &[PointCloud],
    warnings: &mut Vec<String>,
) -> Result<(u64, Vec<ScanInfo>)> {
    let mut declared = 0u64;
    let mut scans = Vec::with_capacity(clouds.len());
    for (i, pc) in clouds.iter().enumerate() {
        let cartesian = pc.has_cartesian();
        if !cartesian && !pc.has_spherical() {
            warnings.push(format!(
                "{}: E57 scan {i} has neither cartesian nor spherical coordinates; its {} records are skipped",
                path.display(),
                pc.records
            ));
        }
        declared = declared.checked_add(pc.records).ok_or_else(|| {
            Error::malformed(path, "bad E57 file: the scans' record counts overflow")
        })?;
        scans.push(ScanInfo {
            name: pc.name.clone(),
            guid: pc.guid.clone(),
            records: pc.records,
            coordinates: if cartesian { "cartesian" } else { "spherical" },
            color: pc.has_color(),
            intensity: pc.has_intensity(),
            pose: pc.transform.as_ref().map(|t| super::Pose {
                rotation: [t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z],
                translation: [t.translation.x, t.translation.y, t.translation.z],
            }),
        });
    }
    Ok((declared, scans))
}

/// What decoding each scan would hold at once (its packets' value queues and three batches),
/// against `budget`.
fn check_decode_cost(path: &Path, bytes: &[u8], clouds: &[PointCloud], budget: u64) -> Result<()> {
    let batch = batch_points(budget);
    for (i, pc) in clouds.iter().enumerate() {
        let need = super::e57_bound::decode_cost(bytes, pc)
            .map_err(|m| Error::malformed(path, format!("bad E57 file: scan {i}: {m}")))?
            + 3 * batch as u64 * BATCH_POINT_BYTES;
        if need > budget {
            return Err(Error::malformed(
                path,
                format!(
                    "E57: decoding scan {i} holds up to {} at once (its packets' value queues), over the reader's share of the memory budget ({}: a quarter of --memory, or of 1 GiB without it): raise --memory",
                    crate::limits::size(need),
                    crate::limits::size(budget)
                ),
            ));
        }
    }
    Ok(())
}

/// The columns of the scans together: colour at the deepest of their depths and intensity, when
/// any scan has them.
fn schema(clouds: &[PointCloud]) -> Schema {
    let rgb_bits = clouds
        .iter()
        .filter(|pc| pc.has_color())
        .map(colour_bits)
        .max();
    Schema {
        rgb_bits,
        intensity: clouds.iter().any(|pc| pc.has_intensity()),
        classification: false,
        // Posed coordinates are computed in f64 whatever the file stores.
        coords: CoordKind::F64,
    }
}

/// The properties the file reports: x, y, z and the columns of `schema`.
fn properties(schema: &Schema) -> Vec<String> {
    let mut properties: Vec<String> = ["x", "y", "z"].map(String::from).into();
    if schema.intensity {
        properties.push("intensity".into());
    }
    if schema.rgb_bits.is_some() {
        properties.extend(["red", "green", "blue"].map(String::from));
    }
    properties
}

/// 8 when the scan's colour range fits in a byte (limits, else the record type), 16 otherwise.
fn colour_bits(pc: &PointCloud) -> u8 {
    let limit = pc.color_limits.as_ref().and_then(|l| {
        [&l.red_max, &l.green_max, &l.blue_max]
            .into_iter()
            .map(|v| match v {
                Some(RecordValue::Integer(i) | RecordValue::ScaledInteger(i)) => Some(*i as f64),
                Some(RecordValue::Double(d)) => Some(*d),
                Some(RecordValue::Single(s)) => Some(f64::from(*s)),
                None => None,
            })
            .try_fold(0.0f64, |m, v| v.map(|v| m.max(v)))
    });
    let limit = limit.or_else(|| {
        pc.prototype
            .iter()
            .filter(|r| {
                matches!(
                    r.name,
                    RecordName::ColorRed | RecordName::ColorGreen | RecordName::ColorBlue
                )
            })
            .map(|r| match r.data_type {
                RecordDataType::Integer { max, .. } => max as f64,
                _ => f64::INFINITY,
            })
            .reduce(f64::max)
    });
    match limit {
        Some(m) if m <= 255.0 => 8,
        _ => 16,
    }
}

impl Source for E57Source {
    fn meta(&self) -> &Meta {
        &self.meta
    }

    fn scans(&self) -> &[ScanInfo] {
        &self.scans
    }

    fn access(&self, columns: Columns) -> Result<Access<'_>> {
        let rgb = columns.rgb && self.meta.schema.rgb_bits.is_some();
        let intensity = columns.intensity && self.meta.schema.intensity;
        Ok(Access::Sequential(Box::new(move || {
            let job = ScanJob {
                map: self.map.clone(),
                path: self.meta.path.clone(),
                clouds: self.clouds.clone(),
                rgb,
                intensity,
            };
            // The crate reads no more records of a scan than it declares.
            let declared = (self.clouds.iter()).fold(0u64, |a, pc| a.saturating_add(pc.records));
            let feed = if declared <= FIRST_BATCH as u64 {
                Feed::Decoded(job.run_here())
            } else {
                let (tx, rx) = bounded(1);
                let (back_tx, back_rx) = bounded(2);
                let worker = std::thread::Builder::new()
                    .name("zedi-e57".into())
                    .spawn(move || job.run(&tx, &back_rx))
                    .map_err(|e| Error::io(&self.meta.path, e))?;
                Feed::Thread {
                    rx,
                    back: back_tx,
                    worker: Some(worker),
                }
            };
            Ok(Box::new(E57Decoder {
                feed,
                batch: Batch::default(),
                at: 0,
                done: 0,
            }) as _)
        })))
    }
}

/// Decoded points, absolute and posed; `rgb` and `intensity` empty unless asked for.
#[derive(Debug, Default)]
struct Batch {
    xyz: Vec<[f64; 3]>,
    rgb: Vec<[u16; 3]>,
    intensity: Vec<u16>,
}

impl Batch {
    fn clear(&mut self) {
        self.xyz.clear();
        self.rgb.clear();
        self.intensity.clear();
    }
}

/// What the scan thread needs: all owned, so the thread may outlive nothing it borrows.
struct ScanJob {
    map: Arc<Map>,
    path: PathBuf,
    clouds: Vec<PointCloud>,
    rgb: bool,
    intensity: bool,
}

impl ScanJob {
    /// Decodes every scan and sends its points in batches; an error (or a panic of the crate) is
    /// sent as the last message. Returns once done or once the decoder has hung up.
    fn run(self, tx: &Sender<Result<Batch>>, back: &Receiver<Batch>) {
        let mut send = |b| tx.send(Ok(b)).is_ok();
        let mut reuse = || back.try_recv().unwrap_or_default();
        if let Err(e) = crate::stream::guard(&self.path, || self.scan_all(&mut send, &mut reuse)) {
            let _ = tx.send(Err(e));
        }
    }

    /// Decodes every scan here, as [`ScanJob::run`] does on its thread: its batches, then its
    /// error if any.
    fn run_here(self) -> VecDeque<Result<Batch>> {
        let mut out = VecDeque::new();
        let mut send = |b| {
            out.push_back(Ok(b));
            true
        };
        let r = crate::stream::guard(&self.path, || self.scan_all(&mut send, &mut Batch::default));
        if let Err(e) = r {
            out.push_back(Err(e));
        }
        out
    }

    /// Decodes every scan, handing each full batch to `send` (false: nothing more is wanted)
    /// and starting the next in a buffer from `reuse`.
    fn scan_all(
        &self,
        send: &mut dyn FnMut(Batch) -> bool,
        reuse: &mut dyn FnMut() -> Batch,
    ) -> Result<()> {
        let path = self.path.as_path();
        let mut reader =
            E57Reader::new(MapCursor::new(self.map.clone())).map_err(|e| bad(path, &e))?;
        let to16 = |v: f32| (f64::from(v) * 65535.0).round().clamp(0.0, 65535.0) as u16;
        let mut batch = Batch::default();
        let mut cap = FIRST_BATCH;
        for pc in &self.clouds {
            if !(pc.has_cartesian() || pc.has_spherical()) {
                continue;
            }
            let mut points = reader.pointcloud_simple(pc).map_err(|e| bad(path, &e))?;
            // Grey colour from intensity would be made up; the pose and spherical conversion
            // are the crate's (f64, the E57 standard's quaternion convention).
            points.intensity_to_color(false);
            points.apply_pose(true);
            points.spherical_to_cartesian(true);
            for p in points {
                let p = p.map_err(|e| bad(path, &e))?;
                let CartesianCoordinate::Valid { x, y, z } = p.cartesian else {
                    continue; // a direction or no position: not a point
                };
                batch.xyz.push([x, y, z]);
                if self.rgb {
                    batch.rgb.push(
                        p.color
                            .map_or([0; 3], |c| [to16(c.red), to16(c.green), to16(c.blue)]),
                    );
                }
                if self.intensity {
                    batch.intensity.push(p.intensity.map_or(0, to16));
                }
                if batch.xyz.len() >= cap {
                    let mut next = reuse();
                    next.clear();
                    if !send(std::mem::replace(&mut batch, next)) {
                        return Ok(()); // the decoder is gone: nothing more is wanted
                    }
                    cap = batch_points(super::read_budget());
                }
            }
        }
        if !batch.xyz.is_empty() {
            send(batch);
        }
        Ok(())
    }
}

/// Where a read's batches come from.
enum Feed {
    /// The scan thread, which takes the consumed batches back.
    Thread {
        rx: Receiver<Result<Batch>>,
        back: Sender<Batch>,
        worker: Option<JoinHandle<()>>,
    },
    /// Decoded when the read opened ([`ScanJob::run_here`]).
    Decoded(VecDeque<Result<Batch>>),
}

impl Feed {
    /// The next batch (or the error that ended the scans); `None` once every scan is read.
    /// `used` is the batch just consumed.
    fn next(&mut self, used: &mut Batch) -> Option<Result<Batch>> {
        match self {
            Feed::Thread { rx, back, .. } => {
                let next = rx.recv().ok()?;
                if next.is_ok() {
                    let _ = back.try_send(std::mem::take(used));
                }
                Some(next)
            }
            Feed::Decoded(batches) => batches.pop_front(),
        }
    }
}

/// The stream's side: copies batches into chunks, relative to the origin.
struct E57Decoder {
    feed: Feed,
    batch: Batch,
    /// Points of `batch` already copied.
    at: usize,
    /// Points delivered so far.
    done: u64,
}

impl SequentialDecoder for E57Decoder {
    fn next_chunk(&mut self, n: usize, chunk: &mut PointChunk) -> Result<bool> {
        let o = chunk.origin;
        chunk.first_record = self.done;
        while (chunk.records as usize) < n {
            if self.at == self.batch.xyz.len() {
                match self.feed.next(&mut self.batch) {
                    Some(Ok(b)) => {
                        self.batch = b;
                        self.at = 0;
                    }
                    Some(Err(e)) => return Err(e),
                    None => break, // every scan read
                }
            }
            let take = (n - chunk.records as usize).min(self.batch.xyz.len() - self.at);
            let range = self.at..self.at + take;
            for p in &self.batch.xyz[range.clone()] {
                chunk.x.push((p[0] - o[0]) as f32);
                chunk.y.push((p[1] - o[1]) as f32);
                chunk.z.push((p[2] - o[2]) as f32);
            }
            if !self.batch.rgb.is_empty() {
                chunk.rgb.extend_from_slice(&self.batch.rgb[range.clone()]);
            }
            if !self.batch.intensity.is_empty() {
                chunk
                    .intensity
                    .extend_from_slice(&self.batch.intensity[range]);
            }
            self.at += take;
            chunk.records += take as u64;
            self.done += take as u64;
        }
        Ok(chunk.records > 0)
    }
}

impl Drop for E57Decoder {
    /// Hangs up, so the scan thread stops at its next send, and waits for it: no thread of a
    /// read outlives the read.
    fn drop(&mut self) {
        if let Feed::Thread { rx, worker, .. } = &mut self.feed {
            let (_, closed) = bounded(0);
            drop(std::mem::replace(rx, closed));
            if let Some(w) = worker.take() {
                let _ = w.join();
            }
        }
    }
}

/// Bytes per E57 page: 1020 of data, then the CRC-32C of those bytes, big-endian.
const PAGE: usize = 1024;

/// Recomputes the checksum of every whole page of an E57 file in place, so that bytes changed
/// by a test or a fuzzer reach the XML and point parsers behind the checksums instead of
/// stopping at the first page's CRC.
pub fn seal_pages(bytes: &mut [u8]) {
    for page in bytes.chunks_exact_mut(PAGE) {
        let (data, crc) = page.split_at_mut(PAGE - 4);
        crc.copy_from_slice(&crc32c(data).to_be_bytes());
    }
}

/// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), bit by bit: only [`seal_pages`] uses
/// it (the crate checks pages with its own, hardware CRC).
fn crc32c(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            let low = crc & 1;
            crc = (crc >> 1) ^ (0x82F6_3B78 & low.wrapping_neg());
        }
    }
    !crc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_check_value() {
        // The CRC-32C check value of "123456789" (RFC 3720, B.4).
        assert_eq!(crc32c(b"123456789"), 0xE306_9283);
    }
}

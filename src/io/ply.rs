//! PLY (ascii, binary little- and big-endian).
//!
//! The header is parsed by `ply-rs-bw` straight from the map. Payloads are decoded here: the
//! crate's element parser builds a map per vertex (≈5 M points/s), while a fixed-stride loop over
//! the mapped bytes reaches hundreds of millions. Only the `vertex` element is read; elements
//! before it are skipped (by stride, or record by record when they hold lists), elements after it
//! (faces, range grids) are ignored.
//!
//! ```text
//! binary vertex element, stride = sum of property sizes:
//! | x f32 | y f32 | z f32 | nx f32 | … | red u8 | green u8 | blue u8 | alpha u8 |  record 0
//! | x f32 | …                                                                   |  record 1
//! ```

use std::path::Path;
use std::sync::Arc;

use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{self as plyrs, DefaultElement, ElementDef, Encoding};

use super::mmap::{Map, RELEASE_STEP};
use super::{Access, Format, Meta, RangeDecoder, SequentialDecoder, Source};
use crate::cloud::{Columns, CoordKind, PointChunk, Schema};
use crate::error::{Error, Result};

/// A PLY scalar type (ply-rs-bw's own is not `Copy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ScalarType {
    Char,
    UChar,
    Short,
    UShort,
    Int,
    UInt,
    Float,
    Double,
}

impl From<&plyrs::ScalarType> for ScalarType {
    fn from(t: &plyrs::ScalarType) -> Self {
        use plyrs::ScalarType as S;
        match t {
            S::Char => ScalarType::Char,
            S::UChar => ScalarType::UChar,
            S::Short => ScalarType::Short,
            S::UShort => ScalarType::UShort,
            S::Int => ScalarType::Int,
            S::UInt => ScalarType::UInt,
            S::Float => ScalarType::Float,
            S::Double => ScalarType::Double,
        }
    }
}

/// A property's type: a scalar, or a list with its count and item types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PropertyType {
    Scalar(ScalarType),
    List(ScalarType, ScalarType),
}

impl From<&plyrs::PropertyType> for PropertyType {
    fn from(t: &plyrs::PropertyType) -> Self {
        match t {
            plyrs::PropertyType::Scalar(s) => PropertyType::Scalar(s.into()),
            plyrs::PropertyType::List(c, i) => PropertyType::List(c.into(), i.into()),
        }
    }
}

/// Where to find one wanted property in a vertex record.
#[derive(Debug, Clone, Copy)]
struct Field {
    /// Index among the element's properties.
    index: usize,
    /// Byte offset inside a record (fixed-stride layout only).
    offset: usize,
    ty: ScalarType,
}

/// The vertex properties zedi uses, located.
#[derive(Debug, Clone)]
struct Layout {
    xyz: [Field; 3],
    rgb: Option<[Field; 3]>,
    intensity: Option<Field>,
    classification: Option<Field>,
    /// Record size when every property is a scalar.
    stride: Option<usize>,
    /// Every property's type, for records walked one by one.
    types: Vec<PropertyType>,
}

impl Layout {
    /// This layout without the optional columns that were not asked for.
    fn masked(&self, columns: Columns) -> Layout {
        Layout {
            rgb: self.rgb.filter(|_| columns.rgb),
            intensity: self.intensity.filter(|_| columns.intensity),
            classification: self.classification.filter(|_| columns.classification),
            ..self.clone()
        }
    }
}

/// An opened PLY file.
#[derive(Debug)]
pub struct PlySource {
    map: Arc<Map>,
    meta: Meta,
    layout: Layout,
    big_endian: bool,
    /// Byte offset where the vertex element's payload starts (binary), or where the payload starts
    /// (ascii).
    payload: usize,
    /// Header line count, for ascii line numbers.
    header_lines: u64,
    /// Ascii: element records (lines) to skip before the vertices.
    skip_lines: u64,
    vertices: u64,
}

impl PlySource {
    /// Parses the header of the mapped file and locates the vertex payload.
    pub fn open(map: Arc<Map>) -> Result<PlySource> {
        let path = map.path().to_path_buf();
        let bytes = map.bytes();
        let header_end = find_end_header(bytes).ok_or_else(|| {
            if bytes.len() > HEADER_LIMIT {
                Error::malformed(
                    &path,
                    "PLY header has no 'end_header' line in its first 16 MiB: zedi reads headers of at most 16 MiB",
                )
            } else {
                Error::malformed(&path, "PLY header has no 'end_header' line")
            }
        })?;
        let mut reader = Reader::new(&bytes[..header_end]);
        let header = Parser::<DefaultElement>::new()
            .read_header(&mut reader)
            .map_err(|e| {
                Error::malformed(
                    &path,
                    format!("bad PLY header: {}", one_line(&e.to_string())),
                )
            })?;
        let payload = header_end - reader.get_ref().len();
        check_unique_properties(&path, &bytes[..payload])?;
        let header_lines = bytes[..payload].iter().filter(|&&b| b == b'\n').count() as u64;

        let (vpos, vertex) = header
            .elements
            .values()
            .enumerate()
            .find(|(_, e)| e.name == "vertex")
            .ok_or_else(|| Error::malformed(&path, "PLY header declares no 'vertex' element"))?;
        let layout = locate(&path, vertex)?;
        let vertices = vertex.count as u64;
        let (format, big_endian) = match header.encoding {
            Encoding::Ascii => (Format::PlyAscii, false),
            Encoding::BinaryLittleEndian => (Format::PlyBinaryLe, false),
            Encoding::BinaryBigEndian => (Format::PlyBinaryBe, true),
        };
        let before: Vec<&ElementDef> = header.elements.values().take(vpos).collect();
        let mut src = PlySource {
            meta: Meta {
                path: path.clone(),
                format,
                version: format!("{}.{}", header.version.major, header.version.minor),
                declared_points: Some(vertices),
                properties: vertex.properties.keys().cloned().collect(),
                schema: Schema {
                    rgb_bits: layout.rgb.map(|f| {
                        if matches!(f[0].ty, ScalarType::UChar | ScalarType::Char) {
                            8
                        } else {
                            16
                        }
                    }),
                    intensity: layout.intensity.is_some(),
                    classification: layout.classification.is_some(),
                    coords: match layout.xyz[0].ty {
                        _ if format == Format::PlyAscii => CoordKind::Text { decimals: 6 },
                        ScalarType::Double => CoordKind::F64,
                        _ => CoordKind::F32,
                    },
                },
                origin: [0.0; 3],
                file_bytes: bytes.len() as u64,
                las_point_format: None,
                warnings: Vec::new(),
                srs: None,
                las_header: None,
                scale: None,
            },
            layout,
            big_endian,
            payload,
            header_lines,
            skip_lines: 0,
            vertices,
            map: map.clone(),
        };
        if format == Format::PlyAscii {
            src.skip_lines = before
                .iter()
                .try_fold(0u64, |a, e| a.checked_add(e.count as u64))
                .ok_or_else(|| {
                    Error::malformed(&path, "element counts before the vertices overflow")
                })?;
        } else {
            src.payload = src.skip_binary_elements(&before)?;
            src.check_binary_length()?;
        }
        src.meta.origin = src.typical_point().map_or([0.0; 3], super::origin_near);
        if let CoordKind::Text { .. } = src.meta.schema.coords {
            src.meta.schema.coords = CoordKind::Text {
                decimals: src.ascii_decimals(),
            };
        }
        Ok(src)
    }

    fn path(&self) -> &Path {
        self.map.path()
    }

    /// Walks over the binary elements stored before the vertices; returns where vertices start.
    fn skip_binary_elements(&self, before: &[&ElementDef]) -> Result<usize> {
        let bytes = self.map.bytes();
        let mut pos = self.payload;
        for e in before {
            let types: Vec<PropertyType> = e
                .properties
                .values()
                .map(|p| (&p.data_type).into())
                .collect();
            if let Some(stride) = fixed_stride(&types) {
                pos = pos.saturating_add(stride.saturating_mul(e.count));
            } else {
                for _ in 0..e.count {
                    pos = record_len(bytes, pos, &types, self.big_endian)
                        .map(|n| pos + n)
                        .ok_or_else(|| {
                            Error::malformed(
                                self.path(),
                                format!("truncated in element '{}' before the vertices", e.name),
                            )
                        })?;
                }
            }
        }
        if pos > bytes.len() {
            return Err(Error::malformed(
                self.path(),
                "the file ends before the vertex element starts",
            ));
        }
        Ok(pos)
    }

    fn check_binary_length(&self) -> Result<()> {
        let available = self.map.bytes().len() - self.payload;
        // Records with lists are measured while walking; that decoder reports a short file.
        if let Some(stride) = self.layout.stride {
            let have = (available / stride.max(1)) as u64;
            if have < self.vertices {
                return Err(Error::Truncated {
                    path: self.path().into(),
                    what: "vertices",
                    expected: self.vertices,
                    actual: have,
                });
            }
        }
        Ok(())
    }

    /// A typical vertex of a sample, to choose the origin.
    fn typical_point(&self) -> Option<[f64; 3]> {
        super::sample_point(self, self.vertices)
    }

    /// Most decimals in the coordinates of the first ascii vertex lines.
    fn ascii_decimals(&self) -> u8 {
        let text = &self.map.bytes()[self.payload..];
        text.split(|&b| b == b'\n')
            .skip(self.skip_lines as usize)
            .take(1024)
            .flat_map(|line| {
                line.split(|b| b.is_ascii_whitespace())
                    .take(3)
                    .map(decimals_of)
            })
            .max()
            .unwrap_or(6)
    }
}

impl Source for PlySource {
    fn meta(&self) -> &Meta {
        &self.meta
    }

    fn access(&self, columns: Columns) -> Result<Access<'_>> {
        Ok(match (self.meta.format, self.layout.stride) {
            (Format::PlyAscii, _) => Access::Sequential(Box::new(move || {
                Ok(Box::new(AsciiDecoder::new(self, columns)) as _)
            })),
            (_, Some(_)) => Access::Ranges {
                records: self.vertices,
                decoder: self,
            },
            (_, None) => Access::Sequential(Box::new(move || {
                Ok(Box::new(WalkDecoder {
                    src: self,
                    layout: self.layout.masked(columns),
                    pos: self.payload,
                    done: 0,
                    released: self.payload,
                }) as _)
            })),
        })
    }
}

impl RangeDecoder for PlySource {
    fn decode(&self, start: u64, n: usize, columns: Columns, chunk: &mut PointChunk) -> Result<()> {
        let stride = self
            .layout
            .stride
            .expect("invariant: ranges only for fixed-stride records");
        let lo = self.payload + start as usize * stride;
        let hi = lo + n * stride;
        let records = &self.map.bytes()[lo..hi];
        chunk.first_record = start;
        chunk.records = n as u64;
        crate::cloud::reserve(chunk, n, columns);
        // Decode in slices of about RELEASE_STEP bytes and release each slice's pages behind us,
        // so a chunk in progress keeps only a few MiB of the file resident.
        let per_step = (RELEASE_STEP / stride).max(1);
        for (k, part) in records.chunks(per_step * stride).enumerate() {
            decode_fixed(part, stride, &self.layout, self.big_endian, columns, chunk);
            let off = lo + k * per_step * stride;
            self.map.release(off, off + part.len());
        }
        Ok(())
    }
}

/// Decodes whole records of a fixed-stride binary vertex element, appending to `chunk`.
fn decode_fixed(
    records: &[u8],
    stride: usize,
    l: &Layout,
    be: bool,
    columns: Columns,
    chunk: &mut PointChunk,
) {
    let n = records.len() / stride;
    chunk.x.reserve(n);
    chunk.y.reserve(n);
    chunk.z.reserve(n);
    let offs = l.xyz.map(|f| f.offset);
    let same = l.xyz.iter().all(|f| f.ty == l.xyz[0].ty);
    // The common cases get a loop specialised on type and byte order; anything else reads each
    // value through a type switch.
    match (same, l.xyz[0].ty, be) {
        (true, ScalarType::Float, false) => xyz_loop::<f32, false>(records, stride, offs, chunk),
        (true, ScalarType::Float, true) => xyz_loop::<f32, true>(records, stride, offs, chunk),
        (true, ScalarType::Double, false) => xyz_loop::<f64, false>(records, stride, offs, chunk),
        (true, ScalarType::Double, true) => xyz_loop::<f64, true>(records, stride, offs, chunk),
        _ => {
            let o = chunk.origin;
            for r in records.chunks_exact(stride) {
                chunk
                    .x
                    .push((read_scalar(&r[offs[0]..], l.xyz[0].ty, be) - o[0]) as f32);
                chunk
                    .y
                    .push((read_scalar(&r[offs[1]..], l.xyz[1].ty, be) - o[1]) as f32);
                chunk
                    .z
                    .push((read_scalar(&r[offs[2]..], l.xyz[2].ty, be) - o[2]) as f32);
            }
        }
    }
    if let (true, Some(rgb)) = (columns.rgb, l.rgb) {
        chunk.rgb.extend(
            records
                .chunks_exact(stride)
                .map(|r| rgb.map(|f| colour(read_scalar(&r[f.offset..], f.ty, be), f.ty))),
        );
    }
    if let (true, Some(f)) = (columns.intensity, l.intensity) {
        chunk.intensity.extend(
            records
                .chunks_exact(stride)
                .map(|r| clamp_u16(read_scalar(&r[f.offset..], f.ty, be))),
        );
    }
    if let (true, Some(f)) = (columns.classification, l.classification) {
        chunk.classification.extend(
            records
                .chunks_exact(stride)
                .map(|r| read_scalar(&r[f.offset..], f.ty, be).clamp(0.0, 255.0) as u8),
        );
    }
}

/// A float type PLY stores coordinates in, and how to make it relative to the origin.
trait Coord: Copy {
    const SIZE: usize;
    /// Reads the value at the start of `b` and subtracts `origin`, rounding once to f32.
    fn relative<const BE: bool>(b: &[u8], origin: f64) -> f32;
}

impl Coord for f32 {
    const SIZE: usize = 4;
    #[inline(always)]
    fn relative<const BE: bool>(b: &[u8], origin: f64) -> f32 {
        let a: [u8; 4] = b[..4].try_into().expect("invariant: 4 bytes");
        let v = if BE {
            f32::from_be_bytes(a)
        } else {
            f32::from_le_bytes(a)
        };
        // A multiple of 1024 below 2^34 is an exact f32, and an IEEE subtraction rounds the
        // exact difference once: the same result as subtracting in f64, and cheaper.
        if origin.abs() < 1.7e10 {
            v - origin as f32
        } else {
            (f64::from(v) - origin) as f32
        }
    }
}

impl Coord for f64 {
    const SIZE: usize = 8;
    #[inline(always)]
    fn relative<const BE: bool>(b: &[u8], origin: f64) -> f32 {
        let a: [u8; 8] = b[..8].try_into().expect("invariant: 8 bytes");
        let v = if BE {
            f64::from_be_bytes(a)
        } else {
            f64::from_le_bytes(a)
        };
        (v - origin) as f32
    }
}

/// Records decoded per block: a block's records (≤ 64 KiB at 16 bytes each) stay in cache while
/// its three coordinate columns are extracted one after the other.
const BLOCK: usize = 4096;

#[inline(always)]
fn xyz_loop<T: Coord, const BE: bool>(
    records: &[u8],
    stride: usize,
    offs: [usize; 3],
    chunk: &mut PointChunk,
) {
    let o = chunk.origin;
    // One column at a time over a cached block: each `extend` knows its exact length (no
    // per-point capacity check) and its loop has a single output stream.
    for block in records.chunks(BLOCK * stride) {
        let recs = || block.chunks_exact(stride);
        chunk
            .x
            .extend(recs().map(|r| T::relative::<BE>(&r[offs[0]..offs[0] + T::SIZE], o[0])));
        chunk
            .y
            .extend(recs().map(|r| T::relative::<BE>(&r[offs[1]..offs[1] + T::SIZE], o[1])));
        chunk
            .z
            .extend(recs().map(|r| T::relative::<BE>(&r[offs[2]..offs[2] + T::SIZE], o[2])));
    }
}

/// Reads one scalar of any PLY type as f64. `b` starts at the value and holds at least its size.
fn read_scalar(b: &[u8], ty: ScalarType, be: bool) -> f64 {
    macro_rules! get {
        ($t:ty, $n:expr) => {{
            let a: [u8; $n] = b[..$n].try_into().expect("invariant: value inside record");
            f64::from(if be {
                <$t>::from_be_bytes(a)
            } else {
                <$t>::from_le_bytes(a)
            })
        }};
    }
    match ty {
        ScalarType::Char => f64::from(b[0] as i8),
        ScalarType::UChar => f64::from(b[0]),
        ScalarType::Short => get!(i16, 2),
        ScalarType::UShort => get!(u16, 2),
        ScalarType::Int => get!(i32, 4),
        ScalarType::UInt => get!(u32, 4),
        ScalarType::Float => get!(f32, 4),
        ScalarType::Double => {
            let a: [u8; 8] = b[..8].try_into().expect("invariant: value inside record");
            if be {
                f64::from_be_bytes(a)
            } else {
                f64::from_le_bytes(a)
            }
        }
    }
}

/// A colour value of PLY type `ty` as 16-bit full range: 8-bit values are multiplied by 257, so
/// 255 becomes 65535 and the mapping is exactly invertible; floats are taken as 0..1.
fn colour(v: f64, ty: ScalarType) -> u16 {
    match ty {
        ScalarType::Char | ScalarType::UChar => (v.clamp(0.0, 255.0) as u16) * 257,
        ScalarType::Float | ScalarType::Double => (v.clamp(0.0, 1.0) * 65535.0).round() as u16,
        _ => clamp_u16(v),
    }
}

fn clamp_u16(v: f64) -> u16 {
    if v.is_nan() {
        0
    } else {
        v.clamp(0.0, 65535.0) as u16
    }
}

fn scalar_size(ty: ScalarType) -> usize {
    match ty {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

fn fixed_stride(types: &[PropertyType]) -> Option<usize> {
    types
        .iter()
        .map(|t| match t {
            PropertyType::Scalar(s) => Some(scalar_size(*s)),
            PropertyType::List(..) => None,
        })
        .sum()
}

/// Length of the binary record starting at `pos`, walking its list counts; `None` if the file
/// ends inside it or a count is negative.
fn record_len(bytes: &[u8], pos: usize, types: &[PropertyType], be: bool) -> Option<usize> {
    let mut p = pos;
    for t in types {
        match t {
            PropertyType::Scalar(s) => p += scalar_size(*s),
            PropertyType::List(count_ty, item_ty) => {
                let c = bytes.get(p..p + scalar_size(*count_ty))?;
                let n = read_scalar(c, *count_ty, be);
                if !(0.0..=1e9).contains(&n) {
                    return None;
                }
                p += scalar_size(*count_ty) + n as usize * scalar_size(*item_ty);
            }
        }
        if p > bytes.len() {
            return None;
        }
    }
    Some(p - pos)
}

/// Finds x, y, z (required) and the optional columns among the vertex properties.
fn locate(path: &Path, vertex: &ElementDef) -> Result<Layout> {
    let types: Vec<PropertyType> = vertex
        .properties
        .values()
        .map(|p| (&p.data_type).into())
        .collect();
    let stride = fixed_stride(&types);
    let mut offset = 0;
    let mut found = std::collections::HashMap::new();
    for (index, (name, p)) in vertex.properties.iter().enumerate() {
        if let PropertyType::Scalar(ty) = PropertyType::from(&p.data_type) {
            found.insert(name.as_str(), Field { index, offset, ty });
            offset += scalar_size(ty);
        } else {
            offset = usize::MAX / 2; // offsets past a list are meaningless; walked instead
        }
    }
    let get = |n: &str| found.get(n).copied();
    let need = |n: &str| {
        get(n).ok_or_else(|| {
            Error::malformed(
                path,
                format!("PLY vertex element has no scalar '{n}' property"),
            )
        })
    };
    let xyz = [need("x")?, need("y")?, need("z")?];
    let is_int = |f: &Field| !matches!(f.ty, ScalarType::Float | ScalarType::Double);
    let rgb = match (get("red"), get("green"), get("blue")) {
        (Some(r), Some(g), Some(b)) => Some([r, g, b]),
        _ => match (get("r"), get("g"), get("b")) {
            (Some(r), Some(g), Some(b)) => Some([r, g, b]),
            _ => None,
        },
    };
    Ok(Layout {
        xyz,
        rgb,
        // Float intensities (0..1 confidences in scanner exports) are not LAS intensities.
        intensity: get("intensity").filter(is_int),
        classification: get("classification").filter(is_int),
        stride,
        types,
    })
}

/// ply-rs-bw keys properties by name, so a repeated name would silently merge two properties
/// and shift every offset after it: refuse such headers.
fn check_unique_properties(path: &Path, header: &[u8]) -> Result<()> {
    let text = String::from_utf8_lossy(header);
    let mut element = String::new();
    let mut seen = std::collections::HashSet::new();
    for line in text.lines() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("element") => {
                element = w.next().unwrap_or("").to_string();
                seen.clear();
            }
            Some("property") => {
                if let Some(name) = line.split_whitespace().last() {
                    if !seen.insert(name.to_string()) {
                        return Err(Error::malformed(
                            path,
                            format!("PLY element '{element}' declares property '{name}' twice"),
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// The longest PLY header read.
const HEADER_LIMIT: usize = 16 << 20;

/// Offset just past the `end_header` line, if there is one in the first 16 MiB.
fn find_end_header(bytes: &[u8]) -> Option<usize> {
    let scan = &bytes[..bytes.len().min(HEADER_LIMIT)];
    let mut line_start = 0;
    for (i, &b) in scan.iter().enumerate() {
        if b == b'\n' {
            let line = &scan[line_start..i];
            let line = line.strip_suffix(b"\r").unwrap_or(line);
            if line.trim_ascii() == b"end_header" {
                return Some(i + 1);
            }
            line_start = i + 1;
        }
    }
    // A file may end right after "end_header" with no newline and no payload.
    (scan[line_start..].trim_ascii() == b"end_header").then_some(scan.len())
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Decimal digits after the point in a number token.
pub(crate) fn decimals_of(tok: &[u8]) -> u8 {
    let mant = tok.split(|&b| b == b'e' || b == b'E').next().unwrap_or(tok);
    match mant.iter().position(|&b| b == b'.') {
        Some(p) => (mant.len() - p - 1).min(17) as u8,
        None => 0,
    }
}

/// Binary records with lists, walked front to back.
struct WalkDecoder<'a> {
    src: &'a PlySource,
    layout: Layout,
    pos: usize,
    done: u64,
    released: usize,
}

impl SequentialDecoder for WalkDecoder<'_> {
    fn next_chunk(&mut self, n: usize, chunk: &mut PointChunk) -> Result<bool> {
        let (src, l, be) = (self.src, &self.layout, self.src.big_endian);
        let bytes = src.map.bytes();
        chunk.first_record = self.done;
        let o = chunk.origin;
        let mut offsets = vec![0usize; l.types.len()];
        while (chunk.records as usize) < n && self.done < src.vertices {
            let mut p = self.pos;
            for (i, t) in l.types.iter().enumerate() {
                offsets[i] = p;
                let len =
                    record_len(bytes, p, std::slice::from_ref(t), be).ok_or(Error::Truncated {
                        path: src.path().into(),
                        what: "vertices",
                        expected: src.vertices,
                        actual: self.done,
                    })?;
                p += len;
            }
            let at = |f: &Field| read_scalar(&bytes[offsets[f.index]..], f.ty, be);
            chunk.x.push((at(&l.xyz[0]) - o[0]) as f32);
            chunk.y.push((at(&l.xyz[1]) - o[1]) as f32);
            chunk.z.push((at(&l.xyz[2]) - o[2]) as f32);
            if let Some(rgb) = l.rgb {
                chunk.rgb.push(rgb.map(|f| colour(at(&f), f.ty)));
            }
            if let Some(f) = l.intensity {
                chunk.intensity.push(clamp_u16(at(&f)));
            }
            if let Some(f) = l.classification {
                chunk.classification.push(at(&f).clamp(0.0, 255.0) as u8);
            }
            self.pos = p;
            self.done += 1;
            chunk.records += 1;
        }
        if self.pos >= self.released + RELEASE_STEP {
            src.map.release(self.released, self.pos);
            self.released = self.pos;
        }
        Ok(chunk.records > 0)
    }
}

/// ASCII vertex lines, parsed front to back.
struct AsciiDecoder<'a> {
    src: &'a PlySource,
    layout: Layout,
    pos: usize,
    line: u64,
    done: u64,
    released: usize,
    skipped: bool,
}

impl<'a> AsciiDecoder<'a> {
    fn new(src: &'a PlySource, columns: Columns) -> Self {
        AsciiDecoder {
            src,
            layout: src.layout.masked(columns),
            pos: src.payload,
            line: src.header_lines,
            done: 0,
            released: src.payload,
            skipped: false,
        }
    }

    /// The next line (without its terminator), or `None` at the end of the file.
    fn next_line(&mut self) -> Option<&'a [u8]> {
        let bytes = self.src.map.bytes();
        if self.pos >= bytes.len() {
            return None;
        }
        let rest = &bytes[self.pos..];
        let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        self.pos += (end + 1).min(rest.len());
        self.line += 1;
        let line = &rest[..end];
        Some(line.strip_suffix(b"\r").unwrap_or(line))
    }

    fn truncated(&self) -> Error {
        Error::Truncated {
            path: self.src.path().into(),
            what: "vertices",
            expected: self.src.vertices,
            actual: self.done,
        }
    }
}

impl SequentialDecoder for AsciiDecoder<'_> {
    fn next_chunk(&mut self, n: usize, chunk: &mut PointChunk) -> Result<bool> {
        if !self.skipped {
            for _ in 0..self.src.skip_lines {
                self.next_line().ok_or_else(|| {
                    Error::malformed(
                        self.src.path(),
                        "the file ends before the vertex element starts",
                    )
                })?;
            }
            self.skipped = true;
        }
        let l = self.layout.clone();
        chunk.first_record = self.done;
        let o = chunk.origin;
        let mut values = vec![0f64; l.types.len()];
        while (chunk.records as usize) < n && self.done < self.src.vertices {
            let line_no = self.line + 1;
            let line = self.next_line().ok_or_else(|| self.truncated())?;
            let mut toks = line
                .split(|b| b.is_ascii_whitespace())
                .filter(|t| !t.is_empty());
            for (i, t) in l.types.iter().enumerate() {
                let bad = |what: &str| {
                    Error::malformed(
                        self.src.path(),
                        format!("line {line_no}: {what} in vertex {}", self.done),
                    )
                };
                match t {
                    PropertyType::Scalar(_) => {
                        let tok = toks.next().ok_or_else(|| bad("too few values"))?;
                        values[i] = parse_number(tok).ok_or_else(|| {
                            bad(&format!(
                                "'{}' is not a number",
                                String::from_utf8_lossy(tok)
                            ))
                        })?;
                    }
                    PropertyType::List(..) => {
                        let tok = toks.next().ok_or_else(|| bad("too few values"))?;
                        let count = parse_number(tok)
                            .filter(|c| *c >= 0.0)
                            .ok_or_else(|| bad("bad list length"))?;
                        for _ in 0..count as u64 {
                            toks.next()
                                .ok_or_else(|| bad("list shorter than its length"))?;
                        }
                    }
                }
            }
            chunk.x.push((values[l.xyz[0].index] - o[0]) as f32);
            chunk.y.push((values[l.xyz[1].index] - o[1]) as f32);
            chunk.z.push((values[l.xyz[2].index] - o[2]) as f32);
            if let Some(rgb) = l.rgb {
                chunk.rgb.push(rgb.map(|f| colour(values[f.index], f.ty)));
            }
            if let Some(f) = l.intensity {
                chunk.intensity.push(clamp_u16(values[f.index]));
            }
            if let Some(f) = l.classification {
                chunk
                    .classification
                    .push(values[f.index].clamp(0.0, 255.0) as u8);
            }
            self.done += 1;
            chunk.records += 1;
        }
        if self.pos >= self.released + RELEASE_STEP {
            self.src.map.release(self.released, self.pos);
            self.released = self.pos;
        }
        Ok(chunk.records > 0)
    }
}

/// Parses a decimal number token ("nan" and "inf" included: they are caught later as non-finite).
pub(crate) fn parse_number(tok: &[u8]) -> Option<f64> {
    std::str::from_utf8(tok).ok()?.parse::<f64>().ok()
}

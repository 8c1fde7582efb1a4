//! XYZ text: one point per line, `x y z [r g b ...]`, separated by spaces, tabs or commas, with an
//! optional header line (the "Point XYZ" export of Pix4D, CloudCompare's ASCII export). Lines
//! starting with `#` or `//` are comments; blank lines are skipped. Colour is read from columns
//! 4–6 when every data line has at least six columns; it is 8-bit unless a value above 255 occurs
//! in the first lines.
//!
//! Leica PTS is the same text with a point-count line before each scan (a line holding one
//! integer) and columns `x y z intensity [r g b]` (or `x y z r g b`, or `x y z`). Its intensity is
//! mapped to 16 bits: Leica's signed range −2048…2047 as (i + 2048) × 16 when a value is negative
//! in the first lines, a 0…1 float × 65535 when none exceeds 1, else as is (clamped).

use std::path::Path;
use std::sync::Arc;

use super::mmap::{Map, RELEASE_STEP};
use super::ply::{decimals_of, parse_number};
use super::{Access, Format, Meta, SequentialDecoder, Source};
use crate::cloud::{Columns, CoordKind, PointChunk, Schema};
use crate::error::{Error, Result};

/// Lines looked at to decide the header, the columns and the colour depth.
const SNIFF_LINES: usize = 1024;

/// An opened XYZ file.
#[derive(Debug)]
pub struct XyzSource {
    map: Arc<Map>,
    meta: Meta,
    /// Byte offset of the first data line (after a header line, if any).
    data_start: usize,
    data_line: u64,
    cols: Layout,
    /// PTS: count lines are skipped.
    pts: bool,
    intensity_scale: IntensityScale,
}

/// Which columns hold x, y, z and colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layout {
    xyz: [usize; 3],
    rgb: Option<[usize; 3]>,
    intensity: Option<usize>,
}

impl Layout {
    /// From the header's names when it names x, y and z (and r/red, g/green, b/blue for colour);
    /// otherwise x y z first and colour in columns 4–6 when every line has six.
    fn from_header(header: Option<&[String]>, min_cols: usize) -> Layout {
        let find = |names: &[&str]| {
            header.and_then(|h| h.iter().position(|n| names.contains(&n.as_str())))
        };
        match (find(&["x"]), find(&["y"]), find(&["z"])) {
            (Some(x), Some(y), Some(z)) => Layout {
                xyz: [x, y, z],
                rgb: match (
                    find(&["r", "red"]),
                    find(&["g", "green"]),
                    find(&["b", "blue"]),
                ) {
                    (Some(r), Some(g), Some(b)) if r.max(g).max(b) < min_cols => Some([r, g, b]),
                    _ => None,
                },
                intensity: None,
            },
            _ => Layout {
                xyz: [0, 1, 2],
                rgb: (min_cols >= 6).then_some([3, 4, 5]),
                intensity: None,
            },
        }
    }

    /// PTS columns: `x y z`, `x y z i`, `x y z r g b` or `x y z i r g b`.
    fn pts(min_cols: usize) -> Layout {
        Layout {
            xyz: [0, 1, 2],
            rgb: match min_cols {
                6 => Some([3, 4, 5]),
                c if c >= 7 => Some([4, 5, 6]),
                _ => None,
            },
            intensity: (min_cols == 4 || min_cols >= 7).then_some(3),
        }
    }

    /// Tokens a line must have.
    fn needed(&self) -> usize {
        let m = self
            .xyz
            .iter()
            .chain(self.rgb.iter().flatten())
            .chain(self.intensity.iter())
            .max()
            .copied()
            .unwrap_or(2);
        m + 1
    }
}

/// True when the first bytes of a file look like text (no NUL, few control characters).
pub fn looks_like_text(head: &[u8]) -> bool {
    let control = head
        .iter()
        .filter(|&&b| b < 0x20 && !matches!(b, b'\n' | b'\r' | b'\t'))
        .count();
    !head.is_empty() && !head.contains(&0) && control * 100 <= head.len()
}

pub(crate) fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|&b| b == b' ' || b == b'\t' || b == b',' || b == b';')
        .filter(|t| !t.is_empty())
}

fn is_comment(line: &[u8]) -> bool {
    let t = line.trim_ascii_start();
    t.is_empty() || t.starts_with(b"#") || t.starts_with(b"//")
}

/// A line holding one unsigned integer: a PTS or PTX count line.
pub(crate) fn is_count_line(line: &[u8]) -> bool {
    let t = line.trim_ascii();
    !t.is_empty() && t.iter().all(u8::is_ascii_digit)
}

/// How PTS intensity becomes 16 bits (see the module's documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
enum IntensityScale {
    /// Leica's −2048…2047.
    Leica,
    /// 0…1.
    Unit,
    /// As is.
    Raw,
}

impl IntensityScale {
    fn from_range(min: f64, max: f64) -> IntensityScale {
        if min < 0.0 {
            IntensityScale::Leica
        } else if max <= 1.0 {
            IntensityScale::Unit
        } else {
            IntensityScale::Raw
        }
    }

    fn apply(self, v: f64) -> u16 {
        let v = match self {
            IntensityScale::Leica => (v + 2048.0) * 16.0,
            IntensityScale::Unit => v * 65535.0,
            IntensityScale::Raw => v,
        };
        v.round().clamp(0.0, 65535.0) as u16
    }
}

/// The longest line of a text cloud: a point with a few hundred columns fits; a line beyond is
/// not a record (and the columns of a 100 MB one would take gigabytes to sniff).
pub(crate) const MAX_LINE: usize = 1 << 16;

/// The error of a line over [`MAX_LINE`].
pub(crate) fn long_line(path: &Path, line: u64, len: usize) -> Error {
    Error::malformed(
        path,
        format!(
            "line {line} is {len} bytes long; a point record is at most {} KiB: not a point cloud, or its line ends are missing",
            MAX_LINE >> 10
        ),
    )
}

fn lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    let mut pos = 0;
    std::iter::from_fn(move || {
        if pos >= bytes.len() {
            return None;
        }
        let start = pos;
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |e| pos + e);
        pos = end + 1;
        let line = &bytes[start..end];
        Some((start, line.strip_suffix(b"\r").unwrap_or(line)))
    })
}

/// What the first lines of a text cloud show: where its points start, its header line and the
/// values of up to [`SNIFF_LINES`] data lines.
struct Sniff {
    /// Byte offset and line index of the first data line.
    data_start: Option<(usize, u64)>,
    /// PTS: where the first count line is (the decoder checks every scan against its count).
    count_start: Option<(usize, u64)>,
    /// The header line's names, lower case, without a leading `//` or `#`.
    header: Option<Vec<String>>,
    /// Each sniffed data line's values and the decimals of each.
    rows: Vec<(Vec<f64>, Vec<u8>)>,
}

impl Sniff {
    /// Reads the first lines of `bytes`; `pts` skips count lines.
    fn read(bytes: &[u8], pts: bool, path: &Path) -> Result<Sniff> {
        // A UTF-8 byte order mark (Windows exports) is not part of the first line.
        let body = if bytes.starts_with(b"\xEF\xBB\xBF") {
            3
        } else {
            0
        };
        let mut sniff = Sniff {
            data_start: None,
            count_start: None,
            header: None,
            rows: Vec::new(),
        };
        for (n, (start, line)) in lines(&bytes[body..]).enumerate() {
            if is_comment(line) {
                continue;
            }
            if pts && is_count_line(line) {
                if sniff.data_start.is_none() && sniff.count_start.is_none() {
                    sniff.count_start = Some((body + start, n as u64));
                }
                continue;
            }
            if line.len() > MAX_LINE {
                return Err(long_line(path, n as u64 + 1, line.len()));
            }
            sniff.take(body + start, n, line, path)?;
            if sniff.rows.len() >= SNIFF_LINES {
                break;
            }
        }
        Ok(sniff)
    }

    /// Takes line `n` (0-based), which starts at byte `start` and is neither a comment nor a
    /// count line: a data line, the header line before the first, or an error.
    fn take(&mut self, start: usize, n: usize, line: &[u8], path: &Path) -> Result<()> {
        let toks: Vec<&[u8]> = tokens(line).collect();
        let nums: Option<Vec<f64>> = toks.iter().map(|t| parse_number(t)).collect();
        match nums {
            Some(v) if v.len() >= 3 => {
                if self.data_start.is_none() {
                    self.data_start = Some((start, n as u64));
                }
                let decimals = toks.iter().map(|t| decimals_of(t)).collect();
                self.rows.push((v, decimals));
            }
            _ if self.data_start.is_none() && self.header.is_none() => {
                self.header = Some(header_names(&toks));
            }
            _ => return Err(not_a_point(path, n, line)),
        }
        Ok(())
    }

    /// Where the decoder starts, byte and line: PTS's first count line, else the first data line.
    fn start(&self, path: &Path) -> Result<(usize, u64)> {
        let data = self
            .data_start
            .ok_or_else(|| Error::NoPoints { path: path.into() })?;
        Ok(self.count_start.unwrap_or(data))
    }

    /// The fewest values on a sniffed line.
    fn min_cols(&self) -> usize {
        self.rows.iter().map(|r| r.0.len()).min().unwrap_or(3)
    }

    /// How the intensity column's sniffed range maps to 16 bits.
    fn intensity_scale(&self, cols: &Layout) -> IntensityScale {
        let (imin, imax) = cols.intensity.map_or((0.0, 0.0), |k| {
            self.rows
                .iter()
                .filter_map(|r| r.0.get(k).copied())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                })
        });
        IntensityScale::from_range(imin, imax)
    }

    /// 16-bit colour when a sniffed colour value is above 255, else 8-bit; none without colour.
    fn rgb_bits(&self, cols: &Layout) -> Option<u8> {
        let max_colour = cols
            .rgb
            .map(|c| {
                self.rows
                    .iter()
                    .flat_map(|r| c.iter().filter_map(|&k| r.0.get(k).copied()))
                    .fold(0.0, f64::max)
            })
            .unwrap_or(0.0);
        cols.rgb.map(|_| if max_colour > 255.0 { 16 } else { 8 })
    }

    /// The most decimals of a sniffed coordinate.
    fn decimals(&self, cols: &Layout) -> u8 {
        self.rows
            .iter()
            .flat_map(|r| cols.xyz.iter().filter_map(|&k| r.1.get(k).copied()))
            .max()
            .unwrap_or(0)
    }

    /// The origin from a typical row of the sniffed lines, so that no stray row decides it.
    fn origin(&self, cols: &Layout) -> [f64; 3] {
        let first = super::median_point(
            self.rows
                .iter()
                .map(|r| cols.xyz.map(|k| r.0.get(k).copied().unwrap_or(f64::NAN))),
        );
        first.map_or([0.0; 3], super::origin_near)
    }
}

/// A header line's tokens as column names.
fn header_names(toks: &[&[u8]]) -> Vec<String> {
    toks.iter()
        .map(|t| {
            String::from_utf8_lossy(t)
                .trim_start_matches(['/', '#'])
                .to_lowercase()
        })
        .collect()
}

/// The error of line `n` (0-based) that is neither a point nor the header.
fn not_a_point(path: &Path, n: usize, line: &[u8]) -> Error {
    Error::malformed(
        path,
        format!(
            "line {}: expected at least three numbers (x y z), found '{}'",
            n + 1,
            String::from_utf8_lossy(line)
                .chars()
                .take(60)
                .collect::<String>()
        ),
    )
}

/// The properties a text cloud reports: its header's names (XYZ), else those of its columns.
fn properties(header: Option<Vec<String>>, pts: bool, cols: &Layout) -> Vec<String> {
    match header {
        Some(h) if h.len() >= 3 && !pts => h,
        _ => {
            let mut p: Vec<String> = ["x", "y", "z"].map(String::from).into();
            if cols.intensity.is_some() {
                p.push("intensity".into());
            }
            if cols.rgb.is_some() {
                p.extend(["red", "green", "blue"].map(String::from));
            }
            p
        }
    }
}

impl XyzSource {
    /// Looks at the first lines: header, columns, colour depth, decimals. With `pts`, the file
    /// is Leica PTS: count lines are skipped and the fourth column is intensity.
    pub fn open(map: Arc<Map>, pts: bool) -> Result<XyzSource> {
        let path = map.path().to_path_buf();
        let file_bytes = map.bytes().len() as u64;
        let sniff = Sniff::read(map.bytes(), pts, &path)?;
        let (data_start, data_line) = sniff.start(&path)?;
        let min_cols = sniff.min_cols();
        let cols = if pts {
            Layout::pts(min_cols)
        } else {
            Layout::from_header(sniff.header.as_deref(), min_cols)
        };
        let schema = Schema {
            rgb_bits: sniff.rgb_bits(&cols),
            intensity: cols.intensity.is_some(),
            classification: false,
            coords: CoordKind::Text {
                decimals: sniff.decimals(&cols),
            },
        };
        let (intensity_scale, origin) = (sniff.intensity_scale(&cols), sniff.origin(&cols));
        let meta = Meta {
            path,
            format: if pts { Format::Pts } else { Format::Xyz },
            version: String::new(),
            declared_points: None,
            properties: properties(sniff.header, pts, &cols),
            schema,
            origin,
            file_bytes,
            las_point_format: None,
            warnings: Vec::new(),
            srs: None,
            las_header: None,
            scale: None,
        };
        Ok(XyzSource {
            map,
            meta,
            data_start,
            data_line,
            cols,
            pts,
            intensity_scale,
        })
    }

    fn path(&self) -> &Path {
        self.map.path()
    }
}

impl Source for XyzSource {
    fn meta(&self) -> &Meta {
        &self.meta
    }

    fn access(&self, columns: Columns) -> Result<Access<'_>> {
        let mut cols = self.cols;
        if !columns.rgb {
            cols.rgb = None;
        }
        if !columns.intensity {
            cols.intensity = None;
        }
        Ok(Access::Sequential(Box::new(move || {
            Ok(Box::new(XyzDecoder {
                src: self,
                pos: self.data_start,
                line: self.data_line,
                done: 0,
                released: 0,
                cols,
                block: None,
            }) as _)
        })))
    }
}

struct XyzDecoder<'a> {
    src: &'a XyzSource,
    pos: usize,
    line: u64,
    done: u64,
    released: usize,
    cols: Layout,
    /// PTS: the current scan's count line (its number and line) and the points seen since.
    block: Option<(u64, u64, u64)>,
}

impl XyzDecoder<'_> {
    /// Checks that the scan that ends here (at the end of the file with `at_eof`) held as many
    /// points as its count line declared.
    fn end_block(&self, at_eof: bool) -> Result<()> {
        match self.block {
            Some((declared, at, seen)) if seen < declared => Err(if at_eof {
                Error::Truncated {
                    path: self.src.path().into(),
                    what: "points (PTS count line)",
                    expected: declared,
                    actual: seen,
                }
            } else {
                Error::malformed(
                    self.src.path(),
                    format!("the PTS count line {at} declares {declared} points but its scan holds {seen}"),
                )
            }),
            _ => Ok(()),
        }
    }
}

impl SequentialDecoder for XyzDecoder<'_> {
    fn next_chunk(&mut self, n: usize, chunk: &mut PointChunk) -> Result<bool> {
        let bytes = self.src.map.bytes();
        let eight_bit = self.src.meta.schema.rgb_bits == Some(8);
        let o = chunk.origin;
        chunk.first_record = self.done;
        while (chunk.records as usize) < n && self.pos < bytes.len() {
            let rest = &bytes[self.pos..];
            let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
            self.pos += (end + 1).min(rest.len());
            self.line += 1;
            let line = &rest[..end];
            if line.len() > MAX_LINE {
                return Err(long_line(&self.src.meta.path, self.line, line.len()));
            }
            let line = line.strip_suffix(b"\r").unwrap_or(line);
            if is_comment(line) {
                continue;
            }
            if self.src.pts && is_count_line(line) {
                self.end_block(false)?;
                let declared = String::from_utf8_lossy(line.trim_ascii())
                    .parse()
                    .unwrap_or(u64::MAX);
                self.block = Some((declared, self.line, 0));
                continue;
            }
            if let Some((declared, at, seen)) = &mut self.block {
                *seen += 1;
                if *seen > *declared {
                    return Err(Error::malformed(
                        self.src.path(),
                        format!("line {}: the PTS count line {at} declares {declared} points but more follow", self.line),
                    ));
                }
            }
            let need = self.cols.needed();
            let mut toks: [&[u8]; 16] = [&[]; 16];
            let mut got = 0;
            for t in tokens(line).take(need.min(16)) {
                toks[got] = t;
                got += 1;
            }
            if got < need {
                return Err(Error::malformed(
                    self.src.path(),
                    format!("line {}: {got} values, expected at least {need}", self.line),
                ));
            }
            let value = |k: usize| {
                parse_number(toks[k]).ok_or_else(|| {
                    Error::malformed(
                        self.src.path(),
                        format!(
                            "line {}: '{}' is not a number",
                            self.line,
                            String::from_utf8_lossy(toks[k])
                        ),
                    )
                })
            };
            let [x, y, z] = self.cols.xyz;
            chunk.x.push((value(x)? - o[0]) as f32);
            chunk.y.push((value(y)? - o[1]) as f32);
            chunk.z.push((value(z)? - o[2]) as f32);
            if let Some([r, g, b]) = self.cols.rgb {
                let c = |x: f64| {
                    if eight_bit {
                        (x.clamp(0.0, 255.0) as u16) * 257
                    } else {
                        x.clamp(0.0, 65535.0) as u16
                    }
                };
                chunk.rgb.push([c(value(r)?), c(value(g)?), c(value(b)?)]);
            }
            if let Some(i) = self.cols.intensity {
                chunk
                    .intensity
                    .push(self.src.intensity_scale.apply(value(i)?));
            }
            chunk.records += 1;
            self.done += 1;
        }
        if self.pos >= bytes.len() && self.src.pts {
            // The last scan ends with the file: a shorter one means a truncated file.
            self.end_block(true)?;
        }
        if self.pos >= self.released + RELEASE_STEP {
            self.src.map.release(self.released, self.pos);
            self.released = self.pos;
        }
        Ok(chunk.records > 0)
    }
}

//! XYZ text: one point per line, `x y z [r g b ...]`, separated by spaces, tabs or commas, with an
//! optional header line (the "Point XYZ" export of Pix4D, CloudCompare's ASCII export). Lines
//! starting with `#` or `//` are comments; blank lines are skipped. Colour is read from columns
//! 4–6 when every data line has at least six columns; it is 8-bit unless a value above 255 occurs
//! in the first lines.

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
}

/// Which columns hold x, y, z and colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layout {
    xyz: [usize; 3],
    rgb: Option<[usize; 3]>,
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
            },
            _ => Layout {
                xyz: [0, 1, 2],
                rgb: (min_cols >= 6).then_some([3, 4, 5]),
            },
        }
    }

    /// Tokens a line must have.
    fn needed(&self) -> usize {
        let m = self
            .xyz
            .iter()
            .chain(self.rgb.iter().flatten())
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

fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|&b| b == b' ' || b == b'\t' || b == b',' || b == b';')
        .filter(|t| !t.is_empty())
}

fn is_comment(line: &[u8]) -> bool {
    let t = line.trim_ascii_start();
    t.is_empty() || t.starts_with(b"#") || t.starts_with(b"//")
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

impl XyzSource {
    /// Looks at the first lines: header, columns, colour depth, decimals.
    pub fn open(map: Arc<Map>) -> Result<XyzSource> {
        let path = map.path().to_path_buf();
        let bytes = map.bytes();
        // A UTF-8 byte order mark (Windows exports) is not part of the first line.
        let body = if bytes.starts_with(b"\xEF\xBB\xBF") {
            3
        } else {
            0
        };
        let mut data_start = None;
        let mut data_line = 0;
        let mut header: Option<Vec<String>> = None;
        let mut rows: Vec<(Vec<f64>, Vec<u8>)> = Vec::new();
        for (n, (start, line)) in lines(&bytes[body..]).enumerate() {
            if is_comment(line) {
                continue;
            }
            let toks: Vec<&[u8]> = tokens(line).collect();
            let nums: Option<Vec<f64>> = toks.iter().map(|t| parse_number(t)).collect();
            match nums {
                Some(v) if v.len() >= 3 => {
                    if data_start.is_none() {
                        data_start = Some(body + start);
                        data_line = n as u64;
                    }
                    let decimals = toks.iter().map(|t| decimals_of(t)).collect();
                    rows.push((v, decimals));
                }
                _ if data_start.is_none() && header.is_none() => {
                    header = Some(
                        toks.iter()
                            .map(|t| {
                                String::from_utf8_lossy(t)
                                    .trim_start_matches(['/', '#'])
                                    .to_lowercase()
                            })
                            .collect(),
                    );
                }
                _ => {
                    return Err(Error::malformed(
                        &path,
                        format!(
                            "line {}: expected at least three numbers (x y z), found '{}'",
                            n + 1,
                            String::from_utf8_lossy(line)
                                .chars()
                                .take(60)
                                .collect::<String>()
                        ),
                    ))
                }
            }
            if rows.len() >= SNIFF_LINES {
                break;
            }
        }
        let data_start = data_start.ok_or_else(|| Error::NoPoints { path: path.clone() })?;
        let min_cols = rows.iter().map(|r| r.0.len()).min().unwrap_or(3);
        let cols = Layout::from_header(header.as_deref(), min_cols);
        let max_colour = cols
            .rgb
            .map(|c| {
                rows.iter()
                    .flat_map(|r| c.iter().filter_map(|&k| r.0.get(k).copied()))
                    .fold(0.0, f64::max)
            })
            .unwrap_or(0.0);
        let decimals = rows
            .iter()
            .flat_map(|r| cols.xyz.iter().filter_map(|&k| r.1.get(k).copied()))
            .max()
            .unwrap_or(0);
        let first = rows
            .iter()
            .filter_map(|r| {
                let p = cols.xyz.map(|k| r.0.get(k).copied().unwrap_or(f64::NAN));
                p.iter().all(|v| v.is_finite()).then_some(p)
            })
            .next();
        let properties = match header {
            Some(h) if h.len() >= 3 => h,
            _ => {
                let mut p: Vec<String> = ["x", "y", "z"].map(String::from).into();
                if cols.rgb.is_some() {
                    p.extend(["red", "green", "blue"].map(String::from));
                }
                p
            }
        };
        let meta = Meta {
            path,
            format: Format::Xyz,
            version: String::new(),
            declared_points: None,
            properties,
            schema: Schema {
                rgb_bits: cols.rgb.map(|_| if max_colour > 255.0 { 16 } else { 8 }),
                intensity: false,
                classification: false,
                coords: CoordKind::Text { decimals },
            },
            origin: first.map_or([0.0; 3], super::origin_near),
            file_bytes: bytes.len() as u64,
            las_point_format: None,
            warnings: Vec::new(),
            srs: None,
            las_header: None,
        };
        Ok(XyzSource {
            map,
            meta,
            data_start,
            data_line,
            cols,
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
        Ok(Access::Sequential(Box::new(move || {
            Ok(Box::new(XyzDecoder {
                src: self,
                pos: self.data_start,
                line: self.data_line,
                done: 0,
                released: 0,
                cols,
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
            let line = line.strip_suffix(b"\r").unwrap_or(line);
            if is_comment(line) {
                continue;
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
            chunk.records += 1;
            self.done += 1;
        }
        if self.pos >= self.released + RELEASE_STEP {
            self.src.map.release(self.released, self.pos);
            self.released = self.pos;
        }
        Ok(chunk.records > 0)
    }
}

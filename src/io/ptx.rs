//! Leica PTX: one or more scans, each a ten-line header then its grid of points.
//!
//! ```text
//! 1041                      columns
//! 1017                      rows
//! tx ty tz                  scanner position  ┐ (registered frame; informative, not applied:
//! a11 a12 a13               scanner axes      │  the matrix below carries the same pose)
//! a21 a22 a23                                 │
//! a31 a32 a33                                 ┘
//! m11 m12 m13 0             4×4 transform, row vector convention:
//! m21 m22 m23 0             [x' y' z' 1] = [x y z 1] · M
//! m31 m32 m33 0
//! m41 m42 m43 1             (the last row is the translation)
//! x y z intensity [r g b]   columns × rows lines; "0 0 0 …" marks a cell with no return
//! ```
//!
//! Every point is transformed into the registered frame; cells with no return are skipped.
//! Intensity (0…1) becomes 16 bits (× 65535); colour is 8-bit.

use std::sync::Arc;

use super::mmap::{Map, RELEASE_STEP};
use super::ply::parse_number;
use super::{Access, Format, Meta, SequentialDecoder, Source};
use crate::cloud::{Columns, CoordKind, PointChunk, Schema};
use crate::error::{Error, Result};

/// An opened PTX file.
#[derive(Debug)]
pub struct PtxSource {
    map: Arc<Map>,
    meta: Meta,
    /// Tokens per point line (4 with intensity, 7 with colour too; 3 without either).
    columns: usize,
}

/// Reads lines from a byte offset, counting them.
struct Lines<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: u64,
}

impl<'a> Lines<'a> {
    fn next_line(&mut self) -> Option<&'a [u8]> {
        loop {
            if self.pos >= self.bytes.len() {
                return None;
            }
            let rest = &self.bytes[self.pos..];
            let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
            self.pos += (end + 1).min(rest.len());
            self.line += 1;
            let l = rest[..end].strip_suffix(b"\r").unwrap_or(&rest[..end]);
            if !l.trim_ascii().is_empty() {
                return Some(l);
            }
        }
    }
}

/// One scan's header.
#[derive(Debug, Clone, Copy)]
struct ScanHeader {
    points: u64,
    m: [[f64; 4]; 4],
}

impl ScanHeader {
    fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let m = &self.m;
        [0, 1, 2].map(|j| p[0] * m[0][j] + p[1] * m[1][j] + p[2] * m[2][j] + m[3][j])
    }
}

/// Parses `n` numbers from a line of the header (`what` names it in an error).
fn numbers<const N: usize>(
    path: &std::path::Path,
    lines: &mut Lines,
    what: &str,
) -> Result<[f64; N]> {
    let line = lines.next_line().ok_or_else(|| {
        Error::malformed(
            path,
            format!(
                "PTX header ends before its {what} (line {})",
                lines.line + 1
            ),
        )
    })?;
    let vals: Option<Vec<f64>> = super::xyz::tokens(line).take(N).map(parse_number).collect();
    match vals {
        Some(v) if v.len() >= N && v.iter().all(|x| x.is_finite()) => {
            Ok(std::array::from_fn(|k| v[k]))
        }
        _ => Err(Error::malformed(
            path,
            format!(
                "PTX line {}: expected {N} numbers ({what}), found '{}'",
                lines.line,
                String::from_utf8_lossy(line)
                    .chars()
                    .take(60)
                    .collect::<String>()
            ),
        )),
    }
}

/// Reads a scan header; `None` at the end of the file.
fn read_header(path: &std::path::Path, lines: &mut Lines) -> Result<Option<ScanHeader>> {
    let start = (lines.pos, lines.line);
    if lines.next_line().is_none() {
        return Ok(None);
    }
    (lines.pos, lines.line) = start;
    let count = |lines: &mut Lines, what: &str| -> Result<u64> {
        let v = numbers::<1>(path, lines, what)?[0];
        if v >= 0.0 && v.fract() == 0.0 && v < 1e12 {
            Ok(v as u64)
        } else {
            Err(Error::malformed(
                path,
                format!(
                    "PTX line {}: {what} must be a whole number, not {v}",
                    lines.line
                ),
            ))
        }
    };
    let cols = count(lines, "column count")?;
    let rows = count(lines, "row count")?;
    numbers::<3>(path, lines, "scanner position")?;
    for _ in 0..3 {
        numbers::<3>(path, lines, "scanner axis")?;
    }
    let mut m = [[0.0; 4]; 4];
    for row in &mut m {
        *row = numbers::<4>(path, lines, "transform row")?;
    }
    Ok(Some(ScanHeader {
        points: cols * rows,
        m,
    }))
}

impl PtxSource {
    /// Reads the first scan's header and first point line.
    pub fn open(map: Arc<Map>) -> Result<PtxSource> {
        let path = map.path().to_path_buf();
        let bytes = map.bytes();
        let mut lines = Lines {
            bytes,
            pos: 0,
            line: 0,
        };
        let header = read_header(&path, &mut lines)?
            .ok_or_else(|| Error::NoPoints { path: path.clone() })?;
        let first = lines.next_line().ok_or_else(|| Error::Truncated {
            path: path.clone(),
            what: "points",
            expected: header.points,
            actual: 0,
        })?;
        let columns = super::xyz::tokens(first).count();
        if columns < 3 {
            return Err(Error::malformed(
                &path,
                format!("PTX line {}: a point needs x y z", lines.line),
            ));
        }
        let p: Vec<f64> = super::xyz::tokens(first)
            .take(3)
            .filter_map(parse_number)
            .collect();
        let origin = if p.len() == 3 {
            super::origin_near(header.apply([p[0], p[1], p[2]]))
        } else {
            [0.0; 3]
        };
        let mut properties: Vec<String> = ["x", "y", "z"].map(String::from).into();
        if columns >= 4 {
            properties.push("intensity".into());
        }
        if columns >= 7 {
            properties.extend(["red", "green", "blue"].map(String::from));
        }
        let meta = Meta {
            path,
            format: Format::Ptx,
            version: String::new(),
            declared_points: None,
            properties,
            schema: Schema {
                rgb_bits: (columns >= 7).then_some(8),
                intensity: columns >= 4,
                classification: false,
                coords: CoordKind::F64,
            },
            origin,
            file_bytes: bytes.len() as u64,
            las_point_format: None,
            warnings: Vec::new(),
            srs: None,
            las_header: None,
            scale: None,
        };
        Ok(PtxSource { map, meta, columns })
    }
}

impl Source for PtxSource {
    fn meta(&self) -> &Meta {
        &self.meta
    }

    fn access(&self, columns: Columns) -> Result<Access<'_>> {
        Ok(Access::Sequential(Box::new(move || {
            Ok(Box::new(PtxDecoder {
                src: self,
                lines: Lines {
                    bytes: self.map.bytes(),
                    pos: 0,
                    line: 0,
                },
                scan: None,
                left: 0,
                done: 0,
                released: 0,
                rgb: columns.rgb && self.columns >= 7,
                intensity: columns.intensity && self.columns >= 4,
            }) as _)
        })))
    }
}

struct PtxDecoder<'a> {
    src: &'a PtxSource,
    lines: Lines<'a>,
    scan: Option<ScanHeader>,
    /// Points left in the current scan.
    left: u64,
    done: u64,
    released: usize,
    rgb: bool,
    intensity: bool,
}

impl SequentialDecoder for PtxDecoder<'_> {
    fn next_chunk(&mut self, n: usize, chunk: &mut PointChunk) -> Result<bool> {
        let path = self.src.meta.path.as_path();
        let o = chunk.origin;
        chunk.first_record = self.done;
        // Scans may differ in columns: a missing intensity or colour is 0.
        let want = if self.rgb {
            7
        } else if self.intensity {
            4
        } else {
            3
        };
        while (chunk.records as usize) < n {
            if self.left == 0 {
                match read_header(path, &mut self.lines)? {
                    Some(h) => {
                        self.left = h.points;
                        self.scan = Some(h);
                        continue;
                    }
                    None => break,
                }
            }
            let scan = self.scan.expect("invariant: a header precedes points");
            let Some(line) = self.lines.next_line() else {
                return Err(Error::Truncated {
                    path: path.into(),
                    what: "points",
                    expected: scan.points,
                    actual: scan.points - self.left,
                });
            };
            let mut v = [0.0f64; 7];
            let mut got = 0;
            for t in super::xyz::tokens(line).take(want) {
                v[got] = parse_number(t).ok_or_else(|| {
                    Error::malformed(
                        path,
                        format!(
                            "PTX line {}: '{}' is not a number",
                            self.lines.line,
                            String::from_utf8_lossy(t)
                        ),
                    )
                })?;
                got += 1;
            }
            if got < 3 {
                return Err(Error::malformed(
                    path,
                    format!(
                        "PTX line {}: {got} values, expected x y z (the scan's header declares {} points; is it lying?)",
                        self.lines.line, scan.points
                    ),
                ));
            }
            self.left -= 1;
            if v[0] == 0.0 && v[1] == 0.0 && v[2] == 0.0 {
                continue; // no return in this cell: not a point
            }
            self.done += 1;
            chunk.records += 1;
            let p = scan.apply([v[0], v[1], v[2]]);
            chunk.x.push((p[0] - o[0]) as f32);
            chunk.y.push((p[1] - o[1]) as f32);
            chunk.z.push((p[2] - o[2]) as f32);
            if self.intensity {
                chunk
                    .intensity
                    .push((v[3] * 65535.0).round().clamp(0.0, 65535.0) as u16);
            }
            if self.rgb {
                let c = |x: f64| (x.round().clamp(0.0, 255.0) as u16) * 257;
                chunk.rgb.push([c(v[4]), c(v[5]), c(v[6])]);
            }
        }
        if self.lines.pos >= self.released + RELEASE_STEP {
            self.src.map.release(self.released, self.lines.pos);
            self.released = self.lines.pos;
        }
        Ok(chunk.records > 0)
    }
}

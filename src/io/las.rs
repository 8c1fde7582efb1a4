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

use std::sync::Arc;

use las::{PointData, PointDataBuilder, Reader};

use super::mmap::{Map, MapCursor, RELEASE_STEP};
use super::{Access, Format, Meta, RangeDecoder, SequentialDecoder, Source};
use crate::cloud::{Columns, CoordKind, PointChunk, Schema};
use crate::error::{Error, Result};

/// Record layout of uncompressed point data.
#[derive(Debug, Clone, Copy)]
struct Records {
    start: usize,
    len: usize,
    rgb_at: Option<usize>,
    class_at: usize,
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
        let reader = Reader::new(MapCursor::new(map.clone()))
            .map_err(|e| Error::malformed(&path, format!("bad LAS header: {e}")))?;
        let header = reader.header();
        let fmt = *header.point_format();
        let t = header.transforms();
        let scale = [t.x.scale, t.y.scale, t.z.scale];
        let offset = [t.x.offset, t.y.offset, t.z.offset];
        let points = header.number_of_points();
        let b = header.bounds();
        let origin = if [b.min.x, b.min.y, b.min.z].iter().all(|v| v.is_finite()) {
            super::origin_near([b.min.x, b.min.y, b.min.z])
        } else {
            super::origin_near(offset)
        };
        let format_number = fmt.to_u8().unwrap_or(0);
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
        if fmt.extra_bytes > 0 {
            properties.push(format!("extra_bytes[{}]", fmt.extra_bytes));
        }
        let records = if fmt.is_compressed {
            None
        } else {
            let raw = las::raw::Header::read_from(map.bytes())
                .map_err(|e| Error::malformed(&path, format!("bad LAS header: {e}")))?;
            let len = usize::from(raw.point_data_record_length);
            if len < usize::from(fmt.len()) || len == 0 {
                return Err(Error::malformed(
                    &path,
                    format!("point record length {len} is shorter than point format {format_number} needs ({})", fmt.len()),
                ));
            }
            let start = raw.offset_to_point_data as usize;
            let available = (map.bytes().len().saturating_sub(start) / len) as u64;
            if available < points {
                return Err(Error::Truncated {
                    path,
                    what: "points",
                    expected: points,
                    actual: available,
                });
            }
            let base = if fmt.is_extended {
                30
            } else {
                20 + if fmt.has_gps_time { 8 } else { 0 }
            };
            Some(Records {
                start,
                len,
                rgb_at: fmt.has_color.then_some(base),
                class_at: if fmt.is_extended { 16 } else { 15 },
            })
        };
        let v = header.version();
        let meta = Meta {
            path,
            format: if fmt.is_compressed {
                Format::Laz
            } else {
                Format::Las
            },
            version: format!("{}.{}", v.major, v.minor),
            declared_points: Some(points),
            properties,
            schema: Schema {
                rgb_bits: fmt.has_color.then_some(16),
                intensity: true,
                classification: true,
                coords: CoordKind::Scaled { scale, offset },
            },
            origin,
            file_bytes: map.bytes().len() as u64,
            las_point_format: Some(format_number),
        };
        Ok(LasSource {
            map,
            meta,
            scale,
            offset,
            points,
            records,
        })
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
            Ok(Box::new(LazDecoder {
                src: self,
                reader,
                data,
                done: 0,
                columns,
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
        // `value = X * scale + offset`, relative to the origin: fold the origin into the offset.
        let rel = [0, 1, 2].map(|a| self.offset[a] - chunk.origin[a]);
        let s = self.scale;
        let per_step = (RELEASE_STEP / r.len).max(1);
        for (k, part) in all.chunks(per_step * r.len).enumerate() {
            for rec in part.chunks_exact(r.len) {
                let i = |o: usize| {
                    f64::from(i32::from_le_bytes(
                        rec[o..o + 4].try_into().expect("invariant: 4 bytes"),
                    ))
                };
                chunk.x.push((i(0) * s[0] + rel[0]) as f32);
                chunk.y.push((i(4) * s[1] + rel[1]) as f32);
                chunk.z.push((i(8) * s[2] + rel[2]) as f32);
            }
            let u16_at = |rec: &[u8], o: usize| u16::from_le_bytes([rec[o], rec[o + 1]]);
            if columns.intensity {
                chunk
                    .intensity
                    .extend(part.chunks_exact(r.len).map(|rec| u16_at(rec, 12)));
            }
            if columns.classification {
                let legacy = r.class_at == 15;
                chunk
                    .classification
                    .extend(part.chunks_exact(r.len).map(|rec| {
                        if legacy {
                            rec[15] & 0x1f
                        } else {
                            rec[16]
                        }
                    }));
            }
            if let (true, Some(at)) = (columns.rgb, r.rgb_at) {
                chunk.rgb.extend(
                    part.chunks_exact(r.len)
                        .map(|rec| [u16_at(rec, at), u16_at(rec, at + 2), u16_at(rec, at + 4)]),
                );
            }
            let off = lo + k * per_step * r.len;
            self.map.release(off, off + part.len());
        }
        Ok(())
    }
}

/// LAZ, decompressed by the `las` crate into a reused `PointData`.
struct LazDecoder<'a> {
    src: &'a LasSource,
    reader: Reader,
    data: PointData,
    done: u64,
    columns: Columns,
}

impl SequentialDecoder for LazDecoder<'_> {
    fn next_chunk(&mut self, n: usize, chunk: &mut PointChunk) -> Result<bool> {
        let want = (n as u64).min(self.src.points - self.done);
        if want == 0 {
            return Ok(false);
        }
        let got = self.reader.fill_points(want, &mut self.data).map_err(|e| {
            Error::malformed(
                &self.src.meta.path,
                format!("LAZ data after point {}: {e}", self.done),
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
        let o = chunk.origin;
        chunk.first_record = self.done;
        chunk.records = got;
        chunk.x.extend(self.data.x().map(|v| (v - o[0]) as f32));
        chunk.y.extend(self.data.y().map(|v| (v - o[1]) as f32));
        chunk.z.extend(self.data.z().map(|v| (v - o[2]) as f32));
        if self.columns.intensity {
            chunk.intensity.extend(self.data.intensity());
        }
        if self.columns.classification {
            chunk.classification.extend(self.data.classification());
        }
        if let (true, Some(rgb)) = (self.columns.rgb, self.data.rgb()) {
            chunk.rgb.extend(rgb.map(|(r, g, b)| [r, g, b]));
        }
        self.done += got;
        Ok(true)
    }
}

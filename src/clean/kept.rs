//! What the cleaning keeps for the stages after it, so that they never read the input again:
//! every candidate point (in the ROI, off the ground) in input order, exactly as decoded (x, y, z
//! relative to the source's origin, and its colour, intensity and class when asked for), and
//! which of them are the monument.
//!
//! ```text
//! record k = the k-th candidate of the stream: x y z (f32 LE) [r g b (u16)] [intensity] [class]
//! monument: one bit per record
//! ```
//!
//! The records live in memory, or in a temporary file (in the spill folder) when the cleaning's
//! tiles spill; the monument's points are read back in chunks, in input order, as the stream
//! would have delivered them.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::Path;

use crate::cloud::{Columns, PointChunk};
use crate::error::{Error, Result};
use crate::stream::PointSet;

/// Where the records are.
#[derive(Debug)]
enum Log {
    Memory(Vec<u8>),
    Disk {
        file: tempfile::NamedTempFile,
        writer: Option<BufWriter<File>>,
        /// Removes the file on SIGINT and SIGTERM too (the signal thread runs no drops).
        _cleanup: crate::io::guard::Cleanup,
    },
}

/// The candidate points, in input order, and the monument among them.
#[derive(Debug)]
pub struct Kept {
    path: std::path::PathBuf,
    origin: [f64; 3],
    columns: Columns,
    rec: usize,
    log: Log,
    len: u64,
    monument: Vec<u64>,
    monument_points: u64,
    /// The monument at other cluster distances: (distance, one bit per record, points).
    variants: Vec<(f64, Vec<u64>, u64)>,
}

/// One bit per record, set for `marked`: the bits and how many were set.
fn bits_of(len: u64, mut marked: impl FnMut(&mut dyn FnMut(u64))) -> (Vec<u64>, u64) {
    let mut bits = vec![0u64; len.div_ceil(64) as usize];
    let mut n = 0u64;
    marked(&mut |k| {
        let w = &mut bits[(k / 64) as usize];
        let m = 1u64 << (k % 64);
        if *w & m == 0 {
            *w |= m;
            n += 1;
        }
    });
    (bits, n)
}

fn is_set(bits: &[u64], k: u64) -> bool {
    bits.get((k / 64) as usize)
        .is_some_and(|w| w & (1 << (k % 64)) != 0)
}

/// The points of a `Kept` marked by one set of bits: the monument, or the monument at another
/// cluster distance.
pub struct Marked<'a> {
    kept: &'a Kept,
    bits: &'a [u64],
}

impl PointSet for Marked<'_> {
    fn path(&self) -> &Path {
        &self.kept.path
    }

    fn decodes_input(&self) -> bool {
        false
    }

    fn for_each(&self, f: &mut dyn FnMut(&PointChunk) -> Result<()>) -> Result<u64> {
        self.kept
            .for_each_marked(self.bits, crate::stream::DEFAULT_CHUNK_POINTS, f)
    }
}

fn record_len(c: Columns) -> usize {
    12 + 6 * usize::from(c.rgb) + 2 * usize::from(c.intensity) + usize::from(c.classification)
}

impl Kept {
    /// An empty log for points of the source at `path` with `origin`, holding `columns` beside
    /// x, y, z; in memory (reserving `expected` records), or in a file in `spill` when given.
    pub fn new(
        path: &Path,
        origin: [f64; 3],
        columns: Columns,
        expected: usize,
        spill: Option<&Path>,
    ) -> Result<Kept> {
        let columns = Columns {
            las_records: false,
            ..columns
        };
        let rec = record_len(columns);
        let log = match spill {
            None => Log::Memory(Vec::with_capacity(expected.saturating_mul(rec))),
            Some(dir) => {
                // Named as a part, so that the next run into the folder removes it after a
                // kill -9, as this one removes those it finds.
                crate::io::guard::sweep_parts(dir);
                let file = tempfile::Builder::new()
                    .prefix(&format!("{}kept-", crate::io::guard::PART_PREFIX))
                    .suffix(crate::io::guard::PART_SUFFIX)
                    .tempfile_in(dir)
                    .map_err(|e| Error::io(dir, e))?;
                crate::io::guard::hold_part(file.as_file());
                let w = file.reopen().map_err(|e| Error::io(file.path(), e))?;
                Log::Disk {
                    _cleanup: crate::io::guard::Cleanup::file(file.path()),
                    file,
                    writer: Some(BufWriter::with_capacity(1 << 16, w)),
                }
            }
        };
        Ok(Kept {
            path: path.to_path_buf(),
            origin,
            columns,
            rec,
            log,
            len: 0,
            monument: Vec::new(),
            monument_points: 0,
            variants: Vec::new(),
        })
    }

    /// Bytes held in memory per record (0 when the records are on disk).
    pub fn memory_per_record(columns: Columns) -> usize {
        record_len(columns)
    }

    /// Appends point `i` of `c` (the next candidate in input order).
    pub fn push(&mut self, c: &PointChunk, i: usize) -> Result<()> {
        let mut b = [0u8; 21];
        b[0..4].copy_from_slice(&c.x[i].to_le_bytes());
        b[4..8].copy_from_slice(&c.y[i].to_le_bytes());
        b[8..12].copy_from_slice(&c.z[i].to_le_bytes());
        let mut n = 12;
        if self.columns.rgb {
            let v = c.rgb.get(i).copied().unwrap_or_default();
            for (a, ch) in v.iter().enumerate() {
                b[n + 2 * a..n + 2 * a + 2].copy_from_slice(&ch.to_le_bytes());
            }
            n += 6;
        }
        if self.columns.intensity {
            let v = c.intensity.get(i).copied().unwrap_or_default();
            b[n..n + 2].copy_from_slice(&v.to_le_bytes());
            n += 2;
        }
        if self.columns.classification {
            b[n] = c.classification.get(i).copied().unwrap_or_default();
            n += 1;
        }
        self.len += 1;
        match &mut self.log {
            Log::Memory(v) => v.extend_from_slice(&b[..n]),
            Log::Disk { file, writer, .. } => writer
                .as_mut()
                .expect("invariant: records are pushed before the log is finished")
                .write_all(&b[..n])
                .map_err(|e| Error::io(file.path(), e))?,
        }
        Ok(())
    }

    /// Records held (the candidates).
    pub fn len(&self) -> u64 {
        self.len
    }

    /// True without records.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether the records are on disk.
    pub fn spilled(&self) -> bool {
        matches!(self.log, Log::Disk { .. })
    }

    /// Marks the monument: `is_monument(k)` for every record k.
    pub fn set_monument(&mut self, is_monument: impl FnMut(&mut dyn FnMut(u64))) -> Result<()> {
        let (bits, n) = bits_of(self.len, is_monument);
        self.monument = bits;
        self.monument_points = n;
        if let Log::Disk { file, writer, .. } = &mut self.log {
            if let Some(mut w) = writer.take() {
                w.flush().map_err(|e| Error::io(file.path(), e))?;
            }
        }
        Ok(())
    }

    /// Points of the monument.
    pub fn monument_points(&self) -> u64 {
        self.monument_points
    }

    /// Records the monument found at cluster distance `distance`: `marked(k)` for its records.
    pub fn add_variant(&mut self, distance: f64, marked: impl FnMut(&mut dyn FnMut(u64))) {
        let (bits, n) = bits_of(self.len, marked);
        self.variants.push((distance, bits, n));
    }

    /// The monuments at other cluster distances: (distance, its points, whether it is the
    /// monument's very points).
    pub fn variants(&self) -> impl Iterator<Item = (f64, Marked<'_>, bool)> + '_ {
        self.variants.iter().map(|(d, bits, n)| {
            (
                *d,
                Marked { kept: self, bits },
                *n == self.monument_points && *bits == self.monument,
            )
        })
    }

    /// The columns the records carry beside x, y, z.
    pub fn columns(&self) -> Columns {
        self.columns
    }

    /// Decodes records `first..first + bytes.len() / rec` into `out` (those set in `bits`).
    fn decode(&self, bits: &[u64], bytes: &[u8], first: u64, out: &mut PointChunk) {
        let f = |b: &[u8], i: usize| f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        let h = |b: &[u8], i: usize| u16::from_le_bytes([b[i], b[i + 1]]);
        for (j, r) in bytes.chunks_exact(self.rec).enumerate() {
            if !is_set(bits, first + j as u64) {
                continue;
            }
            out.x.push(f(r, 0));
            out.y.push(f(r, 4));
            out.z.push(f(r, 8));
            let mut n = 12;
            if self.columns.rgb {
                out.rgb.push([h(r, n), h(r, n + 2), h(r, n + 4)]);
                n += 6;
            }
            if self.columns.intensity {
                out.intensity.push(h(r, n));
                n += 2;
            }
            if self.columns.classification {
                out.classification.push(r[n]);
            }
        }
    }

    /// The monument's points in input order, in chunks of about `chunk_points` records read.
    pub fn for_each_monument_chunk(
        &self,
        chunk_points: usize,
        f: &mut dyn FnMut(&PointChunk) -> Result<()>,
    ) -> Result<u64> {
        self.for_each_marked(&self.monument, chunk_points, f)
    }

    /// The points set in `bits`, in input order, in chunks of about `chunk_points` records read.
    fn for_each_marked(
        &self,
        bits: &[u64],
        chunk_points: usize,
        f: &mut dyn FnMut(&PointChunk) -> Result<()>,
    ) -> Result<u64> {
        let per = chunk_points.max(1);
        let mut chunk = PointChunk {
            origin: self.origin,
            ..PointChunk::default()
        };
        let mut seen = 0u64;
        let mut emit = |bytes: &[u8], first: u64, chunk: &mut PointChunk| -> Result<()> {
            chunk.clear();
            self.decode(bits, bytes, first, chunk);
            chunk.records = chunk.len() as u64;
            if !chunk.is_empty() {
                seen += chunk.len() as u64;
                f(chunk)?;
                chunk.seq += 1;
            }
            Ok(())
        };
        match &self.log {
            Log::Memory(v) => {
                for (c, bytes) in v.chunks(per * self.rec).enumerate() {
                    emit(bytes, (c * per) as u64, &mut chunk)?;
                }
            }
            Log::Disk { file, .. } => {
                let mut r = file.reopen().map_err(|e| Error::io(file.path(), e))?;
                r.seek(SeekFrom::Start(0))
                    .map_err(|e| Error::io(file.path(), e))?;
                let mut r = BufReader::with_capacity(1 << 16, r);
                let mut buf = vec![0u8; per * self.rec];
                let mut first = 0u64;
                while first < self.len {
                    let n = ((self.len - first) as usize).min(per);
                    r.read_exact(&mut buf[..n * self.rec])
                        .map_err(|e| Error::io(file.path(), e))?;
                    emit(&buf[..n * self.rec], first, &mut chunk)?;
                    first += n as u64;
                }
            }
        }
        Ok(seen)
    }
}

impl PointSet for Kept {
    fn path(&self) -> &Path {
        &self.path
    }

    fn decodes_input(&self) -> bool {
        false
    }

    fn for_each(&self, f: &mut dyn FnMut(&PointChunk) -> Result<()>) -> Result<u64> {
        self.for_each_monument_chunk(crate::stream::DEFAULT_CHUNK_POINTS, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chunk() -> PointChunk {
        let mut c = PointChunk {
            origin: [1024.0, 2048.0, 0.0],
            ..PointChunk::default()
        };
        for i in 0..1000 {
            c.x.push(i as f32 * 0.25);
            c.y.push(-(i as f32));
            c.z.push(0.5 + i as f32);
            c.rgb.push([i as u16, 2 * i as u16, 3]);
            c.classification.push((i % 7) as u8);
        }
        c
    }

    #[test]
    fn monument_points_come_back_in_order_from_memory_and_disk() {
        let c = chunk();
        let cols = Columns {
            rgb: true,
            intensity: false,
            classification: true,
            las_records: false,
        };
        let dir = tempfile::tempdir().unwrap();
        for spill in [None, Some(dir.path())] {
            let mut k = Kept::new(Path::new("x.ply"), c.origin, cols, 10, spill).unwrap();
            for i in 0..c.len() {
                k.push(&c, i).unwrap();
            }
            assert_eq!(k.spilled(), spill.is_some());
            k.set_monument(|mark| (0..1000).filter(|i| i % 3 == 1).for_each(mark))
                .unwrap();
            assert_eq!(k.monument_points(), 333);
            let mut got = PointChunk::default();
            let mut chunks = 0;
            let n = k
                .for_each_monument_chunk(64, &mut |ch| {
                    assert_eq!(ch.origin, c.origin);
                    got.x.extend(&ch.x);
                    got.y.extend(&ch.y);
                    got.z.extend(&ch.z);
                    got.rgb.extend(&ch.rgb);
                    got.classification.extend(&ch.classification);
                    chunks += 1;
                    Ok(())
                })
                .unwrap();
            assert_eq!(n, 333);
            assert!(chunks > 1);
            let want: Vec<usize> = (0..1000).filter(|i| i % 3 == 1).collect();
            assert_eq!(got.x, want.iter().map(|&i| c.x[i]).collect::<Vec<_>>());
            assert_eq!(got.z, want.iter().map(|&i| c.z[i]).collect::<Vec<_>>());
            assert_eq!(got.rgb, want.iter().map(|&i| c.rgb[i]).collect::<Vec<_>>());
            assert_eq!(
                got.classification,
                want.iter()
                    .map(|&i| c.classification[i])
                    .collect::<Vec<_>>()
            );
        }
    }
}

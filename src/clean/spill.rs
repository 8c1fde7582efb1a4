//! The points pass 1 decoded, kept on disk for pass 2, so that an input whose decode is
//! expensive is decoded once: pass 2 (the ROI test, the ground and the candidates) reads them
//! back instead of decoding the file again.
//!
//! ```text
//! per chunk of the stream, in stream order:
//!   n (u32 LE)
//!   x[n] y[n] z[n]          f32 LE, relative to the source's origin, exactly as decoded
//!   [r g b][n]              u16 LE ×3, when the columns carry colour
//!   intensity[n]            u16 LE, when asked for
//!   classification[n]       u8, when asked for
//! ```
//!
//! Which inputs: those the stream decodes front to back ([`Access::Sequential`]: LAZ and COPC,
//! E57, the text formats, ASCII PLY). Each of them decodes on one thread and costs far more per
//! point than writing and reading 12–21 bytes; binary PLY and uncompressed LAS decode any range
//! from the mapped file on every thread, at memory speed, so reading them again is cheaper than
//! a spill (docs/performance.md).
//!
//! The file is `.zedi-spill-*.part` in the folder the cleaning spills to (`zedi run`: its
//! `--out`), locked while live and registered with [`Cleanup`]: it goes when dropped (also on an
//! error), on SIGINT and SIGTERM, and a run killed with SIGKILL leaves it to the next writer's
//! sweep of that folder. Memory: one chunk's bytes while writing, and one chunk's bytes and its
//! decoded chunk while reading; nothing grows with the points.
//!
//! A spill that cannot be written (a full disk) is not an error: the spill is dropped, its file
//! removed, and pass 2 decodes the input again, as it did before; the caller warns.

use std::fs::File;
use std::io::{BufReader, Read, Write};
use std::path::{Path, PathBuf};

use crate::cloud::{Columns, PointChunk};
use crate::error::{Error, Result};
use crate::io::guard::{self, Cleanup};
use crate::io::{Access, Source};

/// The prefix of a spill's file name, after [`guard::PART_PREFIX`].
const NAME: &str = "spill-";

/// Bytes of one point in the spill with `columns`: what docs/formats.md quotes.
pub fn bytes_per_point(columns: Columns) -> usize {
    12 + 6 * usize::from(columns.rgb)
        + 2 * usize::from(columns.intensity)
        + usize::from(columns.classification)
}

/// True when pass 2 should read a spill of `source` rather than decode it again: its decode
/// runs front to back on one thread.
pub fn worth_it(source: &dyn Source) -> bool {
    matches!(source.access(Columns::XYZ), Ok(Access::Sequential(_)))
}

/// The warning when a spill in `dir` could not be made or written: the run goes on, decoding
/// the input a second time.
pub fn lost(dir: &Path, e: &Error) -> String {
    let why = match e {
        Error::Io { source, .. } => source.to_string(),
        e => e.to_string(),
    };
    format!(
        "{}: cannot spill the decoded points ({why}); the input is decoded a second time",
        dir.display()
    )
}

/// A spill being written (pass 1) or read (pass 2).
#[derive(Debug)]
pub struct Spill {
    file: File,
    path: PathBuf,
    columns: Columns,
    origin: [f64; 3],
    /// One chunk's bytes, reused.
    buf: Vec<u8>,
    points: u64,
    /// Removes the file on drop and on a stop signal.
    _cleanup: Cleanup,
}

impl Spill {
    /// A new, empty spill in `dir` for points relative to `origin` carrying `columns` (colour,
    /// intensity and class as asked; LAS records never).
    pub fn create(dir: &Path, columns: Columns, origin: [f64; 3]) -> Result<Spill> {
        guard::sweep_parts(dir);
        let tmp = tempfile::Builder::new()
            .prefix(&format!("{}{NAME}", guard::PART_PREFIX))
            .suffix(guard::PART_SUFFIX)
            .tempfile_in(dir)
            .map_err(|e| Error::io(dir, e))?;
        // The file is ours from here: `_cleanup` removes it, not `tempfile`.
        let (file, path) = tmp.keep().map_err(|e| Error::io(dir, e.error))?;
        let cleanup = Cleanup::file(&path);
        guard::hold_part(&file);
        Ok(Spill {
            file,
            path,
            columns: Columns {
                las_records: false,
                ..columns
            },
            origin,
            buf: Vec::new(),
            points: 0,
            _cleanup: cleanup,
        })
    }

    /// The file's path (for messages).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The columns each point carries beside x, y, z.
    pub fn columns(&self) -> Columns {
        self.columns
    }

    /// Points written.
    pub fn points(&self) -> u64 {
        self.points
    }

    /// Appends the points of `c`, in one write of its bytes.
    pub fn push(&mut self, c: &PointChunk) -> Result<()> {
        let n = c.len();
        let len =
            u32::try_from(n).map_err(|_| Error::Invalid("a chunk over 2^32 points".into()))?;
        self.buf.clear();
        self.buf
            .reserve_exact(4 + n * bytes_per_point(self.columns));
        self.buf.extend_from_slice(&len.to_le_bytes());
        encode(c, self.columns, &mut self.buf);
        self.file
            .write_all(&self.buf)
            .map_err(|e| Error::io(&self.path, e))?;
        self.points += n as u64;
        Ok(())
    }

    /// Hands the points back to `f` chunk by chunk, in the order they were pushed, as the stream
    /// delivered them (the same origin, the same f32 values, the same columns).
    pub fn for_each(&mut self, f: &mut dyn FnMut(&PointChunk) -> Result<()>) -> Result<u64> {
        let err = |e| Error::io(&self.path, e);
        self.file.flush().map_err(err)?;
        let mut r = BufReader::with_capacity(1 << 16, File::open(&self.path).map_err(err)?);
        let mut chunk = PointChunk {
            origin: self.origin,
            ..PointChunk::default()
        };
        let (mut read, mut head) = (0u64, [0u8; 4]);
        while read < self.points {
            r.read_exact(&mut head).map_err(err)?;
            let n = u32::from_le_bytes(head) as usize;
            self.buf.resize(n * bytes_per_point(self.columns), 0);
            r.read_exact(&mut self.buf).map_err(err)?;
            chunk.clear();
            decode(&self.buf, n, self.columns, &mut chunk);
            chunk.first_record = read;
            chunk.records = n as u64;
            f(&chunk)?;
            chunk.seq += 1;
            read += n as u64;
        }
        Ok(read)
    }
}

/// Appends the columns of `c` to `out`, column after column.
fn encode(c: &PointChunk, columns: Columns, out: &mut Vec<u8>) {
    for v in [&c.x, &c.y, &c.z] {
        out.extend(v.iter().flat_map(|a| a.to_le_bytes()));
    }
    // A column the source lacks is absent from the chunk: its zeros are what the stream's
    // consumers read for it (`Kept::push` takes a missing value as 0).
    let n = c.len();
    if columns.rgb {
        let rgb = (0..n).map(|i| c.rgb.get(i).copied().unwrap_or_default());
        out.extend(rgb.flat_map(|p| p.map(u16::to_le_bytes)).flatten());
    }
    if columns.intensity {
        let v = (0..n).map(|i| c.intensity.get(i).copied().unwrap_or_default());
        out.extend(v.flat_map(u16::to_le_bytes));
    }
    if columns.classification {
        out.extend((0..n).map(|i| c.classification.get(i).copied().unwrap_or_default()));
    }
}

fn f32s(b: &[u8]) -> impl Iterator<Item = f32> + '_ {
    b.chunks_exact(4)
        .map(|q| f32::from_le_bytes([q[0], q[1], q[2], q[3]]))
}

fn u16s(b: &[u8]) -> impl Iterator<Item = u16> + '_ {
    b.chunks_exact(2).map(|q| u16::from_le_bytes([q[0], q[1]]))
}

/// Decodes `n` points of `columns` from `b` (as [`encode`] wrote them) into `out`.
fn decode(b: &[u8], n: usize, columns: Columns, out: &mut PointChunk) {
    let (xyz, mut rest) = b.split_at(12 * n);
    for (k, v) in [&mut out.x, &mut out.y, &mut out.z].into_iter().enumerate() {
        v.extend(f32s(&xyz[4 * n * k..4 * n * (k + 1)]));
    }
    if columns.rgb {
        let (rgb, r) = rest.split_at(6 * n);
        let mut c = u16s(rgb);
        out.rgb
            .extend((0..n).map(|_| [0; 3].map(|_| c.next().unwrap_or_default())));
        rest = r;
    }
    if columns.intensity {
        let (v, r) = rest.split_at(2 * n);
        out.intensity.extend(u16s(v));
        rest = r;
    }
    if columns.classification {
        out.classification.extend_from_slice(&rest[..n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chunk(n: usize, with: bool) -> PointChunk {
        let mut c = PointChunk {
            origin: [1024.0, 2048.0, 0.0],
            ..PointChunk::default()
        };
        for i in 0..n {
            c.x.push(i as f32 * 0.25 + 1e-3);
            c.y.push(-(i as f32) / 3.0);
            c.z.push(f32::from_bits(0x3f80_0000 + i as u32));
            if with {
                c.rgb.push([i as u16, 2 * i as u16, u16::MAX - i as u16]);
                c.intensity.push(7 * i as u16);
                c.classification.push((i % 9) as u8);
            }
        }
        c
    }

    /// Every column comes back bit for bit, in order, in the chunks it went in, and the file is
    /// removed when the spill is dropped.
    #[test]
    fn points_come_back_as_they_went_in() {
        let dir = tempfile::tempdir().unwrap();
        for (columns, with) in [(Columns::XYZ, false), (Columns::ALL, true)] {
            let chunks = [chunk(1000, with), chunk(0, with), chunk(37, with)];
            let mut s = Spill::create(dir.path(), columns, chunks[0].origin).unwrap();
            chunks.iter().try_for_each(|c| s.push(c)).unwrap();
            let name = s.path().file_name().unwrap().to_str().unwrap().to_string();
            assert!(
                name.starts_with(".zedi-spill-") && name.ends_with(".part"),
                "{name}"
            );
            let mut got = Vec::new();
            let n = s
                .for_each(&mut |c| {
                    got.push(c.clone());
                    Ok(())
                })
                .unwrap();
            assert_eq!(n, 1037);
            assert_eq!(got.len(), 3);
            for (g, w) in got.iter().zip(&chunks) {
                assert_eq!((&g.x, &g.y, &g.z), (&w.x, &w.y, &w.z));
                assert_eq!((&g.rgb, &g.intensity), (&w.rgb, &w.intensity));
                assert_eq!((&g.classification, g.origin), (&w.classification, w.origin));
            }
            let path = s.path().to_path_buf();
            drop(s);
            assert!(!path.exists());
        }
    }

    /// A full disk is an error naming the spill's file, which is then removed.
    #[test]
    fn a_write_that_fails_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Spill::create(dir.path(), Columns::XYZ, [0.0; 3]).unwrap();
        s.file = File::options().write(true).open("/dev/full").unwrap();
        let e = s.push(&chunk(10, false)).unwrap_err().to_string();
        assert!(e.contains(".zedi-spill-"), "{e}");
        drop(s);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}

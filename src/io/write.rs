//! Writers: binary little-endian PLY, LAS, LAZ and XYZ text, fed chunk by chunk.
//!
//! Every writer writes into a temporary file beside the target and renames it over the target only
//! when `finish` succeeds, so an error or a crash never leaves a half-written output (the
//! temporary file is removed when the writer is dropped unfinished).

use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use tempfile::NamedTempFile;

mod las;

use super::srs::Srs;
use super::{guard, Meta};
use crate::cloud::{CoordKind, PointChunk};
use crate::error::{Error, Result};

/// Output formats, chosen from the output file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutFormat {
    /// Binary little-endian PLY.
    Ply,
    /// LAS (the source's version and point format unless told otherwise).
    Las,
    /// LAZ (compressed LAS).
    Laz,
    /// Text, one `x y z [r g b]` line per point.
    Xyz,
}

impl OutFormat {
    /// The format for a file name: `.ply`, `.las`, `.laz`, `.xyz`/`.txt`/`.pts`/`.csv`.
    pub fn from_path(path: &Path) -> Option<OutFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "ply" => OutFormat::Ply,
            "las" => OutFormat::Las,
            "laz" => OutFormat::Laz,
            "xyz" | "txt" | "pts" | "csv" => OutFormat::Xyz,
            _ => return None,
        })
    }
}

/// Coordinate type of PLY output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyCoords {
    /// 32-bit floats: half the size, but absolute georeferenced coordinates lose precision
    /// (spacing 0.06 m at x ≈ 690 000).
    Float,
    /// 64-bit floats.
    Double,
}

/// Choices for writers; `None` means "decide from the source".
#[derive(Debug, Clone, Default)]
pub struct WriteOptions {
    /// PLY coordinate type (default: float if the source stores floats, else double).
    pub ply_coords: Option<PlyCoords>,
    /// LAS scale (default: the source's LAS scale, else 0.001).
    pub las_scale: Option<f64>,
    /// LAS version (major, minor) (default: the source's, else 1.2; raised when the point format
    /// needs it).
    pub las_version: Option<(u8, u8)>,
    /// LAS point format (default: the source's, else 2 with colour, 0 without; lowered to the
    /// nearest one the version holds).
    pub point_format: Option<u8>,
    /// The CRS to record when the source declares none (`zedi synth`: EPSG:32646).
    pub srs: Option<Srs>,
}

/// A destination for points.
pub trait PointWriter {
    /// Appends a chunk.
    fn write(&mut self, chunk: &PointChunk) -> Result<()>;
    /// What the output could not hold or had to add, one line each, gathered since the last
    /// call (take them after the last `write`, before `finish`).
    fn warnings(&mut self) -> Vec<String> {
        Vec::new()
    }
    /// Completes the file and moves it into place; returns the number of points written.
    fn finish(self: Box<Self>) -> Result<u64>;
}

/// Creates a writer for `path`, in `format`, for points from a source described by `src`.
pub fn create(
    path: &Path,
    format: OutFormat,
    src: &Meta,
    opts: &WriteOptions,
) -> Result<Box<dyn PointWriter>> {
    let out = Output::new(path)?;
    let rgb_bits = src.schema.rgb_bits;
    Ok(match format {
        OutFormat::Ply => {
            let coords = opts.ply_coords.unwrap_or(match src.schema.coords {
                CoordKind::F32 => PlyCoords::Float,
                _ => PlyCoords::Double,
            });
            Box::new(PlyWriter::new(
                out,
                PlyLayout {
                    coords,
                    rgb_bits,
                    intensity: src.schema.intensity,
                    classification: src.schema.classification,
                },
            )?)
        }
        OutFormat::Las | OutFormat::Laz => Box::new(las::LasWriter::new(
            out,
            format == OutFormat::Laz,
            src,
            opts,
        )?),
        OutFormat::Xyz => {
            let decimals = match src.schema.coords {
                CoordKind::Text { decimals } => Some(usize::from(decimals)),
                CoordKind::Scaled { scale, .. } => {
                    Some(decimals_for_scale(scale[0].min(scale[1]).min(scale[2])))
                }
                CoordKind::F64 => Some(6),
                CoordKind::F32 => None,
            };
            Box::new(XyzWriter {
                w: out.buffered()?,
                out,
                decimals,
                rgb_bits,
                n: 0,
                line: String::new(),
            })
        }
    })
}

fn decimals_for_scale(scale: f64) -> usize {
    if scale > 0.0 && scale < 1.0 {
        (-scale.log10()).ceil().clamp(0.0, 12.0) as usize
    } else {
        0
    }
}

/// Writes `bytes` to `path` through a temporary file beside it, renamed into place when complete.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let out = Output::new(path)?;
    let mut w = out.buffered()?;
    w.write_all(bytes)
        .and_then(|()| w.flush())
        .map_err(|e| out.err(e))?;
    drop(w);
    out.commit()
}

/// A temporary file beside the target, renamed over it on `commit`.
struct Output {
    target: PathBuf,
    tmp: NamedTempFile,
    /// Removes the temporary file on SIGINT/SIGTERM too.
    part: guard::Cleanup,
}

impl Output {
    fn new(target: &Path) -> Result<Output> {
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if target.is_dir() {
            return Err(Error::output(target, "is a directory"));
        }
        guard::check_output(target)?;
        guard::sweep_parts(dir);
        let mut builder = tempfile::Builder::new();
        builder
            .prefix(guard::PART_PREFIX)
            .suffix(guard::PART_SUFFIX);
        // A temporary file is private (0600) by default; the output should get the permissions
        // of the file it replaces, or those of any new file (0666 less the umask).
        #[cfg(unix)]
        let perms = {
            use std::os::unix::fs::PermissionsExt;
            std::fs::metadata(target)
                .map(|m| m.permissions())
                .unwrap_or_else(|_| std::fs::Permissions::from_mode(0o666))
        };
        #[cfg(unix)]
        builder.permissions(perms);
        let tmp = builder.tempfile_in(dir).map_err(|e| Error::io(target, e))?;
        guard::hold_part(tmp.as_file());
        Ok(Output {
            target: target.into(),
            part: guard::Cleanup::file(tmp.path()),
            tmp,
        })
    }

    fn buffered(&self) -> Result<BufWriter<File>> {
        let f = self.tmp.as_file().try_clone().map_err(|e| self.err(e))?;
        Ok(BufWriter::with_capacity(1 << 20, f))
    }

    fn err(&self, e: std::io::Error) -> Error {
        Error::io(&self.target, e)
    }

    fn commit(self) -> Result<()> {
        self.tmp
            .as_file()
            .sync_all()
            .map_err(|e| Error::io(&self.target, e))?;
        let target = self.target;
        self.tmp
            .persist(&target)
            .map_err(|e| Error::io(&target, e.error))?;
        self.part.keep();
        Ok(())
    }
}

/// The row layout of zedi's binary little-endian PLY: x, y, z, then colour, intensity and
/// classification when present. Public for writers that append rows themselves (the survey's
/// spill files); [`create`] is the usual way to write PLY.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlyLayout {
    /// Coordinate type.
    pub coords: PlyCoords,
    /// Colour bit depth (8 or 16), if any.
    pub rgb_bits: Option<u8>,
    /// An intensity column.
    pub intensity: bool,
    /// A classification column.
    pub classification: bool,
}

impl PlyLayout {
    /// The header for `n` vertices; with `pad_to`, padded to that many bytes by a comment.
    ///
    /// The vertex count is often not known until the end, so a writer writes `header(0, None)`
    /// first (it reserves room for a 20-digit count) and rewrites it in place with
    /// `header(n, Some(first_len))`, which has exactly the first one's length.
    pub fn header(&self, n: u64, pad_to: Option<usize>) -> String {
        let t = match self.coords {
            PlyCoords::Float => "float",
            PlyCoords::Double => "double",
        };
        let mut h = format!(
            "ply\nformat binary_little_endian 1.0\ncomment written by zedi {}\n",
            env!("CARGO_PKG_VERSION")
        );
        let mut body =
            format!("element vertex {n}\nproperty {t} x\nproperty {t} y\nproperty {t} z\n");
        if let Some(bits) = self.rgb_bits {
            let c = if bits == 8 { "uchar" } else { "ushort" };
            for name in ["red", "green", "blue"] {
                body.push_str(&format!("property {c} {name}\n"));
            }
        }
        if self.intensity {
            body.push_str("property ushort intensity\n");
        }
        if self.classification {
            body.push_str("property uchar classification\n");
        }
        body.push_str("end_header\n");
        // The reserved comment is long enough for a 20-digit count.
        let pad = match pad_to {
            Some(total) => total - h.len() - body.len() - "comment \n".len(),
            None => 20,
        };
        h.push_str(&format!("comment {}\n", " ".repeat(pad)));
        h + &body
    }

    /// Appends point `i` of `c` as one row; a column the chunk lacks is written as 0.
    pub fn encode(&self, c: &PointChunk, i: usize, buf: &mut Vec<u8>) {
        let p = c.absolute(i);
        match self.coords {
            PlyCoords::Float => p
                .iter()
                .for_each(|v| buf.extend_from_slice(&(*v as f32).to_le_bytes())),
            PlyCoords::Double => p
                .iter()
                .for_each(|v| buf.extend_from_slice(&v.to_le_bytes())),
        }
        if let Some(bits) = self.rgb_bits {
            let rgb = c.rgb.get(i).copied().unwrap_or([0; 3]);
            for v in rgb {
                if bits == 8 {
                    buf.push((v / 257) as u8);
                } else {
                    buf.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        if self.intensity {
            buf.extend_from_slice(&c.intensity.get(i).copied().unwrap_or(0).to_le_bytes());
        }
        if self.classification {
            buf.push(c.classification.get(i).copied().unwrap_or(0));
        }
    }
}

/// Binary little-endian PLY. The vertex count is not known until the end (non-finite points are
/// dropped on the way), so the header reserves room for it and is rewritten in place, padded with
/// a comment line to exactly its first length.
struct PlyWriter {
    out: Output,
    w: BufWriter<File>,
    layout: PlyLayout,
    header_len: usize,
    n: u64,
    buf: Vec<u8>,
}

impl PlyWriter {
    fn new(out: Output, layout: PlyLayout) -> Result<Self> {
        let mut w = out.buffered()?;
        let header = layout.header(0, None);
        w.write_all(header.as_bytes()).map_err(|e| out.err(e))?;
        w.flush().map_err(|e| out.err(e))?;
        Ok(PlyWriter {
            w,
            out,
            layout,
            header_len: header.len(),
            n: 0,
            buf: Vec::new(),
        })
    }
}

impl PointWriter for PlyWriter {
    fn write(&mut self, c: &PointChunk) -> Result<()> {
        self.buf.clear();
        for i in 0..c.len() {
            self.layout.encode(c, i, &mut self.buf);
        }
        self.w.write_all(&self.buf).map_err(|e| self.out.err(e))?;
        self.n += c.len() as u64;
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<u64> {
        let header = self.layout.header(self.n, Some(self.header_len));
        debug_assert_eq!(header.len(), self.header_len);
        let w = &mut self.w;
        let r = w
            .flush()
            .and_then(|()| w.seek(SeekFrom::Start(0)))
            .and_then(|_| w.write_all(header.as_bytes()))
            .and_then(|()| w.flush());
        r.map_err(|e| self.out.err(e))?;
        let n = self.n;
        drop(self.w);
        self.out.commit()?;
        Ok(n)
    }
}

/// Text, `x y z [r g b]`.
struct XyzWriter {
    out: Output,
    w: BufWriter<File>,
    /// Decimals to print; `None` prints the shortest text that reads back as the same f32.
    decimals: Option<usize>,
    rgb_bits: Option<u8>,
    n: u64,
    line: String,
}

impl PointWriter for XyzWriter {
    fn write(&mut self, c: &PointChunk) -> Result<()> {
        use std::fmt::Write as _;
        for i in 0..c.len() {
            self.line.clear();
            let p = c.absolute(i);
            for (k, v) in p.iter().enumerate() {
                let sep = if k == 0 { "" } else { " " };
                let _ = match self.decimals {
                    Some(d) => write!(self.line, "{sep}{v:.d$}"),
                    None => write!(self.line, "{sep}{}", *v as f32),
                };
            }
            if let (Some(bits), Some(rgb)) = (self.rgb_bits, c.rgb.get(i)) {
                for v in rgb {
                    let _ = write!(self.line, " {}", if bits == 8 { v / 257 } else { *v });
                }
            }
            self.line.push('\n');
            self.w
                .write_all(self.line.as_bytes())
                .map_err(|e| self.out.err(e))?;
        }
        self.n += c.len() as u64;
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<u64> {
        let XyzWriter { out, w, n, .. } = *self;
        w.into_inner().map_err(|e| out.err(e.into_error()))?;
        out.commit()?;
        Ok(n)
    }
}

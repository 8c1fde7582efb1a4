//! The one pass over the mosaics: every point is sent to the spill file of each site whose area
//! holds it, so that each site can then be measured from its own small file.
//!
//! ```text
//! mosaic 1 ─┐                      ┌─ site grid: cell → candidate sites (by bounding box)
//! mosaic 2 ─┼─ stream (chunks) ────┤  exact test: circle or polygon
//!   …       ─┘                      └─ per-site buffer ── full? append to DIR/.spill/<n>.ply
//! ```
//!
//! Memory: one buffer per routed site, each at most `budget / sites` bytes (clamped to
//! 64 KiB–4 MiB), so the buffers stay within the budget or 64 KiB per site, whichever is larger;
//! no file stays open between flushes, so any number of sites works within the open-file limit.
//! A spill file is binary PLY in [`PlyLayout`], with the header's vertex count reserved and
//! written when the pass is complete; overlapping areas each get a copy of the shared points.

use std::fs::OpenOptions;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use super::catalog::{union, Area};
use crate::cloud::{Columns, CoordKind, PointChunk};
use crate::error::{Error, Result};
use crate::io::copc::{self, Region};
use crate::io::write::{PlyCoords, PlyLayout};
use crate::io::Source;
use crate::stream::{for_each_chunk, progress, StreamOptions};

/// Most cells of the site grid along one axis: bounds its memory for catalogs spread wide.
const MAX_GRID_SIDE: f64 = 1024.0;

/// A uniform grid over the sites' bounding boxes: each cell lists the sites whose box meets it.
/// The cell side is the largest site box, so a site is listed in at most four cells when the
/// sites are close together, and it grows when they are spread wider than `MAX_GRID_SIDE` cells.
#[derive(Debug)]
pub struct SiteGrid {
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
    areas: Vec<Area>,
    boxes: Vec<[f64; 4]>,
}

impl SiteGrid {
    /// The grid of `areas` (indices into it are the site numbers).
    pub fn new(areas: Vec<Area>) -> SiteGrid {
        let boxes: Vec<[f64; 4]> = areas.iter().map(Area::bbox).collect();
        let all = union(boxes.iter().copied());
        if boxes.is_empty() {
            return SiteGrid {
                origin: [0.0; 2],
                cell: 1.0,
                nx: 0,
                ny: 0,
                cells: Vec::new(),
                areas,
                boxes,
            };
        }
        let widest = boxes
            .iter()
            .map(|b| (b[2] - b[0]).max(b[3] - b[1]))
            .fold(0.0, f64::max);
        let span = (all[2] - all[0]).max(all[3] - all[1]);
        let cell = widest.max(span / MAX_GRID_SIDE).max(1e-9);
        let side = |lo: f64, hi: f64| (((hi - lo) / cell).floor() as usize + 1).max(1);
        let (nx, ny) = (side(all[0], all[2]), side(all[1], all[3]));
        let mut cells = vec![Vec::new(); nx * ny];
        for (s, b) in boxes.iter().enumerate() {
            let ix = |v: f64| (((v - all[0]) / cell).floor() as usize).min(nx - 1);
            let iy = |v: f64| (((v - all[1]) / cell).floor() as usize).min(ny - 1);
            for y in iy(b[1])..=iy(b[3]) {
                for x in ix(b[0])..=ix(b[2]) {
                    cells[y * nx + x].push(s as u32);
                }
            }
        }
        SiteGrid {
            origin: [all[0], all[1]],
            cell,
            nx,
            ny,
            cells,
            areas,
            boxes,
        }
    }

    /// Calls `f` with every site whose area holds (x, y).
    #[inline]
    pub fn for_sites_at(&self, x: f64, y: f64, mut f: impl FnMut(usize)) {
        let fx = (x - self.origin[0]) / self.cell;
        let fy = (y - self.origin[1]) / self.cell;
        // Also rejects NaN.
        if !(fx >= 0.0 && fy >= 0.0 && fx < self.nx as f64 && fy < self.ny as f64) {
            return;
        }
        for &s in &self.cells[fy as usize * self.nx + fx as usize] {
            let (s, b) = (s as usize, &self.boxes[s as usize]);
            if x >= b[0] && x <= b[2] && y >= b[1] && y <= b[3] && self.areas[s].contains(x, y) {
                f(s);
            }
        }
    }
}

/// What the pass produced.
#[derive(Debug)]
pub struct Routed {
    /// Per site: its spill file and the points in it (`None`: no point fell inside).
    pub files: Vec<Option<(PathBuf, u64)>>,
    /// Per mosaic: the bounding box `[xmin, ymin, xmax, ymax]` of its points (`None`: empty).
    pub bounds: Vec<Option<[f64; 4]>>,
    /// Points read, over all mosaics.
    pub points_read: u64,
    /// Points decoded, over all mosaics: more than read when a COPC mosaic's nodes that meet
    /// the sites also hold points beyond them, fewer than the mosaics hold when its other nodes
    /// were skipped.
    pub points_decoded: u64,
}

/// Streams each of `mosaics` once and writes, for each of `areas`, the points inside it to a
/// spill file in `dir`, keeping at most about `budget` bytes of buffers.
pub fn route(
    mosaics: &[Box<dyn Source>],
    areas: &[Area],
    dir: &Path,
    opts: &StreamOptions,
    budget: usize,
) -> Result<Routed> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let grid = SiteGrid::new(areas.to_vec());
    let cap = (budget / areas.len().max(1)).clamp(64 << 10, 4 << 20);
    let mut spill = Spill {
        layout: layout_for(mosaics),
        files: (0..areas.len())
            .map(|s| SpillFile {
                path: dir.join(format!("{s}.ply")),
                buf: Vec::new(),
                n: 0,
                header_len: None,
            })
            .collect(),
        cap,
    };
    let mut opts = opts.clone();
    opts.columns = Columns::ALL;
    let mut bounds = Vec::with_capacity(mosaics.len());
    let mut points_read = 0;
    let mut points_decoded = 0;
    // A COPC mosaic is read within the sites' bounding box: only the nodes meeting it. When
    // they hold most of its points, the full read is faster (it decompresses on every thread,
    // the nodes are decompressed one after the other) and routes the same points.
    let region = (!areas.is_empty()).then(|| Region::xy(union(areas.iter().map(Area::bbox))));
    for m in mosaics {
        let name = m.meta().path.file_name().map(|f| f.to_string_lossy());
        progress::reading(&format!("routing {}", name.unwrap_or_default()));
        let bounded = match region {
            Some(r) => copc::within(m.as_ref(), r)?.filter(|b| {
                let s = b.selection();
                s.points < s.of_points / 4 * 3
            }),
            None => None,
        };
        let src: &dyn Source = match &bounded {
            Some(b) => b,
            None => m.as_ref(),
        };
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        let summary = for_each_chunk(src, &opts, |c| {
            extend_bounds(&mut b, c);
            let mut failed = Ok(());
            for i in 0..c.len() {
                let x = c.origin[0] + f64::from(c.x[i]);
                let y = c.origin[1] + f64::from(c.y[i]);
                grid.for_sites_at(x, y, |s| {
                    if failed.is_ok() {
                        failed = spill.push(s, c, i);
                    }
                });
            }
            failed
        })?;
        points_read += summary.points;
        points_decoded += bounded
            .as_ref()
            .map_or(summary.records, |b| b.decoded_points());
        // A bounded read saw the sites' part only: the mosaic's extent is its header's.
        if let (Some(_), Some(h)) = (&bounded, &m.meta().las_header) {
            let hb = h.bounds();
            b = [hb.min.x, hb.min.y, hb.max.x, hb.max.y];
        }
        // A box state.json can hold and read back (an empty mosaic, a header's NaN: none).
        bounds.push(super::state::valid_box(&b).then_some(b));
    }
    Ok(Routed {
        files: spill.finish()?,
        bounds,
        points_read,
        points_decoded,
    })
}

/// One layout holding every mosaic's columns: double coordinates unless all store floats, the
/// deepest colour, intensity and classification if any mosaic has them.
fn layout_for(mosaics: &[Box<dyn Source>]) -> PlyLayout {
    let schemas = || mosaics.iter().map(|m| &m.meta().schema);
    PlyLayout {
        coords: if schemas().all(|s| s.coords == CoordKind::F32) {
            PlyCoords::Float
        } else {
            PlyCoords::Double
        },
        rgb_bits: schemas().filter_map(|s| s.rgb_bits).max(),
        intensity: schemas().any(|s| s.intensity),
        classification: schemas().any(|s| s.classification),
    }
}

/// Grows `b` by the x, y extent of a chunk.
fn extend_bounds(b: &mut [f64; 4], c: &PointChunk) {
    let (mut lx, mut ly, mut hx, mut hy) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    for (x, y) in c.x.iter().zip(&c.y) {
        lx = lx.min(*x);
        hx = hx.max(*x);
        ly = ly.min(*y);
        hy = hy.max(*y);
    }
    if lx <= hx {
        b[0] = b[0].min(c.origin[0] + f64::from(lx));
        b[1] = b[1].min(c.origin[1] + f64::from(ly));
        b[2] = b[2].max(c.origin[0] + f64::from(hx));
        b[3] = b[3].max(c.origin[1] + f64::from(hy));
    }
}

/// The spill files of one pass.
struct Spill {
    layout: PlyLayout,
    files: Vec<SpillFile>,
    cap: usize,
}

struct SpillFile {
    path: PathBuf,
    buf: Vec<u8>,
    n: u64,
    /// Length of the reserved header, once the file exists.
    header_len: Option<usize>,
}

impl Spill {
    fn push(&mut self, site: usize, c: &PointChunk, i: usize) -> Result<()> {
        let f = &mut self.files[site];
        self.layout.encode(c, i, &mut f.buf);
        f.n += 1;
        if f.buf.len() >= self.cap {
            f.flush(&self.layout)?;
        }
        Ok(())
    }

    /// Flushes every buffer and writes each file's vertex count into its header.
    fn finish(mut self) -> Result<Vec<Option<(PathBuf, u64)>>> {
        let layout = self.layout;
        self.files
            .iter_mut()
            .map(|f| {
                if f.n == 0 {
                    return Ok(None);
                }
                f.flush(&layout)?;
                let len = f
                    .header_len
                    .expect("invariant: a flushed file has a header");
                let header = layout.header(f.n, Some(len));
                let mut file = OpenOptions::new()
                    .write(true)
                    .open(&f.path)
                    .map_err(|e| Error::io(&f.path, e))?;
                file.seek(SeekFrom::Start(0))
                    .and_then(|_| file.write_all(header.as_bytes()))
                    .map_err(|e| Error::io(&f.path, e))?;
                Ok(Some((f.path.clone(), f.n)))
            })
            .collect()
    }
}

impl SpillFile {
    /// Appends the buffer to the file, creating it with a reserved header the first time.
    fn flush(&mut self, layout: &PlyLayout) -> Result<()> {
        let err = |e| Error::io(&self.path, e);
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)
            .map_err(err)?;
        if self.header_len.is_none() {
            let header = layout.header(0, None);
            file.set_len(0).map_err(err)?;
            file.write_all(header.as_bytes()).map_err(err)?;
            self.header_len = Some(header.len());
        }
        file.write_all(&self.buf).map_err(err)?;
        self.buf.clear();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The grid finds exactly the sites a brute-force test over all areas finds.
    #[test]
    fn grid_agrees_with_brute_force() {
        let areas = vec![
            Area::Circle {
                center: [0.0, 0.0],
                radius_m: 10.0,
            },
            Area::Circle {
                center: [15.0, 0.0],
                radius_m: 8.0,
            },
            Area::Polygon {
                roi: vec![[100.0, 100.0], [140.0, 100.0], [120.0, 130.0]],
            },
            Area::Circle {
                center: [5000.0, -3000.0],
                radius_m: 1.0,
            },
        ];
        let grid = SiteGrid::new(areas.clone());
        let mut s = 0x1234_5678_9abc_def0u64;
        for _ in 0..20_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let x = (s % 20_000) as f64 / 100.0 - 20.0;
            let y = ((s >> 20) % 16_000) as f64 / 100.0 - 20.0;
            let mut got = Vec::new();
            grid.for_sites_at(x, y, |k| got.push(k));
            let want: Vec<usize> = (0..areas.len())
                .filter(|&k| areas[k].contains(x, y))
                .collect();
            assert_eq!(got, want, "at ({x}, {y})");
        }
        let mut got = Vec::new();
        grid.for_sites_at(5000.5, -3000.0, |k| got.push(k));
        assert_eq!(got, vec![3]);
    }
}

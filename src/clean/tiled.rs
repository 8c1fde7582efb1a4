//! Neighbourhood work on tiles: the candidate points are sorted into square tiles, kept in memory
//! or spilled to one file per tile in a temporary folder; each tile is processed with a halo of
//! its neighbours' points wide enough that every answer is the one the whole cloud would give,
//! a bounded number of tiles at a time.
//!
//! ```text
//!   ┌─────────┬─────────┐     a tile's core (its own points) plus, from the tiles around
//!   │      ┌──┼──────┐  │     it, the points within h of the core: the halo
//!   │      │  │ core │  │
//!   ├──────┼──┼──────┼──┤     - clusters and radius counts at distance d: h = d is exact by
//!   │      └──┼──────┘  │       construction;
//!   └─────────┴─────────┘     - k nearest neighbours: exact when the k-th distance ≤ the
//!                               point's distance to the core's edge + h; the few points that
//!                               fail (outliers far from everything) are searched again over
//!                               every tile whose core lies within their k-th distance, one
//!                               tile's core at a time, and the k nearest of the union kept.
//! ```
//!
//! Points are named by their position in tile order (tile by tile, input order within a tile),
//! the same whether the tiles live in memory or on disk, so both give identical answers.
//!
//! On disk each tile also has four strips: its points within the strip width of each side, in
//! tile order. A halo within that width is read from the neighbours' strips facing the tile
//! (about a sixth of a tile each here) instead of from the eight neighbours whole: reading and
//! decoding them was a tenth of the run's CPU on a 25 M-point scene.

use std::borrow::Cow;
use std::fs::{File, OpenOptions};
use std::io::{BufReader, Read, Write};
use std::path::PathBuf;

use rayon::prelude::*;

use crate::cluster::UnionFind;
use crate::error::{Error, Result};
use crate::filter::mean_of_nearest;
use crate::index::KnnGrid;

/// One candidate point: coordinates relative to the ROI's corner and its index in the input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cand {
    /// x, y, z.
    pub p: [f32; 3],
    /// Index of the point in the input stream.
    pub id: u32,
}

/// Bytes of a spilled candidate.
const REC: usize = 16;
/// Bytes of a strip's record: the candidate, then its index in its tile.
const STRIP_REC: usize = REC + 4;
/// A tile's sides, the strips' order: low x, high x, low y, high y.
const SIDES: usize = 4;

impl Cand {
    fn to_bytes(self) -> [u8; REC] {
        let mut b = [0u8; REC];
        for a in 0..3 {
            b[4 * a..4 * a + 4].copy_from_slice(&self.p[a].to_le_bytes());
        }
        b[12..].copy_from_slice(&self.id.to_le_bytes());
        b
    }

    fn from_bytes(b: &[u8]) -> Cand {
        let f = |i: usize| f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        Cand {
            p: [f(0), f(4), f(8)],
            id: u32::from_le_bytes([b[12], b[13], b[14], b[15]]),
        }
    }
}

/// The square tiles over the candidates' extent, fixed before any candidate is seen.
#[derive(Debug, Clone, Copy)]
pub struct TileGrid {
    size: f64,
    nx: usize,
    ny: usize,
}

impl TileGrid {
    /// Tiles of side `size` over [0, ex] × [0, ey] (points beyond go to the edge tiles).
    pub fn new(ex: f64, ey: f64, size: f64) -> TileGrid {
        let size = size.max(1e-6);
        let n = |e: f64| ((e.max(0.0) / size).floor() as usize).clamp(0, 1 << 16) + 1;
        TileGrid {
            size,
            nx: n(ex),
            ny: n(ey),
        }
    }

    /// Number of tiles.
    pub fn tiles(&self) -> usize {
        self.nx * self.ny
    }

    /// The tile of a point.
    pub fn tile_of_point(&self, p: &[f32; 3]) -> usize {
        self.tile_of(p)
    }

    fn tile_of(&self, p: &[f32; 3]) -> usize {
        let k =
            |v: f32, n: usize| ((f64::from(v) / self.size).floor().max(0.0) as usize).min(n - 1);
        k(p[1], self.ny) * self.nx + k(p[0], self.nx)
    }

    /// Core box of tile t: [xmin, xmax, ymin, ymax]; sides on the outside of the grid are open
    /// (no point lies beyond them), so they are infinitely far.
    fn core_box(&self, t: usize) -> [f64; 4] {
        let (i, j) = (t % self.nx, t / self.nx);
        let lo = |k: usize| {
            if k == 0 {
                f64::NEG_INFINITY
            } else {
                k as f64 * self.size
            }
        };
        let hi = |k: usize, n: usize| {
            if k + 1 == n {
                f64::INFINITY
            } else {
                (k + 1) as f64 * self.size
            }
        };
        [lo(i), hi(i, self.nx), lo(j), hi(j, self.ny)]
    }

    /// The strips (sides, in [`SIDES`] order) of tile t that hold `p`: within `w` of the side.
    /// Sides on the outside of the grid are infinitely far, so no strip there holds a point.
    fn strips_of(&self, t: usize, p: &[f32; 3], w: f64) -> [bool; SIDES] {
        let b = self.core_box(t);
        let (x, y) = (f64::from(p[0]), f64::from(p[1]));
        [x <= b[0] + w, x >= b[1] - w, y <= b[2] + w, y >= b[3] - w]
    }

    /// Tiles whose core box comes within `h` (in x and y) of `b`.
    fn near(&self, b: [f64; 4], h: f64) -> impl Iterator<Item = usize> + '_ {
        let k = |v: f64, n: usize| {
            if v.is_finite() {
                ((v / self.size).floor().max(0.0) as usize).min(n - 1)
            } else if v < 0.0 {
                0
            } else {
                n - 1
            }
        };
        let (i0, i1) = (k(b[0] - h, self.nx), k(b[1] + h, self.nx));
        let (j0, j1) = (k(b[2] - h, self.ny), k(b[3] + h, self.ny));
        (j0..=j1).flat_map(move |j| (i0..=i1).map(move |i| j * self.nx + i))
    }
}

/// Where the tiles' candidates live.
#[derive(Debug)]
enum Store {
    /// All candidates, tile by tile.
    Memory(Vec<Cand>),
    /// One file of records per tile, in a folder removed when the store is dropped.
    Disk(Folder),
}

/// The tiles' folder: removed when dropped, and on SIGINT and SIGTERM too (`guard::Cleanup`:
/// the signal thread ends the process without running drops).
#[derive(Debug)]
struct Folder {
    dir: tempfile::TempDir,
    _cleanup: crate::io::guard::Cleanup,
    /// The folder opened and locked while it is used (`guard::hold_part`).
    _held: Option<std::fs::File>,
}

impl Folder {
    fn path(&self) -> &std::path::Path {
        self.dir.path()
    }
}

/// Collects candidates during the stream, in memory or straight into per-tile files.
#[derive(Debug)]
pub struct TileWriter {
    grid: TileGrid,
    store: Store,
    counts: Vec<usize>,
    /// Per tile, records waiting to be appended to its file (disk only).
    pending: Vec<Vec<u8>>,
    flush_bytes: usize,
    /// Width of the strips (disk only).
    strip_m: f64,
    /// Per tile and side, records in its strip and records waiting to be appended to it.
    strip_counts: Vec<[usize; SIDES]>,
    strip_pending: Vec<[Vec<u8>; SIDES]>,
    strip_flush_bytes: usize,
}

impl TileWriter {
    /// In memory, reserving `expected` candidates.
    pub fn memory(grid: TileGrid, expected: usize) -> TileWriter {
        TileWriter {
            grid,
            store: Store::Memory(Vec::with_capacity(expected)),
            counts: vec![0; grid.tiles()],
            pending: Vec::new(),
            flush_bytes: 0,
            strip_m: 0.0,
            strip_counts: Vec::new(),
            strip_pending: Vec::new(),
            strip_flush_bytes: 0,
        }
    }

    /// Spilling to a new temporary folder (in `dir`, or the system's), holding at most about
    /// `buffer_bytes` of records in memory across all tiles and strips; the strips are
    /// `strip_m` wide (the widest halo expected: a wider one reads whole tiles).
    pub fn disk(
        grid: TileGrid,
        dir: Option<&std::path::Path>,
        buffer_bytes: usize,
        strip_m: f64,
    ) -> Result<TileWriter> {
        // Named as a part, so that the next run into the folder removes it after a kill -9, as
        // this one removes those it finds (TMPDIR included).
        let dir = dir.map_or_else(std::env::temp_dir, PathBuf::from);
        crate::io::guard::sweep_parts(&dir);
        let prefix = format!("{}tiles-", crate::io::guard::PART_PREFIX);
        let tmp = tempfile::Builder::new()
            .prefix(&prefix)
            .suffix(crate::io::guard::PART_SUFFIX)
            .tempdir_in(&dir)
            .map_err(|e| Error::io(&dir, e))?;
        let held = std::fs::File::open(tmp.path()).ok();
        if let Some(f) = &held {
            crate::io::guard::hold_part(f);
        }
        let per_buffer =
            (buffer_bytes / (grid.tiles().max(1) * (1 + SIDES))).clamp(16 * STRIP_REC, 1 << 16);
        Ok(TileWriter {
            grid,
            store: Store::Disk(Folder {
                _cleanup: crate::io::guard::Cleanup::tree(tmp.path()),
                dir: tmp,
                _held: held,
            }),
            counts: vec![0; grid.tiles()],
            pending: vec![Vec::new(); grid.tiles()],
            flush_bytes: per_buffer / REC * REC,
            strip_m,
            strip_counts: vec![[0; SIDES]; grid.tiles()],
            strip_pending: vec![Default::default(); grid.tiles()],
            strip_flush_bytes: per_buffer / STRIP_REC * STRIP_REC,
        })
    }

    /// True when the candidates go to disk.
    pub fn spills(&self) -> bool {
        matches!(self.store, Store::Disk(_))
    }

    /// Adds a candidate.
    pub fn push(&mut self, c: Cand) -> Result<()> {
        let t = self.grid.tile_of(&c.p);
        self.counts[t] += 1;
        match &mut self.store {
            Store::Memory(v) => v.push(c),
            Store::Disk(dir) => {
                let buf = &mut self.pending[t];
                buf.extend_from_slice(&c.to_bytes());
                if buf.len() >= self.flush_bytes {
                    append(&tile_path(dir, t), buf)?;
                    buf.clear();
                }
                let index = (self.counts[t] - 1) as u32;
                let inside = self.grid.strips_of(t, &c.p, self.strip_m);
                for side in (0..SIDES).filter(|&s| inside[s]) {
                    self.strip_counts[t][side] += 1;
                    let buf = &mut self.strip_pending[t][side];
                    buf.extend_from_slice(&c.to_bytes());
                    buf.extend_from_slice(&index.to_le_bytes());
                    if buf.len() >= self.strip_flush_bytes {
                        append(&strip_path(dir, t, side), buf)?;
                        buf.clear();
                    }
                }
            }
        }
        Ok(())
    }

    /// Candidates so far.
    pub fn len(&self) -> usize {
        self.counts.iter().sum()
    }

    /// True when no candidate was added.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The tiles, ready for work.
    pub fn finish(mut self) -> Result<Tiled> {
        let mut start = vec![0usize; self.grid.tiles() + 1];
        for (t, &c) in self.counts.iter().enumerate() {
            start[t + 1] = start[t] + c;
        }
        let grid = self.grid;
        if let Store::Disk(dir) = &self.store {
            for (t, buf) in self.pending.iter_mut().enumerate() {
                if !buf.is_empty() {
                    append(&tile_path(dir, t), buf)?;
                }
                *buf = Vec::new();
            }
            for (t, bufs) in self.strip_pending.iter_mut().enumerate() {
                for (side, buf) in bufs.iter_mut().enumerate() {
                    if !buf.is_empty() {
                        append(&strip_path(dir, t, side), buf)?;
                    }
                    *buf = Vec::new();
                }
            }
        }
        let store = match self.store {
            // A stable sort by tile: input order within a tile, as the files keep it.
            Store::Memory(mut v) => {
                v.sort_by_key(|c| grid.tile_of(&c.p));
                Store::Memory(v)
            }
            disk => disk,
        };
        let strips = Strips {
            width: self.strip_m,
            counts: self.strip_counts,
        };
        Ok(Tiled {
            grid,
            start,
            store,
            strips,
        })
    }
}

fn tile_path(dir: &Folder, t: usize) -> PathBuf {
    dir.path().join(format!("tile-{t}.bin"))
}

fn strip_path(dir: &Folder, t: usize, side: usize) -> PathBuf {
    dir.path().join(format!("strip-{t}-{side}.bin"))
}

/// Reads `n` records of `rec` bytes from `path`, handing each to `f`.
fn read_records(
    path: &std::path::Path,
    n: usize,
    rec: usize,
    mut f: impl FnMut(&[u8]),
) -> Result<()> {
    if n == 0 {
        return Ok(());
    }
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut r = BufReader::with_capacity(1 << 16, file);
    let mut buf = vec![0u8; rec * 1024];
    let mut left = n;
    while left > 0 {
        let want = left.min(1024) * rec;
        r.read_exact(&mut buf[..want])
            .map_err(|e| Error::io(path, e))?;
        buf[..want].chunks_exact(rec).for_each(&mut f);
        left -= want / rec;
    }
    Ok(())
}

fn append(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .and_then(|mut f| f.write_all(bytes))
        .map_err(|e| Error::io(path, e))
}

/// A tile's core plus halo: coordinates, and each point's position in tile order.
struct Gathered {
    pts: Vec<[f32; 3]>,
    pos: Vec<u32>,
    /// The first `core` points are the tile's own, in tile order.
    core: usize,
}

/// Candidate points sorted by tile, in memory or on disk.
#[derive(Debug)]
pub struct Tiled {
    grid: TileGrid,
    /// Points of tile t are at positions `start[t]..start[t + 1]`.
    start: Vec<usize>,
    store: Store,
    strips: Strips,
}

/// The tiles' strips on disk (none in memory, where a halo is read in place).
#[derive(Debug)]
struct Strips {
    width: f64,
    /// Per tile and side, records in its strip (empty without strips).
    counts: Vec<[usize; SIDES]>,
}

/// A k-nearest search still to be proven: its position, coordinates and an upper bound on its
/// k-th distance (infinite when unknown).
struct Retry {
    pos: u32,
    p: [f32; 3],
    reach: f64,
}

impl Tiled {
    /// Sorts candidates (with their input ids) into tiles of side `size`, in memory.
    pub fn new(pts: Vec<[f32; 3]>, ids: Vec<u32>, size: f64) -> Tiled {
        let (mut ex, mut ey) = (0f64, 0f64);
        for p in &pts {
            ex = ex.max(f64::from(p[0]));
            ey = ey.max(f64::from(p[1]));
        }
        let grid = TileGrid::new(ex, ey, size);
        let mut w = TileWriter::memory(grid, pts.len());
        for (p, id) in pts.into_iter().zip(ids) {
            w.push(Cand { p, id })
                .expect("invariant: memory pushes do not fail");
        }
        w.finish().expect("invariant: a memory store does not fail")
    }

    /// Number of tiles.
    pub fn tiles(&self) -> usize {
        self.grid.tiles()
    }

    /// Number of candidates.
    pub fn len(&self) -> usize {
        self.start[self.tiles()]
    }

    /// True without candidates.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// True when the tiles live on disk.
    pub fn spilled(&self) -> bool {
        matches!(self.store, Store::Disk(_))
    }

    /// Candidates of tile t.
    pub fn tile_len(&self, t: usize) -> usize {
        self.start[t + 1] - self.start[t]
    }

    /// Candidates of the largest tile.
    pub fn largest_tile(&self) -> usize {
        self.start
            .windows(2)
            .map(|w| w[1] - w[0])
            .max()
            .unwrap_or(0)
    }

    /// Tile t's candidates, in tile order.
    pub fn tile(&self, t: usize) -> Result<Cow<'_, [Cand]>> {
        match &self.store {
            Store::Memory(v) => Ok(Cow::Borrowed(&v[self.start[t]..self.start[t + 1]])),
            Store::Disk(dir) => {
                let n = self.start[t + 1] - self.start[t];
                if n == 0 {
                    return Ok(Cow::Owned(Vec::new()));
                }
                let mut out = Vec::with_capacity(n);
                read_records(&tile_path(dir, t), n, REC, |b| {
                    out.push(Cand::from_bytes(b))
                })?;
                Ok(Cow::Owned(out))
            }
        }
    }

    /// Input ids of every candidate, tile by tile, with their positions: `f(position, id)`.
    pub fn for_each_id(&self, mut f: impl FnMut(usize, u32)) -> Result<()> {
        for t in 0..self.tiles() {
            for (i, c) in self.tile(t)?.iter().enumerate() {
                f(self.start[t] + i, c.id);
            }
        }
        Ok(())
    }

    /// Tile t's points first (in tile order), then every other point within `h` of its core
    /// box (for points where `keep` is true, if given), tile by tile in `near`'s order.
    fn gather(&self, t: usize, h: f64, keep: Option<&[bool]>) -> Result<Gathered> {
        let b = self.grid.core_box(t);
        let ok = |p: usize| keep.is_none_or(|k| k[p]);
        let mut g = Gathered {
            pts: Vec::new(),
            pos: Vec::new(),
            core: 0,
        };
        for (i, c) in self.tile(t)?.iter().enumerate() {
            let p = self.start[t] + i;
            if ok(p) {
                g.pts.push(c.p);
                g.pos.push(p as u32);
            }
        }
        g.core = g.pts.len();
        let mut offer = |p: usize, c: &Cand| {
            let (x, y) = (f64::from(c.p[0]), f64::from(c.p[1]));
            if ok(p) && x >= b[0] - h && x <= b[1] + h && y >= b[2] - h && y <= b[3] + h {
                g.pts.push(c.p);
                g.pos.push(p as u32);
            }
        };
        for u in self.grid.near(b, h) {
            if u == t || self.start[u] == self.start[u + 1] {
                continue;
            }
            match (&self.store, self.facing(t, u, h)) {
                (Store::Disk(dir), Some(side)) => {
                    // The strip is a subsequence of the tile holding every point the test
                    // passes: the same points in the same order as the whole tile gives.
                    let n = self.strips.counts[u][side];
                    read_records(&strip_path(dir, u, side), n, STRIP_REC, |r| {
                        let i = u32::from_le_bytes([r[16], r[17], r[18], r[19]]) as usize;
                        offer(self.start[u] + i, &Cand::from_bytes(&r[..REC]));
                    })?;
                }
                _ => {
                    for (i, c) in self.tile(u)?.iter().enumerate() {
                        offer(self.start[u] + i, c);
                    }
                }
            }
        }
        Ok(g)
    }

    /// The strip of tile u that holds every point of u within `h` of tile t's core box, when
    /// there are strips that wide and u is next to t: the side facing t (of the two a corner
    /// tile has, the one with fewer points).
    fn facing(&self, t: usize, u: usize, h: f64) -> Option<usize> {
        if self.strips.counts.is_empty() || h > self.strips.width {
            return None;
        }
        let nx = self.grid.nx;
        let di = (u % nx) as i64 - (t % nx) as i64;
        let dj = (u / nx) as i64 - (t / nx) as i64;
        // Low x, high x, low y, high y: the side of u towards t along each axis.
        let along_x = match di {
            -1 => Some(1),
            1 => Some(0),
            _ => None,
        };
        let along_y = match dj {
            -1 => Some(3),
            1 => Some(2),
            _ => None,
        };
        let count = |s: usize| self.strips.counts[u][s];
        match (di.abs() <= 1 && dj.abs() <= 1, along_x, along_y) {
            (false, _, _) => None,
            (true, Some(a), Some(b)) => Some(if count(b) < count(a) { b } else { a }),
            (true, a, b) => a.or(b),
        }
    }

    /// Runs `f` over every tile, `batch` tiles at a time in parallel, handing the results to
    /// `apply` in tile order (on the caller's thread, so that the order of the unions, and so
    /// every result, is the same whatever the timing).
    ///
    /// The tiles are tasks of the thread pool, started in order as the results are applied, at
    /// most `2 × batch` of them started and not yet applied: a small tile does not wait for a
    /// large one as a batch did (the clusters took 3.0 s for 2.25 s so on a 25 M-point scene,
    /// 4.2 M candidates in 64 tiles, 2 cores), the pool's `batch` threads gather at most `batch`
    /// tiles at once (what the memory plan allows for; a tile whose own work is parallel, the
    /// radius outliers', may let its thread start another while it waits, `2 × batch` at most)
    /// and fewer than `2 × batch` results wait. No task
    /// blocks: a task waiting inside the pool could be stacked by work stealing on top of the
    /// one it waits for. On a thread of the pool itself (a caller that is a task) the tiles go
    /// in batches instead.
    fn batched<R: Send>(
        &self,
        batch: usize,
        f: impl Fn(usize) -> Result<R> + Sync,
        mut apply: impl FnMut(usize, R) -> Result<()>,
    ) -> Result<()> {
        let (n, batch) = (self.tiles(), batch.max(1));
        if batch == 1 {
            // One thread means one: nothing is spawned.
            return (0..n).try_for_each(|t| apply(t, f(t)?));
        }
        if rayon::current_thread_index().is_some() {
            for first in (0..n).step_by(batch) {
                let last = (first + batch).min(n);
                let out: Vec<Result<R>> = (first..last).into_par_iter().map(&f).collect();
                for (t, r) in (first..last).zip(out) {
                    apply(t, r?)?;
                }
            }
            return Ok(());
        }
        let window = 2 * batch;
        // A tile's result, or `None` when its task panicked (the scope then panics with it).
        let (tx, rx) = crossbeam_channel::unbounded::<(usize, Option<Result<R>>)>();
        rayon::in_place_scope(|s| {
            let f = &f;
            let start = |t: usize| {
                let tx = tx.clone();
                s.spawn(move |_| {
                    // The receiver outlives the scope, so a send cannot fail.
                    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(t))) {
                        Ok(r) => drop(tx.send((t, Some(r)))),
                        Err(p) => {
                            drop(tx.send((t, None)));
                            std::panic::resume_unwind(p);
                        }
                    }
                });
            };
            (0..window.min(n)).for_each(start);
            let mut waiting = std::collections::BTreeMap::new();
            let mut want = 0;
            while want < n {
                let Ok((t, Some(r))) = rx.recv() else { break };
                waiting.insert(t, r);
                while let Some(r) = waiting.remove(&want) {
                    apply(want, r?)?;
                    if want + window < n {
                        start(want + window);
                    }
                    want += 1;
                }
            }
            Ok(())
        })
    }

    /// Mean distance to the k nearest neighbours (the point itself excluded) of every point, in
    /// tile order: exactly what the whole cloud gives (see the module docs). `h` is the halo;
    /// `batch` tiles are worked on at once.
    pub fn mean_distances(&self, k: usize, h: f64, batch: usize) -> Result<Vec<f32>> {
        let mut out = vec![f32::NAN; self.len()];
        let mut retry: Vec<Retry> = Vec::new();
        let h = h.max(1e-3);
        let everything = self.len();
        self.batched(
            batch,
            |t| {
                let g = self.gather(t, h, None)?;
                let Some(grid) = KnnGrid::new(&g.pts, k + 1) else {
                    return Ok((Vec::new(), Vec::new()));
                };
                let b = self.grid.core_box(t);
                let queries: Vec<u32> = (0..g.core as u32).collect();
                let d = crate::filter::neighbour_distances(&grid, &g.pts, &queries, k);
                let (mut done, mut again) = (Vec::new(), Vec::new());
                for (i, &(di, rk, found)) in d.iter().enumerate() {
                    let p = g.pts[i];
                    let edge = (f64::from(p[0]) - b[0])
                        .min(b[1] - f64::from(p[0]))
                        .min(f64::from(p[1]) - b[2])
                        .min(b[3] - f64::from(p[1]));
                    // Exact when nothing outside the gathered set can be nearer than the k-th
                    // neighbour found (a set with fewer than k + 1 points proves nothing).
                    if g.pts.len() == everything || (found == k && f64::from(rk) <= edge + h) {
                        done.push((g.pos[i], di));
                    } else {
                        again.push(Retry {
                            pos: g.pos[i],
                            p,
                            reach: if found == k {
                                f64::from(rk)
                            } else {
                                f64::INFINITY
                            },
                        });
                    }
                }
                Ok((done, again))
            },
            |_, (done, again)| {
                for (p, d) in done {
                    out[p as usize] = d;
                }
                retry.extend(again);
                Ok(())
            },
        )?;
        if retry.is_empty() {
            return Ok(out);
        }
        // The rest: the k + 1 nearest (the point itself included) over the cores of every tile
        // within reach, merged. Each point is in exactly one core, so none counts twice.
        let mut best: Vec<Vec<f32>> = vec![Vec::new(); retry.len()];
        let dist_to_box = |p: &[f32; 3], b: [f64; 4]| {
            let dx = (b[0] - f64::from(p[0]))
                .max(f64::from(p[0]) - b[1])
                .max(0.0);
            let dy = (b[2] - f64::from(p[1]))
                .max(f64::from(p[1]) - b[3])
                .max(0.0);
            (dx * dx + dy * dy).sqrt()
        };
        self.batched(
            batch,
            |u| {
                let b = self.grid.core_box(u);
                let mine: Vec<usize> = (0..retry.len())
                    .filter(|&r| {
                        dist_to_box(&retry[r].p, b) <= retry[r].reach * (1.0 + 1e-5) + 1e-9
                    })
                    .collect();
                if mine.is_empty() || self.start[u] == self.start[u + 1] {
                    return Ok(Vec::new());
                }
                let core: Vec<[f32; 3]> = self.tile(u)?.iter().map(|c| c.p).collect();
                // These queries are the points far from everything.
                let grid = KnnGrid::for_far_queries(&core, k + 1)
                    .expect("invariant: the tile is not empty");
                let mut nn = Vec::new();
                Ok(mine
                    .into_iter()
                    .map(|r| {
                        grid.nearest_d2(&retry[r].p, k + 1, &mut nn);
                        (r, nn.clone())
                    })
                    .collect())
            },
            |_, found: Vec<(usize, Vec<f32>)>| {
                for (r, nn) in found {
                    let b = &mut best[r];
                    b.extend(nn);
                    b.sort_by(f32::total_cmp);
                    b.truncate(k + 1);
                }
                Ok(())
            },
        )?;
        for (r, nn) in retry.iter().zip(best) {
            out[r.pos as usize] = mean_of_nearest(&nn).0;
        }
        Ok(out)
    }

    /// Distance from each candidate whose input id `pick` chooses to its nearest other
    /// candidate, capped at `cap`: `min(nearest, cap)`, in no particular order. The same values
    /// whatever the tiling: with a halo of `cap`, a nearest distance found within the point's
    /// distance to its core's edge + `cap` is exact, and one beyond it proves the true one is at
    /// least `cap`.
    pub fn nearest_capped(
        &self,
        pick: impl Fn(u32) -> bool + Sync,
        cap: f64,
        batch: usize,
    ) -> Result<Vec<f64>> {
        let mut out = Vec::new();
        let everything = self.len();
        self.batched(
            batch,
            |t| {
                let picked: Vec<usize> = self
                    .tile(t)?
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| pick(c.id))
                    .map(|(i, _)| i)
                    .collect();
                if picked.is_empty() {
                    return Ok(Vec::new());
                }
                let g = self.gather(t, cap, None)?;
                let grid = KnnGrid::new(&g.pts, 2).expect("invariant: the tile is not empty");
                let b = self.grid.core_box(t);
                let mut nn = Vec::new();
                Ok(picked
                    .into_iter()
                    .map(|i| {
                        let p = g.pts[i];
                        grid.nearest_d2(&p, 2, &mut nn);
                        let d = nn.get(1).map_or(f64::INFINITY, |&d2| f64::from(d2).sqrt());
                        let edge = (f64::from(p[0]) - b[0])
                            .min(b[1] - f64::from(p[0]))
                            .min(f64::from(p[1]) - b[2])
                            .min(b[3] - f64::from(p[1]));
                        if g.pts.len() == everything || d <= edge + cap {
                            d.min(cap)
                        } else {
                            cap
                        }
                    })
                    .collect())
            },
            |_, d| {
                out.extend(d);
                Ok(())
            },
        )?;
        Ok(out)
    }

    /// Joins in one set every two points where `keep` is true at most `distance` apart: the
    /// whole cloud's connected components, over positions in tile order.
    pub fn cluster_sets(&self, distance: f32, keep: &[bool], batch: usize) -> Result<UnionFind> {
        self.join_sets(distance, keep, batch, None)
    }

    /// The components at `distance` from those of a partition at a shorter one (`finer[p]`,
    /// each position's representative, as [`UnionFind::roots`] gives them): the same sets as
    /// [`Tiled::cluster_sets`], for less work, since a pair of cells already in one set of the
    /// finer partition is never searched for a pair of points (at twice the cleaning's distance
    /// nearly every pair of cells is).
    pub fn coarsen_sets(
        &self,
        distance: f32,
        keep: &[bool],
        batch: usize,
        finer: &[u32],
    ) -> Result<UnionFind> {
        self.join_sets(distance, keep, batch, Some(finer))
    }

    fn join_sets(
        &self,
        distance: f32,
        keep: &[bool],
        batch: usize,
        finer: Option<&[u32]>,
    ) -> Result<UnionFind> {
        let mut sets = finer.map_or_else(|| UnionFind::new(self.len()), UnionFind::from_roots);
        // Two positions in one set of the finer partition (always apart without one).
        let together = |a: u32, b: u32| finer.is_some_and(|f| f[a as usize] == f[b as usize]);
        self.batched(
            batch,
            |t| {
                // Per tile: components of core ∪ halo, joined locally, reported as (point, root)
                // pairs; applied to the global sets in tile order.
                let g = self.gather(t, f64::from(distance), Some(keep))?;
                // Every pair within the distance among core and halo: halo-halo pairs are true
                // edges too, so joining them is still exact.
                let mut uf = UnionFind::new(g.pts.len());
                if let Some(f) = finer {
                    // The finer partition's sets are joined at this distance too: joined first,
                    // they spare `connect` the search between their cells.
                    let mut first: crate::index::IntMap<u32, u32> = Default::default();
                    for (i, &p) in g.pos.iter().enumerate() {
                        let at = *first.entry(f[p as usize]).or_insert(i as u32);
                        uf.union(at, i as u32);
                    }
                }
                crate::cluster::connect(&g.pts, distance, &mut uf);
                Ok((0..g.pts.len() as u32)
                    .filter_map(|i| {
                        let r = uf.find(i);
                        let (a, b) = (g.pos[i as usize], g.pos[r as usize]);
                        (r != i && !together(a, b)).then_some((a, b))
                    })
                    .collect::<Vec<_>>())
            },
            |_, pairs| {
                for (a, b) in pairs {
                    sets.union(a, b);
                }
                Ok(())
            },
        )?;
        Ok(sets)
    }

    /// Per point (in tile order): how many other points lie within `radius` (inclusive), exact
    /// across tiles (the halo is the radius).
    pub fn radius_counts(&self, radius: f32, batch: usize) -> Result<Vec<u32>> {
        let mut out = vec![0u32; self.len()];
        self.batched(
            batch,
            |t| {
                let g = self.gather(t, f64::from(radius), None)?;
                let Some(grid) = KnnGrid::new(&g.pts, 8) else {
                    return Ok(Vec::new());
                };
                Ok((0..g.core)
                    .into_par_iter()
                    .map(|i| {
                        (
                            g.pos[i],
                            grid.count_within(&g.pts[i], radius).saturating_sub(1) as u32,
                        )
                    })
                    .collect::<Vec<_>>())
            },
            |_, counts| {
                for (p, n) in counts {
                    out[p as usize] = n;
                }
                Ok(())
            },
        )?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cluster::{label_where, Clusters};
    use crate::rng::Rng;

    /// A cloud with dense patches, a sparse scatter and a few far outliers.
    fn cloud(seed: u64) -> Vec<[f32; 3]> {
        let mut r = Rng::new(seed, 5);
        let mut pts = Vec::new();
        for c in 0..6 {
            let (cx, cy) = (r.range(0.0, 8.0), r.range(0.0, 8.0));
            for _ in 0..400 {
                pts.push([
                    (cx + 0.6 * r.normal()) as f32,
                    (cy + 0.6 * r.normal()) as f32,
                    (c as f64 * 0.1 + 0.05 * r.normal()) as f32,
                ]);
            }
        }
        for _ in 0..300 {
            pts.push(r.point_in([-2.0, -2.0, 0.0], [10.0, 10.0, 3.0]));
        }
        pts
    }

    fn ids_of(t: &Tiled) -> Vec<u32> {
        let mut ids = vec![0; t.len()];
        t.for_each_id(|p, id| ids[p] = id).unwrap();
        ids
    }

    fn clusters(t: &Tiled, d: f32, keep: &[bool]) -> Clusters {
        let mut sets = t.cluster_sets(d, keep, 3).unwrap();
        label_where(&mut sets, keep, 1)
    }

    /// Labels → canonical partition: each point's cluster named by its smallest id.
    fn canonical(c: &Clusters, ids: &[u32]) -> std::collections::BTreeMap<u32, Option<u32>> {
        let mut name: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
        for (l, &id) in c.labels.iter().zip(ids) {
            if let Some(l) = l {
                let e = name.entry(*l).or_insert(id);
                *e = (*e).min(id);
            }
        }
        c.labels
            .iter()
            .zip(ids)
            .map(|(l, &id)| (id, l.map(|l| name[&l])))
            .collect()
    }

    /// The same candidates spilled to disk, tile files and all.
    fn spilled(pts: &[[f32; 3]], size: f64) -> Tiled {
        let mut ex = 0f64;
        let mut ey = 0f64;
        for p in pts {
            ex = ex.max(f64::from(p[0]));
            ey = ey.max(f64::from(p[1]));
        }
        // A tiny buffer: many appends per tile; strips a third of a tile wide.
        let mut w = TileWriter::disk(TileGrid::new(ex, ey, size), None, 1, size / 3.0).unwrap();
        for (i, p) in pts.iter().enumerate() {
            w.push(Cand {
                p: *p,
                id: i as u32,
            })
            .unwrap();
        }
        let t = w.finish().unwrap();
        assert!(t.spilled());
        t
    }

    /// The capped nearest distances are a brute-force oracle's, whatever the tiling, in memory
    /// or spilled (the spacing reported must not follow --memory or the threads).
    #[test]
    fn nearest_capped_is_exact_whatever_the_tiles() {
        let pts = cloud(7);
        let cap = 0.8;
        let pick = |id: u32| id.is_multiple_of(3);
        let mut oracle: Vec<f64> = (0..pts.len())
            .filter(|&i| pick(i as u32))
            .map(|i| {
                let d2 = pts
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, q)| {
                        (0..3)
                            .map(|a| (f64::from(q[a]) - f64::from(pts[i][a])).powi(2))
                            .sum::<f64>()
                    })
                    .fold(f64::INFINITY, f64::min);
                d2.sqrt().min(cap)
            })
            .collect();
        oracle.sort_by(f64::total_cmp);
        let ids: Vec<u32> = (0..pts.len() as u32).collect();
        for size in [1e6, 3.0, 1.0, 0.4] {
            for t in [
                Tiled::new(pts.clone(), ids.clone(), size),
                spilled(&pts, size),
            ] {
                let mut d = t.nearest_capped(pick, cap, 2).unwrap();
                d.sort_by(f64::total_cmp);
                assert_eq!(d.len(), oracle.len(), "tile {size}");
                for (a, b) in d.iter().zip(&oracle) {
                    assert!((a - b).abs() < 1e-5, "tile {size}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn tiles_give_the_whole_cloud_answer() {
        for seed in 0..3 {
            let pts = cloud(seed);
            let ids: Vec<u32> = (0..pts.len() as u32).collect();
            let whole = Tiled::new(pts.clone(), ids.clone(), 1e6);
            assert_eq!(whole.tiles(), 1);
            let d_whole = whole.mean_distances(8, 1.0, 1).unwrap();
            let keep: Vec<bool> = vec![true; pts.len()];
            let c_whole = clusters(&whole, 0.17, &keep);
            let r_whole = whole.radius_counts(0.3, 1).unwrap();
            let whole_ids = ids_of(&whole);
            // The reference kernels on the whole cloud agree with the one-tile run.
            let direct = crate::cluster::euclidean_clusters(&pts, 0.17, 1);
            assert_eq!(canonical(&c_whole, &whole_ids), canonical(&direct, &ids));
            let by_id = |tt: &Tiled, d: &[f32]| {
                let mut v = vec![0f32; pts.len()];
                tt.for_each_id(|p, id| v[id as usize] = d[p]).unwrap();
                v
            };
            let counts_by_id = |tt: &Tiled, d: &[u32]| {
                let mut v = vec![0u32; pts.len()];
                tt.for_each_id(|p, id| v[id as usize] = d[p]).unwrap();
                v
            };
            for size in [3.0, 1.3, 0.7, 0.31] {
                for t in [
                    Tiled::new(pts.clone(), ids.clone(), size),
                    spilled(&pts, size),
                ] {
                    assert!(t.tiles() > 1);
                    // Halos from tiny (most points retried) to wide.
                    for h in [0.05, 0.5] {
                        let d = t.mean_distances(8, h, 2).unwrap();
                        assert_eq!(
                            by_id(&t, &d),
                            by_id(&whole, &d_whole),
                            "seed {seed} tile {size} halo {h}: SOR distances"
                        );
                    }
                    let c = clusters(&t, 0.17, &keep);
                    assert_eq!(
                        canonical(&c, &ids_of(&t)),
                        canonical(&c_whole, &whole_ids),
                        "seed {seed} tile {size}: clusters"
                    );
                    assert_eq!(c.sizes, c_whole.sizes);
                    assert_eq!(
                        counts_by_id(&t, &t.radius_counts(0.3, 2).unwrap()),
                        counts_by_id(&whole, &r_whole),
                        "seed {seed} tile {size}: radius counts"
                    );
                }
            }
        }
    }

    /// A planted answer: a 1 cm sheet (every point has 8 others within 0.0142 m, 5 on an edge
    /// row, 3 at a corner), a lone point, a pair, and an L of three all within 0.0142 of each
    /// other; any tiling counts the same.
    #[test]
    fn radius_counts_planted() {
        let mut pts: Vec<[f32; 3]> = (0..400)
            .map(|i| [(i % 20) as f32 * 0.01, (i / 20) as f32 * 0.01, 0.0])
            .collect();
        pts.push([1.0, 1.0, 1.0]);
        pts.extend([[2.0, 0.0, 0.5], [2.005, 0.0, 0.5]]);
        pts.extend([[0.0, 2.0, 0.0], [0.0, 2.01, 0.0], [0.01, 2.0, 0.0]]);
        let want: Vec<u32> = (0..400)
            .map(|i| {
                let (x, y) = (i % 20, i / 20);
                let edge = |v: i32| u32::from(v == 0 || v == 19);
                match edge(x) + edge(y) {
                    0 => 8,
                    1 => 5,
                    _ => 3,
                }
            })
            .chain([0, 1, 1, 2, 2, 2])
            .collect();
        for size in [10.0, 0.07, 0.033] {
            let t = Tiled::new(pts.clone(), (0..pts.len() as u32).collect(), size);
            let c = t.radius_counts(0.0142, 2).unwrap();
            let mut by_id = vec![0; pts.len()];
            t.for_each_id(|p, id| by_id[id as usize] = c[p]).unwrap();
            assert_eq!(by_id, want, "tile {size}");
        }
    }

    /// The tiles are worked on in any order, but their results are applied in tile order: the
    /// sets' representatives (which name the clusters) and the distances are the same whatever
    /// the number of tiles at once, down to one at a time on the caller's thread.
    #[test]
    fn results_do_not_depend_on_how_many_tiles_run_at_once() {
        let pts = cloud(4);
        let ids: Vec<u32> = (0..pts.len() as u32).collect();
        let keep = vec![true; pts.len()];
        for t in [Tiled::new(pts.clone(), ids, 0.7), spilled(&pts, 0.31)] {
            assert!(t.tiles() > 8);
            let roots = |batch: usize| t.cluster_sets(0.17, &keep, batch).unwrap().roots();
            let finer = roots(1);
            let coarse = |batch: usize| t.coarsen_sets(0.34, &keep, batch, &finer).unwrap().roots();
            let d = |batch: usize| t.mean_distances(8, 0.5, batch).unwrap();
            for batch in [2, 3, 7, 64] {
                assert_eq!(roots(batch), finer, "batch {batch}: sets");
                assert_eq!(coarse(batch), coarse(1), "batch {batch}: coarsened sets");
                assert_eq!(d(batch), d(1), "batch {batch}: distances");
            }
        }
    }

    #[test]
    fn spilled_tiles_read_back() {
        let pts = cloud(1);
        let mem = Tiled::new(pts.clone(), (0..pts.len() as u32).collect(), 2.0);
        let disk = spilled(&pts, 2.0);
        assert_eq!(mem.tiles(), disk.tiles());
        for t in 0..mem.tiles() {
            assert_eq!(mem.tile(t).unwrap(), disk.tile(t).unwrap(), "tile {t}");
        }
    }

    /// A halo read from the neighbours' strips is the one read from their whole tiles: the
    /// same points in the same order, within the strips' width and beyond it.
    #[test]
    fn strips_give_the_halo_of_whole_tiles() {
        let pts = cloud(2);
        let ids: Vec<u32> = (0..pts.len() as u32).collect();
        for size in [1.3, 0.7] {
            let (mem, disk) = (
                Tiled::new(pts.clone(), ids.clone(), size),
                spilled(&pts, size),
            );
            let keep: Vec<bool> = (0..pts.len()).map(|i| i % 7 != 0).collect();
            for h in [0.01, 0.1, size / 3.0, size / 2.0] {
                for t in 0..mem.tiles() {
                    for mask in [None, Some(keep.as_slice())] {
                        let (a, b) = (
                            mem.gather(t, h, mask).unwrap(),
                            disk.gather(t, h, mask).unwrap(),
                        );
                        assert_eq!(
                            (a.core, &a.pts, &a.pos),
                            (b.core, &b.pts, &b.pos),
                            "tile {t} h {h}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn masked_points_take_no_part() {
        // Three points in a row, 0.1 apart: without the middle one, the ends are apart.
        let pts = vec![[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]];
        let t = Tiled::new(pts, vec![0, 1, 2], 0.05);
        let c = clusters(&t, 0.15, &[true, false, true]);
        assert_eq!(c.sizes, vec![1, 1]);
        assert_eq!(c.labels[1], None);
        assert_eq!(clusters(&t, 0.15, &[true; 3]).sizes, vec![3]);
    }
}

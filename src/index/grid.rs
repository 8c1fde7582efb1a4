//! Exact nearest-neighbour queries over a sorted grid: zedi's own bounded best-k search, which
//! replaced kiddo's k-d tree for statistical outlier removal (faster on these clouds, and about
//! 30 bytes per point).
//!
//! ```text
//!   columns of side s (x, y), dense table        points sorted by (column, z)
//!   ┌──┬──┬──┬──┬──┐                             col[c]      col[c + 1]
//!   │2 │2 │2 │2 │2 │   rings of columns around     ┌───────────┬─────────┐
//!   ├──┼──┼──┼──┼──┤   the query's column, in      │ z₀ ≤ z₁ … │ next …  │
//!   │2 │1 │1 │1 │2 │   order; in each column a     └───────────┴─────────┘
//!   ├──┼──┼──┼──┼──┤   walk up and down from the   a second, 8× coarser grid over
//!   │2 │1 │q │1 │2 │   query's z, while a point     the same points answers the rare
//!   ├──┼──┼──┼──┼──┤   could still be nearer than  query whose k-th neighbour is
//!   │2 │1 │1 │1 │2 │   the k-th found              beyond a few fine rings (outliers,
//!   └──┴──┴──┴──┴──┘                               floaters)
//! ```
//!
//! The search is exact: it stops when the k-th distance found is at most the distance from the
//! query to every column not yet visited (or every column has been), and a column's walk stops
//! only where the z gap alone exceeds the k-th distance. Distances are the f32 `dx² + dy² + dz²`,
//! one value per pair however it is reached; the bounds they are compared with carry a relative
//! slack for rounding. The side s is chosen from the set so that a surface's k nearest lie in
//! about the query's column and the ring around it.
//!
//! Queries for the set's own points ([`KnnGrid::nearest_of_members`], the outlier filter's)
//! are answered a column at a time: the points of the 3 × 3 columns around it are merged into
//! one list sorted by z (x, y, z as columns), each of the column's points walks that list from
//! its own place outwards, and only when the block does not prove its k-th distance is ring 2
//! merged the same way, then the rings beyond walked as above. The same answers, bit for bit,
//! without a search for the query's z in every column it visits.

/// The coarse grid's side, in fine sides.
const COARSE: f64 = 8.0;
/// The grid is sorted again at the corrected side only when it differs from the first guess by
/// more than this ratio: on walls and terraces the guess is about 1.27 × the corrected side,
/// which answers about as fast, and at 1.25 nearly every tile was sorted twice (the bench
/// scene at 2.5 M points, spilled in 6.6 m tiles: the SOR's CPU time under valgrind, which
/// counts instructions, fell 8 % without the second sort).
const REBUILD_RATIO: f64 = 1.35;
/// Fine rings searched before a query moves to the coarse grid.
const FINE_RINGS: usize = 3;

/// Points sorted into the columns of one grid.
#[derive(Debug, Clone)]
struct Level {
    /// The points, sorted by (column, z).
    pts: Vec<[f32; 3]>,
    /// Column c's points are `col[c] .. col[c + 1]` (c = j · nx + i).
    col: Vec<u32>,
    x0: f64,
    y0: f64,
    side: f64,
    nx: usize,
    ny: usize,
}

/// Exact k-nearest and radius queries over a point set.
#[derive(Debug, Clone)]
pub struct KnnGrid {
    fine: Level,
    /// Built when a query first needs it: most sets never do.
    coarse: std::sync::OnceLock<Level>,
    /// The points' extent in x and y, for the coarse grid.
    lo: [f64; 2],
    hi: [f64; 2],
    /// Fine sorted position → index in the points given.
    order: Vec<u32>,
    /// Built for far queries only: the one level is searched without a ring limit.
    far: bool,
}

impl KnnGrid {
    /// Sorts `points` into grids whose side suits queries of `k` neighbours. `None` for an empty
    /// slice.
    pub fn new(points: &[[f32; 3]], k: usize) -> Option<KnnGrid> {
        let (lo, hi) = extent(points)?;
        let m = points.len() as f64;
        let target = (k.max(1) as f64) / std::f64::consts::PI;
        let s0 = first_side(lo, hi, m, k);
        let (mut fine, mut order) = Level::new(points, lo, hi, s0);
        // Surfaces fold (walls, eaves): correct the side from the points per occupied 3-D cell,
        // which grows with s² on a surface.
        let per_cell = m / fine.occupied_cells() as f64;
        let s1 = (s0 * (target / per_cell).sqrt()).max(1e-6);
        if (s1 / s0).ln().abs() > REBUILD_RATIO.ln() {
            (fine, order) = Level::new(points, lo, hi, s1);
        }
        Some(KnnGrid {
            fine,
            coarse: std::sync::OnceLock::new(),
            lo,
            hi,
            order,
            far: false,
        })
    }

    /// A grid for queries far from the set, whose k-th neighbour lies beyond the few fine rings
    /// [`KnnGrid::nearest_d2`] tries before its coarse grid: one level at the coarse side,
    /// searched without a ring limit. The same answers for one sort of the points where
    /// [`KnnGrid::new`] makes up to three (its side guessed, corrected, then the coarse grid).
    pub fn for_far_queries(points: &[[f32; 3]], k: usize) -> Option<KnnGrid> {
        let (lo, hi) = extent(points)?;
        let side = first_side(lo, hi, points.len() as f64, k) * COARSE;
        let (fine, order) = Level::new(points, lo, hi, side);
        Some(KnnGrid {
            fine,
            coarse: std::sync::OnceLock::new(),
            lo,
            hi,
            order,
            far: true,
        })
    }

    /// The coarse grid, built on first use (the same for whichever query builds it).
    fn coarse(&self) -> &Level {
        self.coarse
            .get_or_init(|| Level::new(&self.fine.pts, self.lo, self.hi, self.fine.side * COARSE).0)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// True when the grid holds no point (never: `new` refuses an empty set).
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Sorted position → index in the points given: visiting queries in this order keeps
    /// neighbouring queries' data in cache.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Squared distances from `p` to its `k` nearest points of the set (p itself, if it is one,
    /// at 0), ascending, into `out`; fewer when the set holds fewer than k points.
    pub fn nearest_d2(&self, p: &[f32; 3], k: usize, out: &mut Vec<f32>) {
        out.clear();
        if k == 0 {
            return;
        }
        if self.far {
            self.fine.search(p, k, out, 0, None);
            return;
        }
        if !self.fine.search(p, k, out, 0, Some(FINE_RINGS)) {
            out.clear();
            self.coarse().search(p, k, out, 0, None);
        }
    }

    /// For every point of the set that `pick` chooses (by its index in the points given), in
    /// the grid's order: `(index, f(d2))`, where d2 is what [`KnnGrid::nearest_d2`] gives for
    /// the point, bit for bit. Faster than a query a point: the points of each column are
    /// answered together, from one z-sorted list of the 3 × 3 columns around it (no search
    /// for the query's z in each column, one short loop over contiguous coordinates); only
    /// those whose k-th distance that block does not prove go on to the rings beyond.
    pub fn nearest_of_members<R: Send>(
        &self,
        k: usize,
        pick: impl Fn(u32) -> bool + Sync,
        f: impl Fn(&[f32]) -> R + Sync,
    ) -> Vec<(u32, R)> {
        use rayon::prelude::*;
        let lvl = &self.fine;
        let columns = lvl.nx * lvl.ny;
        // Jobs of about 4096 points, whole columns each.
        let mut cuts = vec![0usize];
        for c in 0..columns {
            if lvl.col[c + 1] as usize - lvl.col[*cuts.last().expect("non-empty")] as usize >= 4096
            {
                cuts.push(c + 1);
            }
        }
        if *cuts.last().expect("non-empty") != columns {
            cuts.push(columns);
        }
        let parts: Vec<Vec<(u32, R)>> = cuts
            .par_windows(2)
            .map_init(Block::default, |b, w| {
                let mut found = Vec::new();
                let mut out = Vec::with_capacity(k + 1);
                for c in w[0]..w[1] {
                    let run = lvl.col[c] as usize..lvl.col[c + 1] as usize;
                    if run.clone().all(|s| !pick(self.order[s])) {
                        continue;
                    }
                    b.fill(lvl, c);
                    for m in 0..b.inner.z.len() {
                        let s = b.inner.pos[m] as usize;
                        if !run.contains(&s) || !pick(self.order[s]) {
                            continue;
                        }
                        let p = &lvl.pts[s];
                        out.clear();
                        if k > 0 {
                            // The block's points below m are below p, the others not.
                            b.inner.scan(p, m, k, &mut out);
                            if !lvl.proven(p, k, &out, 2) {
                                b.scan_ring(lvl, p, k, &mut out);
                                if !lvl.search(p, k, &mut out, 3, Some(FINE_RINGS)) {
                                    out.clear();
                                    self.coarse().search(p, k, &mut out, 0, None);
                                }
                            }
                        }
                        found.push((self.order[s], f(&out)));
                    }
                }
                found
            })
            .collect();
        parts.into_iter().flatten().collect()
    }

    /// Number of points of the set within `radius` of `p` (inclusive; p itself counts if it is
    /// one).
    pub fn count_within(&self, p: &[f32; 3], radius: f32) -> usize {
        let r2 = radius * radius;
        let lvl = if f64::from(radius) > 2.0 * self.fine.side {
            self.coarse()
        } else {
            &self.fine
        };
        let reach = (f64::from(radius) / lvl.side).ceil() as usize + 1;
        let (ci, cj) = lvl.column_xy(f64::from(p[0]), f64::from(p[1]));
        let mut n = 0;
        for j in cj.saturating_sub(reach)..=(cj + reach).min(lvl.ny - 1) {
            for i in ci.saturating_sub(reach)..=(ci + reach).min(lvl.nx - 1) {
                let run = lvl.run(j * lvl.nx + i);
                // z within the radius, f32 bounds rounded outwards.
                let (zlo, zhi) = ((p[2] - radius).next_down(), (p[2] + radius).next_up());
                let a = run.partition_point(|q| q[2] < zlo);
                n += run[a..]
                    .iter()
                    .take_while(|q| q[2] <= zhi)
                    .filter(|q| sq(p, q) <= r2)
                    .count();
            }
        }
        n
    }
}

/// The points' extent in x and y; `None` for an empty slice.
fn extent(points: &[[f32; 3]]) -> Option<([f64; 2], [f64; 2])> {
    if points.is_empty() {
        return None;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for a in 0..2 {
            lo[a] = lo[a].min(f64::from(p[a]));
            hi[a] = hi[a].max(f64::from(p[a]));
        }
    }
    Some((lo, hi))
}

/// The first guess of the fine side for `m` points over [lo, hi] queried for `k` nearest: on a
/// surface of density ρ the k-th distance r has π r² ρ = k, so a column of side r holds k/π
/// points; the guess spreads the points evenly over the footprint.
fn first_side(lo: [f64; 2], hi: [f64; 2], m: f64, k: usize) -> f64 {
    let area = ((hi[0] - lo[0]) * (hi[1] - lo[1])).max(1e-12);
    let target = (k.max(1) as f64) / std::f64::consts::PI;
    (target * area / m).sqrt().max(1e-6)
}

impl Level {
    /// The points sorted by column then z (counting sort, then each column), and the order.
    fn new(points: &[[f32; 3]], lo: [f64; 2], hi: [f64; 2], side: f64) -> (Level, Vec<u32>) {
        let m = points.len();
        // At most about two columns per point: a sparse set gets wider columns.
        let cols =
            |s: f64| (((hi[0] - lo[0]) / s).floor() + 1.0) * (((hi[1] - lo[1]) / s).floor() + 1.0);
        let mut side = side;
        while cols(side) > 2.0 * m as f64 + 1024.0 {
            side *= 1.5;
        }
        let nx = ((hi[0] - lo[0]) / side).floor() as usize + 1;
        let ny = ((hi[1] - lo[1]) / side).floor() as usize + 1;
        let mut g = Level {
            pts: Vec::new(),
            col: vec![0; nx * ny + 1],
            x0: lo[0],
            y0: lo[1],
            side,
            nx,
            ny,
        };
        let key: Vec<u32> = points
            .iter()
            .map(|p| {
                let (i, j) = g.column_xy(f64::from(p[0]), f64::from(p[1]));
                (j * nx + i) as u32
            })
            .collect();
        for &c in &key {
            g.col[c as usize + 1] += 1;
        }
        for c in 0..nx * ny {
            g.col[c + 1] += g.col[c];
        }
        let mut next = g.col.clone();
        let mut order = vec![0u32; m];
        for (i, &c) in key.iter().enumerate() {
            order[next[c as usize] as usize] = i as u32;
            next[c as usize] += 1;
        }
        drop((key, next));
        // Each column by (z, index): z's bits made to sort as f32::total_cmp orders them,
        // above the index, one integer compare a step.
        let mut keys = Vec::new();
        for c in 0..nx * ny {
            let run = &mut order[g.col[c] as usize..g.col[c + 1] as usize];
            if run.len() < 2 {
                continue;
            }
            keys.clear();
            keys.extend(
                run.iter()
                    .map(|&i| u64::from(ordered_bits(points[i as usize][2])) << 32 | u64::from(i)),
            );
            keys.sort_unstable();
            for (o, &key) in run.iter_mut().zip(&keys) {
                *o = key as u32;
            }
        }
        g.pts = order.iter().map(|&i| points[i as usize]).collect();
        (g, order)
    }

    fn column_xy(&self, x: f64, y: f64) -> (usize, usize) {
        let i = (((x - self.x0) / self.side).floor().max(0.0) as usize).min(self.nx - 1);
        let j = (((y - self.y0) / self.side).floor().max(0.0) as usize).min(self.ny - 1);
        (i, j)
    }

    fn run(&self, c: usize) -> &[[f32; 3]] {
        &self.pts[self.col[c] as usize..self.col[c + 1] as usize]
    }

    /// Distinct 3-D cells of side s holding points.
    fn occupied_cells(&self) -> usize {
        let mut n = 0;
        for c in 0..self.nx * self.ny {
            let mut last = i64::MIN;
            for p in self.run(c) {
                let z = (f64::from(p[2]) / self.side).floor() as i64;
                n += usize::from(z != last);
                last = z;
            }
        }
        n.max(1)
    }

    /// The k nearest by rings of columns around p's column, into `out`. With
    /// `max_rings`, gives up (false) when that many rings did not prove the answer.
    /// `first` rings are taken as visited already: `out` holds the k nearest of their points.
    fn search(
        &self,
        p: &[f32; 3],
        k: usize,
        out: &mut Vec<f32>,
        first: usize,
        max_rings: Option<usize>,
    ) -> bool {
        let (x, y) = (f64::from(p[0]), f64::from(p[1]));
        let (ci, cj) = self.column_xy(x, y);
        for rho in first.. {
            if rho > 0 {
                // Every unvisited column lies outside the block of rings < rho: prove or stop.
                if self.proven(p, k, out, rho) {
                    return true;
                }
                if max_rings.is_some_and(|m| rho > m) {
                    return false;
                }
            }
            // The ring's columns inside the grid.
            let (ilo, ihi) = (ci as i64 - rho as i64, (ci + rho) as i64);
            let (jlo, jhi) = (cj as i64 - rho as i64, (cj + rho) as i64);
            let in_x = |i: i64| (0..self.nx as i64).contains(&i);
            for j in jlo.max(0)..=jhi.min(self.ny as i64 - 1) {
                if j == jlo || j == jhi {
                    for i in ilo.max(0)..=ihi.min(self.nx as i64 - 1) {
                        self.walk(p, (i as usize, j as usize), k, out);
                    }
                } else {
                    // Inside rows: only the ring's two ends.
                    for i in [ilo, ihi] {
                        if in_x(i) {
                            self.walk(p, (i as usize, j as usize), k, out);
                        }
                    }
                }
            }
        }
        true
    }

    /// True when `out`, the k nearest of the points in the rings < rho (rho ≥ 1) around p's
    /// column, is p's answer: every column beyond lies at least the k-th distance away, or
    /// there is none.
    fn proven(&self, p: &[f32; 3], k: usize, out: &[f32], rho: usize) -> bool {
        let (x, y) = (f64::from(p[0]), f64::from(p[1]));
        let (ci, cj) = self.column_xy(x, y);
        let (i0, i1) = (ci.checked_sub(rho - 1), ci + rho - 1);
        let (j0, j1) = (cj.checked_sub(rho - 1), cj + rho - 1);
        let side_gap = |lo: Option<usize>, hi: usize, n: usize, o: f64, v: f64| {
            let a = match lo {
                Some(l) if l > 0 => v - (o + l as f64 * self.side),
                _ => f64::INFINITY,
            };
            let b = if hi + 1 >= n {
                f64::INFINITY
            } else {
                o + (hi + 1) as f64 * self.side - v
            };
            a.min(b).max(0.0)
        };
        let gap = side_gap(i0, i1, self.nx, self.x0, x).min(side_gap(j0, j1, self.ny, self.y0, y));
        gap.is_infinite() || (out.len() == k && f64::from(out[k - 1]) <= shrink(gap))
    }

    /// Visits column (i, j) from p's z outwards, while a point could still beat the k-th.
    fn walk(&self, p: &[f32; 3], (i, j): (usize, usize), k: usize, out: &mut Vec<f32>) {
        let run = self.run(j * self.nx + i);
        if run.is_empty() {
            return;
        }
        let (x, y, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
        let gx =
            (self.x0 + i as f64 * self.side - x).max(x - (self.x0 + (i + 1) as f64 * self.side));
        let gy =
            (self.y0 + j as f64 * self.side - y).max(y - (self.y0 + (j + 1) as f64 * self.side));
        let dxy2 = shrink(gx.max(0.0)).min(f64::MAX) + shrink(gy.max(0.0));
        // Once k points at distance 0 are found (copies of p), no point can enter the answer:
        // without this stop, a column of n copies was walked through by each of them (n²).
        let beyond = |out: &Vec<f32>, extra: f64| {
            out.len() == k && (out[k - 1] == 0.0 || dxy2 + extra > grow(f64::from(out[k - 1])))
        };
        if beyond(out, 0.0) {
            return;
        }
        let mid = run.partition_point(|q| q[2] < p[2]);
        let (mut down, mut up) = (mid, mid);
        loop {
            let dz_down = (down > 0).then(|| z - f64::from(run[down - 1][2]));
            let dz_up = (up < run.len()).then(|| f64::from(run[up][2]) - z);
            let (take_up, dz) = match (dz_down, dz_up) {
                (None, None) => return,
                (Some(a), None) => (false, a),
                (None, Some(b)) => (true, b),
                (Some(a), Some(b)) => (b < a, a.min(b)),
            };
            if beyond(out, shrink(dz.max(0.0))) {
                return;
            }
            let q = if take_up {
                up += 1;
                &run[up - 1]
            } else {
                down -= 1;
                &run[down]
            };
            offer(out, k, sq(p, q));
        }
    }
}

/// Points of a few columns of a level sorted by z, as columns of x, y, z and each point's sorted
/// position in the level: scratch reused from column to column.
#[derive(Debug, Default)]
struct Sorted {
    keys: Vec<u64>,
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    pos: Vec<u32>,
}

impl Sorted {
    /// The points at sorted positions `ranges`, sorted by z (then position).
    fn fill(&mut self, lvl: &Level, ranges: impl Iterator<Item = (u32, u32)>) {
        self.keys.clear();
        for (a, b) in ranges {
            // z's bits made to sort as the numbers (finite coordinates), above the position.
            self.keys.extend(
                (a..b)
                    .map(|s| u64::from(ordered_bits(lvl.pts[s as usize][2])) << 32 | u64::from(s)),
            );
        }
        self.keys.sort_unstable();
        self.pos.clear();
        self.x.clear();
        self.y.clear();
        self.z.clear();
        for &key in &self.keys {
            let s = key as u32;
            let q = lvl.pts[s as usize];
            self.pos.push(s);
            self.x.push(q[0]);
            self.y.push(q[1]);
            self.z.push(q[2]);
        }
    }

    /// Merges into `out` (the k smallest so far, ascending) the squared distances from p to
    /// these points: a walk outwards in z from `start` (the first point not below p) that
    /// stops on a side where dz² alone reaches the k-th. dz is the f32 difference that [`sq`]
    /// squares, and it only grows along a side, so no point left out could enter.
    fn scan(&self, p: &[f32; 3], start: usize, k: usize, out: &mut Vec<f32>) {
        let (px, py, pz) = (p[0], p[1], p[2]);
        let n = self.z.len();
        let (mut lo, mut hi) = (start, start);
        loop {
            let dz_dn = if lo > 0 {
                pz - self.z[lo - 1]
            } else {
                f32::INFINITY
            };
            let dz_up = if hi < n {
                self.z[hi] - pz
            } else {
                f32::INFINITY
            };
            let (up, dz) = if dz_up <= dz_dn {
                (true, dz_up)
            } else {
                (false, dz_dn)
            };
            if dz == f32::INFINITY || (out.len() == k && dz * dz >= out[k - 1]) {
                return;
            }
            let q = if up {
                hi += 1;
                hi - 1
            } else {
                lo -= 1;
                lo
            };
            offer(
                out,
                k,
                sq(&[px, py, pz], &[self.x[q], self.y[q], self.z[q]]),
            );
        }
    }
}

/// The scratch of one column's queries: the 3 × 3 columns around it (rings 0 and 1) and,
/// built when a query first needs it, ring 2 alone, with a cursor at the current query's z.
#[derive(Debug, Default)]
struct Block {
    inner: Sorted,
    ring: Sorted,
    ring_built: bool,
    cursor: usize,
    column: usize,
}

impl Block {
    /// The block around column c: each row of it is a contiguous run of the level.
    fn fill(&mut self, lvl: &Level, c: usize) {
        let (i, j) = (c % lvl.nx, c / lvl.nx);
        let (i0, i1) = (i.saturating_sub(1), (i + 1).min(lvl.nx - 1));
        let rows = j.saturating_sub(1)..=(j + 1).min(lvl.ny - 1);
        self.inner.fill(
            lvl,
            rows.map(|r| (lvl.col[r * lvl.nx + i0], lvl.col[r * lvl.nx + i1 + 1])),
        );
        self.ring_built = false;
        self.cursor = 0;
        self.column = c;
    }

    /// Ring 2's points merged into `out`, for a query of the column no lower than the last.
    fn scan_ring(&mut self, lvl: &Level, p: &[f32; 3], k: usize, out: &mut Vec<f32>) {
        if !self.ring_built {
            let (i, j) = (self.column % lvl.nx, self.column / lvl.nx);
            let (i0, i1) = (i.saturating_sub(2), (i + 2).min(lvl.nx - 1));
            let run = |r: usize, a: usize, b: usize| {
                (lvl.col[r * lvl.nx + a], lvl.col[r * lvl.nx + b + 1])
            };
            let mut ranges = Vec::with_capacity(8);
            for r in j.saturating_sub(2)..=(j + 2).min(lvl.ny - 1) {
                if r + 2 == j || r == j + 2 {
                    ranges.push(run(r, i0, i1));
                } else {
                    if i >= 2 {
                        ranges.push(run(r, i - 2, i - 2));
                    }
                    if i + 2 < lvl.nx {
                        ranges.push(run(r, i + 2, i + 2));
                    }
                }
            }
            self.ring.fill(lvl, ranges.into_iter());
            self.ring_built = true;
        }
        let z = &self.ring.z;
        while self.cursor < z.len() && z[self.cursor] < p[2] {
            self.cursor += 1;
        }
        self.ring.scan(p, self.cursor, k, out);
    }
}

/// Puts `d` into `out`, the k smallest so far in ascending order, if it is one of them: an
/// insertion from the top (k is small: no search, no call to move the tail).
#[inline]
fn offer(out: &mut Vec<f32>, k: usize, d: f32) {
    if out.len() == k {
        if d >= out[k - 1] {
            return;
        }
        out.pop();
    }
    let mut at = out.len();
    out.push(d);
    while at > 0 && out[at - 1] > d {
        out[at] = out[at - 1];
        at -= 1;
    }
    out[at] = d;
}

/// An f32's bits as an unsigned integer in the order of [`f32::total_cmp`].
#[inline]
fn ordered_bits(v: f32) -> u32 {
    let bits = v.to_bits();
    if bits >> 31 == 1 {
        !bits
    } else {
        bits | 1 << 31
    }
}

/// The f32 squared distance.
#[inline]
fn sq(p: &[f32; 3], q: &[f32; 3]) -> f32 {
    let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
    dx * dx + dy * dy + dz * dz
}

/// The square of a lower bound on a distance, less a relative slack for the f32 rounding of
/// distances and of column edges: a squared distance computed in f32 for a pair at least
/// `bound` apart is not below it.
fn shrink(bound: f64) -> f64 {
    if bound.is_infinite() {
        return f64::INFINITY;
    }
    let b = (bound * (1.0 - 1e-5) - 1e-9).max(0.0);
    b * b
}

/// A squared distance computed in f32, enlarged by the same slack.
fn grow(d2: f64) -> f64 {
    d2 * (1.0 + 1e-4) + 1e-15
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn brute(points: &[[f32; 3]], p: &[f32; 3], k: usize) -> Vec<f32> {
        let mut d: Vec<f32> = points.iter().map(|q| sq(p, q)).collect();
        d.sort_by(f32::total_cmp);
        d.truncate(k);
        d
    }

    /// Surfaces, a line, duplicates and far scatter: every query's k nearest are the brute
    /// force's, bit for bit.
    fn mixed(seed: u64) -> Vec<[f32; 3]> {
        let mut r = Rng::new(seed, 9);
        let mut pts = Vec::new();
        for _ in 0..3000 {
            // A wall and a floor.
            let (u, v) = (r.range(0.0, 5.0), r.range(0.0, 3.0));
            pts.push([u as f32, 2.0, v as f32]);
            pts.push([u as f32, (v + 2.0) as f32, (0.01 * r.normal()) as f32]);
        }
        for i in 0..200 {
            pts.push([8.0, 0.0, i as f32 * 0.05]);
        }
        for _ in 0..50 {
            pts.push([1.0, 1.0, 1.0]);
        }
        for _ in 0..100 {
            pts.push(r.point_in([-50.0, -50.0, 0.0], [50.0, 50.0, 120.0]));
        }
        pts
    }

    #[test]
    fn nearest_match_brute_force() {
        for seed in 0..3 {
            let pts = mixed(seed);
            let g = KnnGrid::new(&pts, 9).unwrap();
            assert_eq!(g.len(), pts.len());
            let mut out = Vec::new();
            for k in [1, 9, 17] {
                for (i, p) in pts.iter().enumerate().step_by(7) {
                    g.nearest_d2(p, k, &mut out);
                    assert_eq!(out, brute(&pts, p, k), "seed {seed} k {k} point {i}");
                }
            }
            // Queries off the set, far outside too.
            let mut r = Rng::new(seed, 3);
            for _ in 0..300 {
                let q = r.point_in([-80.0, -80.0, -20.0], [80.0, 80.0, 150.0]);
                g.nearest_d2(&q, 9, &mut out);
                assert_eq!(out, brute(&pts, &q, 9));
                let n = pts.iter().filter(|p| sq(&q, p) <= 4.0).count();
                assert_eq!(g.count_within(&q, 2.0), n);
            }
        }
    }

    /// The grid for far queries gives the brute force's answers too, near the set and far off.
    #[test]
    fn far_query_grid_matches_brute_force() {
        for seed in 0..3 {
            let pts = mixed(seed);
            let g = KnnGrid::for_far_queries(&pts, 9).unwrap();
            let mut out = Vec::new();
            for p in pts.iter().step_by(11) {
                g.nearest_d2(p, 9, &mut out);
                assert_eq!(out, brute(&pts, p, 9), "seed {seed}");
            }
            let mut r = Rng::new(seed, 4);
            for _ in 0..300 {
                let q = r.point_in([-80.0, -80.0, -20.0], [80.0, 80.0, 150.0]);
                g.nearest_d2(&q, 9, &mut out);
                assert_eq!(out, brute(&pts, &q, 9));
            }
        }
    }

    /// The column-at-a-time answers are the single queries' (and so the brute force's), bit
    /// for bit, for the members picked and only those.
    #[test]
    fn members_answered_together_match_single_queries() {
        for seed in 0..3 {
            let pts = mixed(seed);
            for (build_k, k) in [(9, 1), (9, 9), (9, 17), (2, 9), (30, 9)] {
                let g = KnnGrid::new(&pts, build_k).unwrap();
                let pick = |i: u32| i % 3 != 1;
                let got = g.nearest_of_members(k, pick, |d| d.to_vec());
                assert_eq!(
                    got.len(),
                    (0..pts.len() as u32).filter(|&i| pick(i)).count()
                );
                let mut out = Vec::new();
                for (i, d) in got {
                    assert!(pick(i));
                    g.nearest_d2(&pts[i as usize], k, &mut out);
                    assert_eq!(d, out, "seed {seed} k {k} point {i}");
                    if i % 11 == 0 {
                        assert_eq!(d, brute(&pts, &pts[i as usize], k));
                    }
                }
            }
        }
    }

    #[test]
    fn small_sets() {
        let pts = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 3.0, 0.0]];
        let g = KnnGrid::new(&pts, 8).unwrap();
        let mut out = Vec::new();
        g.nearest_d2(&pts[0], 8, &mut out);
        assert_eq!(out, vec![0.0, 1.0, 9.0]);
        let one = KnnGrid::new(&[[5.0, 5.0, 5.0]], 8).unwrap();
        one.nearest_d2(&[0.0, 0.0, 0.0], 2, &mut out);
        assert_eq!(out, vec![75.0]);
        assert!(KnnGrid::new(&[], 8).is_none());
    }

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config {
            // 64 fixed cases in CI; PROPTEST_CASES / PROPTEST_SEED for a longer hunt.
            cases: std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(64),
            rng_seed: proptest::test_runner::RngSeed::Fixed(
                std::env::var("PROPTEST_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(3),
            ),
            failure_persistence: None,
            ..proptest::test_runner::Config::default()
        })]

        /// Lattice points (ties everywhere, points on column edges, flat and tall sets): every
        /// query's k nearest and radius count are the brute force's, bit for bit.
        #[test]
        fn exact_on_lattices(
            pts in proptest::collection::vec((-40i32..40, -40i32..40, -40i32..40), 1..300),
            scale in proptest::prop_oneof![
                proptest::strategy::Just(0.01f32),
                proptest::strategy::Just(0.37),
                proptest::strategy::Just(5.0),
            ],
            flat in proptest::prop_oneof![
                proptest::strategy::Just(0.0f32),
                proptest::strategy::Just(0.1),
                proptest::strategy::Just(3.0),
            ],
            k in 1usize..12,
            q in (-50i32..50, -50i32..50, -50i32..50),
        ) {
            let p: Vec<[f32; 3]> = pts
                .iter()
                .map(|&(x, y, z)| [x as f32 * scale, y as f32 * scale, z as f32 * scale * flat])
                .collect();
            let g = KnnGrid::new(&p, k).unwrap();
            let q = [q.0 as f32 * scale, q.1 as f32 * scale, q.2 as f32 * scale];
            let mut out = Vec::new();
            let together = g.nearest_of_members(k, |i| i < 40, |d| d.to_vec());
            proptest::prop_assert_eq!(together.len(), p.len().min(40));
            for (i, d) in together {
                proptest::prop_assert_eq!(&d, &brute(&p, &p[i as usize], k));
            }
            for x in p.iter().take(40).chain([&q]) {
                g.nearest_d2(x, k, &mut out);
                proptest::prop_assert_eq!(&out, &brute(&p, x, k));
                let r = 3.0 * scale;
                let n = p.iter().filter(|y| sq(x, y) <= r * r).count();
                proptest::prop_assert_eq!(g.count_within(x, r), n);
            }
        }
    }
}

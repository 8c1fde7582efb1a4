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

/// The coarse grid's side, in fine sides.
const COARSE: f64 = 8.0;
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
    coarse: Level,
    /// Fine sorted position → index in the points given.
    order: Vec<u32>,
}

impl KnnGrid {
    /// Sorts `points` into grids whose side suits queries of `k` neighbours. `None` for an empty
    /// slice.
    pub fn new(points: &[[f32; 3]], k: usize) -> Option<KnnGrid> {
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
        let m = points.len() as f64;
        let area = ((hi[0] - lo[0]) * (hi[1] - lo[1])).max(1e-12);
        // On a surface of density ρ the k-th distance r has π r² ρ = k: a column of side r
        // holds k/π points. First guess: the points spread evenly over the footprint.
        let target = (k.max(1) as f64) / std::f64::consts::PI;
        let s0 = (target * area / m).sqrt().max(1e-6);
        let (mut fine, mut order) = Level::new(points, lo, hi, s0);
        // Surfaces fold (walls, eaves): correct the side from the points per occupied 3-D cell,
        // which grows with s² on a surface.
        let per_cell = m / fine.occupied_cells() as f64;
        let s1 = (s0 * (target / per_cell).sqrt()).max(1e-6);
        if (s1 / s0).ln().abs() > 1.25f64.ln() {
            (fine, order) = Level::new(points, lo, hi, s1);
        }
        let coarse = Level::new(&fine.pts, lo, hi, fine.side * COARSE).0;
        Some(KnnGrid {
            fine,
            coarse,
            order,
        })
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
        if !self.fine.search(p, k, out, Some(FINE_RINGS)) {
            out.clear();
            self.coarse.search(p, k, out, None);
        }
    }

    /// Number of points of the set within `radius` of `p` (inclusive; p itself counts if it is
    /// one).
    pub fn count_within(&self, p: &[f32; 3], radius: f32) -> usize {
        let r2 = radius * radius;
        let lvl = if f64::from(radius) > 2.0 * self.fine.side {
            &self.coarse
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
        for c in 0..nx * ny {
            let run = &mut order[g.col[c] as usize..g.col[c + 1] as usize];
            run.sort_unstable_by(|&a, &b| {
                points[a as usize][2]
                    .total_cmp(&points[b as usize][2])
                    .then(a.cmp(&b))
            });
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

    /// The k nearest by rings of columns around p's column, into `out` (empty on entry). With
    /// `max_rings`, gives up (false) when that many rings did not prove the answer.
    fn search(&self, p: &[f32; 3], k: usize, out: &mut Vec<f32>, max_rings: Option<usize>) -> bool {
        let (x, y) = (f64::from(p[0]), f64::from(p[1]));
        let (ci, cj) = self.column_xy(x, y);
        for rho in 0usize.. {
            if rho > 0 {
                // Every unvisited column lies outside the block of rings < rho: prove or stop.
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
                let gap = side_gap(i0, i1, self.nx, self.x0, x)
                    .min(side_gap(j0, j1, self.ny, self.y0, y));
                if gap.is_infinite() {
                    return true;
                }
                if out.len() == k && f64::from(out[k - 1]) <= shrink(gap) {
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
            let d = sq(p, q);
            if out.len() < k {
                let at = out.partition_point(|&e| e <= d);
                out.insert(at, d);
            } else if d < out[k - 1] {
                out.pop();
                let at = out.partition_point(|&e| e <= d);
                out.insert(at, d);
            }
        }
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

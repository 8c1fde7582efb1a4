//! Neighbourhood work on tiles: the candidate points are sorted into square tiles; each tile is
//! processed with a halo of its neighbours' points wide enough that every answer is the one the
//! whole cloud would give.
//!
//! ```text
//!   ┌─────────┬─────────┐     a tile's core (its own points) plus, from the tiles around
//!   │      ┌──┼──────┐  │     it, the points within h of the core: the halo
//!   │      │  │ core │  │
//!   ├──────┼──┼──────┼──┤     - clusters at distance d: h = d is exact by construction;
//!   │      └──┼──────┘  │     - k nearest neighbours: exact when the k-th distance ≤ the
//!   └─────────┴─────────┘       point's distance to the core's edge + h, else h doubles.
//! ```

use rayon::prelude::*;

use crate::cluster::{Clusters, UnionFind};
use crate::filter::neighbour_distances;
use crate::index::KdTree;

/// Candidate points sorted by tile.
#[derive(Debug, Clone)]
pub struct Tiled {
    /// Coordinates, tile by tile.
    pub pts: Vec<[f32; 3]>,
    /// Each point's id (its index in the input order).
    pub ids: Vec<u32>,
    /// Points of tile t are `start[t]..start[t + 1]`.
    start: Vec<usize>,
    x0: f64,
    y0: f64,
    size: f64,
    nx: usize,
    ny: usize,
}

impl Tiled {
    /// Sorts `pts` (with their `ids`) into tiles of side `size` (a stable counting sort).
    pub fn new(pts: Vec<[f32; 3]>, ids: Vec<u32>, size: f64) -> Tiled {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &pts {
            for a in 0..2 {
                lo[a] = lo[a].min(f64::from(p[a]));
                hi[a] = hi[a].max(f64::from(p[a]));
            }
        }
        if pts.is_empty() {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        let size = size.max(1e-6);
        let nx = ((hi[0] - lo[0]) / size).floor() as usize + 1;
        let ny = ((hi[1] - lo[1]) / size).floor() as usize + 1;
        let mut t = Tiled {
            pts: Vec::new(),
            ids: Vec::new(),
            start: vec![0; nx * ny + 1],
            x0: lo[0],
            y0: lo[1],
            size,
            nx,
            ny,
        };
        let tile_of: Vec<u32> = pts.iter().map(|p| t.tile_of(p) as u32).collect();
        for &k in &tile_of {
            t.start[k as usize + 1] += 1;
        }
        for k in 0..nx * ny {
            t.start[k + 1] += t.start[k];
        }
        let mut next = t.start.clone();
        let mut order = vec![0u32; pts.len()];
        for (i, &k) in tile_of.iter().enumerate() {
            order[next[k as usize]] = i as u32;
            next[k as usize] += 1;
        }
        drop(tile_of);
        // One column at a time, each input freed as soon as it is permuted.
        t.pts = order.iter().map(|&i| pts[i as usize]).collect();
        drop(pts);
        t.ids = order.iter().map(|&i| ids[i as usize]).collect();
        t
    }

    fn tile_of(&self, p: &[f32; 3]) -> usize {
        let i =
            (((f64::from(p[0]) - self.x0) / self.size).floor().max(0.0) as usize).min(self.nx - 1);
        let j =
            (((f64::from(p[1]) - self.y0) / self.size).floor().max(0.0) as usize).min(self.ny - 1);
        j * self.nx + i
    }

    /// Number of tiles.
    pub fn tiles(&self) -> usize {
        self.nx * self.ny
    }

    /// Core box of tile t: [xmin, xmax, ymin, ymax]; sides on the outside of the grid are open
    /// (no point lies beyond them), so they are infinitely far.
    fn core_box(&self, t: usize) -> [f64; 4] {
        let (i, j) = (t % self.nx, t / self.nx);
        let edge = |k: usize, n: usize, o: f64, lo: bool| {
            if (lo && k == 0) || (!lo && k + 1 == n) {
                if lo {
                    f64::NEG_INFINITY
                } else {
                    f64::INFINITY
                }
            } else {
                o + (k + usize::from(!lo)) as f64 * self.size
            }
        };
        [
            edge(i, self.nx, self.x0, true),
            edge(i, self.nx, self.x0, false),
            edge(j, self.ny, self.y0, true),
            edge(j, self.ny, self.y0, false),
        ]
    }

    /// Tile t's points first (positions in tile order), then every other point within `h` of its
    /// core box (for points where `keep` is true, if given).
    fn gather(&self, t: usize, h: f64, keep: Option<&[bool]>) -> (Vec<u32>, usize) {
        let b = self.core_box(t);
        let (i, j) = (t % self.nx, t / self.nx);
        let reach = (h / self.size).ceil() as usize;
        let ok = |p: usize| keep.is_none_or(|k| k[p]);
        let mut out: Vec<u32> = (self.start[t]..self.start[t + 1])
            .filter(|&p| ok(p))
            .map(|p| p as u32)
            .collect();
        let core = out.len();
        for nj in j.saturating_sub(reach)..=(j + reach).min(self.ny - 1) {
            for ni in i.saturating_sub(reach)..=(i + reach).min(self.nx - 1) {
                let u = nj * self.nx + ni;
                if u == t {
                    continue;
                }
                for p in self.start[u]..self.start[u + 1] {
                    let q = self.pts[p];
                    let (x, y) = (f64::from(q[0]), f64::from(q[1]));
                    if ok(p) && x >= b[0] - h && x <= b[1] + h && y >= b[2] - h && y <= b[3] + h {
                        out.push(p as u32);
                    }
                }
            }
        }
        (out, core)
    }

    /// Mean distance to the k nearest neighbours (the point itself excluded) of every point, in
    /// tile order: exactly what the whole cloud gives (see the module docs). `h0` is the first
    /// halo width to try.
    pub fn mean_distances(&self, k: usize, h0: f64) -> Vec<f32> {
        let per_tile: Vec<Vec<f32>> = (0..self.tiles())
            .into_par_iter()
            .map(|t| {
                let n = self.start[t + 1] - self.start[t];
                let mut out = vec![f32::NAN; n];
                let mut todo: Vec<usize> = (0..n).collect();
                let mut h = h0.max(1e-3);
                while !todo.is_empty() {
                    let (set, _) = self.gather(t, h, None);
                    let local: Vec<[f32; 3]> = set.iter().map(|&p| self.pts[p as usize]).collect();
                    let Some(tree) = KdTree::new(&local) else {
                        break;
                    };
                    let b = self.core_box(t);
                    // Core points come first in `set`, in tile order.
                    let queries: Vec<u32> = todo.iter().map(|&i| i as u32).collect();
                    let d = neighbour_distances(&tree, &local, &queries, k);
                    let everything = set.len() == self.pts.len();
                    let mut again = Vec::new();
                    for (&i, &(di, rk, found)) in todo.iter().zip(&d) {
                        let p = local[i];
                        let edge = (f64::from(p[0]) - b[0])
                            .min(b[1] - f64::from(p[0]))
                            .min(f64::from(p[1]) - b[2])
                            .min(b[3] - f64::from(p[1]));
                        // Exact when nothing outside the gathered set can be nearer than the k-th
                        // neighbour found (a set with fewer than k + 1 points proves nothing).
                        if everything || (found == k && f64::from(rk) <= edge + h) {
                            out[i] = di;
                        } else {
                            again.push(i);
                        }
                    }
                    todo = again;
                    h *= 2.0;
                }
                out
            })
            .collect();
        per_tile.concat()
    }

    /// Connected components at `distance` of the points where `keep` is true (positions in tile
    /// order): exactly the whole cloud's components. Others get no label.
    pub fn clusters(&self, distance: f32, keep: &[bool], min_points: usize) -> Clusters {
        let n = self.pts.len();
        let mut sets = UnionFind::new(n);
        let batch = 2 * rayon::current_num_threads().max(1);
        for first in (0..self.tiles()).step_by(batch) {
            let last = (first + batch).min(self.tiles());
            // Per tile: components of core ∪ halo, joined locally, reported as (point, root)
            // pairs; applied to the global sets in tile order.
            let pairs: Vec<Vec<(u32, u32)>> = (first..last)
                .into_par_iter()
                .map(|t| {
                    let (set, _core) = self.gather(t, f64::from(distance), Some(keep));
                    let local: Vec<[f32; 3]> = set.iter().map(|&p| self.pts[p as usize]).collect();
                    // Every pair within the distance among core and halo: halo-halo pairs are
                    // true edges too, so joining them is still exact.
                    let mut uf = UnionFind::new(local.len());
                    crate::cluster::connect(&local, distance, &mut uf);
                    (0..local.len() as u32)
                        .filter_map(|i| {
                            let r = uf.find(i);
                            (r != i).then(|| (set[i as usize], set[r as usize]))
                        })
                        .collect()
                })
                .collect();
            for (a, b) in pairs.into_iter().flatten() {
                sets.union(a, b);
            }
        }
        crate::cluster::label_where(&mut sets, keep, min_points)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
            pts.push([
                r.range(-2.0, 10.0) as f32,
                r.range(-2.0, 10.0) as f32,
                r.range(0.0, 3.0) as f32,
            ]);
        }
        pts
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

    #[test]
    fn tiles_give_the_whole_cloud_answer() {
        for seed in 0..3 {
            let pts = cloud(seed);
            let ids: Vec<u32> = (0..pts.len() as u32).collect();
            let whole = Tiled::new(pts.clone(), ids.clone(), 1e6);
            assert_eq!(whole.tiles(), 1);
            let d_whole = whole.mean_distances(8, 1.0);
            let keep: Vec<bool> = vec![true; pts.len()];
            let c_whole = whole.clusters(0.17, &keep, 1);
            // The reference kernels on the whole cloud agree with the one-tile run.
            let direct = crate::cluster::euclidean_clusters(&pts, 0.17, 1);
            assert_eq!(canonical(&c_whole, &whole.ids), canonical(&direct, &ids));
            for size in [3.0, 1.3, 0.7, 0.31] {
                let t = Tiled::new(pts.clone(), ids.clone(), size);
                assert!(t.tiles() > 1);
                let d = t.mean_distances(8, 0.2);
                let by_id = |tt: &Tiled, d: &[f32]| {
                    let mut v = vec![0f32; pts.len()];
                    for (i, &id) in tt.ids.iter().enumerate() {
                        v[id as usize] = d[i];
                    }
                    v
                };
                assert_eq!(
                    by_id(&t, &d),
                    by_id(&whole, &d_whole),
                    "seed {seed} tile {size}: SOR distances"
                );
                let c = t.clusters(0.17, &keep, 1);
                assert_eq!(
                    canonical(&c, &t.ids),
                    canonical(&c_whole, &whole.ids),
                    "seed {seed} tile {size}: clusters"
                );
                assert_eq!(c.sizes, c_whole.sizes);
            }
        }
    }

    #[test]
    fn masked_points_take_no_part() {
        // Three points in a row, 0.1 apart: without the middle one, the ends are apart.
        let pts = vec![[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]];
        let t = Tiled::new(pts, vec![0, 1, 2], 0.05);
        let c = t.clusters(0.15, &[true, false, true], 1);
        assert_eq!(c.sizes, vec![1, 1]);
        assert_eq!(c.labels[1], None);
        assert_eq!(t.clusters(0.15, &[true; 3], 1).sizes, vec![3]);
    }
}

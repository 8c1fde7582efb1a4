//! The slab lattice: horizontal slabs of `slice` metres, each cut into square cells of `cell`
//! metres, and the sparse occupancy of that lattice by a cloud (count and mean height of the
//! points in each occupied cell of each slab).
//!
//! Memory is bounded by the occupied voxels, not by the points: a shell of N points occupies far
//! fewer cells than N once the cell is a few point spacings wide.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::index::IntMap;
use crate::stream::PointSet;

/// Geometry of the lattice, in absolute coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    /// Lower corner: x, y of cell (0, 0), z of slab 0's bottom.
    pub origin: [f64; 3],
    /// Side of a cell.
    pub cell: f64,
    /// Thickness of a slab.
    pub slice: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Slabs.
    pub nz: usize,
}

impl Lattice {
    /// A lattice over `min..max` (x, y with `margin` empty cells on every side, so outlines
    /// never touch the border) with slabs from `min[2]`.
    pub fn covering(min: [f64; 3], max: [f64; 3], cell: f64, slice: f64, margin: usize) -> Self {
        let pad = margin as f64 * cell;
        let n = |lo: f64, hi: f64, step: f64| ((hi - lo) / step).floor() as usize + 1;
        Lattice {
            origin: [min[0] - pad, min[1] - pad, min[2]],
            cell,
            slice,
            nx: n(min[0], max[0], cell) + 2 * margin,
            ny: n(min[1], max[1], cell) + 2 * margin,
            nz: n(min[2], max[2], slice),
        }
    }

    /// Cells in one slab.
    pub fn plane(&self) -> usize {
        self.nx * self.ny
    }

    /// Cell-slab pairs in the whole lattice.
    pub fn voxels(&self) -> u64 {
        self.plane() as u64 * self.nz as u64
    }

    /// The voxel key of a point and its offset from the voxel's lower corner, if inside.
    pub fn locate(&self, p: [f64; 3]) -> Option<(u64, [f32; 3])> {
        let fx = (p[0] - self.origin[0]) / self.cell;
        let fy = (p[1] - self.origin[1]) / self.cell;
        let fz = (p[2] - self.origin[2]) / self.slice;
        if !(fx >= 0.0 && fy >= 0.0 && fz >= 0.0) {
            return None;
        }
        let (i, j, k) = (fx as usize, fy as usize, fz as usize);
        if i >= self.nx || j >= self.ny || k >= self.nz {
            return None;
        }
        let d = [
            ((fx - i as f64) * self.cell) as f32,
            ((fy - j as f64) * self.cell) as f32,
            ((fz - k as f64) * self.slice) as f32,
        ];
        Some((self.key(i, j, k), d))
    }

    /// The key of cell (`i`, `j`) in slab `k`.
    pub fn key(&self, i: usize, j: usize, k: usize) -> u64 {
        (k as u64 * self.ny as u64 + j as u64) * self.nx as u64 + i as u64
    }

    /// Slab and in-slab cell index of a key.
    pub fn split(&self, key: u64) -> (usize, usize) {
        let plane = self.plane() as u64;
        ((key / plane) as usize, (key % plane) as usize)
    }

    /// Centre of cell index `c` (within a slab).
    pub fn centre(&self, c: usize) -> [f64; 2] {
        let (i, j) = (c % self.nx, c / self.nx);
        [
            self.origin[0] + (i as f64 + 0.5) * self.cell,
            self.origin[1] + (j as f64 + 0.5) * self.cell,
        ]
    }

    /// Absolute x, y of the mean of voxel `v`'s points (one point per occupied cell: the slab
    /// thinned to the grid).
    pub fn mean_xy(&self, v: &Voxel) -> [f64; 2] {
        let c = self.split(v.key).1;
        let mean = v.mean();
        [
            self.origin[0] + (c % self.nx) as f64 * self.cell + mean[0],
            self.origin[1] + (c / self.nx) as f64 * self.cell + mean[1],
        ]
    }

    /// Bottom of slab `k`.
    pub fn bottom(&self, k: usize) -> f64 {
        self.origin[2] + k as f64 * self.slice
    }
}

/// Points in one occupied voxel: how many, and the sum of their offsets from its lower corner
/// (where the surface passes inside the voxel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Voxel {
    /// Lattice key.
    pub key: u64,
    /// Points.
    pub n: u32,
    /// Σ offsets (x, y from the cell's corner, z from the slab's bottom).
    pub sum: [f32; 3],
}

impl Voxel {
    /// Mean offset of the voxel's points from its corner, in cloud units.
    pub fn mean(&self) -> [f64; 3] {
        let n = f64::from(self.n.max(1));
        self.sum.map(|v| f64::from(v) / n)
    }
}

type Acc = (u32, [f32; 3]);

fn accumulate(e: &mut Acc, n: u32, d: [f32; 3]) {
    e.0 += n;
    for (s, v) in e.1.iter_mut().zip(d) {
        *s += v;
    }
}

/// Accumulates points into voxels.
#[derive(Debug, Clone)]
pub struct Occupancy {
    lattice: Lattice,
    map: IntMap<u64, Acc>,
}

impl Occupancy {
    /// An empty occupancy of `lattice`; fails when the lattice is too large to index.
    pub fn new(lattice: Lattice) -> Result<Occupancy> {
        if lattice.voxels() >= 1 << 62 || lattice.plane() == 0 || lattice.nz == 0 {
            return Err(Error::Invalid(format!(
                "a lattice of {} × {} × {} cells cannot be indexed",
                lattice.nx, lattice.ny, lattice.nz
            )));
        }
        Ok(Occupancy {
            lattice,
            map: IntMap::default(),
        })
    }

    /// Adds one point (points outside the lattice are ignored).
    pub fn add(&mut self, p: [f64; 3]) {
        if let Some((key, d)) = self.lattice.locate(p) {
            accumulate(self.map.entry(key).or_default(), 1, d);
        }
    }

    /// The voxels sorted by key (slab by slab).
    pub fn finish(self) -> Voxels {
        Voxels::from_sorted(self.lattice, sorted(self.map))
    }

    /// The occupied voxels of `points`, read once: those of adding them one by one. With more
    /// than one band, the points are dealt in blocks to `bands` bands of slabs, whose maps are
    /// filled in parallel: a band's map stays in cache where one map of every voxel does not. A
    /// voxel's sums still add its points in input order, so the voxels do not depend on
    /// `bands`. Returns the voxels and the points read.
    pub fn of_points(
        lattice: Lattice,
        points: &dyn PointSet,
        bands: usize,
    ) -> Result<(Voxels, u64)> {
        let mut one = Occupancy::new(lattice)?;
        let bands = bands.clamp(1, lattice.nz);
        if bands == 1 {
            let n = points.for_each(&mut |c| {
                (0..c.len()).for_each(|i| one.add(c.absolute(i)));
                Ok(())
            })?;
            return Ok((one.finish(), n));
        }
        let band = |key: u64| lattice.split(key).0 * bands / lattice.nz;
        let mut maps: Vec<IntMap<u64, Acc>> = (0..bands).map(|_| IntMap::default()).collect();
        let mut dealt: Vec<Vec<(u64, [f32; 3])>> = vec![Vec::new(); bands];
        let mut held = 0;
        let n = points.for_each(&mut |c| {
            for i in 0..c.len() {
                if let Some((key, d)) = lattice.locate(c.absolute(i)) {
                    dealt[band(key)].push((key, d));
                    held += 1;
                    if held == BLOCK {
                        take(&mut maps, &mut dealt);
                        held = 0;
                    }
                }
            }
            Ok(())
        })?;
        take(&mut maps, &mut dealt);
        let voxels: Vec<Vec<Voxel>> = maps.into_par_iter().map(sorted).collect();
        Ok((Voxels::from_sorted(lattice, voxels.concat()), n))
    }
}

/// The key on `coarse` (`l` made `fxy` × `fz` coarser) of fine voxel `v`, and its sums of
/// offsets from the coarse voxel's corner.
fn coarse_part(
    l: Lattice,
    coarse: &Lattice,
    (fxy, fz): (usize, usize),
    v: &Voxel,
) -> (u64, [f32; 3]) {
    let (k, c) = l.split(v.key);
    let (i, j) = (c % l.nx, c / l.nx);
    let n = f64::from(v.n);
    let shift = [
        (i % fxy) as f64 * l.cell,
        (j % fxy) as f64 * l.cell,
        (k % fz) as f64 * l.slice,
    ];
    let d = [0, 1, 2].map(|a| v.sum[a] + (shift[a] * n) as f32);
    (coarse.key(i / fxy, j / fxy, k / fz), d)
}

/// Points `Occupancy::of_points` deals before the bands' maps take them: 6 MB of (key,
/// offset), and about twice that held at most, whatever the chunks' size or order.
const BLOCK: usize = 1 << 18;

/// Each band's dealt points into its map, the bands in parallel.
fn take(maps: &mut [IntMap<u64, Acc>], dealt: &mut [Vec<(u64, [f32; 3])>]) {
    let room = BLOCK / maps.len().max(1);
    maps.par_iter_mut()
        .zip(dealt.par_iter_mut())
        .for_each(|(map, points)| {
            for (key, d) in points.drain(..) {
                accumulate(map.entry(key).or_default(), 1, d);
            }
            // A band that took a whole block (points in height order) gives its room back.
            points.shrink_to(room);
        });
}

/// The voxels of `map`, sorted by key.
fn sorted(map: IntMap<u64, Acc>) -> Vec<Voxel> {
    let mut voxels: Vec<Voxel> = map
        .into_iter()
        .map(|(key, (n, sum))| Voxel { key, n, sum })
        .collect();
    voxels.sort_unstable_by_key(|v| v.key);
    voxels
}

/// Occupied voxels, sorted by key, with an index of where each slab starts.
#[derive(Debug, Clone)]
pub struct Voxels {
    /// The lattice.
    pub lattice: Lattice,
    voxels: Vec<Voxel>,
    slab_start: Vec<usize>,
}

impl Voxels {
    fn from_sorted(lattice: Lattice, voxels: Vec<Voxel>) -> Voxels {
        let mut slab_start = Vec::with_capacity(lattice.nz + 1);
        let mut at = 0;
        for k in 0..=lattice.nz {
            let first = lattice.key(0, 0, k);
            while at < voxels.len() && voxels[at].key < first {
                at += 1;
            }
            slab_start.push(at);
        }
        Voxels {
            lattice,
            voxels,
            slab_start,
        }
    }

    /// Occupied voxels of slab `k`, by cell.
    pub fn slab(&self, k: usize) -> &[Voxel] {
        &self.voxels[self.slab_start[k]..self.slab_start[k + 1]]
    }

    /// The occupied voxel of cell `c` in slab `k`, if any.
    pub fn find(&self, k: usize, c: usize) -> Option<&Voxel> {
        let key = self
            .lattice
            .key(c % self.lattice.nx, c / self.lattice.nx, k);
        let slab = self.slab(k);
        slab.binary_search_by_key(&key, |v| v.key)
            .ok()
            .map(|at| &slab[at])
    }

    /// All occupied voxels.
    pub fn all(&self) -> &[Voxel] {
        &self.voxels
    }

    /// Points counted.
    pub fn points(&self) -> u64 {
        self.voxels.iter().map(|v| u64::from(v.n)).sum()
    }

    /// The same points on a lattice `fxy` times coarser in x and y and `fz` times in z (exact:
    /// counts and heights are summed, not resampled).
    pub fn coarsen(&self, fxy: usize, fz: usize) -> Voxels {
        let l = self.lattice;
        let coarse = Lattice {
            origin: l.origin,
            cell: l.cell * fxy as f64,
            slice: l.slice * fz as f64,
            nx: l.nx.div_ceil(fxy),
            ny: l.ny.div_ceil(fxy),
            nz: l.nz.div_ceil(fz),
        };
        // Coarse slab by coarse slab, in parallel: a voxel's sums add its fine voxels in key
        // order either way, and one slab's map stays in cache where the whole lattice's does not.
        let per_slab: Vec<Vec<Voxel>> = (0..coarse.nz)
            .into_par_iter()
            .map(|kc| {
                let mut map: IntMap<u64, Acc> = IntMap::default();
                for k in kc * fz..((kc + 1) * fz).min(l.nz) {
                    for v in self.slab(k) {
                        let (key, d) = coarse_part(l, &coarse, (fxy, fz), v);
                        accumulate(map.entry(key).or_default(), v.n, d);
                    }
                }
                sorted(map)
            })
            .collect();
        let voxels = per_slab.concat();
        Voxels::from_sorted(coarse, voxels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::PointChunk;

    #[test]
    fn locate_and_split_agree() {
        let l = Lattice::covering([0.0, 0.0, 0.0], [1.0, 2.0, 3.0], 0.1, 0.5, 2);
        assert_eq!((l.nx, l.ny, l.nz), (15, 25, 7));
        let (key, d) = l.locate([0.36, 1.05, 1.2]).unwrap();
        let (k, c) = l.split(key);
        assert_eq!(k, 2);
        assert!((d[0] - 0.06).abs() < 1e-6 && (d[2] - 0.2).abs() < 1e-6);
        let [x, y] = l.centre(c);
        assert!((x - 0.35).abs() < 1e-9 && (y - 1.05).abs() < 1e-9);
        assert!(l.locate([-1.0, 0.0, 0.0]).is_none());
        assert!(l.locate([0.0, 0.0, f64::NAN]).is_none());
    }

    /// Points held in chunks of a few hundred, as a stage after the cleaning reads them.
    struct Held(Vec<PointChunk>);

    impl PointSet for Held {
        fn path(&self) -> &std::path::Path {
            std::path::Path::new("held")
        }

        fn decodes_input(&self) -> bool {
            false
        }

        fn for_each(&self, f: &mut dyn FnMut(&PointChunk) -> Result<()>) -> Result<u64> {
            self.0.iter().try_for_each(f)?;
            Ok(self.0.iter().map(|c| c.len() as u64).sum())
        }
    }

    /// The occupancy of `held`'s points added one by one.
    fn one_by_one(l: Lattice, held: &Held) -> Voxels {
        let mut one = Occupancy::new(l).unwrap();
        held.for_each(&mut |c| {
            (0..c.len()).for_each(|i| one.add(c.absolute(i)));
            Ok(())
        })
        .unwrap();
        one.finish()
    }

    /// Dealt to bands in blocks, the voxels are those of adding the points one by one, to the
    /// last bit of every sum: many points to a voxel, some outside the lattice, more than one
    /// block.
    #[test]
    fn occupancy_in_bands_is_the_one_by_one_occupancy() {
        let l = Lattice::covering([0.0, 0.0, 0.0], [2.0, 2.0, 3.0], 0.25, 0.125, 1);
        let mut rng = crate::rng::Rng::new(7, 1);
        let origin = [0.1, -0.2, 0.05];
        let chunks: Vec<PointChunk> = (0..1300)
            .map(|_| {
                let mut c = PointChunk {
                    origin,
                    ..PointChunk::default()
                };
                for _ in 0..300 {
                    let [x, y, z] = rng.point_in([-0.3, -0.3, -0.2], [2.3, 2.3, 3.2]);
                    c.x.push(x);
                    c.y.push(y);
                    c.z.push(z);
                }
                c
            })
            .collect();
        let held = Held(chunks);
        let one = one_by_one(l, &held);
        assert!(
            one.all().len() > 2500 && one.points() > 300_000,
            "{}",
            one.all().len()
        );
        for bands in [1, 2, 7, 1000] {
            let (v, n) = Occupancy::of_points(l, &held, bands).unwrap();
            assert_eq!(n, 390_000);
            assert_eq!(v.all(), one.all(), "{bands} bands");
            assert_eq!(v.slab_start, one.slab_start);
        }
        // One chunk of every point in height order: blocks end inside the chunk, each in one
        // band.
        let mut by_z = PointChunk {
            origin,
            ..PointChunk::default()
        };
        let mut order: Vec<(usize, usize)> = (0..held.0.len())
            .flat_map(|c| (0..held.0[c].len()).map(move |i| (c, i)))
            .collect();
        order.sort_by(|a, b| held.0[a.0].z[a.1].total_cmp(&held.0[b.0].z[b.1]));
        for (c, i) in order {
            let h = &held.0[c];
            by_z.x.push(h.x[i]);
            by_z.y.push(h.y[i]);
            by_z.z.push(h.z[i]);
        }
        let by_z = Held(vec![by_z]);
        let one = one_by_one(l, &by_z);
        for bands in [1, 3, 25] {
            let (v, _) = Occupancy::of_points(l, &by_z, bands).unwrap();
            assert_eq!(v.all(), one.all(), "{bands} bands, in height order");
        }
    }

    /// Coarsened slab by slab in parallel, the voxels are those of one map filled in key order.
    #[test]
    fn coarsening_in_parallel_is_the_sequential_coarsening() {
        let l = Lattice::covering([0.0, 0.0, 0.0], [3.0, 3.0, 2.0], 0.1, 0.1, 2);
        let mut rng = crate::rng::Rng::new(8, 2);
        let mut o = Occupancy::new(l).unwrap();
        for _ in 0..50_000 {
            let [x, y, z] = rng.point_in([0.0; 3], [3.0, 3.0, 2.0]);
            o.add([f64::from(x), f64::from(y), f64::from(z)]);
        }
        let v = o.finish();
        for (fxy, fz) in [(2, 2), (3, 1), (1, 4)] {
            let c = v.coarsen(fxy, fz);
            let mut map: IntMap<u64, Acc> = IntMap::default();
            for w in v.all() {
                let (key, d) = coarse_part(l, &c.lattice, (fxy, fz), w);
                accumulate(map.entry(key).or_default(), w.n, d);
            }
            assert_eq!(c.all(), sorted(map), "{fxy} × {fz}");
            assert_eq!(c.points(), v.points());
        }
    }

    #[test]
    fn coarsening_keeps_counts_and_heights() {
        let l = Lattice::covering([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 0.1, 0.1, 0);
        let mut o = Occupancy::new(l).unwrap();
        let pts = [[0.05, 0.05, 0.05], [0.15, 0.05, 0.15], [0.95, 0.95, 0.95]];
        pts.iter().for_each(|p| o.add(*p));
        let v = o.finish().coarsen(2, 2);
        assert_eq!(v.points(), 3);
        let first = v.slab(0)[0];
        assert_eq!(first.n, 2);
        // Mean offsets (0.1, 0.05, 0.1) in a voxel of 0.2.
        let m = first.mean();
        assert!(
            (m[0] - 0.1).abs() < 1e-6 && (m[1] - 0.05).abs() < 1e-6 && (m[2] - 0.1).abs() < 1e-6
        );
    }
}

//! Connected components at a distance on a voxel grid: cells of side d/√3, so that any two points
//! of one cell are within d of each other and are joined without a single distance computed;
//! then each pair of cells close enough to hold a pair within d is checked, point pair by point
//! pair, only while the two cells are still apart, and no further once one pair joins them. On
//! dense surfaces that costs a few operations per point, where a radius query per point returns
//! every one of its (often a hundred) neighbours.
//!
//! The search runs over the occupied cells, not the points: a union-find of cells (seeded with
//! the sets the caller's points already share), the points copied in cell order, so that the
//! finds and the point pairs read memory close together, and the caller's sets joined once at
//! the end, a cell at a time. The cells are sorted by a radix sort of one word a point (cell key
//! above point index), and a cell's neighbours in one column of cells (one x, y offset) are one
//! run of the sorted keys, found by a cursor per column that only moves forward.

use super::UnionFind;

/// Joins in `sets` (over exactly `points`) every two of `points` at most `distance` apart
/// (inclusive).
pub(crate) fn connect(points: &[[f32; 3]], distance: f32, sets: &mut UnionFind) {
    if points.is_empty() {
        return;
    }
    let side = f64::from(distance) / 3f64.sqrt();
    let key = |p: &[f32; 3]| p.map(|v| floor_i64(f64::from(v) / side));
    let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
    for p in points {
        let k = key(p);
        for a in 0..3 {
            lo[a] = lo[a].min(k[a]);
            hi[a] = hi[a].max(k[a]);
        }
    }
    if let Some(pack) = Packing::new(lo, hi, points.len()) {
        let mut words: Vec<u64> = (0..points.len())
            .map(|i| pack.word(key(&points[i]), i))
            .collect();
        radix_sort(&mut words, pack.index_bits, pack.key_bits);
        let mask = (1u64 << pack.index_bits) - 1;
        let order = words.iter().map(|&w| (w & mask) as u32).collect();
        let cells = Cells::new(order, words.iter().map(|&w| w >> pack.index_bits), points);
        drop(words);
        cells.search(distance, sets, |o| pack.offset(o));
    } else {
        // Cells too far apart to pack (absurd inputs): the triples, by a comparison sort.
        let keys: Vec<[i64; 3]> = points.iter().map(key).collect();
        let mut order: Vec<u32> = (0..points.len() as u32).collect();
        order.sort_unstable_by_key(|&i| keys[i as usize]);
        let sorted: Vec<[i64; 3]> = order.iter().map(|&i| keys[i as usize]).collect();
        Cells::new(order, sorted.into_iter(), points).search(distance, sets, |o| o);
    }
}

/// `v.floor() as i64`, without the call to libm's `floor` that the baseline x86-64 target
/// makes (it has no rounding instruction): the truncation, less one below a negative
/// non-integer. The same value for every f64, NaN and the saturated ends included.
fn floor_i64(v: f64) -> i64 {
    let t = v as i64;
    t.saturating_sub(i64::from(t as f64 > v))
}

/// Cell triples packed into one word, x, y, z from the top, each offset from the lowest cell by
/// a padding, in as few bits as the cells span, with the point's index below them: sorting the
/// words sorts the points by cell (in the order of the triples), and by index within a cell.
struct Packing {
    lo: [i64; 3],
    shift: [u32; 3],
    index_bits: u32,
    key_bits: u32,
}

impl Packing {
    /// A neighbour is at most 2 cells away along an axis: the padding keeps its field from
    /// carrying into the next one, or below zero.
    const PAD: i64 = 4;

    /// `None` when the cells and the indices of `n` points do not fit in one word.
    fn new(lo: [i64; 3], hi: [i64; 3], n: usize) -> Option<Packing> {
        let bits = |v: u64| 64 - v.leading_zeros();
        let width = |a: usize| {
            let span = hi[a].checked_sub(lo[a])?.checked_add(2 * Self::PAD)?;
            Some(bits(span as u64))
        };
        let [wx, wy, wz] = [width(0)?, width(1)?, width(2)?];
        let index_bits = bits(n as u64 - 1);
        let key_bits = wx + wy + wz;
        (key_bits + index_bits <= 64).then_some(Packing {
            lo,
            shift: [wy + wz, wz, 0],
            index_bits,
            key_bits,
        })
    }

    fn word(&self, k: [i64; 3], index: usize) -> u64 {
        let field = |a: usize| ((k[a] - self.lo[a] + Self::PAD) as u64) << self.shift[a];
        ((field(0) | field(1) | field(2)) << self.index_bits) | index as u64
    }

    /// What adding the offset `o` (in cells) adds to a packed key.
    fn offset(&self, o: [i64; 3]) -> i64 {
        (0..3).map(|a| o[a] << self.shift[a]).sum()
    }
}

/// Sorts `words` by their `bits` bits above the lowest `low` (stable, least significant digit
/// first, at most 11 bits a pass): the order the points are in stays within one cell.
fn radix_sort(words: &mut Vec<u64>, low: u32, bits: u32) {
    let passes = bits.div_ceil(11).max(1);
    let digit = bits.div_ceil(passes);
    let mask = (1u64 << digit) - 1;
    let mut spare = vec![0u64; words.len()];
    let mut at = vec![0usize; 1 << digit];
    for pass in 0..passes {
        let shift = low + pass * digit;
        let bucket = |w: u64| ((w >> shift) & mask) as usize;
        at.fill(0);
        for &w in words.iter() {
            at[bucket(w)] += 1;
        }
        if at.contains(&words.len()) {
            continue;
        }
        let mut sum = 0;
        for c in at.iter_mut() {
            (*c, sum) = (sum, sum + *c);
        }
        for &w in words.iter() {
            let b = &mut at[bucket(w)];
            spare[*b] = w;
            *b += 1;
        }
        std::mem::swap(words, &mut spare);
    }
}

/// A cell key: added to an offset's own form, it names the neighbour cell (within the padding
/// of a packed key, so no field carries into another).
trait CellKey: Copy + Ord {
    type Offset: Copy;
    fn offset(self, o: Self::Offset) -> Self;
}

impl CellKey for u64 {
    type Offset = i64;
    fn offset(self, o: i64) -> u64 {
        self.wrapping_add_signed(o)
    }
}

impl CellKey for [i64; 3] {
    type Offset = [i64; 3];
    fn offset(self, o: [i64; 3]) -> [i64; 3] {
        [self[0] + o[0], self[1] + o[1], self[2] + o[2]]
    }
}

/// The occupied cells in ascending key order, and their points in that order.
struct Cells<K> {
    keys: Vec<K>,
    /// Cell c's points are `order[start[c]..start[c + 1]]` (indices into the caller's points).
    start: Vec<u32>,
    order: Vec<u32>,
    /// The points, in `order`.
    pts: Vec<[f32; 3]>,
}

impl<K: CellKey> Cells<K> {
    /// From the points' indices sorted by cell and their cells' keys in that order.
    fn new(order: Vec<u32>, sorted: impl Iterator<Item = K>, points: &[[f32; 3]]) -> Cells<K> {
        let (mut keys, mut start) = (Vec::new(), Vec::new());
        for (i, k) in sorted.enumerate() {
            if keys.last() != Some(&k) {
                keys.push(k);
                start.push(i as u32);
            }
        }
        start.push(order.len() as u32);
        let pts = order.iter().map(|&i| points[i as usize]).collect();
        Cells {
            keys,
            start,
            order,
            pts,
        }
    }

    fn run(&self, c: usize) -> std::ops::Range<usize> {
        self.start[c] as usize..self.start[c + 1] as usize
    }

    /// Joins in `sets` the points of each cell, and the cells holding a pair within `distance`.
    fn search(
        &self,
        distance: f32,
        sets: &mut UnionFind,
        offset_of: impl Fn([i64; 3]) -> K::Offset,
    ) {
        let n = self.keys.len();
        let mut cells = self.seeded(sets);
        let columns = columns(distance, offset_of);
        let d2 = distance * distance;
        // A column's first cell in range grows with the cell's key (translation keeps the
        // order of the triples, and of the packed keys, which never carry): one cursor per
        // column moving forward through the sorted keys, no hash table, no random reads.
        let mut cursor = vec![0usize; columns.len()];
        for a in 0..n {
            let k = self.keys[a];
            let mut root = cells.find(a as u32);
            for (&(first, last), c) in columns.iter().zip(cursor.iter_mut()) {
                let (first, last) = (k.offset(first), k.offset(last));
                while *c < n && self.keys[*c] < first {
                    *c += 1;
                }
                for b in *c..n {
                    if self.keys[b] > last {
                        break;
                    }
                    if cells.find(b as u32) != root && self.touch(a, b, d2) {
                        cells.union(a as u32, b as u32);
                        root = cells.find(a as u32);
                    }
                }
            }
        }
        self.join_points(&mut cells, sets);
    }

    /// The cells' union-find, with the cells holding points of one set of `sets` joined.
    fn seeded(&self, sets: &mut UnionFind) -> UnionFind {
        let mut cells = UnionFind::new(self.keys.len());
        if sets.all_apart() {
            return cells;
        }
        let mut cell_of_set = vec![u32::MAX; self.order.len()];
        for c in 0..self.keys.len() {
            for &i in &self.order[self.run(c)] {
                let at = &mut cell_of_set[sets.find(i) as usize];
                if *at == u32::MAX {
                    *at = c as u32;
                } else {
                    cells.union(*at, c as u32);
                }
            }
        }
        cells
    }

    /// True when a point of cell a and one of cell b are within the distance (squared, `d2`).
    fn touch(&self, a: usize, b: usize, d2: f32) -> bool {
        let other = &self.pts[self.run(b)];
        self.pts[self.run(a)].iter().any(|p| {
            other.iter().any(|q| {
                (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2) <= d2
            })
        })
    }

    /// Joins in `sets` every cell's points, and each cell's first point to its root cell's.
    fn join_points(&self, cells: &mut UnionFind, sets: &mut UnionFind) {
        for c in 0..self.keys.len() {
            let run = self.run(c);
            let first = self.order[run.start];
            for &i in &self.order[run.start + 1..run.end] {
                sets.union(first, i);
            }
            let r = cells.find(c as u32) as usize;
            if r != c {
                sets.union(first, self.order[self.start[r] as usize]);
            }
        }
    }
}

/// The columns of cells whose boxes can hold points within `distance` of a cell's: per x, y
/// offset the first and last z offset, every unordered pair of cells once (the offset is
/// lexicographically positive), as offsets in a key's own form.
fn columns<O>(distance: f32, offset_of: impl Fn([i64; 3]) -> O) -> Vec<(O, O)> {
    let d = f64::from(distance);
    let side = d / 3f64.sqrt();
    // Offsets up to ⌈d / side⌉ = 2 per axis.
    let reach = (d / side).ceil() as i64;
    // The nearest points of two cells are at least (|Δ| − 1)·side apart per axis.
    let near = |o: [i64; 3]| {
        let gap2: f64 = o
            .iter()
            .map(|&c| ((c.abs() - 1).max(0) as f64 * side).powi(2))
            .sum();
        o > [0, 0, 0] && gap2 <= d * d
    };
    let mut out = Vec::new();
    for dx in -reach..=reach {
        for dy in -reach..=reach {
            // The z offsets within reach grow and shrink with |dz|: one run.
            let dz: Vec<i64> = (-reach..=reach).filter(|&z| near([dx, dy, z])).collect();
            if let (Some(&f), Some(&l)) = (dz.first(), dz.last()) {
                debug_assert_eq!(dz.len() as i64, l - f + 1);
                out.push((offset_of([dx, dy, f]), offset_of([dx, dy, l])));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Brute force: the components of every pair at most `d` apart (the same f32 test as the
    /// grid's) and of the pairs `seeds` already joins, as each point's smallest fellow member.
    fn oracle(points: &[[f32; 3]], d: f32, seeds: &[(u32, u32)]) -> Vec<u32> {
        let n = points.len();
        let mut sets = UnionFind::new(n);
        for &(a, b) in seeds {
            sets.union(a, b);
        }
        for i in 0..n {
            for j in i + 1..n {
                let (p, q) = (points[i], points[j]);
                let dd = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                if dd <= d * d {
                    sets.union(i as u32, j as u32);
                }
            }
        }
        smallest_members(&mut sets, n)
    }

    /// Each element's set named by its smallest member: equal for equal partitions.
    fn smallest_members(sets: &mut UnionFind, n: usize) -> Vec<u32> {
        let mut least = vec![u32::MAX; n];
        for i in 0..n as u32 {
            let r = sets.find(i) as usize;
            least[r] = least[r].min(i);
        }
        (0..n as u32)
            .map(|i| least[sets.find(i) as usize])
            .collect()
    }

    fn grid(points: &[[f32; 3]], d: f32, seeds: &[(u32, u32)]) -> Vec<u32> {
        let mut sets = UnionFind::new(points.len());
        for &(a, b) in seeds {
            sets.union(a, b);
        }
        connect(points, d, &mut sets);
        smallest_members(&mut sets, points.len())
    }

    /// Clouds that stress the cells: random, lattices at the distance and at a cell's side
    /// (points on the cells' faces), duplicates, negative coordinates, two points per cell.
    fn clouds(seed: u64, d: f32) -> Vec<Vec<[f32; 3]>> {
        let mut r = Rng::new(seed, 3);
        let random: Vec<[f32; 3]> = (0..700)
            .map(|_| r.point_in([-2.0, -1.5, -0.5], [2.0, 1.5, 0.5]))
            .collect();
        let lattice = |step: f32, m: i32| {
            let mut v = Vec::new();
            for i in -m..m {
                for j in -m..m {
                    for k in 0..3 {
                        v.push([i as f32 * step, j as f32 * step, k as f32 * step * 1.5]);
                    }
                }
            }
            v
        };
        let side = (f64::from(d) / 3f64.sqrt()) as f32;
        let mut dups = random[..200].to_vec();
        dups.extend_from_slice(&random[..100]);
        let sparse: Vec<[f32; 3]> = (0..500)
            .map(|_| r.point_in([0.0, 0.0, 0.0], [30.0 * d as f64, 30.0 * d as f64, 3.0]))
            .collect();
        vec![
            random,
            lattice(d, 9),
            lattice(side, 9),
            lattice(d * 1.0001, 8),
            dups,
            sparse,
        ]
    }

    #[test]
    fn connect_matches_brute_force() {
        for seed in 0..3 {
            for d in [0.05f32, 0.111, 0.223, 0.446] {
                for (c, pts) in clouds(seed, d).iter().enumerate() {
                    assert_eq!(
                        grid(pts, d, &[]),
                        oracle(pts, d, &[]),
                        "seed {seed} d {d} cloud {c}"
                    );
                }
            }
        }
    }

    #[test]
    fn connect_keeps_and_uses_the_sets_it_is_given() {
        // Seeded sets (the finer partition of `coarsen_sets`, or any pairs): the result is the
        // components of the seeds and the distance edges together.
        let mut r = Rng::new(7, 9);
        for d in [0.05f32, 0.223] {
            for pts in clouds(5, d) {
                let n = pts.len() as u64;
                let seeds: Vec<(u32, u32)> = (0..n / 5)
                    .map(|_| ((r.next_u64() % n) as u32, (r.next_u64() % n) as u32))
                    .collect();
                assert_eq!(grid(&pts, d, &seeds), oracle(&pts, d, &seeds), "d {d}");
                // The components at d/2 as seeds give the components at d.
                let finer: Vec<(u32, u32)> = grid(&pts, d / 2.0, &[])
                    .iter()
                    .enumerate()
                    .map(|(i, &m)| (i as u32, m))
                    .collect();
                assert_eq!(grid(&pts, d, &finer), oracle(&pts, d, &[]), "d {d}");
            }
        }
    }

    #[test]
    fn cells_too_far_apart_to_pack_take_the_triples() {
        // 10^6 m apart at 0.05 m: 2 · 25 bits of cells and more, past one word with the index.
        let mut pts = clouds(1, 0.05).swap_remove(0);
        let far: Vec<[f32; 3]> = pts.iter().map(|p| [p[0] + 1e6, p[1] - 1e6, p[2]]).collect();
        pts.extend(far);
        assert!(Packing::new([0; 3], [20_000_000, 20_000_000, 20], pts.len()).is_none());
        assert_eq!(grid(&pts, 0.05, &[]), oracle(&pts, 0.05, &[]));
        // A single point, and one cell.
        assert_eq!(grid(&[[1.0, 2.0, 3.0]], 0.1, &[]), vec![0]);
        assert_eq!(grid(&[[0.0; 3]; 5], 0.1, &[]), vec![0; 5]);
    }

    #[test]
    fn radix_sort_sorts_by_the_bits_it_is_given() {
        let mut r = Rng::new(3, 4);
        for bits in [1u32, 7, 11, 12, 23, 33, 44] {
            let words: Vec<u64> = (0..5000u64)
                .map(|i| ((r.next_u64() % (1 << bits)) << 20) | i)
                .collect();
            let (mut got, mut want) = (words.clone(), words);
            radix_sort(&mut got, 20, bits);
            want.sort_unstable();
            assert_eq!(got, want, "{bits} bits");
        }
    }

    #[test]
    fn floor_i64_is_floor() {
        let mut v = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.5,
            -2.5,
            1e-300,
            -1e-300,
            4e15 + 0.5,
        ];
        v.extend([
            -4e15 - 0.5,
            9.3e18,
            -9.3e18,
            1e300,
            -1e300,
            f64::NAN,
            f64::INFINITY,
        ]);
        v.extend([
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            0.999_999_999_999,
            -0.999_999_999_999,
        ]);
        v.extend((0..2000).map(|i| (i as f64 - 1000.0) * 0.0137));
        for x in v {
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
        }
    }
}

//! Connected components at a distance on a voxel grid: cells of side d/√3, so that any two points
//! of one cell are within d of each other and are joined without a single distance computed;
//! then each pair of cells close enough to hold a pair within d is checked, point pair by point
//! pair, only while the two cells are still apart, and no further once one pair joins them. On
//! dense surfaces that costs a few operations per point, where a radius query per point returns
//! every one of its (often a hundred) neighbours.

use super::UnionFind;

/// Joins in `sets` every two of `points` at most `distance` apart (inclusive).
pub(crate) fn connect(points: &[[f32; 3]], distance: f32, sets: &mut UnionFind) {
    if points.is_empty() {
        return;
    }
    let d = f64::from(distance);
    let side = d / 3f64.sqrt();
    let key = |p: &[f32; 3]| p.map(|v| floor_i64(f64::from(v) / side));
    let cells3: Vec<[i64; 3]> = points.iter().map(key).collect();
    // Cells offset from the lowest by at most 2^20 along every axis (all but absurd inputs)
    // are packed into one word, 21 bits per axis in x, y, z order: one multiply to hash, one
    // compare to sort, the same order as the triples.
    let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
    for k in &cells3 {
        for a in 0..3 {
            lo[a] = lo[a].min(k[a]);
            hi[a] = hi[a].max(k[a]);
        }
    }
    const BITS: u32 = 21;
    const PAD: i64 = 4;
    if (0..3).all(|a| hi[a] - lo[a] + 2 * PAD < 1 << BITS) {
        let pack = |k: [i64; 3]| {
            let c = |a: usize| (k[a] - lo[a] + PAD) as u64;
            (c(0) << (2 * BITS)) | (c(1) << BITS) | c(2)
        };
        let keys: Vec<u64> = cells3.into_iter().map(pack).collect();
        let shift = |o: [i64; 3]| (o[0] << (2 * BITS)) + (o[1] << BITS) + o[2];
        join_cells(points, distance, sets, &keys, shift);
    } else {
        join_cells(points, distance, sets, &cells3, |o| o);
    }
}

/// `v.floor() as i64`, without the call to libm's `floor` that the baseline x86-64 target
/// makes (it has no rounding instruction): the truncation, less one below a negative
/// non-integer. The same value for every f64, NaN and the saturated ends included.
fn floor_i64(v: f64) -> i64 {
    let t = v as i64;
    t.saturating_sub(i64::from(t as f64 > v))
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

fn join_cells<K: CellKey>(
    points: &[[f32; 3]],
    distance: f32,
    sets: &mut UnionFind,
    keys: &[K],
    offset_of: impl Fn([i64; 3]) -> K::Offset,
) {
    let d = f64::from(distance);
    let side = d / 3f64.sqrt();
    // Points sorted by cell: each cell is a run.
    let mut order: Vec<u32> = (0..points.len() as u32).collect();
    order.sort_unstable_by_key(|&i| keys[i as usize]);
    // The occupied cells in ascending key order, and each one's run of `order`.
    let mut sorted: Vec<K> = Vec::new();
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut start = 0;
    for i in 1..=order.len() {
        if i == order.len() || keys[order[i] as usize] != keys[order[start] as usize] {
            runs.push((start, i));
            sorted.push(keys[order[start] as usize]);
            // Within a cell every pair is within d.
            for j in start + 1..i {
                sets.union(order[start], order[j]);
            }
            start = i;
        }
    }
    // Cells whose boxes can hold points within d: offsets up to ⌈d / side⌉ = 2 per axis, each
    // unordered pair once (the offset is lexicographically positive).
    let reach = (d / side).ceil() as i64;
    let mut offsets = Vec::new();
    for dx in -reach..=reach {
        for dy in -reach..=reach {
            for dz in -reach..=reach {
                let o = [dx, dy, dz];
                if o > [0, 0, 0] {
                    // The nearest points of two cells are at least (|Δ| − 1)·side apart per axis.
                    let gap2: f64 = o
                        .iter()
                        .map(|&c| ((c.abs() - 1).max(0) as f64 * side).powi(2))
                        .sum();
                    if gap2 <= d * d {
                        offsets.push(offset_of(o));
                    }
                }
            }
        }
    }
    let d2 = distance * distance;
    // The cells in key order (as the points were sorted). A cell's neighbour at a given offset
    // has a key that grows with the cell's (translation keeps the order of the triples, and of
    // the packed keys, which never carry), so each offset's neighbour is found by a cursor
    // moving forward through the sorted keys: no hash table, no random reads.
    let mut cursor = vec![0usize; offsets.len()];
    for (&k, &(a0, a1)) in sorted.iter().zip(&runs) {
        for (&o, c) in offsets.iter().zip(cursor.iter_mut()) {
            let want = k.offset(o);
            while *c < sorted.len() && sorted[*c] < want {
                *c += 1;
            }
            if *c == sorted.len() || sorted[*c] != want {
                continue;
            }
            let (b0, b1) = runs[*c];
            if sets.find(order[a0]) == sets.find(order[b0]) {
                continue;
            }
            'pairs: for &i in &order[a0..a1] {
                let p = points[i as usize];
                for &j in &order[b0..b1] {
                    let q = points[j as usize];
                    let dd = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                    if dd <= d2 {
                        sets.union(i, j);
                        break 'pairs;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::floor_i64;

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

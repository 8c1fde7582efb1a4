//! Clusters as connected components of the graph whose edges join points at most `distance`
//! apart: exactly MATLAB's `pcsegdist(..., "exhaustive")` (DBSCAN with minPts 1) and PCL's
//! `EuclideanClusterExtraction`, which both find these components (MATLAB's default
//! "approximate" search can split a component; zedi never does).

use super::UnionFind;

/// Cluster labels of a point set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Clusters {
    /// Per point: its cluster, numbered 0.. by decreasing size (ties: by smallest point index),
    /// or `None` for points in clusters smaller than the minimum.
    pub labels: Vec<Option<u32>>,
    /// Size of each cluster, largest first.
    pub sizes: Vec<u32>,
}

/// Connected components at `distance` (inclusive) of `points`, keeping clusters of at least
/// `min_points` points.
pub fn euclidean_clusters(points: &[[f32; 3]], distance: f32, min_points: usize) -> Clusters {
    let n = points.len();
    let mut sets = UnionFind::new(n);
    super::connect(points, distance, &mut sets);
    label_where(&mut sets, &vec![true; n], min_points)
}

/// Numbers the sets of `sets` restricted to the points where `keep` is true, by decreasing size
/// (ties by their smallest member), dropping sets smaller than `min_points`. Points not kept get
/// no label (their sets must hold no kept point).
pub(crate) fn label_where(sets: &mut UnionFind, keep: &[bool], min_points: usize) -> Clusters {
    let roots = ranked_sets(sets, keep, min_points);
    let n = keep.len();
    let mut id = vec![None; n];
    for (k, r) in roots.iter().enumerate() {
        id[r.root as usize] = Some(k as u32);
    }
    let labels = (0..n as u32)
        .map(|i| {
            if keep[i as usize] {
                id[sets.find(i) as usize]
            } else {
                None
            }
        })
        .collect();
    Clusters {
        labels,
        sizes: roots.iter().map(|r| r.size).collect(),
    }
}

/// One set of a partition, as ranked by [`ranked_sets`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RankedSet {
    /// Points in it.
    pub size: u32,
    /// Its smallest member.
    pub first: u32,
    /// Its representative in the union-find.
    pub root: u32,
}

/// The sets holding points where `keep` is true, of at least `min_points`, by decreasing size
/// (ties by smallest member): a bit per point of scratch, so that a caller needing only the
/// largest set never holds a label per point. Sets with a kept point must hold no other.
pub fn ranked_sets(sets: &mut UnionFind, keep: &[bool], min_points: usize) -> Vec<RankedSet> {
    let n = keep.len();
    let mut seen = vec![0u64; n.div_ceil(64)];
    let mut roots = Vec::new();
    for i in (0..n as u32).filter(|&i| keep[i as usize]) {
        let r = sets.find(i);
        let (w, b) = (r as usize / 64, r % 64);
        if (seen[w] >> b) & 1 == 0 {
            seen[w] |= 1 << b;
            // Ascending scan: the first member met is the smallest.
            let size = sets.set_size(r);
            if size as usize >= min_points.max(1) {
                roots.push(RankedSet {
                    size,
                    first: i,
                    root: r,
                });
            }
        }
    }
    roots.sort_by(|a, b| b.size.cmp(&a.size).then(a.first.cmp(&b.first)));
    roots
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Brute force: components by repeated flooding over all pairs.
    fn oracle(points: &[[f32; 3]], d: f32) -> Vec<usize> {
        let n = points.len();
        let mut comp = vec![usize::MAX; n];
        let mut next = 0;
        for s in 0..n {
            if comp[s] != usize::MAX {
                continue;
            }
            let mut stack = vec![s];
            comp[s] = next;
            while let Some(i) = stack.pop() {
                for j in 0..n {
                    let dd: f32 = (0..3).map(|k| (points[i][k] - points[j][k]).powi(2)).sum();
                    if comp[j] == usize::MAX && dd <= d * d {
                        comp[j] = next;
                        stack.push(j);
                    }
                }
            }
            next += 1;
        }
        comp
    }

    /// Two labelings are the same partition.
    fn same_partition(a: &[Option<u32>], b: &[usize]) -> bool {
        let mut ab = std::collections::HashMap::new();
        let mut ba = std::collections::HashMap::new();
        a.iter().zip(b).all(|(x, y)| {
            let x = x.expect("min_points 1 keeps every point");
            *ab.entry(x).or_insert(*y) == *y && *ba.entry(*y).or_insert(x) == x
        })
    }

    #[test]
    fn matches_brute_force_on_random_points() {
        for seed in 0..5 {
            let mut rng = Rng::new(seed, 1);
            let pts: Vec<[f32; 3]> = (0..600)
                .map(|_| {
                    [
                        rng.range(0.0, 4.0) as f32,
                        rng.range(0.0, 4.0) as f32,
                        rng.range(0.0, 1.0) as f32,
                    ]
                })
                .collect();
            for d in [0.1f32, 0.2, 0.35] {
                let got = euclidean_clusters(&pts, d, 1);
                assert!(
                    same_partition(&got.labels, &oracle(&pts, d)),
                    "seed {seed} d {d}"
                );
                assert_eq!(got.sizes.iter().sum::<u32>(), 600);
                assert!(got.sizes.windows(2).all(|w| w[0] >= w[1]));
            }
        }
    }

    #[test]
    fn two_clusters_point_18_cm_apart() {
        // Two dense lines 0.18 m apart: two clusters at 0.17 m, one at 0.19 m.
        let mut pts = Vec::new();
        for i in 0..100 {
            let y = i as f32 * 0.05;
            pts.push([0.0, y, 0.0]);
            pts.push([0.18, y, 0.0]);
        }
        assert_eq!(euclidean_clusters(&pts, 0.17, 1).sizes, vec![100, 100]);
        assert_eq!(euclidean_clusters(&pts, 0.19, 1).sizes, vec![200]);
    }

    #[test]
    fn small_clusters_are_dropped_and_numbering_is_by_size() {
        let mut pts: Vec<[f32; 3]> = (0..10).map(|i| [i as f32 * 0.1, 0.0, 0.0]).collect();
        pts.extend((0..3).map(|i| [100.0 + i as f32 * 0.1, 0.0, 0.0]));
        pts.push([50.0, 50.0, 50.0]);
        pts.splice(0..0, (0..20).map(|i| [-50.0, i as f32 * 0.1, 0.0]));
        let c = euclidean_clusters(&pts, 0.15, 3);
        assert_eq!(c.sizes, vec![20, 10, 3]);
        assert_eq!(c.labels[0], Some(0));
        assert_eq!(c.labels[20], Some(1));
        assert_eq!(c.labels[30], Some(2));
        assert_eq!(c.labels[33], None);
        assert!(euclidean_clusters(&[], 1.0, 1).sizes.is_empty());
    }
}

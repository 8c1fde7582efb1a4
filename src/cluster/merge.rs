//! Union-find (disjoint sets) with union by size and path halving: near-constant time per
//! operation, and the structure that joins clusters found on both sides of a tile seam.

/// Disjoint sets over `0..n`.
#[derive(Debug, Clone)]
pub struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
    /// Number of sets.
    sets: usize,
}

impl UnionFind {
    /// `n` singletons.
    pub fn new(n: usize) -> UnionFind {
        UnionFind {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
            sets: n,
        }
    }

    /// The sets of a partition given as each element's representative (`roots[r] == r` for a
    /// representative, as [`UnionFind::roots`] gives them).
    pub fn from_roots(roots: &[u32]) -> UnionFind {
        let mut size = vec![0; roots.len()];
        for &r in roots {
            size[r as usize] += 1;
        }
        let sets = size.iter().filter(|&&s| s > 0).count();
        UnionFind {
            parent: roots.to_vec(),
            size,
            sets,
        }
    }

    /// Every element's representative: the partition in 4 bytes an element.
    pub fn roots(&mut self) -> Vec<u32> {
        (0..self.parent.len() as u32)
            .map(|i| self.find(i))
            .collect()
    }

    /// The representative of `i`'s set.
    pub fn find(&mut self, mut i: u32) -> u32 {
        while self.parent[i as usize] != i {
            let p = self.parent[i as usize];
            self.parent[i as usize] = self.parent[p as usize];
            i = p;
        }
        i
    }

    /// Joins the sets of `a` and `b`; true if they were apart.
    pub fn union(&mut self, a: u32, b: u32) -> bool {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return false;
        }
        if self.size[a as usize] < self.size[b as usize] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b as usize] = a;
        self.size[a as usize] += self.size[b as usize];
        self.sets -= 1;
        true
    }

    /// True while no two elements are in one set.
    pub fn all_apart(&self) -> bool {
        self.sets == self.parent.len()
    }

    /// Size of `i`'s set.
    pub fn set_size(&mut self, i: u32) -> u32 {
        let r = self.find(i);
        self.size[r as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::UnionFind;

    #[test]
    fn all_apart_until_a_union_joins_two() {
        let mut u = UnionFind::new(4);
        assert!(u.all_apart());
        assert!(!u.union(2, 2));
        assert!(u.all_apart());
        assert!(u.union(1, 3));
        assert!(!u.all_apart());
        assert!(UnionFind::from_roots(&[0, 1, 2]).all_apart());
        assert!(!UnionFind::from_roots(&[0, 0, 2]).all_apart());
        assert!(!UnionFind::from_roots(&u.roots()).all_apart());
    }
}

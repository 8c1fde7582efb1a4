//! The one bounded, deterministic uniform sample of a stream (reservoir sampling, Vitter's
//! Algorithm R): after n items every item has been kept with probability k/n, in memory for k
//! items, and the same stream gives the same sample. The Hough baseline's points, the report's
//! 3-D view and the volume's spacing seeds are drawn with it.

use crate::rng::Rng;

/// Seed of the samples that take no seed of their own, fixed so that a run is reproducible.
const SEED: u64 = 0x4854_3344; // "HT3D"

/// Keeps a uniform sample of at most `capacity` items (points, by default) of everything pushed.
#[derive(Debug, Clone)]
pub struct Reservoir<T = [f64; 3]> {
    capacity: usize,
    seen: u64,
    rng: Rng,
    points: Vec<T>,
}

impl<T> Reservoir<T> {
    /// An empty reservoir for `capacity` points (at least 1), with the fixed seed.
    pub fn new(capacity: usize) -> Reservoir<T> {
        Reservoir::seeded(capacity, Rng::new(SEED, 0))
    }

    /// An empty reservoir for `capacity` points (at least 1) drawing from `rng`.
    pub(crate) fn seeded(capacity: usize, rng: Rng) -> Reservoir<T> {
        Reservoir {
            capacity: capacity.max(1),
            seen: 0,
            rng,
            points: Vec::new(),
        }
    }

    /// Offers one point.
    pub fn push(&mut self, p: T) {
        if self.points.len() < self.capacity {
            self.points.push(p);
        } else {
            // Uniform in 0..=seen (the modulo's bias is below 2⁻⁴⁰ at any count a cloud has).
            let j = self.rng.next_u64() % (self.seen + 1);
            if (j as usize) < self.capacity {
                self.points[j as usize] = p;
            }
        }
        self.seen += 1;
    }

    /// Points offered so far.
    pub fn seen(&self) -> u64 {
        self.seen
    }

    /// Whether points were dropped (more were offered than fit).
    pub fn sampled(&self) -> bool {
        self.seen > self.points.len() as u64
    }

    /// The sample.
    pub fn into_points(self) -> Vec<T> {
        self.points
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_everything_below_capacity_and_a_uniform_sample_above() {
        let mut r = Reservoir::new(10);
        (0..5).for_each(|i| r.push([i as f64, 0.0, 0.0]));
        assert!(!r.sampled());
        assert_eq!(r.into_points().len(), 5);

        let mut r = Reservoir::new(1000);
        (0..10_000).for_each(|i| r.push([i as f64, 0.0, 0.0]));
        assert!(r.sampled());
        assert_eq!(r.seen(), 10_000);
        let pts = r.clone().into_points();
        assert_eq!(pts.len(), 1000);
        // A uniform sample of 0..10000 has mean ≈ 5000 (sd of the mean ≈ 91).
        let mean = pts.iter().map(|p| p[0]).sum::<f64>() / 1000.0;
        assert!((mean - 5000.0).abs() < 400.0, "{mean}");
        // Deterministic.
        let mut again = Reservoir::new(1000);
        (0..10_000).for_each(|i| again.push([i as f64, 0.0, 0.0]));
        assert_eq!(again.into_points(), pts);
    }
}

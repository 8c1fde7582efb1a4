//! A small seeded generator (SplitMix64): fast, well mixed, and the same on every platform, so
//! scenes and sample-based fits are reproducible for a seed.

/// SplitMix64 (Steele, Lea & Flood, "Fast splittable pseudorandom number generators", 2014).
#[derive(Debug, Clone)]
pub(crate) struct Rng(u64);

impl Rng {
    /// A generator for stream `stream` of seed `seed`: streams of one seed are independent.
    pub(crate) fn new(seed: u64, stream: u64) -> Rng {
        let mut r = Rng(seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03));
        r.next_u64();
        r
    }

    /// The bare SplitMix64 sequence whose state starts at `state` (no stream mixing).
    pub(crate) fn from_state(state: u64) -> Rng {
        Rng(state)
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(crate) fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [a, b).
    pub(crate) fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f64()
    }

    /// A point uniform in the box [lo, hi), as f32 (test clouds).
    #[cfg(test)]
    pub(crate) fn point_in(&mut self, lo: [f64; 3], hi: [f64; 3]) -> [f32; 3] {
        [0, 1, 2].map(|a| self.range(lo[a], hi[a]) as f32)
    }

    /// Standard normal (Box–Muller).
    pub(crate) fn normal(&mut self) -> f64 {
        let u = 1.0 - self.f64(); // (0, 1]
        let v = self.f64();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    /// An index in 0..n chosen with probability proportional to `weights[i]`.
    pub(crate) fn pick(&mut self, cumulative: &[f64]) -> usize {
        let total = *cumulative.last().expect("invariant: at least one weight");
        let t = self.f64() * total;
        cumulative
            .partition_point(|&c| c <= t)
            .min(cumulative.len() - 1)
    }
}

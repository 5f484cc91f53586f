//! A small seeded generator (SplitMix64) with Gaussian samples: a run is the same for a seed.

#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }

    /// Where the stream is (for a checkpoint); [`Self::resume`] goes on from it.
    pub fn state(&self) -> u64 {
        self.0
    }

    pub fn resume(state: u64) -> Self {
        Self(state)
    }

    /// An independent stream for part `k` of the world (each person, each sensor).
    pub fn fork(&mut self, k: u64) -> Self {
        Self(self.next_u64() ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        (self.uniform() * n as f64) as usize % n.max(1)
    }

    /// Standard normal (Box–Muller).
    pub fn gaussian(&mut self) -> f64 {
        let u1 = self.uniform().max(f64::MIN_POSITIVE);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A hash of a few integers to [0, 1): the colour of a texture cell, stable across runs.
pub fn hash01(parts: &[i64]) -> f64 {
    let mut r = Rng::new(0);
    for &p in parts {
        r.0 ^= p as u64;
        r.next_u64();
    }
    r.uniform()
}

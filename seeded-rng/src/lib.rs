//! The one seeded generator of ActionPool, so that a run is the same for a seed: the pool's
//! roulette and exploratory selection, the simulator's world, the random test EL, the chaos runs;
//! and `mix` and `hash01`, which scatter integers the same way in every run. No IO and no
//! dependencies.

/// SplitMix64 (Steele, Lea and Flood, 2014): 64 bits of state, a fixed increment and a finaliser
/// that scatters nearby states; not for cryptography.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SplitMix64(u64);

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

impl SplitMix64 {
    /// The generator whose state is `state` (a saved [`Self::state`] goes on from there).
    pub const fn new(state: u64) -> Self {
        Self(state)
    }

    /// A generator for a user's seed: small seeds (0, 1, 2 …) start far apart.
    pub const fn seeded(seed: u64) -> Self {
        Self(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }

    /// Where the stream is, for a checkpoint.
    pub const fn state(&self) -> u64 {
        self.0
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(GOLDEN);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `0..n` (0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.uniform() * n as f64) as usize % n.max(1)
    }

    /// Standard normal (Box–Muller).
    pub fn gaussian(&mut self) -> f64 {
        let u1 = self.uniform().max(f64::MIN_POSITIVE);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// An independent stream for part `k` (each person, each sensor of a world).
    pub fn fork(&mut self, k: u64) -> Self {
        Self(self.next_u64() ^ k.wrapping_mul(GOLDEN))
    }
}

/// SplitMix64's output for state `x`: a bijection on u64 that scatters nearby inputs.
pub fn mix(x: u64) -> u64 {
    SplitMix64::new(x).next_u64()
}

/// A few integers hashed to [0, 1), the same in every run (a texture cell's colour).
pub fn hash01(parts: &[i64]) -> f64 {
    let mut r = SplitMix64::seeded(0);
    for &p in parts {
        r = SplitMix64::new(r.state() ^ p as u64);
        r.next_u64();
    }
    r.uniform()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_seed_gives_the_same_stream_and_a_saved_state_goes_on_from_it() {
        let mut a = SplitMix64::seeded(7);
        let mut b = SplitMix64::seeded(7);
        let first: Vec<u64> = (0..5).map(|_| a.next_u64()).collect();
        assert_eq!(first, (0..5).map(|_| b.next_u64()).collect::<Vec<_>>());
        let mut again = SplitMix64::new(a.state());
        assert_eq!(again.next_u64(), a.next_u64());
        assert_ne!(
            SplitMix64::seeded(8).next_u64(),
            SplitMix64::seeded(7).next_u64()
        );
    }

    #[test]
    fn the_reference_outputs_of_splitmix64() {
        // The first outputs for state 0 published with the algorithm.
        let mut g = SplitMix64::new(0);
        assert_eq!(g.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(g.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(mix(0), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn uniform_below_and_gaussian_stay_in_range() {
        let mut g = SplitMix64::seeded(1);
        let mut sum = 0.0;
        for _ in 0..10_000 {
            let u = g.uniform();
            assert!((0.0..1.0).contains(&u));
            assert!(g.below(7) < 7);
            sum += g.gaussian();
        }
        assert!((sum / 10_000.0).abs() < 0.05, "mean {}", sum / 10_000.0);
        assert_eq!(g.below(0), 0);
    }
}

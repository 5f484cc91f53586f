//! The simulator's seeded generator: one SplitMix64 for the whole workspace (the `numbers`
//! crate), so a run is the same for a seed. `Rng::seeded(seed)` starts a world, each part of it
//! forks its own stream, and a checkpoint keeps `state()` to go on with `Rng::new(state)`.

pub use numbers::{SplitMix64 as Rng, hash01};

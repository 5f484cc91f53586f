//! The simulator's seeded generator: one SplitMix64 for the whole workspace (the `seeded-rng`
//! crate), so a run is the same for a seed. `Rng::seeded(seed)` starts a world, each part of it
//! forks its own stream, and a checkpoint keeps `state()` to go on with `Rng::new(state)`.

pub use seeded_rng::{SplitMix64 as Rng, hash01};

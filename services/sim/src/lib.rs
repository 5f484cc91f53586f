//! The simulator (docs/rules.md, "The simulator"; the role Stage/Player played for the thesis's
//! robots, §6.1, §7.1.1): a world file, Rolloottori's and MARY's bodies, people walking on two
//! legs, a Hokuyo URG-04LX-like laser ray-cast with parry2d, a PTU camera that renders what it
//! sees, MARY's arm, a bumper, and noisy odometry. Deterministic for a seed; stepped at a fixed simulated
//! period so it can run faster than real time. The library has no IO; [`wire`] is what the process
//! reads and publishes, `src/shell.rs` the process's shell.

pub mod arm;
pub mod body;
pub mod camera;
pub mod people;
pub mod rng;
pub mod scene;
pub mod sim;
pub mod wire;
/// The world file, shared with every layer (the `world-and-bodies` crate).
pub use world_and_bodies::world;

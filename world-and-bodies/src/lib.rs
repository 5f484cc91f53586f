//! What every layer knows of the robot and its world, and nothing of a simulator: `world`, the
//! world file (the wall map and roadmap base-control plans in, the wall segments the executor
//! textures, the places and objects the world model is seeded with); `models`, the bodies' and the
//! PTU's fixed properties; `arm`, MARY's arm and its kinematics. The simulator (`services/sim`)
//! simulates these; a build for real hardware carries this crate and no simulator.

pub mod arm;
pub mod models;
pub mod world;

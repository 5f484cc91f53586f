//! Perception agents (thesis §5.5: the only writers of observations into the world model).
//!
//! - [`legs`]: the laser leg-based human detector, Algorithm 3 of §7.1.2 with its heuristics and a
//!   Bayesian existence estimate (no IO; `leg-detector` is its process).
//! - [`forward`]: when the base's pose goes to the robot object (id 1; `pose-forwarder` is its
//!   process).
//! - [`search`]: known objects found in the PTU's pictures, with distance and bearing (no IO;
//!   `object-search` is its process).
//! - [`wire`]: the scans, poses and pictures they read, the observations they post.

pub mod forward;
pub mod legs;
pub mod search;
pub mod wire;

//! The base HAL's planning (thesis §6.2.4): paths over a roadmap by Algorithm 2, and the path
//! lengths the Action pool's cost estimates are made from (§5.2, eq. 5.1 needs an expected time
//! for every candidate target in one request).
//!
//! Algorithm 2, as the thesis states it:
//! 1. if the direct line from start to end is free, that is the path;
//! 2. otherwise find the roadmap node closest to the start with a free line from the start,
//! 3. and the node closest to the end with a free line to the end,
//! 4. and join them by the shortest roadmap path (Dijkstra).
//!
//! "Free" means the robot, a disc of `clearance` radius, swept along the line touches no wall: a
//! capsule against the wall map, tested by parry2d. One [`Planner::lengths`] call answers many
//! targets with one Dijkstra from the start; which node each target sees is cached, as targets
//! repeat from one selection to the next.
//!
//! [`avoid`] is Algorithm 1, the reactive obstacle avoidance with the panic reactions.

pub mod avoid;
mod roadmap;

pub use roadmap::{Path, PlanError, Planner, Roadmap, WallMap};

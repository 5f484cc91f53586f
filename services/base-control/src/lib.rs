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
//! [`avoid`] is Algorithm 1, the reactive obstacle avoidance with the panic reactions;
//! [`control`] the goal-pose controller, deadman and cost estimates the process runs, through a
//! [`driver::BaseDriver`] (the simulator's, or hardware's); [`objects`] the world-model objects
//! it drives to, [`jitter`] its loop's period jitter, [`wire`] the payloads it reads and writes.

pub mod avoid;
pub mod control;
pub mod driver;
pub mod guard;
pub mod jitter;
pub mod localize;
pub mod objects;
mod roadmap;
pub mod wire;

pub use roadmap::{Path, PlanError, Planner, Roadmap, WallMap};

/// Algorithm 2's planner over a world file's walls and roadmap, for a robot of `clearance` radius.
pub fn planner(
    world: &world_and_bodies::world::World,
    clearance: f64,
) -> Result<Planner, PlanError> {
    let walls = WallMap::new(&world.wall_lines());
    let roadmap = Roadmap {
        nodes: world
            .roadmap
            .nodes
            .iter()
            .map(|n| nalgebra::Point2::new(n[0], n[1]))
            .collect(),
        edges: world.roadmap.edges.iter().map(|e| (e[0], e[1])).collect(),
    };
    Planner::new(walls, roadmap, clearance)
}

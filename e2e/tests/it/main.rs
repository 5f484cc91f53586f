//! The crate's integration tests, one module per subject, linked into one test binary (a
//! binary per file linked the crate and iceoryx2 once each).

mod apctl_commands;
mod bridge;
mod executor_on_sim;
mod experiments;
mod launcher;
mod layering;
mod logs;
mod perception;
mod pool_and_event_listener;
mod pool_and_executor;
mod pool_process;
mod readme;
mod simulator;
mod wire_robustness;
mod world_model;

//! `base-control --world FILE --model rolloottori|mary`: the base HAL as a process (thesis
//! §6.2.3); its shell is [`shell::BaseControl`].

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use runtime::{Endpoint, Process};

mod shell;

#[derive(Debug, Parser)]
#[command(name = "base-control", version, about)]
pub struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// The map: walls and roadmap (a world file; only those two parts are read).
    #[arg(long)]
    world: PathBuf,
    /// rolloottori (differential drive) or mary (omni-directional).
    #[arg(long, default_value = "rolloottori")]
    model: String,
    /// The Resource this HAL moves: its pool's cost requests are answered (the launcher passes
    /// the robot's `[[resource]]` of kind `base`).
    #[arg(long, default_value = "base")]
    resource: ipc_types::Resource,
    /// Robot-clock seconds per wall-clock second (as the simulator runs).
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// Arm on start, and again after every restart.
    #[arg(long)]
    auto_arm: bool,
    /// Deadman deadline [s wall time].
    #[arg(long, default_value_t = 1.5)]
    deadman: f64,
    /// The gap the base keeps between its edge and a person's body [m] (the speed guard,
    /// src/guard.rs; people as the leg detector reports them).
    #[arg(long, default_value_t = base_control::control::DEFAULT_PEOPLE_CLEARANCE)]
    people_clearance: f64,
    /// Believe odometry as it is: no correction by the laser against the wall map
    /// (src/localize.rs).
    #[arg(long)]
    no_localize: bool,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let process = Process::named("base-control", a.endpoint.clone());
    match shell::controller(&a) {
        Ok(ctl) => runtime::run(process, |cx| shell::open(cx, ctl, &a)),
        Err(e) => runtime::refuse(&process, e),
    }
}

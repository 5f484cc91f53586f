//! `sim --world FILE --model rolloottori|mary`: the simulated world and robot body as a process;
//! its shell is [`shell::Simulator`].

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use runtime::{Endpoint, Process};

mod shell;

#[derive(Debug, Parser)]
#[command(name = "sim", version, about)]
pub struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// The world file (TOML).
    #[arg(long)]
    world: PathBuf,
    /// The body: rolloottori (differential drive) or mary (omni-directional).
    #[arg(long, default_value = "rolloottori")]
    model: String,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulated seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// Simulation step [s].
    #[arg(long, default_value_t = 0.02)]
    step: f64,
    /// Camera picture size.
    #[arg(long, default_value_t = 320)]
    camera_width: u32,
    #[arg(long, default_value_t = 240)]
    camera_height: u32,
    /// Where the world's state is kept so a restart goes on from it (`sim.state`).
    #[arg(long)]
    state_dir: Option<PathBuf>,
    /// How often the state is written [simulated s].
    #[arg(long, default_value_t = 0.2)]
    checkpoint_s: f64,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let process = Process::named("sim", a.endpoint.clone());
    match shell::Simulator::new(&a) {
        Ok(sim) => runtime::run(process, |cx| sim.open(cx)),
        Err(e) => runtime::refuse(&process, e),
    }
}

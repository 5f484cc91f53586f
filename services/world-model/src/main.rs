//! `world-model`: the robot's world model as its own process (thesis §5.4); its shell is
//! [`shell::WorldModelService`].

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use runtime::{Endpoint, Process};

mod shell;

#[derive(Debug, Parser)]
#[command(name = "world-model", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// The SQLite database (created if missing).
    #[arg(long, default_value = "/tmp/actionpool/world.db")]
    db: PathBuf,
    /// A world file (TOML): its wall segments are added as `wall_segment` objects when the model
    /// has none of that name (the map given to the robot, §7.2.2 reads segment sizes from it).
    #[arg(long)]
    world: Option<PathBuf>,
    /// Robot-clock seconds per wall-clock second: the model's own stamps (edits, snapshots) are
    /// robot time, so they go on where they were when the model restarts.
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
}

fn main() -> ExitCode {
    let a = Args::parse();
    runtime::run(Process::named("world-model", a.endpoint), |cx| {
        shell::open(cx, &a.db, a.world.as_deref(), a.time_scale)
    })
}

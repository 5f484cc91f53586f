//! `event-listener`: hosts the EL instances of one robot (thesis §5.3) as its own process; its
//! shell is [`shell::EventListener`].

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use ipc_types::resources::Resources;
use runtime::{Endpoint, Process};

mod shell;

#[derive(Debug, Parser)]
#[command(name = "event-listener", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// Directories EL files resolve in.
    #[arg(long = "library", short = 'L', default_value = "tasks/library")]
    library: Vec<PathBuf>,
    /// Seed of the random test EL.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Robot-clock seconds per wall-clock second: EL frequencies, timers and "stopped for"
    /// thresholds are robot time, as the simulator runs it.
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// The robot's Resources, `name=hal[@parent],…` (as the launcher passes them): the pools
    /// its ELs' responses may name.
    #[arg(long, default_value_t = Resources::default())]
    resources: Resources,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let process = Process::named("event-listener", a.endpoint);
    let settings = shell::Settings {
        library: a.library,
        seed: a.seed,
        time_scale: a.time_scale,
        resources: a.resources,
    };
    runtime::run(process, |cx| shell::open(cx, settings))
}

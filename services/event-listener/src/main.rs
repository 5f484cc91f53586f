//! `event-listener`: hosts the EL instances of one robot (thesis §5.3) as its own process; its
//! shell is [`shell::EventListener`].

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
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
}

fn main() -> ExitCode {
    let a = Args::parse();
    runtime::run(Process::named("event-listener", a.endpoint), |cx| {
        shell::open(cx, a.library, a.seed, a.time_scale)
    })
}

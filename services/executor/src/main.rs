//! `executor --resource <name>`: runs the aPlans of one Resource's pool (thesis §6.2.2) as its
//! own process, reaching the hardware only through the real-time services' protocols; its shell
//! is [`shell::ExecutorService`].

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use ipc_types::Resource;
use ipc_types::resources::Resources;
use runtime::{Endpoint, Process};

mod shell;

#[derive(Debug, Parser)]
#[command(name = "executor", version, about)]
pub struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// The Resource whose pool's aPlans this executor runs: one of `--resources`.
    #[arg(long)]
    resource: Resource,
    /// The robot's Resources, `name=hal[@parent],…` (as the launcher passes them).
    #[arg(long, default_value_t = Resources::default())]
    resources: Resources,
    /// Robot-clock seconds per wall-clock second (as the simulator runs).
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// The world file whose named places `random_goto` chooses from.
    #[arg(long)]
    world: Option<PathBuf>,
    /// Seed of the executor's random choices.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let r = a.resource.as_str();
    // The pool's process: found when a run comes (the pool just sent it), watched from then on;
    // its death wakes the executor at once, which winds the running plan down.
    let process = Process::new(
        &format!("executor-{r}"),
        &format!("executor {r}"),
        a.endpoint.clone(),
    )
    .watching(vec![format!("action-pool-{r}")]);
    if let Err(e) = a.resources.require(a.resource) {
        return runtime::refuse(&process, e.into());
    }
    runtime::run(process, |cx| shell::open(cx, &a, &a.resources))
}

//! `executor --resource base|ptu`: runs the aPlans of one Resource's pool (thesis §6.2.2) as its
//! own process, reaching the hardware only through the real-time services' protocols; its shell
//! is [`shell::ExecutorService`].

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use ipc_types::Resource;
use runtime::{Endpoint, Process};

mod shell;

#[derive(Debug, Parser)]
#[command(name = "executor", version, about)]
pub struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    #[arg(long, value_parser = parse_resource)]
    resource: Resource,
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

fn parse_resource(s: &str) -> Result<Resource, String> {
    Resource::parse(s).ok_or_else(|| format!("`{s}` is no Resource (base, ptu)"))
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
    runtime::run(process, |cx| shell::open(cx, &a))
}

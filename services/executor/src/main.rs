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
    #[arg(long, default_value_t = Resources::default().spec(), value_parser = parse_resources)]
    resources: String,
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

fn parse_resources(s: &str) -> Result<String, String> {
    Resources::parse(s)
        .map(|r| r.spec())
        .map_err(|e| e.to_string())
}

impl Args {
    /// The robot's Resources, this executor's among them.
    fn resources(&self) -> anyhow::Result<Resources> {
        let table = Resources::parse(&self.resources)?;
        if !table.contains(self.resource) {
            anyhow::bail!(
                "`{}` is none of the robot's Resources ({})",
                self.resource,
                table.listed()
            );
        }
        Ok(table)
    }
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
    let resources = match a.resources() {
        Ok(t) => t,
        Err(e) => return runtime::refuse(&process, e),
    };
    runtime::run(process, |cx| shell::open(cx, &a, &resources))
}

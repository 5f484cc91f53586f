//! `ap-bridge`: this robot's services on other hosts and theirs here, over Zenoh through
//! iceoryx2's link (docs/bridge.md); its shell is [`ap_bridge::shell::Bridge`]. The launcher
//! starts it from the robot configuration's `[bridge]` table; `apctl --zenoh` starts one with
//! `--operator` in a domain of its own on an operator's machine.

use std::process::ExitCode;

use ap_bridge::config::BridgeArgs;
use ap_bridge::shell::{Bridge, Plan};
use clap::Parser;
use ipc_types::resources::Resources;
use runtime::{Endpoint, Process};

#[derive(Debug, Parser)]
#[command(name = "ap-bridge", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    #[command(flatten)]
    bridge: BridgeArgs,
    /// On an operator's machine: mirror the robot `--robot` into this domain (which no robot
    /// runs in), export nothing, print `ready N` once its N services are here.
    #[arg(long)]
    operator: bool,
    /// The process that started it (apctl, a benchmark); the bridge ends when it does.
    #[arg(long)]
    parent: Option<u32>,
    /// The robot's Resources (the launcher passes them): which pools' services are exported.
    #[arg(long, default_value_t = Resources::default())]
    resources: Resources,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let mut process = Process::named("ap-bridge", a.endpoint.clone());
    if a.operator {
        process = process.without_presence();
    }
    if let Some(parent) = a.parent
        && let Err(e) = end_with(parent)
    {
        return runtime::refuse(&process, e);
    }
    let plan = match Plan::new(
        a.bridge,
        &a.endpoint.robot,
        &a.resources.names(),
        a.operator,
    ) {
        Ok(p) => p,
        Err(e) => return runtime::refuse(&process, e),
    };
    runtime::run(process, |cx| Bridge::open(&plan, cx))
}

/// SIGTERM when the parent `pid` ends, however it ends; refused if it has already.
fn end_with(pid: u32) -> anyhow::Result<()> {
    nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGTERM)?;
    if nix::unistd::getppid().as_raw() as u32 != pid {
        anyhow::bail!("its parent {pid} has ended");
    }
    Ok(())
}

//! `action-pool --resource base|ptu`: the Action pool of one Resource as its own process
//! (thesis §5.2, §6.2.1 "Action pool manager").

use std::path::PathBuf;
use std::process::ExitCode;

use action_pool::links::LinkConfig;
use action_pool::pool::Deadlines;
use action_pool::{Policy, PoolConfig};
use clap::Parser;
use ipc_types::Resource;

mod shell;
mod writer;

/// The Action pool of one Resource.
#[derive(Debug, Parser)]
#[command(name = "action-pool", version, about)]
struct Args {
    /// The robot whose services to use (service names start with `ap/<robot>/`).
    #[arg(long, default_value = "rolloottori")]
    robot: String,
    /// The Resource this pool manages: base or ptu.
    #[arg(long, value_parser = parse_resource)]
    resource: Resource,
    /// The iceoryx2 domain's prefix and root directory (one per robot).
    #[arg(long, default_value = "actionpool")]
    domain: String,
    #[arg(long, default_value = "/tmp/actionpool")]
    domain_root: PathBuf,
    /// Where the pool keeps its state (`<resource>.state.xml`).
    #[arg(long, default_value = "/tmp/actionpool/state")]
    state_dir: PathBuf,
    /// Directories Task and Action files resolve in.
    #[arg(long = "library", short = 'L', default_value = "tasks/library")]
    library: Vec<PathBuf>,
    /// Selection policy: greedy, roulette or exploratory.
    #[arg(long, default_value = "greedy", value_parser = parse_policy)]
    policy: Policy,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Robot seconds ELstart / ELfinal wait for the event-listener to confirm their ELs (past
    /// it, ELstart's Action is paused with the reason; ELfinal's is done anyway).
    #[arg(long, default_value_t = 30.0)]
    el_timeout: f64,
    /// Robot-clock seconds per wall-clock second (as the simulator runs).
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
}

fn parse_resource(s: &str) -> Result<Resource, String> {
    Resource::parse(s).ok_or_else(|| format!("`{s}` is no Resource (base, ptu)"))
}

fn parse_policy(s: &str) -> Result<Policy, String> {
    Policy::parse(s).ok_or_else(|| format!("`{s}` is no policy (greedy, roulette, exploratory)"))
}

fn main() -> ExitCode {
    let a = Args::parse();
    let mut registry = tasks::Registry::new();
    executor::register_utasks(&mut registry);
    event_listener::register_el_kinds(&mut registry);
    let settings = shell::Settings {
        config: PoolConfig {
            resource: a.resource.as_str().to_string(),
            policy: a.policy,
            seed: a.seed,
            deadlines: Deadlines {
                el_s: a.el_timeout.max(0.0),
                ..Deadlines::default()
            },
            ..PoolConfig::default()
        },
        links: LinkConfig::default(),
        robot: a.robot,
        resource: a.resource,
        domain: a.domain,
        domain_root: a.domain_root,
        state_dir: a.state_dir,
        library: a.library,
        time_scale: a.time_scale,
    };
    match shell::run(settings, registry) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("action-pool: {e:#}");
            ExitCode::FAILURE
        }
    }
}

//! `action-pool --resource <name>`: the Action pool of one Resource as its own process
//! (thesis §5.2, §6.2.1 "Action pool manager"); its shell is [`shell::Pool`].

use std::path::PathBuf;
use std::process::ExitCode;

use action_pool::links::LinkConfig;
use action_pool::pool::Deadlines;
use action_pool::{Policy, PoolConfig};
use clap::Parser;
use ipc_types::Resource;
use ipc_types::resources::Resources;
use runtime::{Endpoint, Process};

mod hal;
mod shell;
mod writer;

/// The Action pool of one Resource.
#[derive(Debug, Parser)]
#[command(name = "action-pool", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// The Resource this pool manages: one of `--resources`.
    #[arg(long)]
    resource: Resource,
    /// The robot's Resources, `name=hal[@parent],…` (its configuration's `[[resource]]`
    /// tables, as the launcher passes them).
    #[arg(long, default_value_t = Resources::default())]
    resources: Resources,
    /// Where the pool keeps its state: the journal `<resource>.journal.*` and the snapshot
    /// `<resource>.state.xml`.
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
    /// Added to a Task's priority when its first Action executes (§5.2 focus), 0 to 100.
    #[arg(long, default_value_t = PoolConfig::default().focus_raise, value_parser = unit_range(100.0))]
    focus_raise: f64,
    /// Added to an Action's priority per robot second it waits (§5.2 aging; 0: off), 0 to 100.
    #[arg(long, default_value_t = PoolConfig::default().aging_per_s, value_parser = unit_range(100.0))]
    aging_per_s: f64,
    /// The running Action's wind-up estimate `t_w,v_w` [s, s²] (§5.2, eq. 5.1).
    #[arg(long, default_value = "1,0.25", value_parser = parse_wind_up)]
    wind_up: (f64, f64),
    /// Robot-clock seconds per wall-clock second (as the simulator runs).
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// The robot's world file: its named free places are where an Action's `place` reserves the
    /// Resource (§7.2.1).
    #[arg(long)]
    world: Option<PathBuf>,
}

/// The robot's Resources, this pool's among them.
fn resources(a: &Args) -> anyhow::Result<Resources> {
    a.resources.require(a.resource)?;
    Ok(a.resources.clone())
}

/// A parser of numbers from 0 to `max`.
fn unit_range(max: f64) -> impl Fn(&str) -> Result<f64, String> + Clone {
    move |s: &str| match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..=max).contains(&v) => Ok(v),
        _ => Err(format!("`{s}` is not a number from 0 to {max}")),
    }
}

fn parse_wind_up(s: &str) -> Result<(f64, f64), String> {
    let bad = || format!("`{s}` is not `t_w,v_w` (two non-negative numbers)");
    let (t, v) = s.split_once(',').ok_or_else(bad)?;
    let num = |x: &str| {
        x.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
    };
    Ok((num(t).ok_or_else(bad)?, num(v).ok_or_else(bad)?))
}

/// The pool's tunables from its arguments.
fn config(a: &Args, resources: &Resources) -> PoolConfig {
    PoolConfig {
        resource: a.resource.as_str().to_string(),
        policy: a.policy,
        seed: a.seed,
        focus_raise: a.focus_raise,
        aging_per_s: a.aging_per_s,
        wind_up: a.wind_up,
        deadlines: Deadlines {
            el_s: a.el_timeout.max(0.0),
            ..Deadlines::default()
        },
        other_pools: (resources.others(a.resource).iter())
            .map(|r| r.as_str().to_string())
            .collect(),
        ..PoolConfig::default()
    }
}

fn parse_policy(s: &str) -> Result<Policy, String> {
    Policy::parse(s).ok_or_else(|| format!("`{s}` is no policy (greedy, roulette, exploratory)"))
}

fn main() -> ExitCode {
    let a = Args::parse();
    let r = a.resource.as_str();
    let process = Process::new(
        &format!("action-pool-{r}"),
        &format!("action-pool {r}"),
        a.endpoint.clone(),
    );
    let settings = match settings(&a) {
        Ok(s) => s,
        Err(e) => return runtime::refuse(&process, e),
    };
    let process = process.watching(watched(&settings));
    let mut registry = tasks::Registry::new();
    executor::register_utasks(&mut registry);
    event_listener::register_el_kinds(&mut registry);
    registry.set_pools(settings.resources.names().iter().map(|r| r.to_string()));
    let preload = shell::preload(&settings, &registry);
    runtime::run_preloading(process, preload, |preloaded, cx| {
        shell::open(preloaded, cx, settings, registry)
    })
}

/// What the pool is started with, its world's places read.
fn settings(a: &Args) -> anyhow::Result<shell::Settings> {
    let resources = resources(a)?;
    let mut config = config(a, &resources);
    if let Some(w) = &a.world {
        config.places = world_and_bodies::world::named_places(w)?;
    }
    Ok(shell::Settings {
        config,
        links: LinkConfig::default(),
        resource: a.resource,
        resources,
        state_dir: a.state_dir.clone(),
        library: a.library.clone(),
        time_scale: a.time_scale,
    })
}

/// The peers whose deaths wake the pool: its HAL, its executor, the event-listener and the other
/// pools.
fn watched(settings: &shell::Settings) -> Vec<String> {
    let peers = settings.peers();
    let mut nodes = vec![
        peers.hal.clone(),
        peers.executor.clone(),
        peers.event_listener.clone(),
    ];
    nodes.extend(peers.pools.values().cloned());
    nodes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(extra: &[&str]) -> Result<Args, clap::Error> {
        let mut all = vec!["action-pool", "--resource", "ptu"];
        all.extend_from_slice(extra);
        Args::try_parse_from(all)
    }

    #[test]
    fn selection_tunables_reach_the_pool_and_default_to_its_own() {
        let table = Resources::default();
        let c = config(&args(&[]).expect("valid"), &table);
        let d = PoolConfig::default();
        assert_eq!(
            (c.focus_raise, c.aging_per_s, c.wind_up),
            (d.focus_raise, d.aging_per_s, d.wind_up)
        );
        let c = config(
            &args(&[
                "--focus-raise",
                "0.3",
                "--aging-per-s",
                "0.02",
                "--wind-up",
                "2,0.5",
            ])
            .expect("valid"),
            &table,
        );
        assert_eq!(
            (c.focus_raise, c.aging_per_s, c.wind_up),
            (0.3, 0.02, (2.0, 0.5))
        );
        assert_eq!(c.resource, "ptu");
        assert_eq!(c.other_pools, ["base"], "told of its Tasks' pauses");
    }

    #[test]
    fn a_pool_of_a_resource_the_robot_does_not_declare_is_refused() {
        let three = ["--resources", "base=base,ptu=ptu@base,arm=arm@base"];
        let a = Args::try_parse_from(["action-pool", "--resource", "arm", three[0], three[1]]);
        let table = resources(&a.expect("valid")).expect("declared");
        let c = config(&args(&three).expect("valid"), &table);
        assert_eq!(c.other_pools, ["base", "arm"]);
        let e = resources(
            &args(&[])
                .map(|mut a| {
                    a.resource = Resource::new("arm").expect("a name");
                    a
                })
                .expect("valid"),
        )
        .expect_err("not declared");
        assert!(
            e.to_string()
                .contains("none of the robot's Resources (base, ptu)"),
            "{e}"
        );
        assert!(args(&["--resources", "base=wheel"]).is_err());
        assert!(Args::try_parse_from(["action-pool", "--resource", "Arm"]).is_err());
    }

    #[test]
    fn bad_tunables_are_refused() {
        for bad in [
            ["--focus-raise", "-1"],
            ["--aging-per-s", "NaN"],
            ["--wind-up", "2"],
            ["--wind-up", "1,-3"],
        ] {
            let e = args(&bad).expect_err("refused").to_string();
            assert!(e.contains(bad[1]), "{e}");
        }
    }
}

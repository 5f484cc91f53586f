//! `ap-launch <robot.toml>`: creates every iceoryx2 service of a robot, then starts its processes
//! in dependency order, each in its own process group, and supervises them: a restart policy per
//! service with exponential backoff and an intensity window, a janitor for dead nodes' resources,
//! and on SIGINT/SIGTERM a stop in reverse order — SIGTERM, then SIGKILL after the grace time
//! (ARCHITECTURE.md; docs/rules.md, "Reliability"). The launcher is not a `runtime::Service`: it
//! owns the domain and outlives its children, so it waits in the same `runtime::serve_until`
//! loop directly.

mod commands;
mod supervisor;

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::Parser;
use iceoryx2::prelude::*;
use ipc_types::services::ServiceNames;
use launch::config::Robot;
use nix::sys::signal::Signal;
use runtime::domain::OwnedDomain;

use supervisor::{Exit, ExitEvents, Launcher, janitor};

#[derive(Debug, Parser)]
#[command(name = "ap-launch", version, about)]
struct Args {
    /// The robot configuration (robots/rolloottori.toml, robots/mary.toml).
    config: PathBuf,
    /// Only check the configuration.
    #[arg(long)]
    check: bool,
    /// Override a configuration value: KEY=VALUE (repeatable), e.g. `time_scale=10`,
    /// `domain.root=/tmp/run1` (paths written `${root}/…` follow it), `backoff.first_s=0.1`.
    #[arg(long = "set")]
    overrides: Vec<String>,
    /// Stop the robot (as on SIGTERM) when process PID, the one that started the launcher, ends
    /// however it ends — even by SIGKILL (for tools such as `apctl experiment`).
    #[arg(long, value_name = "PID")]
    parent: Option<u32>,
}

fn main() -> ExitCode {
    runtime::log::init("[ap-launch]");
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::FAILURE
        }
    }
}

/// With `--parent`: the launcher gets SIGTERM when the process that started it ends.
fn follow_parent(parent: Option<u32>) -> anyhow::Result<()> {
    let Some(parent) = parent else { return Ok(()) };
    // The kernel sends SIGTERM when the parent ends; it may have ended already.
    nix::sys::prctl::set_pdeathsig(Signal::SIGTERM).context("asking for the parent's end")?;
    if nix::unistd::getppid().as_raw() as u32 != parent {
        bail!("process {parent}, which started the launcher, is gone");
    }
    Ok(())
}

/// The robot's domain, made and cleared of what dead nodes left.
fn own_domain(robot: &Robot) -> anyhow::Result<OwnedDomain> {
    std::fs::create_dir_all(&robot.domain.root)
        .with_context(|| format!("creating {}", robot.domain.root.display()))?;
    let root = robot.domain.root.canonicalize()?;
    let domain = OwnedDomain::new(&robot.domain.prefix, &root)?;
    janitor(&domain);
    Ok(domain)
}

/// The event that wakes the main loop when a child exits or a command comes, and its listener.
fn exit_events(
    domain: &OwnedDomain,
    robot: &Robot,
) -> anyhow::Result<(
    ExitEvents,
    iceoryx2::port::listener::Listener<ipc_threadsafe::Service>,
)> {
    let node = NodeBuilder::new()
        .config(&domain.config)
        .create::<ipc_threadsafe::Service>()
        .context("creating the exit-watch node")?;
    let name = format!("ap/{}/launch/exits", robot.robot);
    let events = node
        .service_builder(&ServiceName::new(&name).map_err(|e| anyhow::anyhow!("{e:?}"))?)
        .event()
        .max_notifiers(robot.services.len() * 4 + 4)
        .create()
        .map_err(|e| anyhow::anyhow!("exit events: {e:?}"))?;
    let listener = events
        .listener_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("exit listener: {e:?}"))?;
    Ok((events, listener))
}

/// The configuration with its overrides, and its world file read (its problems are the
/// configuration's), before anything starts.
fn load(a: &Args) -> anyhow::Result<Robot> {
    let robot = Robot::load_with(&a.config, &a.overrides)?;
    if let Some(w) = &robot.world {
        world_and_bodies::world::World::load(w)?;
    }
    Ok(robot)
}

/// Until SIGINT or SIGTERM: children's exits taken (and restarts made as their policies say),
/// `apctl service` commands answered, the next restart's deadline waited for.
fn supervise(
    l: &mut Launcher,
    listener: &iceoryx2::port::listener::Listener<ipc_threadsafe::Service>,
    exits: &mpsc::Receiver<Exit>,
    answers: &mut commands::Answers,
    commands: &mpsc::Receiver<ipc_types::launch::LaunchCommand>,
) -> anyhow::Result<()> {
    let waitset = WaitSetBuilder::new().create::<ipc_threadsafe::Service>()?;
    let guard = waitset.attach_notification(listener)?;
    runtime::serve_until(&waitset, |woke| {
        if woke.by(&guard) {
            let _ = listener.try_wait(|_| {});
        }
        l.take_exits(exits)?;
        answers.answer(l, commands)?;
        let next = l.next_deadline().map_or(Duration::MAX, |t| {
            t.saturating_duration_since(Instant::now())
        });
        Ok(ControlFlow::Continue(next))
    })
}

fn run(a: Args) -> anyhow::Result<()> {
    follow_parent(a.parent)?;
    let robot = load(&a)?;
    if a.check {
        println!(
            "{}: valid, {} service(s), Resources {}",
            a.config.display(),
            robot.services.len(),
            robot.table.spec()
        );
        return Ok(());
    }
    let order = robot.start_order().context("dependency cycle")?;
    let domain = own_domain(&robot)?;
    let names = ServiceNames::new(&robot.robot)?;
    let node = NodeBuilder::new()
        .name(&NodeName::new("ap-launch").context("node name")?)
        .config(&domain.config)
        .create::<ipc::Service>()
        .context("creating the launcher's node")?;
    // Every service first: children only open them (docs/rules.md, "IPC").
    let resources = robot.table.names();
    let _services = runtime::channel::create_robot(&node, &names, &resources)
        .context("creating the robot's services (is another launcher running this robot?)")?;
    let (events, listener) = exit_events(&domain, &robot)?;
    let (exits_tx, exits) = mpsc::channel::<Exit>();
    let bin_dir = std::env::current_exe()?
        .parent()
        .map(Path::to_path_buf)
        .context("the launcher's directory")?;
    std::fs::create_dir_all(&robot.paths.state)?;
    let config = domain.config.clone();
    let mut l = Launcher::new(robot, bin_dir, exits_tx, events, domain);
    tracing::info!(
        "robot `{}`: {} services in domain `{}` at {}",
        l.robot.robot,
        names.all(&resources).len(),
        l.domain.prefix,
        l.domain.root.display()
    );
    for &i in &order {
        l.start(i)?;
    }
    let commands = commands::listen(config, &names, &l.notifier_factory)?;
    let mut answers = commands::Answers::open(&node, &names, peer_protocol::Life::random().get())?;
    supervise(&mut l, &listener, &exits, &mut answers, &commands)?;
    tracing::info!("stopping");
    l.stop_all(&order, &exits);
    tracing::info!("stopped");
    Ok(())
}

//! `ap-launch <robot.toml>`: creates every iceoryx2 service of a robot, then starts its processes
//! in dependency order, each in its own process group, and supervises them: a restart policy per
//! service with exponential backoff and an intensity window, a janitor for dead nodes' resources,
//! and on SIGINT/SIGTERM a stop in reverse order — SIGTERM, then SIGKILL after the grace time
//! (ARCHITECTURE.md; docs/rules.md, "Reliability").

use std::collections::VecDeque;
use std::ops::ControlFlow;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::Parser;
use iceoryx2::prelude::*;
use ipc_types::channel::{Receiver, Sender, SliceSender};
use ipc_types::domain::OwnedDomain;
use ipc_types::launch::{
    LaunchCommand, LaunchCommandKind, LaunchReply, ServiceListing, ServiceRow,
};
use ipc_types::pool::PoolListingHeader;
use ipc_types::services::ServiceNames;
use nix::sys::signal::{Signal, killpg};
use nix::unistd::Pid;

use launch::config;

use config::{Restart, Robot, Service};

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
    ipc_types::log::init("[ap-launch]");
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::FAILURE
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Running { pid: u32, since: Instant },
    Backoff { until: Instant },
    Stopped,
    Failed,
}

/// What a person asked of a running service (`apctl service restart | stop`), carried out when it
/// has exited.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Asked {
    /// Nothing: its restart policy decides.
    Policy,
    Restart,
    Stop,
}

#[derive(Debug)]
struct Supervised {
    spec: Service,
    state: State,
    restarts: VecDeque<Instant>,
    backoff: Duration,
    asked: Asked,
    /// Its `cpus` that this machine has (`None`: any CPU).
    cpus: Option<nix::sched::CpuSet>,
}

/// The CPUs of a service's `cpus` list that this process may run on (the machine's, less any
/// the launcher was itself kept off); `None`, with a warning, when that leaves none. A number the
/// machine lacks is left out with a warning: a configuration written for a larger machine runs.
fn placement(service: &str, cpus: &[u32]) -> Option<nix::sched::CpuSet> {
    let allowed = match nix::sched::sched_getaffinity(Pid::from_raw(0)) {
        Ok(a) => a,
        Err(e) => {
            tracing::warn!(
                "{service}: the CPUs this launcher may use are unknown ({e}); `cpus` is ignored"
            );
            return None;
        }
    };
    let mut set = nix::sched::CpuSet::new();
    let (mut kept, mut missing) = (Vec::new(), Vec::new());
    for &c in cpus {
        let c = c as usize;
        // `is_set` refuses a number past the set's size, as `set` would.
        if allowed.is_set(c).unwrap_or(false) && set.set(c).is_ok() {
            kept.push(c);
        } else {
            missing.push(c);
        }
    }
    if kept.is_empty() {
        tracing::warn!(
            "{service}: none of its `cpus` {cpus:?} is one this launcher may use; it runs on any"
        );
        return None;
    }
    if !missing.is_empty() {
        tracing::warn!(
            "{service}: CPUs {missing:?} of its `cpus` are not here; it runs on {kept:?}"
        );
    }
    Some(set)
}

/// A child's exit, from its waiter thread.
type Exit = (usize, u32, ExitStatus);

struct Launcher {
    robot: Robot,
    bin_dir: PathBuf,
    services: Vec<Supervised>,
    exits_tx: mpsc::Sender<Exit>,
    notifier_factory: iceoryx2::service::port_factory::event::PortFactory<ipc_threadsafe::Service>,
    domain: OwnedDomain,
}

impl Launcher {
    fn program(&self, name: &str) -> PathBuf {
        self.bin_dir.join(name)
    }

    fn start(&mut self, i: usize) -> anyhow::Result<()> {
        let s = &self.services[i].spec;
        let mut cmd = Command::new(self.program(&s.program));
        cmd.args([
            "--robot",
            &self.robot.robot,
            "--domain",
            &self.domain.prefix,
        ])
        .arg("--domain-root")
        .arg(&self.domain.root)
        .args(&s.args)
        .stdin(Stdio::null())
        // Its own process group: a signal to the launcher's terminal does not reach it first,
        // and a stop reaches everything it started.
        .process_group(0);
        // The launcher's death, even by SIGKILL, stops what it started: the kernel sends SIGTERM
        // to the child when the thread that forked it ends (always the main thread here).
        let parent = std::process::id();
        let cpus = self.services[i].cpus;
        // SAFETY: runs in the forked child before exec and only makes async-signal-safe calls
        // (prctl, getppid, sched_setaffinity); the project's one use of `unsafe`.
        #[allow(unsafe_code)]
        unsafe {
            cmd.pre_exec(move || {
                nix::sys::prctl::set_pdeathsig(Signal::SIGTERM)?;
                // The launcher may have died between fork and prctl.
                if nix::unistd::getppid().as_raw() as u32 != parent {
                    return Err(std::io::Error::other("the launcher is gone"));
                }
                // Set before exec, so the service's every thread starts on its CPUs.
                if let Some(set) = &cpus {
                    nix::sched::sched_setaffinity(Pid::from_raw(0), set)?;
                }
                Ok(())
            });
        }
        if s.library {
            for l in &self.robot.paths.library {
                cmd.arg("--library").arg(l);
            }
        }
        if s.state {
            cmd.arg("--state-dir").arg(&self.robot.paths.state);
        }
        if let (true, Some(w)) = (s.world, &self.robot.world) {
            cmd.arg("--world").arg(w);
        }
        if let Some(sel) = &s.selection {
            cmd.args(sel.args());
        }
        if s.time_scale {
            cmd.arg("--time-scale")
                .arg(self.robot.time_scale.to_string());
        }
        if s.seed {
            cmd.arg("--seed").arg(self.robot.seed.to_string());
        }
        let mut child = cmd.spawn().with_context(|| {
            format!(
                "starting {} ({})",
                s.name,
                self.program(&s.program).display()
            )
        })?;
        let pid = child.id();
        let tx = self.exits_tx.clone();
        let notifier = self
            .notifier_factory
            .notifier_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("exit notifier: {e:?}"))?;
        std::thread::spawn(move || {
            if let Ok(status) = child.wait() {
                let _ = tx.send((i, pid, status));
                let _ = notifier.notify();
            }
        });
        self.services[i].state = State::Running {
            pid,
            since: Instant::now(),
        };
        status_line(&self.services[i]);
        Ok(())
    }

    fn on_exit(&mut self, (i, pid, status): Exit, stopping: bool) {
        let sup = &mut self.services[i];
        if !matches!(sup.state, State::Running { pid: p, .. } if p == pid) {
            return;
        }
        let ran = match sup.state {
            State::Running { since, .. } => since.elapsed(),
            _ => Duration::ZERO,
        };
        let failed = !status.success();
        let asked = std::mem::replace(&mut sup.asked, Asked::Policy);
        tracing::info!("{} exited ({status})", sup.spec.name);
        if asked == Asked::Restart && !stopping {
            // Asked for: started again at once, outside the restart intensity's count.
            sup.state = State::Backoff {
                until: Instant::now(),
            };
            status_line(sup);
            return;
        }
        let again = !stopping
            && asked == Asked::Policy
            && match sup.spec.restart {
                Restart::Never => false,
                Restart::OnFailure => failed,
                Restart::Always => true,
            };
        if !again {
            sup.state = State::Stopped;
            status_line(sup);
            return;
        }
        let now = Instant::now();
        let window = Duration::from_secs_f64(self.robot.intensity.seconds.max(0.0));
        sup.restarts.push_back(now);
        while sup
            .restarts
            .front()
            .is_some_and(|t| now.duration_since(*t) > window)
        {
            sup.restarts.pop_front();
        }
        if sup.restarts.len() as u32 > self.robot.intensity.restarts {
            tracing::warn!(
                "{} restarted more than {} times in {} s: given up",
                sup.spec.name,
                self.robot.intensity.restarts,
                self.robot.intensity.seconds
            );
            sup.state = State::Failed;
            return;
        }
        let b = self.robot.backoff;
        let first = Duration::from_secs_f64(b.first_s);
        let cap = Duration::from_secs_f64(b.cap_s.max(b.first_s));
        sup.backoff = if ran >= Duration::from_secs_f64(b.healthy_after_s) {
            first
        } else {
            (sup.backoff * 2).clamp(first, cap)
        };
        sup.state = State::Backoff {
            until: now + sup.backoff,
        };
        status_line(sup);
    }

    /// Carries out a person's command; the answer's message.
    fn command(&mut self, c: &LaunchCommand) -> Result<String, String> {
        if c.kind == LaunchCommandKind::List {
            return Ok(format!("{} service(s)", self.services.len()));
        }
        let name = c.service.as_str();
        let i = self
            .services
            .iter()
            .position(|s| s.spec.name == name)
            .ok_or_else(|| {
                let known: Vec<&str> = self.services.iter().map(|s| s.spec.name.as_str()).collect();
                format!("no service `{name}` (known: {})", known.join(", "))
            })?;
        let sup = &mut self.services[i];
        match (c.kind.known(), sup.state) {
            (LaunchCommandKind::Restart | LaunchCommandKind::Stop, State::Running { pid, .. }) => {
                sup.asked = if c.kind == LaunchCommandKind::Restart {
                    Asked::Restart
                } else {
                    Asked::Stop
                };
                let group = Pid::from_raw(i32::try_from(pid).unwrap_or(i32::MAX));
                killpg(group, Signal::SIGTERM).map_err(|e| format!("signalling {name}: {e}"))?;
                Ok(format!("{name}: stopping (pid {pid})"))
            }
            (LaunchCommandKind::Stop, _) => {
                sup.state = State::Stopped;
                status_line(sup);
                Ok(format!("{name}: stopped"))
            }
            (LaunchCommandKind::Start, State::Running { pid, .. }) => {
                Ok(format!("{name}: already running (pid {pid})"))
            }
            (LaunchCommandKind::Restart | LaunchCommandKind::Start, _) => {
                sup.restarts.clear();
                janitor(&self.domain);
                self.start(i).map_err(|e| format!("{e:#}"))?;
                Ok(format!("{name}: started"))
            }
            (LaunchCommandKind::List, _) => Ok(String::new()),
        }
    }

    /// The services as `apctl service list` shows them.
    fn listing(&self) -> ServiceListing {
        ServiceListing {
            robot: self.robot.robot.clone(),
            services: self
                .services
                .iter()
                .map(|s| ServiceRow {
                    name: s.spec.name.clone(),
                    program: s.spec.program.clone(),
                    state: match s.state {
                        State::Running { .. } => "running",
                        State::Backoff { .. } => "restarting",
                        State::Stopped => "stopped",
                        State::Failed => "failed",
                    }
                    .into(),
                    pid: match s.state {
                        State::Running { pid, .. } => Some(pid),
                        _ => None,
                    },
                    restarts: s.restarts.len() as u32,
                })
                .collect(),
        }
    }

    fn next_deadline(&self) -> Option<Instant> {
        self.services
            .iter()
            .filter_map(|s| match s.state {
                State::Backoff { until } => Some(until),
                _ => None,
            })
            .min()
    }

    fn restart_due(&mut self) -> anyhow::Result<()> {
        let now = Instant::now();
        for i in 0..self.services.len() {
            if matches!(self.services[i].state, State::Backoff { until } if until <= now) {
                janitor(&self.domain);
                self.start(i)?;
            }
        }
        Ok(())
    }
}

fn status_line(s: &Supervised) {
    let state = match s.state {
        State::Running { pid, .. } => format!("running (pid {pid})"),
        State::Backoff { until } => format!(
            "restarting in {:.1} s",
            until
                .saturating_duration_since(Instant::now())
                .as_secs_f64()
        ),
        State::Stopped => "stopped".into(),
        State::Failed => "FAILED".into(),
    };
    tracing::info!(
        "{:<18} {state}{}",
        s.spec.name,
        if s.restarts.is_empty() {
            String::new()
        } else {
            format!(", {} restart(s)", s.restarts.len())
        }
    );
}

/// Removes what dead processes of the domain left behind (iceoryx2 notices death only when asked).
fn janitor(domain: &OwnedDomain) {
    ipc_types::domain::remove_dead_nodes(&domain.config);
}

fn run(a: Args) -> anyhow::Result<()> {
    if let Some(parent) = a.parent {
        // The kernel sends SIGTERM when the parent ends; it may have ended already.
        nix::sys::prctl::set_pdeathsig(Signal::SIGTERM).context("asking for the parent's end")?;
        if nix::unistd::getppid().as_raw() as u32 != parent {
            bail!("process {parent}, which started the launcher, is gone");
        }
    }
    let robot = Robot::load_with(&a.config, &a.overrides)?;
    // The world file is read before anything starts: its problems are the configuration's.
    if let Some(w) = &robot.world {
        robot::world::World::load(w)?;
    }
    if a.check {
        println!(
            "{}: valid, {} service(s)",
            a.config.display(),
            robot.services.len()
        );
        return Ok(());
    }
    let order = robot.start_order().context("dependency cycle")?;
    let life = conversation::Life::random().get();
    std::fs::create_dir_all(&robot.domain.root)
        .with_context(|| format!("creating {}", robot.domain.root.display()))?;
    let root = robot.domain.root.canonicalize()?;
    let domain = OwnedDomain::new(&robot.domain.prefix, &root)?;
    janitor(&domain);
    let names = ServiceNames::new(&robot.robot)?;
    let node = NodeBuilder::new()
        .name(&NodeName::new("ap-launch").context("node name")?)
        .config(&domain.config)
        .create::<ipc::Service>()
        .context("creating the launcher's node")?;
    // Every service first: children only open them (docs/rules.md, "IPC").
    let _services = ipc_types::channel::create_robot(&node, &names)
        .context("creating the robot's services (is another launcher running this robot?)")?;

    // Child exits arrive from waiter threads as events, so the main loop waits in a WaitSet.
    let exits_node = NodeBuilder::new()
        .config(&domain.config)
        .create::<ipc_threadsafe::Service>()
        .context("creating the exit-watch node")?;
    let exits_name = format!("ap/{}/launch/exits", robot.robot);
    let notifier_factory = exits_node
        .service_builder(&ServiceName::new(&exits_name).map_err(|e| anyhow::anyhow!("{e:?}"))?)
        .event()
        .max_notifiers(robot.services.len() * 4 + 4)
        .create()
        .map_err(|e| anyhow::anyhow!("exit events: {e:?}"))?;
    let listener = notifier_factory
        .listener_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("exit listener: {e:?}"))?;
    let (exits_tx, exits_rx) = mpsc::channel::<Exit>();

    let bin_dir = std::env::current_exe()?
        .parent()
        .map(Path::to_path_buf)
        .context("the launcher's directory")?;
    std::fs::create_dir_all(&robot.paths.state)?;
    let grace = Duration::from_secs_f64(robot.stop_grace_s.max(0.0));
    let mut l = Launcher {
        services: robot
            .services
            .iter()
            .map(|s| Supervised {
                spec: s.clone(),
                state: State::Stopped,
                restarts: VecDeque::new(),
                backoff: Duration::ZERO,
                asked: Asked::Policy,
                cpus: s.cpus.as_deref().and_then(|c| placement(&s.name, c)),
            })
            .collect(),
        robot,
        bin_dir,
        exits_tx,
        notifier_factory,
        domain,
    };
    tracing::info!(
        "robot `{}`: {} services in domain `{}` at {}",
        l.robot.robot,
        names.all().len(),
        l.domain.prefix,
        l.domain.root.display()
    );
    for &i in &order {
        l.start(i)?;
    }

    // A person's commands (apctl service …) arrive on a thread of their own, which wakes the main
    // loop like a child's exit does; answers and the listing go out from here.
    let (commands_tx, commands_rx) = mpsc::channel::<LaunchCommand>();
    {
        let config = l.domain.config.clone();
        let name = names.launch_command();
        let notifier = l
            .notifier_factory
            .notifier_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("command notifier: {e:?}"))?;
        std::thread::spawn(move || {
            let listen = || -> anyhow::Result<()> {
                let node = NodeBuilder::new()
                    .config(&config)
                    .create::<ipc::Service>()?;
                let rx: Receiver<LaunchCommand> = Receiver::open(&node, &name)?;
                // Leaves SIGINT and SIGTERM to the main loop: a stop signal is taken by the
                // first wait that looks, and this thread lives as long as the launcher anyway.
                let waitset = WaitSetBuilder::new()
                    .signal_handling_mode(SignalHandlingMode::Disabled)
                    .create::<ipc::Service>()?;
                let guard = waitset.attach_notification(rx.listener())?;
                let take = || -> anyhow::Result<()> {
                    rx.drain(|c| {
                        let _ = commands_tx.send(*c);
                    })?;
                    let _ = notifier.notify();
                    Ok(())
                };
                // A command that came before the WaitSet was attached is taken now (apctl
                // sends a launcher command once).
                take()?;
                ipc_types::shell::serve(&waitset, |id| {
                    if id.has_event_from(&guard) {
                        take()?;
                    }
                    Ok(())
                })
            };
            if let Err(e) = listen() {
                tracing::error!("commands: {e:#}");
            }
        });
    }
    let replies: Sender<LaunchReply> = Sender::open(&node, &names.launch_reply())?;
    let status: SliceSender<PoolListingHeader> =
        SliceSender::open(&node, &names.launch_status(), 4096)?;
    let mut published: Option<ServiceListing> = None;
    let mut seq = 0u64;

    let waitset = WaitSetBuilder::new().create::<ipc_threadsafe::Service>()?;
    let guard = waitset.attach_notification(&listener)?;
    ipc_types::shell::serve_until(&waitset, |woke| {
        if woke.by(&guard) {
            let _ = listener.try_wait(|_| {});
        }
        while let Ok(exit) = exits_rx.try_recv() {
            l.on_exit(exit, false);
        }
        l.restart_due()?;
        let mut listed = false;
        while let Ok(c) = commands_rx.try_recv() {
            let (status, message) = match l.command(&c) {
                Ok(m) => (ipc_types::ReplyStatus::Ok, m),
                Err(m) => (ipc_types::ReplyStatus::Rejected, m),
            };
            listed |= c.kind == LaunchCommandKind::List;
            replies.send(LaunchReply {
                life,
                id: c.id,
                status: status.into(),
                message: ipc_types::Message::new(&message),
            })?;
        }
        let now = l.listing();
        if listed || published.as_ref() != Some(&now) {
            seq += 1;
            let bytes = ipc_types::codec::encode(&now);
            status.send(
                PoolListingHeader {
                    seq,
                    len: bytes.len() as u64,
                    ..Default::default()
                },
                &bytes,
            )?;
            published = Some(now);
        }
        let timeout = l.next_deadline().map_or(Duration::MAX, |t| {
            t.saturating_duration_since(Instant::now())
        });
        Ok(ControlFlow::Continue(timeout))
    })?;

    // Stop in reverse order: SIGTERM, then SIGKILL after the grace time.
    tracing::info!("stopping");
    for &i in order.iter().rev() {
        let State::Running { pid, .. } = l.services[i].state else {
            l.services[i].state = State::Stopped;
            continue;
        };
        let group = Pid::from_raw(i32::try_from(pid).unwrap_or(i32::MAX));
        let _ = killpg(group, Signal::SIGTERM);
        let deadline = Instant::now() + grace;
        while matches!(l.services[i].state, State::Running { .. }) {
            let left = deadline.saturating_duration_since(Instant::now());
            match exits_rx.recv_timeout(left) {
                Ok(exit) => l.on_exit(exit, true),
                Err(_) => {
                    tracing::warn!(
                        "{} ignored SIGTERM for {} s: SIGKILL",
                        l.services[i].spec.name,
                        grace.as_secs_f64()
                    );
                    let _ = killpg(group, Signal::SIGKILL);
                    if let Ok(exit) = exits_rx.recv_timeout(Duration::from_secs(2)) {
                        l.on_exit(exit, true);
                    }
                    l.services[i].state = State::Stopped;
                }
            }
        }
    }
    drop(guard);
    janitor(&l.domain);
    tracing::info!("stopped");
    Ok(())
}

//! The supervisor: each service's state (running, waiting out its backoff, stopped, given up), its
//! start as a child in a process group of its own, the restart policy applied when it exits, and
//! a person's commands (`apctl service restart | stop | start`) carried out (docs/rules.md,
//! "Reliability").

use std::collections::VecDeque;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::Context;
use ipc_types::launch::{LaunchCommand, LaunchCommandKind, ServiceListing, ServiceRow};
use nix::sys::signal::{Signal, killpg};
use nix::unistd::Pid;
use runtime::domain::OwnedDomain;

use launch::config::{Restart, Robot, Service};

/// The exit events' notifier factory: a waiter thread notifies the main loop through it.
pub type ExitEvents =
    iceoryx2::service::port_factory::event::PortFactory<iceoryx2::prelude::ipc_threadsafe::Service>;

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
pub type Exit = (usize, u32, ExitStatus);

pub struct Launcher {
    pub robot: Robot,
    bin_dir: PathBuf,
    services: Vec<Supervised>,
    exits_tx: mpsc::Sender<Exit>,
    pub notifier_factory: ExitEvents,
    pub domain: OwnedDomain,
}

impl Launcher {
    /// The launcher of `robot`'s services, none started yet; they are programs in `bin_dir`.
    pub fn new(
        robot: Robot,
        bin_dir: PathBuf,
        exits_tx: mpsc::Sender<Exit>,
        notifier_factory: ExitEvents,
        domain: OwnedDomain,
    ) -> Self {
        let services = robot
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
            .collect();
        Self {
            robot,
            bin_dir,
            services,
            exits_tx,
            notifier_factory,
            domain,
        }
    }

    /// Takes the exits that came, then starts what is due.
    pub fn take_exits(&mut self, exits: &mpsc::Receiver<Exit>) -> anyhow::Result<()> {
        while let Ok(exit) = exits.try_recv() {
            self.on_exit(exit, false);
        }
        self.restart_due()
    }

    /// Stops every service in `order` reversed: SIGTERM, then SIGKILL after the grace time.
    pub fn stop_all(&mut self, order: &[usize], exits: &mpsc::Receiver<Exit>) {
        let grace = Duration::from_secs_f64(self.robot.stop_grace_s.max(0.0));
        for &i in order.iter().rev() {
            let State::Running { pid, .. } = self.services[i].state else {
                self.services[i].state = State::Stopped;
                continue;
            };
            let group = Pid::from_raw(i32::try_from(pid).unwrap_or(i32::MAX));
            let _ = killpg(group, Signal::SIGTERM);
            let deadline = Instant::now() + grace;
            while matches!(self.services[i].state, State::Running { .. }) {
                let left = deadline.saturating_duration_since(Instant::now());
                match exits.recv_timeout(left) {
                    Ok(exit) => self.on_exit(exit, true),
                    Err(_) => {
                        tracing::warn!(
                            "{} ignored SIGTERM for {} s: SIGKILL",
                            self.services[i].spec.name,
                            grace.as_secs_f64()
                        );
                        let _ = killpg(group, Signal::SIGKILL);
                        if let Ok(exit) = exits.recv_timeout(Duration::from_secs(2)) {
                            self.on_exit(exit, true);
                        }
                        self.services[i].state = State::Stopped;
                    }
                }
            }
        }
        janitor(&self.domain);
    }

    fn program(&self, name: &str) -> PathBuf {
        self.bin_dir.join(name)
    }

    /// Service `i`'s command line, as its configuration says, in a process group of its own
    /// and set to end with the launcher.
    fn command_line(&self, i: usize) -> Command {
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
        cmd
    }

    pub fn start(&mut self, i: usize) -> anyhow::Result<()> {
        let mut cmd = self.command_line(i);
        let s = &self.services[i].spec;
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

    pub fn on_exit(&mut self, (i, pid, status): Exit, stopping: bool) {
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
    pub fn command(&mut self, c: &LaunchCommand) -> Result<String, String> {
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
    pub fn listing(&self) -> ServiceListing {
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

    pub fn next_deadline(&self) -> Option<Instant> {
        self.services
            .iter()
            .filter_map(|s| match s.state {
                State::Backoff { until } => Some(until),
                _ => None,
            })
            .min()
    }

    pub fn restart_due(&mut self) -> anyhow::Result<()> {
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
pub fn janitor(domain: &OwnedDomain) {
    runtime::domain::remove_dead_nodes(&domain.config);
}

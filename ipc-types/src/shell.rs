//! What every service process's shell does the same way: take the robot and its iceoryx2 domain
//! from the command line, open its node, wait in one WaitSet until asked to stop, and turn an
//! error into a message and a failing exit code.

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use iceoryx2::node::{Node, NodeBuilder};
use iceoryx2::prelude::CallbackProgression;
use iceoryx2::prelude::NodeName;
use iceoryx2::waitset::{WaitSet, WaitSetAttachmentId, WaitSetGuard, WaitSetRunResult};

use crate::channel::Ipc;
use crate::services::ServiceNames;

/// The robot a service serves and the domain its services live in (`--robot`, `--domain`,
/// `--domain-root`, as the launcher passes them).
#[derive(Debug, Clone, clap::Args)]
pub struct Endpoint {
    #[arg(long, default_value = "rolloottori")]
    pub robot: String,
    #[arg(long, default_value = "actionpool")]
    pub domain: String,
    #[arg(long, default_value = "/tmp/actionpool")]
    pub domain_root: PathBuf,
}

impl Endpoint {
    /// The domain's iceoryx2 configuration.
    pub fn config(&self) -> anyhow::Result<iceoryx2::config::Config> {
        Ok(crate::domain::config(&self.domain, &self.domain_root)?)
    }

    /// Opens this process's node, named `node`, and the robot's service names.
    pub fn open(&self, node: &str) -> anyhow::Result<(Node<Ipc>, ServiceNames)> {
        let config = crate::domain::config(&self.domain, &self.domain_root)?;
        let names = ServiceNames::new(&self.robot)?;
        let node = NodeBuilder::new()
            .name(&NodeName::new(node).context("node name")?)
            .config(&config)
            .create::<Ipc>()
            .context("creating the iceoryx2 node")?;
        Ok((node, names))
    }
}

/// The process's exit: success, or the error with its causes on stderr, prefixed by `program`.
/// Catches SIGINT and SIGTERM from now on. iceoryx2 installs its handler at a process's first
/// wait; until then a stop signal kills with the default action, so a service stopped while it
/// starts (loading its state, opening ports) died by signal instead of ending its loop (seen: a
/// pool stopped just after a restart exited "signal: 15"). Caught, the first wait returns
/// "termination requested" and the service stops cleanly. Every service calls it first.
pub fn catch_stop_signals() {
    let _ = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
}

/// Whether SIGINT or SIGTERM came since [`catch_stop_signals`] (for tools that wait in loops of
/// their own).
pub fn stop_requested() -> bool {
    iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
}

pub fn exit(program: &str, result: anyhow::Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if crate::log::initialized() => {
            tracing::error!("{e:#}");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("{program}: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// What woke a process in [`serve_until`]: the attachments that had something to say. None when
/// the deadline passed, when a signal that does not stop the process cut the wait short, and on
/// the first call, before any wait.
#[derive(Debug)]
pub struct Woke<'a, S: iceoryx2::service::Service>(&'a [WaitSetAttachmentId<S>]);

impl<S: iceoryx2::service::Service> Woke<'_, S> {
    /// Whether `guard`'s attachment (a notification or an interval) is among them.
    pub fn by(&self, guard: &WaitSetGuard<S>) -> bool {
        self.0.iter().any(|id| id.has_event_from(guard))
    }

    /// The attachments, in the order the WaitSet reported them.
    pub fn ids(&self) -> impl Iterator<Item = &WaitSetAttachmentId<S>> {
        self.0.iter()
    }
}

/// The one wait loop of every process. `wake` is called once before the first wait and then after
/// every wake-up, with what woke it; it does the process's work and says how long the next wait may
/// last at most (`Continue(Duration::MAX)`: no deadline, only events) or that the process is done
/// (`Break`). Ends with `Ok` at a termination request (SIGTERM, SIGINT) or a `Break`, with the
/// first error otherwise. A wait some other signal cut short (the process stopped and continued, a
/// debugger attached) is reported as a wake-up with nothing: only a stop signal ends a service.
pub fn serve_until<S: iceoryx2::service::Service>(
    waitset: &WaitSet<S>,
    mut wake: impl FnMut(Woke<'_, S>) -> anyhow::Result<ControlFlow<(), Duration>>,
) -> anyhow::Result<()> {
    let mut ids: Vec<WaitSetAttachmentId<S>> = Vec::new();
    let mut timeout = match wake(Woke(&ids))? {
        ControlFlow::Continue(t) => t,
        ControlFlow::Break(()) => return Ok(()),
    };
    loop {
        ids.clear();
        let result = waitset.wait_and_process_once_with_timeout(
            |id| {
                ids.push(id);
                CallbackProgression::Continue
            },
            timeout,
        );
        match result {
            Ok(WaitSetRunResult::TerminationRequest) => return Ok(()),
            Ok(_) => {}
            Err(e) => anyhow::bail!("WaitSet: {e:?}"),
        }
        timeout = match wake(Woke(&ids))? {
            ControlFlow::Continue(t) => t,
            ControlFlow::Break(()) => return Ok(()),
        };
    }
}

/// Keeps `listener` attached to `waitset` exactly while `wanted`, in `guard`: for a channel whose
/// messages matter only while this process waits on its sender (a pool's replies, status and
/// listing). While detached, a notification that comes stays pending in the listener, and its
/// sender sends no second one until it is taken, so the first wake-up after attaching takes what
/// came meanwhile; and no wake-up is spent on what nothing waits for.
pub fn attach_while<'w>(
    waitset: &'w WaitSet<Ipc>,
    listener: &'w iceoryx2::port::listener::Listener<Ipc>,
    wanted: bool,
    guard: &mut Option<WaitSetGuard<'w, 'w, Ipc>>,
) -> anyhow::Result<()> {
    match (wanted, guard.is_some()) {
        (true, false) => {
            *guard = Some(
                waitset
                    .attach_notification(listener)
                    .map_err(|e| anyhow::anyhow!("attaching a listener: {e:?}"))?,
            )
        }
        (false, true) => *guard = None,
        _ => {}
    }
    Ok(())
}

/// [`serve_until`] without a deadline: each attachment that woke the process goes to `on`.
pub fn serve(
    waitset: &WaitSet<Ipc>,
    mut on: impl FnMut(&WaitSetAttachmentId<Ipc>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    serve_until(waitset, |woke| {
        for id in woke.ids() {
            on(id)?;
        }
        Ok(ControlFlow::Continue(Duration::MAX))
    })
}

/// The robot's clock as a process follows it: the simulator's published time when it runs
/// (interpolated between its samples at the configured time scale), else the wall clock times the
/// scale. Read when the process wakes; never waited on (it ticks hundreds of times a second).
pub struct RobotClock {
    rx: crate::channel::Polled<crate::sim::SimClock>,
    scale: f64,
    started: std::time::Instant,
    last: std::cell::Cell<Option<(f64, std::time::Instant)>>,
    latest: std::cell::Cell<f64>,
    /// When the channel was last looked at.
    looked: std::cell::Cell<Option<std::time::Instant>>,
}

/// How long a look at the clock's channel holds: a wake-up asks the time several times, and
/// each look costs microseconds on the cold cache a wake-up starts with (five to fifteen, three
/// times per wake-up in a pool, measured with in-process stamps); in between, the time is
/// interpolated as it is between the simulator's samples (a step is 1 ms at ten times real time).
const CLOCK_LOOK: Duration = Duration::from_micros(500);

impl std::fmt::Debug for RobotClock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RobotClock(×{}, {:.3} s)", self.scale, self.latest.get())
    }
}

impl RobotClock {
    pub fn open(node: &Node<Ipc>, names: &ServiceNames, scale: f64) -> anyhow::Result<Self> {
        if scale.is_nan() || scale <= 0.0 {
            anyhow::bail!("--time-scale must be positive, not {scale}");
        }
        Ok(Self {
            rx: crate::channel::Polled::latest(node, &names.clock())?,
            scale,
            started: std::time::Instant::now(),
            last: std::cell::Cell::new(None),
            latest: std::cell::Cell::new(0.0),
            looked: std::cell::Cell::new(None),
        })
    }

    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Robot time now [s]; never goes backwards. (Should the clock's channel fail, the time goes
    /// on from its last sample at the time scale.)
    pub fn now(&self) -> f64 {
        let at = std::time::Instant::now();
        if self
            .looked
            .get()
            .is_none_or(|l| at.duration_since(l) >= CLOCK_LOOK)
        {
            self.looked.set(Some(at));
            let mut sample = None;
            let _ = self.rx.drain(|c| sample = Some(c.now.as_secs_f64()));
            if let Some(t) = sample {
                self.last.set(Some((t, at)));
            }
        }
        let t = match self.last.get() {
            Some((t, then)) => t + at.duration_since(then).as_secs_f64() * self.scale,
            None => at.duration_since(self.started).as_secs_f64() * self.scale,
        };
        let t = self.latest.get().max(t);
        self.latest.set(t);
        t
    }

    /// Wall time until robot time `t`.
    pub fn until(&self, t: f64) -> std::time::Duration {
        std::time::Duration::from_secs_f64(((t - self.now()) / self.scale).max(0.0))
    }
}

/// This process's announcements on the robot's presence channel (ARCHITECTURE.md,
/// "Conversations"): its life once it is ready, so peers resynchronise with it at once and an
/// onlooker can time a restart; and that it stops.
pub struct Presence {
    tx: crate::channel::Sender<crate::common::Presence>,
    node: crate::common::Name,
    life: u64,
}

impl std::fmt::Debug for Presence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Presence({} {:016x})", self.node, self.life)
    }
}

impl Presence {
    /// Opens the channel for node `node` of life `life`; announces nothing yet.
    pub fn open(
        iox: &Node<Ipc>,
        names: &ServiceNames,
        node: &str,
        life: u64,
    ) -> anyhow::Result<Self> {
        Ok(Self {
            tx: crate::channel::Sender::open(iox, &names.presence())?,
            node: crate::common::Name::new(node),
            life,
        })
    }

    fn announce(&self, state: u32) -> anyhow::Result<()> {
        let unix_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
        self.tx.send(crate::common::Presence {
            life: self.life,
            node: self.node,
            pid: std::process::id(),
            state,
            unix_ns,
        })?;
        Ok(())
    }

    /// The process is ready: its ports are open and it answers.
    pub fn ready(&self) -> anyhow::Result<()> {
        self.announce(crate::common::PRESENCE_READY)
    }

    /// The process is stopping.
    pub fn stopping(&self) -> anyhow::Result<()> {
        self.announce(crate::common::PRESENCE_STOPPING)
    }

    /// Hands the announcement to subscribers that came since (call it now and then).
    pub fn refresh(&self) {
        let _ = self.tx.refresh();
    }
}

//! The one way a service process runs (ARCHITECTURE.md, "Writing a service"). A service is its
//! pure core (a state machine in its crate's library), a `wire` module that turns payloads into
//! the core's events and its outputs into payloads, and a shell: a type implementing [`Service`]
//! that declares what can wake it and handles each wake-up. [`run`] does the rest, the same for
//! every service:
//!
//! 1. the log set-up and the stop signals caught ([`Process::new`]), before anything can fail;
//! 2. the process's life, its iceoryx2 node in the robot's domain, and its peers watched by pidfd
//!    (a death wakes it at once);
//! 3. the service's ports opened by its `open` (with a preload on a thread of its own beside the
//!    node's making, for a service that reads a saved state: [`run_preloading`]);
//! 4. its sources attached to one WaitSet, its presence announced, and the loop: each wake-up
//!    handed to [`Service::wake`] with what woke it, the next wait as long as it says, sources
//!    that are wanted only sometimes attached exactly while they are;
//! 5. at SIGTERM or SIGINT, the presence's "stopping", [`Service::stop`], and the exit code (an
//!    error ends the process with its causes in the log and status 1).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeBuilder};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::NodeName;
use iceoryx2::waitset::{WaitSet, WaitSetBuilder, WaitSetGuard};
use ipc_types::services::ServiceNames;
use peer_protocol::Life;

use crate::channel::Ipc;
use crate::peers::PeerWatch;
use crate::presence::Presence;
use crate::wait::{Attachments, attach_while, catch_stop_signals, serve_until};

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
    pub fn config(&self) -> anyhow::Result<Config> {
        Ok(crate::domain::config(&self.domain, &self.domain_root)?)
    }
}

/// A process before it runs: who it is and whose deaths it watches.
#[derive(Debug, Clone)]
pub struct Process {
    /// Its iceoryx2 node's name, which is also its name on the presence channel
    /// (`action-pool-base`).
    pub node: String,
    /// How its log lines begin (`action-pool base`).
    pub log: String,
    pub endpoint: Endpoint,
    /// The nodes whose deaths wake it ([`Woke::deaths`]).
    pub peers: Vec<String>,
    /// Whether it announces its life on the robot's presence channel: every process of a robot
    /// does; a bridge on an operator's machine, where no robot runs, does not.
    pub presence: bool,
}

impl Process {
    /// The process whose node is `node` and whose log lines begin with `log`, watching no peer.
    /// Its log is set up and SIGTERM and SIGINT are caught from here on, so whatever the service
    /// does before it runs (reading its arguments' files) is logged, and a stop then ends it
    /// cleanly.
    pub fn new(node: &str, log: &str, endpoint: Endpoint) -> Self {
        crate::log::init(log);
        catch_stop_signals();
        Self {
            node: node.into(),
            log: log.into(),
            endpoint,
            peers: Vec::new(),
            presence: true,
        }
    }

    /// [`Process::new`] with one name for the node and the log.
    pub fn named(name: &str, endpoint: Endpoint) -> Self {
        Self::new(name, name, endpoint)
    }

    /// The same, announcing nothing on the presence channel (a process outside any robot's
    /// graph).
    pub fn without_presence(mut self) -> Self {
        self.presence = false;
        self
    }

    /// The same, watching `peers` die.
    pub fn watching(mut self, peers: Vec<String>) -> Self {
        self.peers = peers;
        self
    }
}

/// A running process as its service sees it.
#[derive(Debug)]
pub struct Context {
    node: Node<Ipc>,
    names: ServiceNames,
    config: Config,
    life: Life,
    name: String,
    peers: PeerWatch,
    watching: bool,
    presence: bool,
}

impl Context {
    pub fn node(&self) -> &Node<Ipc> {
        &self.node
    }

    /// Another node of this process in the domain, named `name`, for a part that takes a node
    /// of its own (iceoryx2's link owns the node it bridges through).
    pub fn another_node(&self, name: &str) -> anyhow::Result<Node<Ipc>> {
        NodeBuilder::new()
            .name(&NodeName::new(name).context("node name")?)
            .config(&self.config)
            .create::<Ipc>()
            .context("creating an iceoryx2 node")
    }

    /// The robot's service names.
    pub fn names(&self) -> &ServiceNames {
        &self.names
    }

    /// The domain's iceoryx2 configuration.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// This process's life: in every message it sends.
    pub fn life(&self) -> Life {
        self.life
    }

    /// Its node's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The peers that died since the last look, each once; a peer that was down is looked for
    /// again in the domain's node list. [`run`] looks when a death wakes the process; a service
    /// looks itself when it wants a peer that was down found (at a slow tick), or the process
    /// that just sent it something watched.
    pub fn dead_peers(&self) -> anyhow::Result<Vec<String>> {
        if !self.watching {
            return Ok(Vec::new());
        }
        self.peers.dead(&self.config)
    }
}

/// What can wake a service.
#[derive(Debug)]
pub enum Source<'a> {
    /// A channel's notifications ([`crate::channel::Receiver::listener`]).
    Notified(&'a Listener<Ipc>),
    /// The same, attached only while [`Service::wants`] says so: a channel whose messages matter
    /// only while the service waits on their sender. What comes meanwhile waits in its queue,
    /// and the first wake-up after attaching takes it.
    NotifiedWhileWanted(&'a Listener<Ipc>),
    /// Every period of wall time.
    Every(Duration),
    /// A channel's listener that exists only once something appears (a service another host
    /// offers, mirrored here): attached from the first wake-up after the cell is filled.
    Later(&'a std::cell::OnceCell<Listener<Ipc>>),
    /// Any file-descriptor-based waitable of another iceoryx2 flavour (iceoryx2's link wakes
    /// its owner through a listener of its own thread-safe flavour).
    Fd(&'a dyn Waitable),
}

/// What a WaitSet can wait on: a file descriptor iceoryx2 multiplexes.
pub trait Waitable:
    iceoryx2_bb_posix::file_descriptor_set::SynchronousMultiplexing + std::fmt::Debug
{
}

impl<T: iceoryx2_bb_posix::file_descriptor_set::SynchronousMultiplexing + std::fmt::Debug> Waitable
    for T
{
}

/// How long the next wait may last.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Next {
    /// Until something wakes the service.
    Wait,
    /// At most this long.
    WaitAtMost(Duration),
    /// The service is done: it stops as at SIGTERM.
    Stop,
}

impl Next {
    /// The shorter of two waits; `Stop` wins.
    pub fn min(self, other: Next) -> Next {
        match (self, other) {
            (Next::Stop, _) | (_, Next::Stop) => Next::Stop,
            (Next::Wait, n) | (n, Next::Wait) => n,
            (Next::WaitAtMost(a), Next::WaitAtMost(b)) => Next::WaitAtMost(a.min(b)),
        }
    }

    /// At most until `deadline`, when there is one.
    pub fn until(deadline: Option<Duration>) -> Next {
        deadline.map_or(Next::Wait, Next::WaitAtMost)
    }
}

/// What woke the service.
#[derive(Debug)]
pub struct Woke<'a, K> {
    fired: &'a [K],
    deaths: &'a [String],
    first: bool,
}

impl<K: Copy + PartialEq> Woke<'_, K> {
    /// Whether source `key` woke it.
    pub fn by(&self, key: K) -> bool {
        self.fired.contains(&key)
    }

    /// Whether `key` should be looked at: it woke the service, or nothing did (a deadline, the
    /// first wake-up, a wait a signal cut short), so that a sample whose notification was lost
    /// waits at most until the next deadline.
    pub fn due(&self, key: K) -> bool {
        self.fired.is_empty() || self.by(key)
    }

    /// The sources that woke it, in the order [`Service::sources`] gave them.
    pub fn fired(&self) -> &[K] {
        self.fired
    }

    /// The peers ([`Process::peers`]) whose death woke it.
    pub fn deaths(&self) -> &[String] {
        self.deaths
    }

    /// Whether this is the wake-up before the first wait, just after the presence said ready.
    pub fn first(&self) -> bool {
        self.first
    }
}

/// A service process's shell: what can wake it and what it does then. Its ports live in
/// [`Service::Inputs`], apart from the service's state, because the WaitSet borrows them for the
/// whole run while each wake-up changes the state.
pub trait Service {
    /// Names each source of [`Service::sources`].
    type Key: Copy + PartialEq + std::fmt::Debug;
    /// The ports the sources borrow.
    type Inputs;

    /// What can wake it, each with its key.
    fn sources<'a>(&self, inputs: &'a Self::Inputs) -> Vec<(Self::Key, Source<'a>)>;

    /// Whether a [`Source::NotifiedWhileWanted`] source is wanted now (asked after each
    /// wake-up).
    fn wants(&self, _key: Self::Key) -> bool {
        true
    }

    /// One wake-up: take what came, step the core, send what it says; and how long the next
    /// wait may last.
    fn wake(
        &mut self,
        inputs: &Self::Inputs,
        woke: &Woke<'_, Self::Key>,
        cx: &Context,
    ) -> anyhow::Result<Next>;

    /// After the last wake-up, at SIGTERM or SIGINT (or [`Next::Stop`]): write what must be
    /// written.
    fn stop(&mut self, _inputs: &Self::Inputs, _cx: &Context) -> anyhow::Result<()> {
        Ok(())
    }
}

/// What [`run_preloading`]'s preload gives, once it is done.
#[derive(Debug)]
pub struct Preloaded<P>(std::thread::JoinHandle<anyhow::Result<P>>);

impl<P> Preloaded<P> {
    /// Waits for the preload to end.
    pub fn join(self) -> anyhow::Result<P> {
        self.0
            .join()
            .map_err(|_| anyhow::anyhow!("the preload panicked"))?
    }
}

/// Runs the service `open` makes until SIGTERM or SIGINT; the process's exit code.
pub fn run<S: Service>(
    process: Process,
    open: impl FnOnce(&Context) -> anyhow::Result<(S, S::Inputs)>,
) -> ExitCode {
    run_preloading(process, || Ok(()), |_, cx| open(cx))
}

/// [`run`], with `preload` on a thread of its own while the node is made and `open` opens the
/// ports (making a node after a killed predecessor cleans up what it left, which takes about as
/// long as reading a large saved state); `open` joins it when it needs what it gave.
pub fn run_preloading<S: Service, P: Send + 'static>(
    process: Process,
    preload: impl FnOnce() -> anyhow::Result<P> + Send + 'static,
    open: impl FnOnce(Preloaded<P>, &Context) -> anyhow::Result<(S, S::Inputs)>,
) -> ExitCode {
    let log = process.log.clone();
    let preloading = Preloaded(std::thread::spawn(preload));
    exit(
        &log,
        start(process).and_then(|cx| serve(cx, preloading, open)),
    )
}

/// Ends a process that cannot start with what it was given (a bad argument): the error in its
/// log, status 1, nothing of the robot touched.
pub fn refuse(process: &Process, e: anyhow::Error) -> ExitCode {
    exit(&process.log, Err(e))
}

/// The process's exit: success, or the error with its causes, prefixed by `program` where no log
/// is set up.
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

/// The process's life, node and peers.
fn start(process: Process) -> anyhow::Result<Context> {
    let config = process.endpoint.config()?;
    let names = ServiceNames::new(&process.endpoint.robot)?;
    let node = NodeBuilder::new()
        .name(&NodeName::new(&process.node).context("node name")?)
        .config(&config)
        .create::<Ipc>()
        .context("creating the iceoryx2 node")?;
    Ok(Context {
        node,
        names,
        config,
        life: Life::random(),
        peers: PeerWatch::new(&process.peers)?,
        watching: !process.peers.is_empty(),
        presence: process.presence,
        name: process.node,
    })
}

/// How often at most the presence is handed to subscribers that came since.
const PRESENCE_REFRESH: Duration = Duration::from_secs(1);

/// A source as the WaitSet holds it.
enum Attached<'w> {
    Notified(WaitSetGuard<'w, 'w, Ipc>),
    Interval(WaitSetGuard<'w, 'static, Ipc>),
    WhileWanted(&'w Listener<Ipc>, Option<WaitSetGuard<'w, 'w, Ipc>>),
    Later(
        &'w std::cell::OnceCell<Listener<Ipc>>,
        Option<WaitSetGuard<'w, 'w, Ipc>>,
    ),
}

impl Attached<'_> {
    /// Whether this source is among what woke the WaitSet.
    fn fired(&self, woke: &Attachments<'_, Ipc>) -> bool {
        match self {
            Attached::Notified(g) => woke.by(g),
            Attached::Interval(g) => woke.by(g),
            Attached::WhileWanted(_, g) | Attached::Later(_, g) => {
                g.as_ref().is_some_and(|g| woke.by(g))
            }
        }
    }
}

fn serve<S: Service, P>(
    cx: Context,
    preloaded: Preloaded<P>,
    open: impl FnOnce(Preloaded<P>, &Context) -> anyhow::Result<(S, S::Inputs)>,
) -> anyhow::Result<()> {
    let presence = match cx.presence {
        true => Some(Presence::open(
            &cx.node,
            &cx.names,
            &cx.name,
            cx.life.get(),
        )?),
        false => None,
    };
    let (mut service, inputs) = open(preloaded, &cx)?;
    let waitset = WaitSetBuilder::new()
        .create::<Ipc>()
        .context("creating the WaitSet")?;
    let mut attached = attach(&waitset, service.sources(&inputs))?;
    let peers = match cx.watching {
        true => Some(waitset.attach_notification(&cx.peers)?),
        false => None,
    };
    if let Some(p) = &presence {
        p.ready()?;
    }
    tracing::info!("ready (life {})", cx.life);
    let mut fired = Vec::new();
    let mut refreshed = Instant::now();
    let mut first = true;
    serve_until(&waitset, |woke| {
        fired.clear();
        fired.extend(
            (attached.iter())
                .filter(|(_, a)| a.fired(&woke))
                .map(|(k, _)| *k),
        );
        let deaths = match &peers {
            Some(g) if woke.by(g) => cx.dead_peers()?,
            _ => Vec::new(),
        };
        let woke = Woke {
            fired: &fired,
            deaths: &deaths,
            first: std::mem::take(&mut first),
        };
        let next = service.wake(&inputs, &woke, &cx)?;
        for (key, a) in &mut attached {
            match a {
                Attached::WhileWanted(listener, guard) => {
                    attach_while(&waitset, listener, service.wants(*key), guard)?
                }
                Attached::Later(cell, guard @ None) => {
                    if let Some(listener) = cell.get() {
                        attach_while(&waitset, listener, true, guard)?
                    }
                }
                _ => {}
            }
        }
        if let Some(p) = presence
            .as_ref()
            .filter(|_| refreshed.elapsed() >= PRESENCE_REFRESH)
        {
            p.refresh();
            refreshed = Instant::now();
        }
        Ok(match next {
            Next::Wait => std::ops::ControlFlow::Continue(Duration::MAX),
            Next::WaitAtMost(d) => std::ops::ControlFlow::Continue(d),
            Next::Stop => std::ops::ControlFlow::Break(()),
        })
    })?;
    if let Some(p) = &presence {
        let _ = p.stopping();
    }
    service.stop(&inputs, &cx)?;
    tracing::info!("stopped");
    Ok(())
}

/// Every source on `waitset`; those wanted only sometimes start detached (the first wake-up
/// attaches them if they are wanted).
fn attach<'w, K>(
    waitset: &'w WaitSet<Ipc>,
    sources: Vec<(K, Source<'w>)>,
) -> anyhow::Result<Vec<(K, Attached<'w>)>> {
    sources
        .into_iter()
        .map(|(k, s)| {
            let a = match s {
                Source::Notified(l) => Attached::Notified(waitset.attach_notification(l)?),
                Source::NotifiedWhileWanted(l) => Attached::WhileWanted(l, None),
                Source::Every(d) => Attached::Interval(waitset.attach_interval(d)?),
                Source::Later(cell) => Attached::Later(cell, None),
                Source::Fd(w) => Attached::Notified(waitset.attach_notification(w)?),
            };
            Ok((k, a))
        })
        .collect()
}

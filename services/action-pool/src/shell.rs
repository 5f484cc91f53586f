//! The iceoryx2 shell of one pool: it turns samples into calls of the [`Driver`] and what those
//! return into samples ([`action_pool::wire`] says how), loads the files commands name, and hands
//! the state to the writer thread. Nothing else: what the pool decides is the pool's
//! ([`action_pool::pool`]), what it says to whom, with which deadline, is its conversations'
//! ([`action_pool::links`]), and when a reply may go is the driver's. It wakes for commands,
//! costs, the Resource's state, the executor, the event-listener, the other pools, presence
//! announcements, the writer, a slow interval tick, and the earliest deadline.
//!
//! Group commit (docs/rules.md, "Reliability": no reply before its change is on disk): within one
//! wake-up, commands to other processes (cost requests, aborts, reservations, aPlans) go out as
//! the pool decides them; at the end of the wake-up the state is handed to the writer thread
//! ([`crate::writer`]), and the replies go only once it is on disk. A crash in between leaves the
//! previous state on disk and nobody told of the new one; an Action that state shows running is
//! undone on restart (§5.1.1) and the executor's stale run is pre-empted by the next. That
//! bookkeeping (status, state, replies) also waits, at most [`BOOKKEEPING_DELAY`], while an
//! answer the next decision needs is due (costs, the executor's abort).

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use action_pool::driver::{Driver, Out, Reply};
use action_pool::journal::{Journal, Recovered};
use action_pool::links::{In, LinkConfig, Links, PeerNames, Wire};
use action_pool::persist::Store;
use action_pool::pool::{ActionPool, CommandMeta, PoolConfig};
use action_pool::wire;
use ipc_types::base::*;
use ipc_types::el::*;
use ipc_types::executor::*;
use ipc_types::pool::*;
use ipc_types::ptu::*;
use ipc_types::resources::{HalKind, Resources};
use ipc_types::{ReplyStatus, Resource, Stamp};
use runtime::channel::{Ipc, Receiver, Sender, SliceReceiver, SliceSender};
use runtime::remote_pools::RemotePools;
use runtime::{Context, Next, Preloaded, RobotClock, Service, Source, Woke};
use tasks::load::LibraryFiles;
use tasks::model::Document;

use crate::hal::HalPort;
use crate::writer::StateWriter;

/// Everything the process is started with.
#[derive(Debug, Clone)]
pub struct Settings {
    pub resource: Resource,
    /// The robot's Resources: the other pools, and what this one rides on.
    pub resources: Resources,
    pub state_dir: PathBuf,
    pub library: Vec<PathBuf>,
    pub config: PoolConfig,
    pub links: LinkConfig,
    /// Robot-clock seconds per wall-clock second: the pool's times (execution statistics,
    /// aging, explanations, deadlines) are robot time, like the HAL's cost estimates.
    pub time_scale: f64,
}

impl Settings {
    /// The other pools of the robot.
    fn others(&self) -> Vec<Resource> {
        self.resources.others(self.resource)
    }

    /// The kind of HAL that moves this pool's Resource.
    pub fn hal(&self) -> HalKind {
        (self.resources.get(self.resource)).map_or(HalKind::Base, |s| s.hal)
    }

    /// The kinds of HAL whose states this pool's costs depend on: its own Resource's, and those
    /// of what it rides on, up to the base (§5.1: Resources form a tree).
    fn watched_kinds(&self) -> Vec<HalKind> {
        let chain = self.resources.chain(self.resource);
        chain.iter().map(|s| s.hal).collect()
    }

    /// The nodes of the pool's peers: its HAL, executor, the event-listener, the other pools.
    pub fn peers(&self) -> PeerNames {
        let others: Vec<Resource> = self.others();
        let names: Vec<&str> = others.iter().map(|o| o.as_str()).collect();
        PeerNames::of(self.resource.as_str(), self.hal().program(), &names)
    }
}

/// How long a wake-up's bookkeeping (status, state, replies) may wait for an answer the next
/// decision needs ([`Driver::awaiting_answer`]).
const BOOKKEEPING_DELAY: Duration = Duration::from_millis(2);
/// A listing up to this long [bytes] is published with every change that publishes the status,
/// so a recording sees every Task and Action come and go (a PTU's picture lives a fraction of a
/// tick); a longer one (thousands of Actions) waits for the tick.
const EAGER_LISTING_BYTES: usize = 64 * 1024;
/// The slow tick: deadlines, the deadman's heartbeat, peers that were down, late readers.
const TICK: Duration = Duration::from_millis(500);
/// Ticks between two sends of an unchanged status and listing.
const REPUBLISH_TICKS: u64 = 2;
/// Selections, and candidates per selection, the published listing carries.
const LISTED_EXPLANATIONS: usize = 16;
const LISTED_CANDIDATES: usize = 64;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Key {
    Presence,
    Commands,
    Costs,
    BaseState,
    PtuState,
    ArmState,
    ExecResults,
    ExecStatus,
    ExecProgress,
    ElReplies,
    /// Another pool's replies: listened to only while a message to it is unanswered.
    Pool(Resource),
    /// The state writer: a generation is on disk.
    Persisted,
    Tick,
}

/// The ports the WaitSet listens on.
pub struct Ports {
    commands: Receiver<PoolCommand>,
    costs: SliceReceiver<CostReplyHeader, CostEstimate>,
    /// The states of the Resources this pool's costs depend on: its own and what it rides on (the
    /// base's pose is the root of the Resource tree, §5.1).
    base_state: Option<Receiver<BaseState>>,
    ptu_state: Option<Receiver<PtuState>>,
    arm_state: Option<Receiver<ipc_types::arm::ArmState>>,
    exec_results: Receiver<RunResult>,
    exec_status: Receiver<ExecStatus>,
    exec_progress: Receiver<Progress>,
    el_replies: Receiver<ElReply>,
    other_replies: Vec<(Resource, Receiver<PoolReply>)>,
    presence: Receiver<ipc_types::Presence>,
    persisted: iceoryx2::port::listener::Listener<Ipc>,
}

/// What the pool sends on.
struct Outlets {
    clock: RobotClock,
    replies: Sender<PoolReply>,
    status: Sender<PoolStatus>,
    listing: SliceSender<PoolListingHeader>,
    cost_requests: SliceSender<CostRequestHeader, CostTarget>,
    /// The Resource's HAL: base-control or ptu-control.
    hal: HalPort,
    exec_run: SliceSender<RunHeader>,
    exec_control: Sender<Control>,
    el_commands: SliceSender<ElCommandHeader>,
    other_pools: HashMap<Resource, Sender<PoolCommand>>,
}

pub struct Pool {
    out: Outlets,
    settings: Settings,
    driver: Driver,
    writer: StateWriter,
    files: LibraryFiles,
    life: u64,
    /// This pool as the sender of its messages to other pools.
    sender: String,
    /// The robot's name (`ap/<robot>/`): a pool named `robot/resource` with another is another
    /// robot's, reached through the bridges (docs/bridge.md).
    robot: String,
    /// Other robots' pools (`mary/base`), through the bridge; what cannot go yet is sent
    /// again by the outbox's deadlines.
    remote: RemotePools,
    /// The listing changed since it was last published.
    listing_dirty: bool,
    /// Slow ticks since the start (the state is sent again every [`REPUBLISH_TICKS`]).
    ticks: u64,
    /// How long the listing last published was [bytes]: a small one goes out with every
    /// change, a large one at most every tick.
    listing_bytes: usize,
    status_seq: u64,
    /// `apctl pool snapshot` commands waiting for a snapshot holding this record.
    snapshot_waiting: Vec<(u64, Reply)>,
    /// Bookkeeping waiting for an answer since then.
    deferred: Option<Instant>,
}

/// Reads the saved state of the pool `settings` describe (on the preload thread); how long it
/// took.
pub fn preload(
    settings: &Settings,
    registry: &tasks::Registry,
) -> impl FnOnce() -> anyhow::Result<(Recovered, Duration)> + Send + 'static {
    let (settings, registry) = (settings.clone(), registry.clone());
    move || {
        let started = Instant::now();
        std::fs::create_dir_all(&settings.state_dir)
            .map_err(|e| anyhow::anyhow!("creating {}: {e}", settings.state_dir.display()))?;
        let store = Store::new(&settings.state_dir, settings.resource.as_str());
        Ok((
            store.recover(&settings.config, &registry)?,
            started.elapsed(),
        ))
    }
}

impl Ports {
    fn open(cx: &Context, settings: &Settings) -> anyhow::Result<Self> {
        let (r, others) = (settings.resource, settings.others());
        let (node, names) = (cx.node(), cx.names());
        let watched = settings.watched_kinds();
        Ok(Self {
            commands: Receiver::open(node, &names.pool_command(r))?,
            costs: SliceReceiver::open(node, &names.cost_reply(r))?,
            base_state: (watched.contains(&HalKind::Base))
                .then(|| Receiver::open(node, &names.base_state()))
                .transpose()?,
            ptu_state: (watched.contains(&HalKind::Ptu))
                .then(|| Receiver::open(node, &names.ptu_state()))
                .transpose()?,
            arm_state: (watched.contains(&HalKind::Arm))
                .then(|| Receiver::open(node, &names.arm_state()))
                .transpose()?,
            exec_results: Receiver::open(node, &names.exec_result(r))?,
            exec_status: Receiver::open(node, &names.exec_status(r))?,
            exec_progress: Receiver::open(node, &names.exec_progress(r))?,
            el_replies: Receiver::open(node, &names.el_reply(r))?,
            other_replies: (others.iter())
                .map(|o| Ok((*o, Receiver::open(node, &names.pool_reply(*o))?)))
                .collect::<anyhow::Result<_>>()?,
            presence: Receiver::open(node, &names.presence())?,
            persisted: crate::writer::listener(node, &names.pool_persisted(r))?,
        })
    }
}

impl Outlets {
    fn open(cx: &Context, settings: &Settings) -> anyhow::Result<Self> {
        let (r, others) = (settings.resource, settings.others());
        let (node, names) = (cx.node(), cx.names());
        Ok(Self {
            clock: RobotClock::open(node, names, settings.time_scale)?,
            replies: Sender::open(node, &names.pool_reply(r))?,
            status: Sender::open(node, &names.pool_status(r))?,
            listing: SliceSender::open(node, &names.pool_listing(r), 64 * 1024)?,
            cost_requests: SliceSender::open(node, &names.cost_request(r), 64)?,
            hal: HalPort::open(node, names, settings.hal())?,
            exec_run: SliceSender::open(node, &names.exec_run(r), 16 * 1024)?,
            exec_control: Sender::open(node, &names.exec_control(r))?,
            el_commands: SliceSender::open(node, &names.el_command(), 4096)?,
            other_pools: (others.iter())
                .map(|o| Ok((*o, Sender::open(node, &names.pool_command(*o))?)))
                .collect::<anyhow::Result<_>>()?,
        })
    }
}

/// Opens the ports while the saved state is read, then resumes it: the running Action undone
/// (§5.1.1), its peers told what it wants. Nothing is read or sent before the state is in.
pub fn open(
    preloaded: Preloaded<(Recovered, Duration)>,
    cx: &Context,
    settings: Settings,
    registry: tasks::Registry,
) -> anyhow::Result<(Pool, Ports)> {
    let r = settings.resource;
    let ports = Ports::open(cx, &settings)?;
    let out = Outlets::open(cx, &settings)?;
    let (mut recovered, load_time) = preloaded.join()?;
    let store = Store::new(&settings.state_dir, r.as_str());
    let mut pool = resume(&mut recovered, &store, load_time, &settings, cx.life());
    let links = Links::new(cx.life(), settings.peers(), settings.links);
    // The new life's journal starts with whatever the load itself changed (the running Action
    // undone); the writer keeps the state as elements from there on.
    let mut journaled = action_pool::persist::Journaled::of(&pool);
    let first = action_pool::persist::changes(&mut pool, &mut journaled);
    let journal = Journal::open(
        store,
        recovered.header,
        recovered.entries,
        recovered.seq,
        recovered.snapshot_seq,
    )?;
    let mut writer =
        StateWriter::start(journal, cx.config().clone(), cx.names().pool_persisted(r))?;
    writer.submit(first)?;
    let mut service = Pool {
        driver: Driver::new(pool, links),
        writer,
        files: LibraryFiles::new(settings.library.iter().cloned(), registry),
        out,
        life: cx.life().get(),
        sender: format!("pool/{}", r.as_str()),
        robot: cx.names().robot().to_string(),
        remote: RemotePools::default(),
        listing_dirty: true,
        ticks: 0,
        // Not known before the first listing: that one goes out once the pool is ready (a
        // listing of thousands of Actions takes milliseconds to make), not with the first flush.
        listing_bytes: usize::MAX,
        status_seq: 0,
        snapshot_waiting: Vec::new(),
        deferred: None,
        settings,
    };
    let outs = service.driver.start(service.now());
    service.carry_out(outs)?;
    service.flush()?;
    Ok((service, ports))
}

/// The pool the saved state holds (a new one on a first start), its running Action undone.
fn resume(
    recovered: &mut Recovered,
    store: &Store,
    load_time: Duration,
    settings: &Settings,
    life: peer_protocol::Life,
) -> ActionPool {
    for p in &recovered.problems {
        tracing::info!("{p}");
    }
    let mut pool = match recovered.pool.take() {
        Some(pool) => {
            let (tasks, actions) = (pool.task_count(), pool.action_count());
            let (from, ms) = (store.path().display(), load_time.as_secs_f64() * 1e3);
            let records = recovered.replayed;
            tracing::info!(
                "resumed {tasks} Task(s), {actions} Action(s) from {from} and {records} journal record(s) in {ms:.1} ms"
            );
            pool
        }
        None => ActionPool::new(settings.config.clone()),
    };
    // §5.1.1: whatever was running is undone; it is selected again.
    pool.resume_after_restart();
    pool.begin_life(life);
    pool
}

impl Service for Pool {
    type Key = Key;
    type Inputs = Ports;

    fn sources<'a>(&self, p: &'a Ports) -> Vec<(Key, Source<'a>)> {
        let mut s = vec![
            (Key::Presence, Source::Notified(p.presence.listener())),
            (Key::Commands, Source::Notified(p.commands.listener())),
            (Key::Costs, Source::Notified(p.costs.listener())),
        ];
        s.extend((p.base_state.iter()).map(|rx| (Key::BaseState, Source::Notified(rx.listener()))));
        s.extend((p.ptu_state.iter()).map(|rx| (Key::PtuState, Source::Notified(rx.listener()))));
        s.extend((p.arm_state.iter()).map(|rx| (Key::ArmState, Source::Notified(rx.listener()))));
        s.extend([
            (
                Key::ExecResults,
                Source::Notified(p.exec_results.listener()),
            ),
            (Key::ExecStatus, Source::Notified(p.exec_status.listener())),
            (
                Key::ExecProgress,
                Source::Notified(p.exec_progress.listener()),
            ),
            (Key::ElReplies, Source::Notified(p.el_replies.listener())),
        ]);
        s.extend(
            (p.other_replies.iter())
                .map(|(r, rx)| (Key::Pool(*r), Source::NotifiedWhileWanted(rx.listener()))),
        );
        s.push((Key::Persisted, Source::Notified(&p.persisted)));
        s.push((Key::Tick, Source::Every(TICK)));
        s
    }

    fn wants(&self, key: Key) -> bool {
        match key {
            Key::Pool(pool) => self.driver.links().waits_on_pool(pool.as_str()),
            _ => true,
        }
    }

    fn wake(&mut self, p: &Ports, woke: &Woke<'_, Key>, cx: &Context) -> anyhow::Result<Next> {
        if woke.first() {
            self.publish_listing()?;
        }
        self.on_inputs(p, woke)?;
        let ticked = woke.by(Key::Tick);
        // A peer's death wakes the pool at once (its pidfd); one that was down is looked for
        // again at each tick.
        let mut deaths = woke.deaths().to_vec();
        if ticked {
            deaths.extend(cx.dead_peers()?);
        }
        for node in deaths {
            tracing::info!("`{node}` died");
            self.input(In::Gone { node })?;
        }
        self.on_remote_replies()?;
        if ticked {
            self.on_tick()?;
        }
        if self.driver.poll_timeout().is_some_and(|t| self.now() >= t) {
            self.tick()?;
        }
        self.remote.open_held(cx.node())?;
        let since = *self.deferred.get_or_insert_with(Instant::now);
        if !self.driver.awaiting_answer() || since.elapsed() >= BOOKKEEPING_DELAY {
            self.flush()?;
            self.deferred = None;
        }
        let bookkeeping = self
            .deferred
            .map(|t| BOOKKEEPING_DELAY.saturating_sub(t.elapsed()));
        let deadline = self.driver.poll_timeout().map(|t| self.out.clock.until(t));
        Ok(Next::until(bookkeeping).min(Next::until(deadline)))
    }

    /// What was decided is written, then acknowledged.
    fn stop(&mut self, _: &Ports, _: &Context) -> anyhow::Result<()> {
        self.flush()?;
        self.writer.finish()?;
        self.release_replies()
    }
}

/// Drains a receiver into a vector (the samples are handled after the borrow ends).
fn take<T: Clone + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + ipc_types::wire::Checked>(
    rx: &Receiver<T>,
) -> anyhow::Result<Vec<T>> {
    let mut v = Vec::new();
    rx.drain(|x| v.push(x.clone()))?;
    Ok(v)
}

impl Pool {
    fn now(&self) -> f64 {
        self.out.clock.now()
    }

    fn me(&self) -> wire::Me<'_> {
        wire::Me {
            robot: &self.robot,
            resource: self.settings.resource,
        }
    }

    /// Other robots' pools' replies to this pool (read at every wake-up, [`RemotePools`]).
    fn on_remote_replies(&mut self) -> anyhow::Result<()> {
        let sender = wire::remote_sender(&self.robot, &self.sender);
        let mut inputs = Vec::new();
        self.remote
            .replies(|pool, rep| inputs.extend(wire::pool_reply(pool, rep, &sender)))?;
        for i in inputs {
            self.input(i)?;
        }
        Ok(())
    }

    fn stamp(&self) -> Stamp {
        Stamp::from_secs_f64(self.out.clock.now())
    }

    fn input(&mut self, input: In) -> anyhow::Result<()> {
        let outs = self.driver.input(input, self.now());
        self.carry_out(outs)
    }

    /// Every input that woke the process, in a fixed order: presence first (a peer's new life
    /// before its messages), then commands, costs, the Resources' states, the executor (its
    /// result first), the event-listener, the other pools, the writer.
    fn on_inputs(&mut self, p: &Ports, woke: &Woke<'_, Key>) -> anyhow::Result<()> {
        if woke.by(Key::Presence) {
            for pr in take(&p.presence)? {
                match wire::presence(&pr) {
                    Ok(i) => self.input(i)?,
                    Err(e) => tracing::warn!("{e}: dropped"),
                }
            }
        }
        // At each tick too: a command from another host may come after its notification.
        if woke.by(Key::Commands) || woke.by(Key::Tick) {
            for c in take(&p.commands)? {
                self.on_command(&c)?;
            }
        }
        if woke.by(Key::Costs) {
            let mut replies = Vec::new();
            p.costs
                .drain(|h, e| replies.push(wire::cost_reply(h.life, h.id, e)))?;
            for r in replies {
                self.input(r)?;
            }
        }
        // A Resource this pool rides on is heard only for where it is (the costs depend on
        // it); its own Resource's state also says how the reservation goes.
        let own = self.settings.hal();
        if let Some(rx) = p.base_state.as_ref().filter(|_| woke.by(Key::BaseState)) {
            for s in take(rx)? {
                let (at, state) = wire::base_state(&s);
                self.resource_at(HalKind::Base, at, (own == HalKind::Base).then_some(state))?;
            }
        }
        if let Some(rx) = p.ptu_state.as_ref().filter(|_| woke.by(Key::PtuState)) {
            for s in take(rx)? {
                let (at, state) = wire::ptu_state(&s);
                self.resource_at(HalKind::Ptu, at, (own == HalKind::Ptu).then_some(state))?;
            }
        }
        if let Some(rx) = p.arm_state.as_ref().filter(|_| woke.by(Key::ArmState)) {
            for s in take(rx)? {
                let (at, state) = wire::arm_state(&s);
                self.resource_at(HalKind::Arm, at, (own == HalKind::Arm).then_some(state))?;
            }
        }
        self.on_executor(p, woke)?;
        if woke.by(Key::ElReplies) {
            for r in take(&p.el_replies)? {
                if let Some(i) = wire::el_reply(&r, self.settings.resource) {
                    self.input(i)?;
                }
            }
        }
        for (pool, rx) in &p.other_replies {
            if woke.by(Key::Pool(*pool)) {
                for rep in take(rx)? {
                    if let Some(i) = wire::pool_reply(pool.as_str(), &rep, &self.sender) {
                        self.input(i)?;
                    }
                }
            }
        }
        if woke.by(Key::Persisted) {
            (p.persisted.try_wait(|_| {}))
                .map_err(|e| anyhow::anyhow!("state writer's event: {e:?}"))?;
        }
        Ok(())
    }

    /// The executor's result before its status and reports, which only mark a run taken up (a
    /// run's id is never reused, so one that ended stays ended): the decision that follows a
    /// result (the next Action's reservation) is what the robot waits on.
    fn on_executor(&mut self, p: &Ports, woke: &Woke<'_, Key>) -> anyhow::Result<()> {
        if woke.by(Key::ExecResults) {
            for r in take(&p.exec_results)? {
                self.input(wire::run_result(&r))?;
            }
        }
        if woke.by(Key::ExecStatus) {
            for s in take(&p.exec_status)? {
                let life = peer_protocol::Life::from_raw(s.life);
                self.input(In::ExecStatus {
                    life,
                    run: s.run_id,
                })?;
            }
        }
        if woke.by(Key::ExecProgress) {
            for s in take(&p.exec_progress)? {
                let life = peer_protocol::Life::from_raw(s.life);
                self.input(In::Progress {
                    life,
                    run: s.run_id,
                })?;
            }
        }
        Ok(())
    }

    /// A watched Resource's state: where it is, and for this pool's own Resource what its HAL
    /// says of the reservation.
    fn resource_at(&mut self, part: HalKind, at: [f64; 3], own: Option<In>) -> anyhow::Result<()> {
        let outs = self.driver.resource_at(part, at, self.now());
        self.carry_out(outs)?;
        match own {
            Some(state) => self.input(state),
            None => Ok(()),
        }
    }

    fn on_command(&mut self, c: &PoolCommand) -> anyhow::Result<()> {
        let meta = CommandMeta {
            sender: c.sender.as_str().to_string(),
            id: c.id,
        };
        if c.kind.known() == PoolCommandKind::Snapshot {
            // The writer thread writes it; answered once on disk ([`Self::release_replies`]).
            let seq = self.writer.snapshot()?;
            let reply = Reply {
                meta,
                kind: PoolCommandKind::Snapshot,
                attempt: c.attempt,
                status: ReplyStatus::Ok,
                ids: Vec::new(),
                message: String::new(),
            };
            self.snapshot_waiting.push((seq, reply));
            return Ok(());
        }
        let files = &self.files;
        let decoded = wire::command(c, self.me(), |f| files.load(f).map(|d| Document::clone(&d)));
        let outs = (self.driver).command(meta, c.kind.known(), c.attempt, decoded, self.now());
        self.carry_out(outs)
    }

    /// Sends what a step decided: first what the Resource's HAL and the executor wait on, then
    /// what goes to the event-listener and the other pools, the log last. On two cores a woken
    /// receiver often takes this process's core at once, so a message to an onlooker sent first
    /// delays the one the robot's reaction waits for (docs/reaction-chain.md).
    fn carry_out(&mut self, mut outs: Vec<Out>) -> anyhow::Result<()> {
        outs.sort_by_key(|o| match o {
            Out::Send(
                Wire::Costs { .. }
                | Wire::Reserve { .. }
                | Wire::Halt { .. }
                | Wire::Run { .. }
                | Wire::Control { .. },
            ) => 0,
            Out::Send(Wire::El { .. } | Wire::ToPool { .. }) => 1,
            Out::Status | Out::Log(_) => 2,
        });
        for o in outs {
            match o {
                Out::Send(w) => self.send(w)?,
                Out::Status => self.listing_dirty = true,
                Out::Log(m) => tracing::info!("{m}"),
            }
        }
        Ok(())
    }

    fn send(&mut self, w: Wire) -> anyhow::Result<()> {
        let (life, me) = (self.life, self.settings.resource);
        match w {
            Wire::Costs { id, targets } => {
                let (header, body) = wire::cost_request(life, id, &targets);
                self.out.cost_requests.send(header, &body)?;
            }
            Wire::Reserve { id, target } => self.out.hal.reserve(life, id, &target)?,
            Wire::Halt { id } => self.out.hal.halt(life, id)?,
            Wire::Run { run, request } => {
                let (header, xml) = wire::run(life, run, &request).map_err(anyhow::Error::msg)?;
                self.out.exec_run.send(header, xml.as_bytes())?;
            }
            Wire::Control { run, control } => {
                self.out
                    .exec_control
                    .send(wire::control(life, run, control))?;
            }
            Wire::El { id, command } => {
                let (header, body) =
                    wire::el_command(life, me, id, command).map_err(anyhow::Error::msg)?;
                self.out.el_commands.send(header, &body)?;
            }
            Wire::ToPool {
                id,
                attempt,
                message,
            } => {
                let pool = message.pool().to_string();
                match wire::to_pool(life, self.me(), &self.sender, (id, attempt), message) {
                    Some((to, cmd)) if to.robot.is_none() => {
                        if let Some(s) = self.out.other_pools.get(&to.resource) {
                            s.send(cmd)?;
                        }
                    }
                    Some((_, cmd)) => self.remote.send(&pool, cmd)?,
                    None => tracing::warn!("message for unknown pool `{pool}` dropped"),
                }
            }
        }
        Ok(())
    }

    /// The slow tick: base-control's deadman fed while this pool holds the base (reserving or
    /// running an Action: should the pool die, the base stops on its own), the deadlines, and
    /// the latest status and listing for late readers (apctl, the monitor).
    fn on_tick(&mut self) -> anyhow::Result<()> {
        if self.driver.holding() {
            self.out.hal.heartbeat(self.life)?;
        }
        self.tick()?;
        // Once a second the latest status and listing again (the same sequence number): a
        // reader on another host joins through a bridge whose subscriber here took the history
        // long before, so a state sent only on change would never reach it.
        self.ticks += 1;
        if self.ticks.is_multiple_of(REPUBLISH_TICKS) {
            self.listing_dirty = true;
            self.send_status()?;
        }
        self.publish_listing()?;
        self.out.status.refresh()?;
        self.out.listing.refresh()?;
        Ok(())
    }

    fn tick(&mut self) -> anyhow::Result<()> {
        let outs = self.driver.tick(self.now());
        self.carry_out(outs)
    }

    /// The bookkeeping after a wake-up: the status if it changed, the state handed to the
    /// writer if it changed, then the replies whose state is on disk.
    fn flush(&mut self) -> anyhow::Result<()> {
        let f = self.driver.flush();
        if f.status {
            self.status_seq += 1;
            self.send_status()?;
        }
        let generation = match f.state {
            Some(changes) => self.writer.submit(changes)?,
            None => self.writer.submitted(),
        };
        self.driver.submitted(generation);
        self.release_replies()?;
        // After the replies: a reader of the listing is an onlooker, a reply's sender waits.
        if f.status && self.listing_bytes <= EAGER_LISTING_BYTES {
            self.publish_listing()?;
        }
        Ok(())
    }

    /// Sends the replies whose state is on disk. A failed write is an error: the process ends,
    /// the supervisor restarts it from the last state on disk, and those replies are never sent.
    fn release_replies(&mut self) -> anyhow::Result<()> {
        let durable = self.writer.durable()?;
        let mut ready = self.driver.durable(durable);
        if let Some(&done) = self.writer.take_snapshots().iter().max() {
            let path = Store::new(&self.settings.state_dir, self.settings.resource.as_str());
            let path = path.path().display().to_string();
            let (now, later) = std::mem::take(&mut self.snapshot_waiting)
                .into_iter()
                .partition::<Vec<_>, _>(|(seq, _)| *seq <= done);
            self.snapshot_waiting = later;
            ready.extend(now.into_iter().map(|(_, mut r)| {
                r.message = format!("{path} (holds journal record {done})");
                r
            }));
        }
        for r in ready {
            if let Err(e) = self.out.replies.send(wire::reply(self.life, &r)) {
                tracing::warn!("reply not sent: {e}");
            }
        }
        Ok(())
    }

    /// Publishes the full listing when it changed.
    fn send_status(&mut self) -> anyhow::Result<()> {
        let status = wire::status(
            self.life,
            self.stamp(),
            self.status_seq,
            self.settings.resource,
            &self.driver,
        );
        self.out.status.send(status)?;
        Ok(())
    }

    fn publish_listing(&mut self) -> anyhow::Result<()> {
        if !self.listing_dirty {
            return Ok(());
        }
        self.listing_dirty = false;
        let listing =
            (self.driver.pool()).listing(self.now(), LISTED_EXPLANATIONS, LISTED_CANDIDATES);
        let body = ipc_types::codec::encode(&listing);
        self.listing_bytes = body.len();
        let header = PoolListingHeader {
            life: self.life,
            stamp: self.stamp(),
            seq: self.status_seq,
            resource: self.settings.resource,
            len: body.len() as u64,
        };
        self.out.listing.send(header, &body)?;
        Ok(())
    }
}

//! `event-listener`: hosts the EL instances of one robot (thesis §5.3) as its own process. Pools
//! start and stop ELs (ELstart / ELfinal); the world model's snapshots drive them; their responses
//! go to any pool as ordinary pool commands, each sent again until that pool has answered it
//! (ARCHITECTURE.md, "Conversations": ids unique across lives, a deadline on every request). A
//! pool that cannot be sure what runs sends the whole set it wants (`Sync`); a restarted
//! event-listener is rebuilt that way.

use std::collections::{HashMap, VecDeque};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use conversation::Life;
use event_listener::host::{ElHost, ElKey, Event, Obj, Output, PoolOrder, Wanted, World};
use event_listener::orders::{Note, Orders};
use iceoryx2::prelude::*;
use ipc_types::channel::SliceSender;
use ipc_types::channel::{Ipc, Receiver, Sender, SliceReceiver};
use ipc_types::el::{ElCommandHeader, ElCommandKind, ElEvent, ElEventKind, ElReply};
use ipc_types::listing::{ElListing, ElRow, WantedEls};
use ipc_types::pool::{
    ERROR_RECOVERABLE, ERROR_SERIOUS, PoolCommand, PoolCommandKind, PoolListingHeader, PoolReply,
    RemoteOrigin,
};
use ipc_types::services::ServiceNames;
use ipc_types::shell::RobotClock;
use ipc_types::world::{ROBOT, WmObject, WmSnapshotHeader};
use ipc_types::{Message, Name, ReplyStatus, Resource, Stamp};
use tasks::model::{Document, ElDef, ErrorSeverity, ResponseCommand};
use tasks::{Library, Loader, Registry};

#[derive(Debug, Parser)]
#[command(name = "event-listener", version, about)]
struct Args {
    #[arg(long, default_value = "rolloottori")]
    robot: String,
    #[arg(long, default_value = "actionpool")]
    domain: String,
    #[arg(long, default_value = "/tmp/actionpool")]
    domain_root: PathBuf,
    /// Directories EL files resolve in.
    #[arg(long = "library", short = 'L', default_value = "tasks/library")]
    library: Vec<PathBuf>,
    /// Seed of the random test EL.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Robot-clock seconds per wall-clock second: EL frequencies, timers and "stopped for"
    /// thresholds are robot time, as the simulator runs it.
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
}

fn main() -> ExitCode {
    ipc_types::log::init("event-listener");
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::FAILURE
        }
    }
}

struct Shell {
    library: Library,
    registry: Registry,
    loaded: std::cell::RefCell<tasks::load::LoadCache>,
    life: u64,
    /// Answers to each pool's EL commands, on that pool's channel.
    replies: HashMap<Resource, Sender<ElReply>>,
    events: Sender<ElEvent>,
    pools: HashMap<Resource, Sender<PoolCommand>>,
    kinds: HashMap<ElKey, String>,
    /// Robot time of the latest step [s], for the stamps of events.
    now: f64,
    /// Pool commands (the ELs' responses) not answered yet, sent again until they are.
    orders: Orders,
    /// The latest EL commands answered: a repeat (a pool that had no answer) gets the same
    /// answer, and is not carried out twice.
    answered: VecDeque<(u64, ReplyStatus, String)>,
    listing: SliceSender<PoolListingHeader>,
    listing_dirty: bool,
    /// Listings published in this life: a reader tells a new listing from a repeat by it.
    listing_seq: u64,
}

/// Late readers of the listing get its latest at least this often.
const REFRESH: Duration = Duration::from_secs(1);
/// EL commands whose answers are kept for repeats.
const ANSWERS_KEPT: usize = 256;

impl Shell {
    /// Publishes every instance with its owners, when something changed.
    fn publish_listing(&mut self, host: &ElHost) -> anyhow::Result<()> {
        if self.listing_dirty {
            self.listing_dirty = false;
            let l = ElListing {
                els: host
                    .instances()
                    .map(|i| ElRow {
                        pool: i.pool.clone(),
                        task: i.key.task,
                        action: i.key.action,
                        el_id: i.key.el_id,
                        name: i.def.name.clone().unwrap_or_default(),
                        kind: i.def.kind.clone(),
                        threshold: i.def.threshold,
                        object: i.object,
                        file: i.file.clone(),
                        fired: i.fired,
                    })
                    .collect(),
            };
            let body = ipc_types::codec::encode(&l);
            self.listing_seq += 1;
            let header = PoolListingHeader {
                life: self.life,
                stamp: self.stamp(),
                seq: self.listing_seq,
                len: body.len() as u64,
                ..Default::default()
            };
            self.listing.send(header, &body)?;
        }
        self.listing.refresh()?;
        Ok(())
    }

    fn stamp(&self) -> Stamp {
        Stamp::from_secs_f64(self.now)
    }

    fn load_el(&self, file: &str, body: &[u8]) -> Result<ElDef, String> {
        let make =
            || Loader::new(self.library.clone(), &self.registry).without_following_references();
        if body.is_empty() {
            // A file started before is reused while it is unchanged.
            return match &*self
                .loaded
                .borrow_mut()
                .load_reference(&self.library, file, make)?
            {
                Document::El(def) => Ok(def.clone()),
                _ => Err(format!("`{file}` is not an EL")),
            };
        }
        let mut loader = make();
        match loader.load_bytes(std::path::Path::new("inline EL"), body) {
            Some(Document::El(def)) if loader.diagnostics().is_empty() => Ok(def),
            Some(_) if loader.diagnostics().is_empty() => Err(format!("`{file}` is not an EL")),
            _ => Err(loader.diagnostics().to_string().trim().to_string()),
        }
    }

    /// Answers command `id` of `pool`, and keeps the answer for a repeat.
    fn reply(
        &mut self,
        pool: Resource,
        id: u64,
        status: ReplyStatus,
        message: &str,
    ) -> anyhow::Result<()> {
        if self.answered.len() == ANSWERS_KEPT {
            self.answered.pop_front();
        }
        self.answered.push_back((id, status, message.to_string()));
        self.send_reply(pool, id, status, message)
    }

    fn send_reply(
        &self,
        pool: Resource,
        id: u64,
        status: ReplyStatus,
        message: &str,
    ) -> anyhow::Result<()> {
        // On the asking pool's own channel: the other pools are not woken for it.
        if let Some(s) = self.replies.get(&pool) {
            s.send(ElReply {
                life: self.life,
                pool: pool.into(),
                id,
                status: status.into(),
                message: Message::new(message),
            })?;
        }
        Ok(())
    }

    fn event(
        &self,
        key: ElKey,
        event: ElEventKind,
        object: Option<u64>,
        message: &str,
    ) -> anyhow::Result<()> {
        let pool = key.pool;
        self.events.send(ElEvent {
            life: self.life,
            stamp: self.stamp(),
            pool: pool.into(),
            task_id: key.task,
            action_id: key.action,
            el_id: key.el_id,
            kind_name: Name::new(self.kinds.get(&key).map_or("", String::as_str)),
            event: event.into(),
            object: object.unwrap_or(0),
            message: Message::new(message),
        })?;
        Ok(())
    }

    fn order(&mut self, o: &PoolOrder, from: Option<Resource>) -> anyhow::Result<()> {
        let Some(pool) = Resource::parse(&o.pool) else {
            tracing::warn!("response for unknown pool `{}` dropped", o.pool);
            return Ok(());
        };
        let kind = match o.command {
            ResponseCommand::AddAction => PoolCommandKind::AddAction,
            ResponseCommand::RemoveAction => PoolCommandKind::RemoveAction,
            ResponseCommand::AddTask => PoolCommandKind::AddTask,
            ResponseCommand::RemoveTask => PoolCommandKind::RemoveTask,
            ResponseCommand::PauseTask => PoolCommandKind::PauseTask,
            ResponseCommand::RestartAction => PoolCommandKind::RestartAction,
            ResponseCommand::Error => PoolCommandKind::ActionError,
            ResponseCommand::AddEl | ResponseCommand::RemoveEl => return Ok(()),
        };
        // A Task id means something only in the pool that holds the Task; an Action added to
        // another pool names its EL's Task as its origin, whose pauses it follows (§5.7.2).
        let same_pool = from == Some(pool);
        let origin = match (from, kind) {
            (Some(owner), PoolCommandKind::AddAction) if !same_pool && o.task != 0 => {
                RemoteOrigin {
                    pool: owner.into(),
                    task_id: o.task,
                    action_id: o.action,
                    ..Default::default()
                }
            }
            _ => RemoteOrigin::default(),
        };
        let cmd = self.orders.order(
            pool,
            PoolCommand {
                kind: kind.into(),
                file: o.file.as_deref().unwrap_or("").into(),
                task_id: if same_pool { o.task } else { 0 },
                action_id: o.action,
                instances: 1,
                event_object: o.event_object.unwrap_or(0),
                origin,
                notice: match &o.error {
                    Some((ErrorSeverity::Serious, _)) => ERROR_SERIOUS,
                    Some((ErrorSeverity::Recoverable, _)) => ERROR_RECOVERABLE,
                    None => 0,
                },
                message: Message::new(o.error.as_ref().map_or("", |e| e.1.as_str())),
                ..Default::default()
            },
            self.now,
        );
        self.send_order(pool, cmd)
    }

    fn send_order(&self, pool: Resource, cmd: PoolCommand) -> anyhow::Result<()> {
        if let Some(s) = self.pools.get(&pool) {
            s.send(cmd)?;
        }
        Ok(())
    }

    fn note(n: &Note) {
        match n {
            Note::Refused { pool, id, why } => {
                tracing::warn!("the {} pool refused command {id}: {why}", pool.as_str())
            }
            Note::GaveUp { pool, id, waited } => tracing::warn!(
                "the {} pool did not answer command {id} in {waited:.0} s; given up",
                pool.as_str()
            ),
        }
    }

    /// A pool answered one of the ELs' commands.
    fn on_pool_reply(&mut self, r: &PoolReply) {
        if let Some(n) = self.orders.answered(r) {
            Self::note(&n);
        }
    }

    /// Sends again what the pools have not answered by their deadlines.
    fn resend_due(&mut self) -> anyhow::Result<()> {
        let (again, notes) = self.orders.due(self.now);
        notes.iter().for_each(Self::note);
        for (pool, cmd) in again {
            self.send_order(pool, cmd)?;
        }
        Ok(())
    }

    /// A presence announcement: a pool's new life is sent what it has not answered.
    fn on_presence(&mut self, p: &ipc_types::Presence) -> anyhow::Result<()> {
        let Some(pool) = Resource::ALL
            .into_iter()
            .find(|r| p.node.as_str() == format!("action-pool-{}", r.as_str()))
        else {
            return Ok(());
        };
        if p.ready() != Some(true) {
            return Ok(());
        }
        for (pool, cmd) in self.orders.presence(pool, Life::from_raw(p.life), self.now) {
            self.send_order(pool, cmd)?;
        }
        Ok(())
    }

    fn carry_out(
        &mut self,
        host: &mut ElHost,
        outputs: Vec<Output>,
        now: f64,
    ) -> anyhow::Result<()> {
        // Pool commands first: they are what a pool reacts to; the events are for onlookers.
        let (mut queue, rest): (Vec<Output>, Vec<Output>) = outputs
            .into_iter()
            .partition(|o| matches!(o, Output::Order(_)));
        queue.extend(rest);
        while !queue.is_empty() {
            let mut more = Vec::new();
            for o in queue {
                if !matches!(o, Output::Order(_)) {
                    self.listing_dirty = true;
                }
                match o {
                    Output::Started(k) => self.event(k, ElEventKind::Started, None, "")?,
                    Output::Stopped(k) => {
                        self.event(k, ElEventKind::Stopped, None, "")?;
                        self.kinds.remove(&k);
                    }
                    Output::Fired { key, object } => {
                        self.event(key, ElEventKind::Fired, object, "")?
                    }
                    Output::Error { key, message } => {
                        self.event(key, ElEventKind::Error, None, &message)?
                    }
                    Output::Order(order) => {
                        // The pool of the EL's own Task: its Task id means something there.
                        self.order(&order, Some(order.owner))?;
                    }
                    Output::StartFromFile {
                        key,
                        pool,
                        file,
                        object,
                        root,
                    } => match self.load_el(&file, &[]) {
                        Ok(def) => {
                            self.kinds.insert(key, def.kind.clone());
                            more.extend(host.step(
                                Event::Start {
                                    key,
                                    pool,
                                    def: Box::new(def),
                                    object,
                                    file,
                                    root: Some(root),
                                },
                                now,
                            ));
                        }
                        Err(message) => self.event(key, ElEventKind::Error, None, &message)?,
                    },
                }
            }
            queue = more;
        }
        Ok(())
    }

    fn on_command(
        &mut self,
        host: &mut ElHost,
        h: &ElCommandHeader,
        body: &[u8],
        now: f64,
    ) -> anyhow::Result<()> {
        let key = ElKey {
            pool: h.pool.known(),
            task: h.task_id,
            action: h.action_id,
            el_id: h.el_id,
        };
        // A repeat: the same answer, nothing carried out again.
        if let Some((_, status, message)) =
            self.answered.iter().find(|(id, _, _)| *id == h.id).cloned()
        {
            return self.send_reply(h.pool.known(), h.id, status, &message);
        }
        let outputs = match h.kind.known() {
            ElCommandKind::Start => match self.load_el(h.file.as_str(), body) {
                Ok(def) => {
                    self.kinds.insert(key, def.kind.clone());
                    self.reply(h.pool.known(), h.id, ReplyStatus::Ok, "")?;
                    host.step(
                        Event::Start {
                            key,
                            pool: h.pool.as_str().to_string(),
                            def: Box::new(def),
                            object: (h.object != 0).then_some(h.object),
                            file: h.file.as_str().to_string(),
                            root: None,
                        },
                        now,
                    )
                }
                Err(message) => {
                    self.reply(h.pool.known(), h.id, ReplyStatus::Rejected, &message)?;
                    return Ok(());
                }
            },
            ElCommandKind::Stop => {
                self.reply(h.pool.known(), h.id, ReplyStatus::Ok, "")?;
                host.step(Event::Stop(key), now)
            }
            ElCommandKind::StopTask => {
                self.reply(h.pool.known(), h.id, ReplyStatus::Ok, "")?;
                host.step(
                    Event::StopTask {
                        pool: h.pool.known(),
                        task: h.task_id,
                    },
                    now,
                )
            }
            ElCommandKind::Sync => {
                let wanted = match self.wanted(h.pool.known(), body) {
                    Ok(w) => w,
                    Err(message) => {
                        self.reply(h.pool.known(), h.id, ReplyStatus::Rejected, &message)?;
                        return Ok(());
                    }
                };
                for w in &wanted {
                    self.kinds.insert(w.key, w.def.kind.clone());
                }
                self.reply(h.pool.known(), h.id, ReplyStatus::Ok, "")?;
                host.step(
                    Event::Sync {
                        pool: h.pool.known(),
                        wanted,
                    },
                    now,
                )
            }
        };
        self.carry_out(host, outputs, now)
    }
}

impl Shell {
    /// The ELs a `Sync` names, each loaded as a start would load it. One that cannot be loaded
    /// (its file changed and is wrong now) is left out and reported as the EL's error.
    fn wanted(&self, pool: Resource, body: &[u8]) -> Result<Vec<Wanted>, String> {
        let list: WantedEls = ipc_types::codec::decode(body)
            .map_err(|e| format!("the set of wanted ELs does not decode: {e}"))?;
        let mut out = Vec::with_capacity(list.els.len());
        for w in list.els {
            let key = ElKey {
                pool,
                task: w.task,
                action: w.action,
                el_id: w.el_id,
            };
            let inline = w.inline.unwrap_or_default();
            match self.load_el(&w.file, inline.as_bytes()) {
                Ok(def) => out.push(Wanted {
                    key,
                    def,
                    object: (w.object != 0).then_some(w.object),
                    file: w.file,
                }),
                Err(message) => {
                    let _ = self.event(key, ElEventKind::Error, None, &message);
                }
            }
        }
        Ok(out)
    }
}

/// The world model's snapshot as ELs see it.
fn world(objects: &[WmObject]) -> World {
    let robot = objects
        .iter()
        .find(|o| o.id == ROBOT)
        .map_or((0.0, 0.0), |r| (r.place[0], r.place[1]));
    World {
        robot,
        objects: objects
            .iter()
            .map(|o| Obj {
                id: o.id,
                kind: o.kind.as_str().to_string(),
                x: o.place[0],
                y: o.place[1],
                speed: o.speed[0].hypot(o.speed[1]),
                existence: o.existence,
                located: 1.0 - o.uniform_weight(),
            })
            .collect(),
    }
}

fn run(a: Args) -> anyhow::Result<()> {
    ipc_types::shell::catch_stop_signals();
    let config = ipc_types::domain::config(&a.domain, &a.domain_root)?;
    let names = ServiceNames::new(&a.robot)?;
    let node = NodeBuilder::new()
        .name(&NodeName::new("event-listener").context("node name")?)
        .config(&config)
        .create::<Ipc>()
        .context("creating the iceoryx2 node")?;
    let life = Life::random();
    let commands: SliceReceiver<ElCommandHeader> = SliceReceiver::open(&node, &names.el_command())?;
    let snapshots: SliceReceiver<WmSnapshotHeader, WmObject> =
        SliceReceiver::open(&node, &names.wm_snapshot())?;
    let pool_replies: Vec<Receiver<PoolReply>> = Resource::ALL
        .iter()
        .map(|r| Receiver::open(&node, &names.pool_reply(*r)))
        .collect::<Result<_, _>>()?;
    let presences: Receiver<ipc_types::Presence> = Receiver::open(&node, &names.presence())?;
    let mut registry = Registry::new();
    event_listener::register_el_kinds(&mut registry);
    let mut shell = Shell {
        library: Library::new(a.library.iter().cloned()),
        registry,
        loaded: Default::default(),
        life: life.get(),
        replies: Resource::ALL
            .iter()
            .map(|r| Ok((*r, Sender::open(&node, &names.el_reply(*r))?)))
            .collect::<anyhow::Result<_>>()?,
        events: Sender::open(&node, &names.el_event())?,
        pools: Resource::ALL
            .iter()
            .map(|r| Ok((*r, Sender::open(&node, &names.pool_command(*r))?)))
            .collect::<anyhow::Result<_>>()?,
        kinds: HashMap::new(),
        now: 0.0,
        orders: Orders::new(life),
        answered: VecDeque::new(),
        listing: SliceSender::open(&node, &names.el_listing(), 4096)?,
        listing_dirty: true,
        listing_seq: 0,
    };
    let mut host = ElHost::new(a.seed);
    let clock = RobotClock::open(&node, &names, a.time_scale)?;
    let presence = ipc_types::shell::Presence::open(&node, &names, "event-listener", life.get())?;

    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let g_commands = waitset.attach_notification(commands.listener())?;
    let g_world = waitset.attach_notification(snapshots.listener())?;
    // A pool's replies are listened to only while a command to it is unanswered: a pool answers
    // the executors, the other pools and the CLI on the same channel, and each wake-up for one of
    // those cost the core the reaction chain runs on.
    let mut g_replies: Vec<Option<WaitSetGuard<Ipc>>> = pool_replies.iter().map(|_| None).collect();
    let g_presence = waitset.attach_notification(presences.listener())?;
    presence.ready()?;
    tracing::info!("ready (life {life})");
    ipc_types::shell::serve_until(&waitset, |woke| {
        let mut cmds: Vec<(ElCommandHeader, Vec<u8>)> = Vec::new();
        let mut latest: Option<Vec<WmObject>> = None;
        let mut replies: Vec<PoolReply> = Vec::new();
        let mut announced: Vec<ipc_types::Presence> = Vec::new();
        if woke.by(&g_commands)
            && let Err(e) = commands.drain(|h, b| cmds.push((*h, b.to_vec())))
        {
            tracing::warn!("{e}");
        }
        if woke.by(&g_world)
            && let Err(e) = snapshots.drain(|_, objects| latest = Some(objects.to_vec()))
        {
            tracing::warn!("{e}");
        }
        for (rx, g) in pool_replies.iter().zip(&g_replies) {
            if g.as_ref().is_some_and(|g| woke.by(g))
                && let Err(e) = rx.drain(|r| replies.push(r.clone()))
            {
                tracing::warn!("{e}");
            }
        }
        if woke.by(&g_presence)
            && let Err(e) = presences.drain(|p| announced.push(*p))
        {
            tracing::warn!("{e}");
        }
        let t = clock.now();
        shell.now = t;
        for r in &replies {
            shell.on_pool_reply(r);
        }
        for p in &announced {
            shell.on_presence(p)?;
        }
        for (h, body) in cmds {
            shell.on_command(&mut host, &h, &body, t)?;
        }
        let outputs = match latest {
            Some(objects) => host.step(Event::World(world(&objects)), t),
            None => host.step(Event::Tick, t),
        };
        shell.carry_out(&mut host, outputs, t)?;
        shell.resend_due()?;
        for ((r, rx), g) in Resource::ALL.iter().zip(&pool_replies).zip(&mut g_replies) {
            ipc_types::shell::attach_while(&waitset, rx.listener(), shell.orders.waits_on(*r), g)?;
        }
        shell.publish_listing(&host)?;
        presence.refresh();
        // Until the next EL's evaluation or request deadline (robot time), at most REFRESH.
        let mut timeout = host
            .next_due()
            .map_or(REFRESH, |t| clock.until(t).min(REFRESH));
        if let Some(t) = shell.orders.poll_timeout() {
            timeout = timeout.min(clock.until(t));
        }
        Ok(ControlFlow::Continue(timeout))
    })?;
    let _ = presence.stopping();
    tracing::info!("stopped");
    Ok(())
}

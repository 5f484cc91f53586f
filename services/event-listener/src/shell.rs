//! The event-listener's shell. Pools start and stop ELs (ELstart / ELfinal); the world model's
//! snapshots drive them; their responses go to any pool as ordinary pool commands, each sent
//! again until that pool has answered it (ARCHITECTURE.md, "Conversations": ids unique across
//! lives, a deadline on every request). A pool that cannot be sure what runs sends the whole set
//! it wants (`Sync`); a restarted event-listener is rebuilt that way.

use std::collections::{HashMap, VecDeque};
use std::path::PathBuf;
use std::time::Duration;

use event_listener::host::{ElHost, ElKey, Event, Output, Wanted};
use event_listener::orders::{Note, Orders};
use event_listener::wire;
use ipc_types::el::{ElCommandHeader, ElCommandKind, ElEvent, ElEventKind, ElReply};
use ipc_types::pool::{PoolCommand, PoolListingHeader, PoolReply};
use ipc_types::resources::Resources;
use ipc_types::world::{WmObject, WmSnapshotHeader};
use ipc_types::{ReplyStatus, Resource, Stamp};
use peer_protocol::Life;
use runtime::RobotClock;
use runtime::channel::{Receiver, Sender, SliceReceiver, SliceSender};
use runtime::remote_pools::RemotePools;
use runtime::{Context, Next, Service, Source, Woke};
use tasks::load::LibraryFiles;
use tasks::model::{Document, ElDef};

/// Late readers of the listing get its latest at least this often.
const REFRESH: Duration = Duration::from_secs(1);
/// EL commands whose answers are kept for repeats.
const ANSWERS_KEPT: usize = 256;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Key {
    Commands,
    World,
    Presence,
    /// A pool's replies: listened to only while a command to it is unanswered (a pool answers
    /// the executors, the other pools and the CLI on the same channel).
    Replies(Resource),
}

pub struct Ports {
    commands: SliceReceiver<ElCommandHeader>,
    snapshots: SliceReceiver<WmSnapshotHeader, WmObject>,
    presences: Receiver<ipc_types::Presence>,
    pool_replies: Vec<(Resource, Receiver<PoolReply>)>,
}

pub struct EventListener {
    host: ElHost,
    files: LibraryFiles,
    clock: RobotClock,
    life: u64,
    /// Answers to each pool's EL commands, on that pool's channel.
    replies: HashMap<Resource, Sender<ElReply>>,
    events: Sender<ElEvent>,
    pools: HashMap<Resource, Sender<PoolCommand>>,
    /// Other robots' pools (`mary/ptu`) the responses add to, through the bridge.
    remote: RemotePools,
    /// The robot's name: a response's `robot/resource` with another is another robot's pool.
    robot: String,
    kinds: HashMap<ElKey, String>,
    /// Robot time of the latest step [s], for the stamps of events.
    now: f64,
    /// Pool commands (the ELs' responses) not answered yet, sent again until they are.
    orders: Orders,
    /// The robot's pools: what a response may name.
    pool_names: Vec<Resource>,
    /// The latest EL commands answered: a repeat (a pool that had no answer) gets the same
    /// answer, and is not carried out twice.
    answered: VecDeque<(u64, ReplyStatus, String)>,
    listing: SliceSender<PoolListingHeader>,
    listing_dirty: bool,
    /// Listings published in this life: a reader tells a new listing from a repeat by it.
    listing_seq: u64,
}

/// What the event-listener is started with.
#[derive(Debug)]
pub struct Settings {
    pub library: Vec<PathBuf>,
    pub seed: u64,
    pub time_scale: f64,
    /// The robot's pools, whose Actions and Tasks its ELs order.
    pub resources: Resources,
}

pub fn open(cx: &Context, settings: Settings) -> anyhow::Result<(EventListener, Ports)> {
    let (node, names) = (cx.node(), cx.names());
    let pools = settings.resources.names();
    let ports = Ports {
        commands: SliceReceiver::open(node, &names.el_command())?,
        snapshots: SliceReceiver::open(node, &names.wm_snapshot())?,
        presences: Receiver::open(node, &names.presence())?,
        pool_replies: (pools.iter())
            .map(|r| Ok((*r, Receiver::open(node, &names.pool_reply(*r))?)))
            .collect::<anyhow::Result<_>>()?,
    };
    let mut registry = tasks::Registry::new();
    event_listener::register_el_kinds(&mut registry);
    registry.set_pools(pools.iter().map(|r| r.to_string()));
    let service = EventListener {
        host: ElHost::new(settings.seed),
        files: LibraryFiles::new(settings.library, registry).without_following_references(),
        clock: RobotClock::open(node, names, settings.time_scale)?,
        life: cx.life().get(),
        replies: senders(node, &pools, |r| names.el_reply(r))?,
        events: Sender::open(node, &names.el_event())?,
        pools: senders(node, &pools, |r| names.pool_command(r))?,
        kinds: HashMap::new(),
        now: 0.0,
        orders: Orders::new(cx.life(), cx.names().robot()),
        remote: RemotePools::default(),
        robot: cx.names().robot().to_string(),
        pool_names: pools.clone(),
        answered: VecDeque::new(),
        listing: SliceSender::open(node, &names.el_listing(), 4096)?,
        listing_dirty: true,
        listing_seq: 0,
    };
    Ok((service, ports))
}

/// A sender to each pool's channel `name` gives.
fn senders<T: iceoryx2::prelude::ZeroCopySend + std::fmt::Debug + 'static>(
    node: &iceoryx2::node::Node<runtime::channel::Ipc>,
    pools: &[Resource],
    name: impl Fn(Resource) -> String,
) -> anyhow::Result<HashMap<Resource, Sender<T>>> {
    (pools.iter())
        .map(|r| Ok((*r, Sender::open(node, &name(*r))?)))
        .collect()
}

impl Service for EventListener {
    type Key = Key;
    type Inputs = Ports;

    fn sources<'a>(&self, p: &'a Ports) -> Vec<(Key, Source<'a>)> {
        let mut s = vec![
            (Key::Commands, Source::Notified(p.commands.listener())),
            (Key::World, Source::Notified(p.snapshots.listener())),
            (Key::Presence, Source::Notified(p.presences.listener())),
        ];
        s.extend(
            (p.pool_replies.iter())
                .map(|(r, rx)| (Key::Replies(*r), Source::NotifiedWhileWanted(rx.listener()))),
        );
        s
    }

    fn wants(&self, key: Key) -> bool {
        match key {
            Key::Replies(pool) => self.orders.waits_on(pool.as_str()),
            _ => true,
        }
    }

    fn wake(&mut self, p: &Ports, woke: &Woke<'_, Key>, cx: &Context) -> anyhow::Result<Next> {
        let mut came = Came::take(p, woke);
        self.now = self.clock.now();
        self.remote.replies(|_, r| came.replies.push(r.clone()))?;
        for r in &came.replies {
            if let Some(n) = self.orders.answered(r) {
                note(&n);
            }
        }
        for presence in &came.presences {
            self.on_presence(presence)?;
        }
        for (h, body) in &came.commands {
            self.on_command(h, body)?;
        }
        let outputs = match came.world {
            Some(objects) => self
                .host
                .step(Event::World(wire::world(&objects)), self.now),
            None => self.host.step(Event::Tick, self.now),
        };
        self.carry_out(outputs)?;
        self.resend_due()?;
        self.remote.open_held(cx.node())?;
        self.publish_listing()?;
        // Until the next EL's evaluation or request deadline (robot time), at most REFRESH.
        let due = [self.host.next_due(), self.orders.poll_timeout()]
            .into_iter()
            .flatten()
            .reduce(f64::min);
        Ok(Next::WaitAtMost(
            due.map_or(REFRESH, |t| self.clock.until(t).min(REFRESH)),
        ))
    }
}

/// What came on the inputs that woke the event-listener.
#[derive(Default)]
struct Came {
    commands: Vec<(ElCommandHeader, Vec<u8>)>,
    world: Option<Vec<WmObject>>,
    replies: Vec<PoolReply>,
    presences: Vec<ipc_types::Presence>,
}

impl Came {
    /// A channel that fails to give its samples is said in the log; the others are still read.
    fn take(p: &Ports, woke: &Woke<'_, Key>) -> Self {
        let mut c = Came::default();
        let said = |r: Result<usize, runtime::channel::ChannelError>| {
            if let Err(e) = r {
                tracing::warn!("{e}");
            }
        };
        if woke.by(Key::Commands) {
            said(p.commands.drain(|h, b| c.commands.push((*h, b.to_vec()))));
        }
        if woke.by(Key::World) {
            said(
                p.snapshots
                    .drain(|_, objects| c.world = Some(objects.to_vec())),
            );
        }
        for (pool, rx) in &p.pool_replies {
            if woke.by(Key::Replies(*pool)) {
                said(rx.drain(|r| c.replies.push(r.clone())));
            }
        }
        if woke.by(Key::Presence) {
            said(p.presences.drain(|pr| c.presences.push(*pr)));
        }
        c
    }
}

fn note(n: &Note) {
    match n {
        Note::Refused { pool, id, why } => {
            tracing::warn!("the {pool} pool refused command {id}: {why}")
        }
        Note::GaveUp { pool, id, waited } => {
            tracing::warn!("the {pool} pool did not answer command {id} in {waited:.0} s; given up")
        }
    }
}

impl EventListener {
    fn stamp(&self) -> Stamp {
        Stamp::from_secs_f64(self.now)
    }

    /// An EL file (a file started before is reused while it is unchanged), or one sent inline.
    fn load_el(&self, file: &str, body: &[u8]) -> Result<ElDef, String> {
        let doc = match body.is_empty() {
            true => (*self.files.load(file)?).clone(),
            false => self.files.parse("inline EL", body)?,
        };
        match doc {
            Document::El(def) => Ok(def),
            _ => Err(format!("`{file}` is not an EL")),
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

    /// On the asking pool's own channel: the other pools are not woken for it.
    fn send_reply(
        &self,
        pool: Resource,
        id: u64,
        status: ReplyStatus,
        message: &str,
    ) -> anyhow::Result<()> {
        if let Some(s) = self.replies.get(&pool) {
            s.send(wire::reply(self.life, pool, id, status, message))?;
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
        let kind = self.kinds.get(&key).map_or("", String::as_str);
        (self.events).send(wire::event(
            self.life,
            self.stamp(),
            key,
            kind,
            event,
            object,
            message,
        ))?;
        Ok(())
    }

    /// To this robot's pool `pool`, or to another robot's (`mary/ptu`) through the bridge.
    fn send_order(&mut self, pool: &str, cmd: PoolCommand) -> anyhow::Result<()> {
        if pool.contains('/') {
            return self.remote.send(pool, cmd);
        }
        if let Some(s) = Resource::parse(pool).and_then(|r| self.pools.get(&r)) {
            s.send(cmd)?;
        }
        Ok(())
    }

    /// Sends again what the pools have not answered by their deadlines.
    fn resend_due(&mut self) -> anyhow::Result<()> {
        let (again, notes) = self.orders.due(self.now);
        notes.iter().for_each(note);
        for (pool, cmd) in again {
            self.send_order(&pool, cmd)?;
        }
        Ok(())
    }

    /// A pool's new life is sent what it has not answered.
    fn on_presence(&mut self, p: &ipc_types::Presence) -> anyhow::Result<()> {
        let pool = (self.pools.keys().copied())
            .find(|r| p.node.as_str() == format!("action-pool-{}", r.as_str()));
        let Some(pool) = pool.filter(|_| p.ready() == Some(true)) else {
            return Ok(());
        };
        for (pool, cmd) in self
            .orders
            .presence(pool.as_str(), Life::from_raw(p.life), self.now)
        {
            self.send_order(&pool, cmd)?;
        }
        Ok(())
    }

    /// What the host said: pool commands first (they are what a pool reacts to; the events are
    /// for onlookers), then what starting an EL from its file makes the host say in turn.
    fn carry_out(&mut self, outputs: Vec<Output>) -> anyhow::Result<()> {
        let (mut queue, rest): (Vec<Output>, Vec<Output>) = outputs
            .into_iter()
            .partition(|o| matches!(o, Output::Order(_)));
        queue.extend(rest);
        while !queue.is_empty() {
            let mut more = Vec::new();
            for o in queue {
                more.extend(self.carry_out_one(o)?);
            }
            queue = more;
        }
        Ok(())
    }

    fn carry_out_one(&mut self, o: Output) -> anyhow::Result<Vec<Output>> {
        if !matches!(o, Output::Order(_)) {
            self.listing_dirty = true;
        }
        match o {
            Output::Started(k) => self.event(k, ElEventKind::Started, None, "")?,
            Output::Stopped(k) => {
                self.event(k, ElEventKind::Stopped, None, "")?;
                self.kinds.remove(&k);
            }
            Output::Fired { key, object } => self.event(key, ElEventKind::Fired, object, "")?,
            Output::Error { key, message } => {
                self.event(key, ElEventKind::Error, None, &message)?
            }
            Output::Order(order) => match wire::order(&order, &self.pool_names, &self.robot) {
                Ok(Some((pool, cmd))) => {
                    let cmd = self.orders.order(&pool, cmd, self.now);
                    self.send_order(&pool, cmd)?;
                }
                Ok(None) => {}
                Err(e) => tracing::warn!("{e}: dropped"),
            },
            Output::StartFromFile {
                key,
                pool,
                file,
                object,
                root,
            } => match self.load_el(&file, &[]) {
                Ok(def) => {
                    self.kinds.insert(key, def.kind.clone());
                    let start = Event::Start {
                        key,
                        pool,
                        def: Box::new(def),
                        object,
                        file,
                        root: Some(root),
                    };
                    return Ok(self.host.step(start, self.now));
                }
                Err(message) => self.event(key, ElEventKind::Error, None, &message)?,
            },
        }
        Ok(Vec::new())
    }

    /// A pool's EL command; a repeat gets the same answer and is not carried out again.
    fn on_command(&mut self, h: &ElCommandHeader, body: &[u8]) -> anyhow::Result<()> {
        let (key, pool) = (wire::key(h), h.pool);
        let repeat = self.answered.iter().find(|(id, _, _)| *id == h.id).cloned();
        if let Some((_, status, message)) = repeat {
            return self.send_reply(pool, h.id, status, &message);
        }
        let event = match h.kind.known() {
            ElCommandKind::Start => match self.load_el(h.file.as_str(), body) {
                Ok(def) => {
                    self.kinds.insert(key, def.kind.clone());
                    let object = (h.object != 0).then_some(h.object);
                    let (pool, file) = (h.pool.as_str().to_string(), h.file.as_str().to_string());
                    Event::Start {
                        key,
                        pool,
                        def: Box::new(def),
                        object,
                        file,
                        root: None,
                    }
                }
                Err(message) => return self.reply(pool, h.id, ReplyStatus::Rejected, &message),
            },
            ElCommandKind::Stop => Event::Stop(key),
            ElCommandKind::StopTask => Event::StopTask {
                pool,
                task: h.task_id,
            },
            ElCommandKind::Sync => match self.wanted(pool, body) {
                Ok(wanted) => Event::Sync { pool, wanted },
                Err(message) => return self.reply(pool, h.id, ReplyStatus::Rejected, &message),
            },
        };
        self.reply(pool, h.id, ReplyStatus::Ok, "")?;
        let outputs = self.host.step(event, self.now);
        self.carry_out(outputs)
    }

    /// The ELs a `Sync` names, each loaded as a start would load it. One that cannot be loaded
    /// (its file changed and is wrong now) is left out and reported as the EL's error.
    fn wanted(&mut self, pool: Resource, body: &[u8]) -> Result<Vec<Wanted>, String> {
        let list = wire::wanted(body).map_err(|e| e.to_string())?;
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
                Ok(def) => {
                    self.kinds.insert(key, def.kind.clone());
                    let object = (w.object != 0).then_some(w.object);
                    out.push(Wanted {
                        key,
                        def,
                        object,
                        file: w.file,
                    });
                }
                Err(message) => {
                    let _ = self.event(key, ElEventKind::Error, None, &message);
                }
            }
        }
        Ok(out)
    }

    /// Publishes every instance with its owners, when something changed; late readers get the
    /// latest.
    fn publish_listing(&mut self) -> anyhow::Result<()> {
        if self.listing_dirty {
            self.listing_dirty = false;
            let body = ipc_types::codec::encode(&wire::listing(&self.host));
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
}

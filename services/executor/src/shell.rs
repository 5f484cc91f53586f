//! The executor's shell. A run, its pool's controls, the HAL's state, the world model's answers
//! and the pools' answers wake it; each wake-up turns what came into the runtime's events and
//! carries out what the runtime says. A pool's replies, status and listing are listened to only
//! while something waits on that pool.

use std::collections::VecDeque;
use std::time::Duration;

use executor::peers::{Heard, Peers};
use executor::runtime::{Event, Executor, Output};
use executor::wire;
use ipc_types::arm::{ArmCommand, ArmState};
use ipc_types::base::{BaseCommand, BaseState};
use ipc_types::executor::{Control, ExecStatus, Progress, RunHeader, RunResult, Utterance};
use ipc_types::pool::{PoolCommand, PoolListingHeader, PoolReply, PoolStatus};
use ipc_types::ptu::{ImageHeader, PtuCommand, PtuState};
use ipc_types::resources::{HalKind, Resources};
use ipc_types::world::{TextureHeader, WmCommand, WmObject, WmReply, WmSnapshotHeader};
use ipc_types::{Resource, Stamp};
use runtime::RobotClock;
use runtime::channel::{Receiver, Sender, SlicePolled, SliceReceiver, SliceSender};
use runtime::{Context, Next, Service, Source, Woke};
use tasks::load::LibraryFiles;

use crate::Args;

/// Pictures kept for a `take_picture` that stores its texture.
const PICTURES_KEPT: usize = 4;
/// How often an ended speech is looked for, while one is spoken.
const SPEECH_CHECK: Duration = Duration::from_secs(1);

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Key {
    Runs,
    Controls,
    Presences,
    World,
    BaseState,
    PtuState,
    ArmState,
    /// A pool's replies, status and listing.
    Pool(Resource),
}

/// Every input the WaitSet listens to.
pub struct Ports {
    runs: SliceReceiver<RunHeader>,
    controls: Receiver<Control>,
    presences: Receiver<ipc_types::Presence>,
    kept_pictures: SliceReceiver<TextureHeader>,
    world_replies: Receiver<WmReply>,
    base_state: Option<Receiver<BaseState>>,
    ptu_state: Option<Receiver<PtuState>>,
    arm_state: Option<Receiver<ArmState>>,
    images: Option<SliceReceiver<ImageHeader>>,
    /// Every pool, for remote Actions (the others) and added Actions (its own).
    pools: Vec<RemotePool>,
}

/// A pool's answers, running Actions and listings.
struct RemotePool {
    pool: Resource,
    replies: Receiver<PoolReply>,
    status: Receiver<PoolStatus>,
    listing: SliceReceiver<PoolListingHeader>,
}

/// What the executor sends on.
struct Outlets {
    progress: Sender<Progress>,
    results: Sender<RunResult>,
    status: Sender<ExecStatus>,
    base: Option<Sender<BaseCommand>>,
    ptu: Option<Sender<PtuCommand>>,
    arm: Option<Sender<ArmCommand>>,
    textures: SliceSender<TextureHeader>,
    world_edits: Sender<WmCommand>,
    speech: Sender<Utterance>,
    pools: Vec<(Resource, Sender<PoolCommand>)>,
}

pub struct ExecutorService {
    exec: Executor,
    out: Outlets,
    files: LibraryFiles,
    clock: RobotClock,
    /// The world model's snapshot: read at each wake-up, never waited on.
    snapshot: SlicePolled<WmSnapshotHeader, WmObject>,
    life: u64,
    /// This executor as the sender of its pool commands, and the pool it serves.
    sender: String,
    own: String,
    peers: Peers,
    wake: Option<f64>,
    /// What the status last said: the run, its pool's life, paused.
    told: Option<(u64, u64, bool)>,
    /// The life of the pool that sent the running plan.
    run_pool_life: u64,
    /// The last pictures ptu-control delivered.
    pictures: VecDeque<(ImageHeader, Vec<u8>)>,
    /// Picture requests to the world model not answered yet, and the pictures received for them.
    fetching: Vec<u64>,
    fetched: Vec<(TextureHeader, Vec<u8>)>,
    /// Speech synthesisers started and not yet reaped.
    speaking: Vec<std::process::Child>,
    /// Answers the shell gives the runtime itself (a picture to store that never came).
    early: Vec<Event>,
}

impl Ports {
    fn open(cx: &Context, r: Resource, resources: &Resources) -> anyhow::Result<Self> {
        let (node, names) = (cx.node(), cx.names());
        let hal = moved_by(r, resources);
        let (base, ptu, arm) = (
            hal == Some(HalKind::Base),
            hal == Some(HalKind::Ptu),
            hal == Some(HalKind::Arm),
        );
        Ok(Ports {
            runs: SliceReceiver::open(node, &names.exec_run(r))?,
            controls: Receiver::open(node, &names.exec_control(r))?,
            presences: Receiver::open(node, &names.presence())?,
            kept_pictures: SliceReceiver::open(node, &names.wm_picture())?,
            world_replies: Receiver::open(node, &names.wm_reply())?,
            base_state: base
                .then(|| Receiver::open(node, &names.base_state()))
                .transpose()?,
            ptu_state: ptu
                .then(|| Receiver::open(node, &names.ptu_state()))
                .transpose()?,
            arm_state: arm
                .then(|| Receiver::open(node, &names.arm_state()))
                .transpose()?,
            images: ptu
                .then(|| SliceReceiver::open(node, &names.ptu_image()))
                .transpose()?,
            pools: (resources.names().into_iter())
                .map(|pool| {
                    Ok(RemotePool {
                        pool,
                        replies: Receiver::open(node, &names.pool_reply(pool))?,
                        status: Receiver::open(node, &names.pool_status(pool))?,
                        listing: SliceReceiver::open(node, &names.pool_listing(pool))?,
                    })
                })
                .collect::<anyhow::Result<_>>()?,
        })
    }
}

impl Outlets {
    fn open(cx: &Context, r: Resource, resources: &Resources) -> anyhow::Result<Self> {
        let (node, names) = (cx.node(), cx.names());
        let hal = moved_by(r, resources);
        let (base, ptu, arm) = (
            hal == Some(HalKind::Base),
            hal == Some(HalKind::Ptu),
            hal == Some(HalKind::Arm),
        );
        Ok(Outlets {
            progress: Sender::open(node, &names.exec_progress(r))?,
            results: Sender::open(node, &names.exec_result(r))?,
            status: Sender::open(node, &names.exec_status(r))?,
            base: base
                .then(|| Sender::open(node, &names.base_command()))
                .transpose()?,
            ptu: ptu
                .then(|| Sender::open(node, &names.ptu_command()))
                .transpose()?,
            arm: arm
                .then(|| Sender::open(node, &names.arm_command()))
                .transpose()?,
            textures: SliceSender::open(node, &names.wm_texture(), 320 * 240 * 3)?,
            world_edits: Sender::open(node, &names.wm_command())?,
            speech: Sender::open(node, &names.speech())?,
            pools: (resources.names().into_iter())
                .map(|p| Ok((p, Sender::open(node, &names.pool_command(p))?)))
                .collect::<anyhow::Result<_>>()?,
        })
    }
}

/// Which HAL moves the Resource `r`: the uTasks that command and wait for it reach that one.
fn moved_by(r: Resource, resources: &Resources) -> Option<HalKind> {
    resources.get(r).map(|s| s.hal)
}

pub fn open(
    cx: &Context,
    a: &Args,
    resources: &Resources,
) -> anyhow::Result<(ExecutorService, Ports)> {
    let (node, names, r) = (cx.node(), cx.names(), a.resource);
    let ports = Ports::open(cx, r, resources)?;
    let out = Outlets::open(cx, r, resources)?;
    let places = match &a.world {
        Some(w) => world_and_bodies::world::named_places(w)?,
        None => Vec::new(),
    };
    let mut registry = tasks::Registry::new();
    executor::register_utasks(&mut registry);
    registry.set_pools(resources.names().iter().map(|r| r.to_string()));
    // An aPlan is read as the pools read it: its ELs' kinds are known too.
    let mut with_els = registry.clone();
    event_listener::register_el_kinds(&mut with_els);
    let exec = Executor::new(registry)
        .with_places(places, a.seed)
        .with_pool(r.as_str())
        .with_pools(resources.names().iter().map(|p| p.to_string()).collect())
        .with_life(cx.life());
    let mut service = ExecutorService {
        exec,
        out,
        files: LibraryFiles::new([], with_els),
        clock: RobotClock::open(node, names, a.time_scale)?,
        snapshot: SlicePolled::latest(node, &names.wm_snapshot())?,
        life: cx.life().get(),
        sender: cx.name().to_string(),
        own: r.as_str().to_string(),
        peers: Peers::new(r.as_str()),
        wake: None,
        told: None,
        run_pool_life: 0,
        pictures: VecDeque::new(),
        fetching: Vec::new(),
        fetched: Vec::new(),
        speaking: Vec::new(),
        early: Vec::new(),
    };
    let now = service.clock.now();
    service.publish_status(now)?;
    Ok((service, ports))
}

impl Service for ExecutorService {
    type Key = Key;
    type Inputs = Ports;

    fn sources<'a>(&self, p: &'a Ports) -> Vec<(Key, Source<'a>)> {
        let mut s = vec![
            (Key::Runs, Source::Notified(p.runs.listener())),
            (Key::Controls, Source::Notified(p.controls.listener())),
            (Key::Presences, Source::Notified(p.presences.listener())),
            (Key::World, Source::Notified(p.kept_pictures.listener())),
            (Key::World, Source::Notified(p.world_replies.listener())),
        ];
        s.extend((p.base_state.iter()).map(|r| (Key::BaseState, Source::Notified(r.listener()))));
        s.extend((p.ptu_state.iter()).map(|r| (Key::PtuState, Source::Notified(r.listener()))));
        s.extend((p.arm_state.iter()).map(|r| (Key::ArmState, Source::Notified(r.listener()))));
        for rp in &p.pools {
            let key = Key::Pool(rp.pool);
            s.push((key, Source::NotifiedWhileWanted(rp.replies.listener())));
            s.push((key, Source::NotifiedWhileWanted(rp.status.listener())));
            s.push((key, Source::NotifiedWhileWanted(rp.listing.listener())));
        }
        s
    }

    fn wants(&self, key: Key) -> bool {
        match key {
            Key::Pool(pool) => self.exec.waits_on_pool(pool.as_str()),
            _ => true,
        }
    }

    fn wake(&mut self, p: &Ports, woke: &Woke<'_, Key>, cx: &Context) -> anyhow::Result<Next> {
        let mut events = Vec::new();
        let mut runs_seen: Vec<(u64, u64)> = Vec::new();
        if let Err(e) = self.collect(p, woke, &mut runs_seen, &mut events) {
            tracing::error!("{e:#}");
        }
        // The pool's death, seen the moment it happens (a run that comes makes its process the
        // one watched). Its next life is told by its presence as well.
        let pool_died =
            !woke.deaths().is_empty() || (!runs_seen.is_empty() && !cx.dead_peers()?.is_empty());
        let now = self.clock.now();
        // Two batches: a pool's abort, pause or continue that came first, before the world
        // model's snapshot is read (copying it costs more than carrying them out; none of them
        // reads it); then the rest, with the world read and the deadlines looked at.
        let controls = (events.iter())
            .take_while(|e| {
                matches!(
                    e,
                    Event::Abort { .. } | Event::Pause { .. } | Event::Continue { .. }
                )
            })
            .count();
        let rest = events.split_off(controls);
        self.step_all(events, now, &runs_seen)?;
        let rest = self.with_world_and_deadlines(rest, now, pool_died)?;
        self.step_all(rest, now, &runs_seen)?;
        self.publish_status(now)?;
        // After the result went out: the ended run's plan is freed off the pool's path.
        self.exec.tidy();
        self.reap();
        // Until the next uTask timer or request deadline (robot time), or an event; while a
        // speech is spoken, at least every SPEECH_CHECK to see it end.
        let due = [self.wake, self.exec.poll_timeout()]
            .into_iter()
            .flatten()
            .reduce(f64::min);
        let next = Next::until(due.map(|t| self.clock.until(t)));
        Ok(match self.speaking.is_empty() {
            true => next,
            false => next.min(Next::WaitAtMost(SPEECH_CHECK)),
        })
    }

    fn stop(&mut self, _: &Ports, _: &Context) -> anyhow::Result<()> {
        for mut child in self.speaking.drain(..) {
            let _ = child.wait();
        }
        Ok(())
    }
}

impl ExecutorService {
    /// The world model as it is now (and a tick when a uTask waits for it), a tick when a
    /// deadline passed, and the pool's loss first, before a run that came with it (that one is
    /// from the pool's next life).
    fn with_world_and_deadlines(
        &mut self,
        mut batch: Vec<Event>,
        now: f64,
        pool_died: bool,
    ) -> anyhow::Result<Vec<Event>> {
        let mut latest: Option<Vec<WmObject>> = None;
        self.snapshot
            .drain(|_, objects| latest = Some(objects.to_vec()))?;
        if let Some(objects) = latest {
            self.exec.set_world(&objects);
            if self.exec.waits_for_world() {
                batch.push(Event::Tick);
            }
        }
        let woken = self.wake.is_some_and(|t| now >= t);
        if woken {
            self.wake = None;
        }
        if woken || self.exec.poll_timeout().is_some_and(|t| now >= t) {
            batch.push(Event::Tick);
        }
        if self.exec.running().is_some() && pool_died {
            tracing::warn!("the pool is gone; winding the plan down");
            batch.insert(0, Event::PoolGone);
        }
        Ok(batch)
    }

    fn step_all(
        &mut self,
        batch: Vec<Event>,
        now: f64,
        runs_seen: &[(u64, u64)],
    ) -> anyhow::Result<()> {
        for e in batch {
            self.step(e, now, runs_seen)?;
        }
        Ok(())
    }

    /// Steps the runtime with `e` and carries out what it says, then the answers the shell gave
    /// it on the way (a picture that is not here).
    fn step(&mut self, e: Event, now: f64, runs_seen: &[(u64, u64)]) -> anyhow::Result<()> {
        if let Event::Run { run, .. } = &e
            && self.exec.running() != Some(*run)
            && let Some((_, l)) = runs_seen.iter().find(|(id, _)| id == run)
        {
            self.run_pool_life = *l;
        }
        let mut outs = self.exec.step(e, now);
        // A step's progress reports after everything else it says: the pool waits on the result
        // (it reads reports only to see its run taken up, which the run's first report shows).
        outs.sort_by_key(|o| matches!(o, Output::Progress { .. }));
        for o in outs {
            self.carry_out(o, now)?;
        }
        for e in std::mem::take(&mut self.early) {
            for o in self.exec.step(e, now) {
                self.carry_out(o, now)?;
            }
        }
        Ok(())
    }

    /// Publishes what runs when it changed (a state topic: the pool learns from it that the run
    /// it asked for was taken); late readers get the latest.
    fn publish_status(&mut self, now: f64) -> anyhow::Result<()> {
        let state = (
            self.exec.running().unwrap_or(0),
            self.run_pool_life,
            self.exec.paused(),
        );
        if self.told == Some(state) {
            let _ = self.out.status.refresh();
            return Ok(());
        }
        self.told = Some(state);
        let (run, pool_life, paused) = state;
        (self.out.status).send(wire::status(
            self.life,
            Stamp::from_secs_f64(now),
            run,
            pool_life,
            paused,
        ))?;
        Ok(())
    }

    /// Reaps the speech synthesisers that have ended (none is left a zombie).
    fn reap(&mut self) {
        (self.speaking).retain_mut(|c| !matches!(c.try_wait(), Ok(Some(_)) | Err(_)));
    }

    /// False when a message is from a life that ended (ignored); a new life's events are queued.
    fn seen(&mut self, node: &str, life: u64, events: &mut Vec<Event>) -> bool {
        match self.peers.heard(node, life) {
            Heard::Current => true,
            Heard::Stale => {
                tracing::warn!("a message from an ended life of {node} ignored");
                false
            }
            Heard::Restarted(e) => {
                tracing::info!("{node} has a new life ({life:016x})");
                events.extend(e);
                true
            }
        }
    }

    fn carry_out(&mut self, o: Output, now: f64) -> anyhow::Result<()> {
        // Progress and results are stamped with the robot's time, like everything the pools see.
        let stamp = Stamp::from_secs_f64(now);
        let life = self.life;
        let Some(o) = self.carry_to_pools(o)? else {
            return Ok(());
        };
        let Some(o) = self.carry_to_world(o)? else {
            return Ok(());
        };
        match o {
            Output::Progress {
                run,
                node,
                kind,
                event,
            } => {
                self.out
                    .progress
                    .send(wire::progress(life, stamp, run, node, &kind, event))?;
            }
            Output::Result {
                run,
                end,
                elapsed_s,
            } => {
                self.out
                    .results
                    .send(wire::run_result(life, stamp, run, end, elapsed_s))?;
            }
            Output::Base(req) => {
                if let Some(s) = &self.out.base {
                    s.send(wire::base_command(life, req))?;
                }
            }
            Output::Ptu(req) => {
                if let Some(s) = &self.out.ptu {
                    s.send(wire::ptu_command(life, req))?;
                }
            }
            Output::Arm(req) => {
                if let Some(s) = &self.out.arm {
                    s.send(wire::arm_command(life, req))?;
                }
            }
            Output::Say { phrase, person } => {
                self.out
                    .speech
                    .send(wire::utterance(life, stamp, person, &phrase))?;
                self.speaking.extend(say(&phrase));
            }
            Output::WakeAt(t) => self.wake = Some(self.wake.map_or(t, |w| w.min(t))),
            Output::Log(m) => tracing::info!("{m}"),
            // Sent above.
            Output::AddRemote { .. }
            | Output::AddOwn { .. }
            | Output::RemoveRemote { .. }
            | Output::FetchPictures { .. }
            | Output::SaveTexture { .. }
            | Output::StoreTexture { .. }
            | Output::WorldEdit { .. } => {}
        }
        Ok(())
    }

    /// Sends what goes to a pool (Actions added and removed); what does not, it gives back.
    fn carry_to_pools(&mut self, o: Output) -> anyhow::Result<Option<Output>> {
        let life = self.life;
        match o {
            Output::AddRemote {
                id,
                attempt,
                pool,
                file,
                object,
                location,
                params,
            } => {
                let mut cmd = wire::add_action(life, &self.sender, (id, attempt), &file, &params)
                    .map_err(anyhow::Error::msg)?;
                cmd.event_object = object;
                if let Some(l) = location {
                    cmd.has_location = true.into();
                    cmd.location = wire::location(l);
                }
                self.pool_port(&pool)?.send(cmd)?;
            }
            Output::AddOwn {
                id,
                attempt,
                task,
                file,
                location,
                params,
            } => {
                let cmd = PoolCommand {
                    task_id: task,
                    join_set: true.into(),
                    has_location: true.into(),
                    location: wire::location(location),
                    ..wire::add_action(life, &self.sender, (id, attempt), &file, &params)
                        .map_err(anyhow::Error::msg)?
                };
                self.pool_port(&self.own)?.send(cmd)?;
            }
            Output::RemoveRemote {
                id,
                attempt,
                pool,
                action,
            } => {
                let cmd = wire::remove_action(life, &self.sender, (id, attempt), action);
                self.pool_port(&pool)?.send(cmd)?;
            }
            o => return Ok(Some(o)),
        }
        Ok(None)
    }

    /// Sends what goes to the world model (pictures fetched, textures stored, edits); what does
    /// not, it gives back.
    fn carry_to_world(&mut self, o: Output) -> anyhow::Result<Option<Output>> {
        let life = self.life;
        match o {
            Output::FetchPictures { id, object } => {
                if !self.fetching.contains(&id) {
                    self.fetching.push(id);
                }
                self.out
                    .world_edits
                    .send(wire::fetch_pictures(life, id, object))?;
            }
            Output::SaveTexture {
                id,
                object,
                width,
                height,
                pixels,
            } => {
                let header = wire::stitched_texture(life, id, object, width, height);
                self.out.textures.send(header, &pixels)?;
            }
            Output::StoreTexture {
                id,
                picture,
                object,
                face,
                index,
            } => {
                let Some((h, px)) = self.pictures.iter().find(|(h, _)| h.command_id == picture)
                else {
                    let result = Err(format!("picture {picture} never came from the PTU"));
                    self.early.push(Event::WorldReply { id, result });
                    return Ok(None);
                };
                let header = wire::picture_texture(life, id, h, object, face, index);
                self.out.textures.send(header, px)?;
            }
            Output::WorldEdit { id, object, fields } => {
                self.out
                    .world_edits
                    .send(wire::world_edit(life, id, *object, fields))?;
            }
            o => return Ok(Some(o)),
        }
        Ok(None)
    }

    /// The command port of pool `name`.
    fn pool_port(&self, name: &str) -> anyhow::Result<&Sender<PoolCommand>> {
        (self.out.pools.iter())
            .find(|(r, _)| r.as_str() == name)
            .map(|(_, s)| s)
            .ok_or_else(|| anyhow::anyhow!("no pool `{name}` to send a remote Action to"))
    }
}

/// Greets aloud where espeak-ng is installed (the child is reaped later); the phrase is logged
/// either way.
fn say(phrase: &str) -> Option<std::process::Child> {
    tracing::info!("says \"{phrase}\"");
    std::process::Command::new("espeak-ng")
        .arg(phrase)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .ok()
}

impl ExecutorService {
    /// What came since the last look on the inputs due, as the runtime's events: peers' lives,
    /// runs, the pools' answers and state, the world model's replies (pictures first), controls,
    /// the HAL's state. Only the inputs a notification came for are looked at (each look is a
    /// system call), or all of them when none came (a deadline: a lost notification waits no
    /// longer); a pool not listened to is never looked at.
    fn collect(
        &mut self,
        p: &Ports,
        woke: &Woke<'_, Key>,
        runs_seen: &mut Vec<(u64, u64)>,
        events: &mut Vec<Event>,
    ) -> anyhow::Result<()> {
        if woke.due(Key::Presences) {
            let mut ready = Vec::new();
            p.presences.drain(|pr| {
                if pr.ready() == Some(true) {
                    ready.push((pr.node, pr.life));
                }
            })?;
            for (node, life) in ready {
                self.seen(node.as_str(), life, events);
            }
        }
        if woke.due(Key::Runs) {
            p.runs
                .drain(|h, xml| match wire::run(h, xml, &self.files) {
                    Ok(e) => {
                        runs_seen.push((h.run_id, h.life));
                        events.push(e);
                    }
                    Err(message) => {
                        tracing::warn!("run {} refused: {message}", h.run_id);
                        events.push(Event::Refuse {
                            run: h.run_id,
                            message,
                        });
                    }
                })?;
        }
        for rp in &p.pools {
            if self.wants(Key::Pool(rp.pool)) && woke.due(Key::Pool(rp.pool)) {
                self.collect_pool(rp, events)?;
            }
        }
        if woke.due(Key::World) {
            self.collect_world(p, events)?;
        }
        if woke.due(Key::Controls) {
            p.controls.drain(|c| events.push(wire::control(c)))?;
        }
        self.collect_hal(p, woke, events)?;
        Ok(())
    }

    /// The HAL's state, and for the PTU the pictures it took (a picture arrives before the state
    /// that says it was taken).
    fn collect_hal(
        &mut self,
        p: &Ports,
        woke: &Woke<'_, Key>,
        events: &mut Vec<Event>,
    ) -> anyhow::Result<()> {
        if let Some(rx) = p.base_state.as_ref().filter(|_| woke.due(Key::BaseState)) {
            let mut states = Vec::new();
            rx.drain(|s| states.push(*s))?;
            for s in states {
                if self.seen("base-control", s.life, events) {
                    events.extend(wire::base_state(&s));
                }
            }
        }
        if let Some(rx) = p.ptu_state.as_ref().filter(|_| woke.due(Key::PtuState)) {
            if let Some(images) = &p.images {
                images.drain(|h, px| {
                    if self.pictures.len() == PICTURES_KEPT {
                        self.pictures.pop_front();
                    }
                    self.pictures.push_back((*h, px.to_vec()));
                })?;
            }
            let mut states = Vec::new();
            rx.drain(|s| states.push(*s))?;
            for s in states {
                if self.seen("ptu-control", s.life, events) {
                    events.extend(wire::ptu_state(&s));
                }
            }
        }
        if let Some(rx) = p.arm_state.as_ref().filter(|_| woke.due(Key::ArmState)) {
            let mut states = Vec::new();
            rx.drain(|s| states.push(*s))?;
            for s in states {
                if self.seen("arm-control", s.life, events) {
                    events.extend(wire::arm_state(&s));
                }
            }
        }
        Ok(())
    }

    /// A pool's replies to this executor, its running Action and its listing.
    fn collect_pool(&mut self, rp: &RemotePool, events: &mut Vec<Event>) -> anyhow::Result<()> {
        let (pool, node) = (
            rp.pool.as_str(),
            format!("action-pool-{}", rp.pool.as_str()),
        );
        let mut replies = Vec::new();
        rp.replies.drain(|r| {
            if r.sender.as_str() == self.sender {
                replies.push(r.clone());
            }
        })?;
        for r in replies {
            if self.seen(&node, r.life, events) {
                events.push(wire::pool_reply(&r));
            }
        }
        let mut statuses = Vec::new();
        rp.status.drain(|s| statuses.push(*s))?;
        for s in statuses {
            if self.seen(&node, s.life, events) {
                events.push(wire::pool_running(pool, &s));
            }
        }
        let mut listings = Vec::new();
        rp.listing
            .drain(|h, bytes| listings.push((h.life, wire::pool_actions(pool, bytes))))?;
        for (life, listing) in listings {
            match listing {
                Ok(e) if self.seen(&node, life, events) => events.push(e),
                Ok(_) => {}
                Err(e) => tracing::warn!("{e}"),
            }
        }
        Ok(())
    }

    /// The world model's replies; the pictures a fetch asked for come before the reply that
    /// counts them, so they are taken first.
    fn collect_world(&mut self, p: &Ports, events: &mut Vec<Event>) -> anyhow::Result<()> {
        let (fetching, fetched) = (&self.fetching, &mut self.fetched);
        p.kept_pictures.drain(|h, px| {
            if fetching.contains(&h.id) {
                fetched.push((*h, px.to_vec()));
            }
        })?;
        let mut replies = Vec::new();
        p.world_replies.drain(|w| replies.push(*w))?;
        for w in replies {
            if !self.seen("world-model", w.life, events) {
                continue;
            }
            let Some(at) = self.fetching.iter().position(|f| *f == w.id) else {
                events.push(wire::world_reply(&w));
                continue;
            };
            self.fetching.remove(at);
            let (mine, rest): (Vec<_>, Vec<_>) = std::mem::take(&mut self.fetched)
                .into_iter()
                .partition(|(h, _)| h.id == w.id);
            self.fetched = rest;
            let pictures = mine.into_iter().map(|(h, px)| (h.view, px)).collect();
            events.push(Event::Pictures { id: w.id, pictures });
        }
        Ok(())
    }
}

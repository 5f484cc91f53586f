//! `executor --resource base|ptu`: runs the aPlans of one Resource's pool (thesis §6.2.2) as its
//! own process, reaching the hardware only through the real-time services' protocols.

use std::collections::VecDeque;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::bail;
use clap::Parser;
use conversation::Life;
use executor::peers::{Heard, Peers};
use executor::runtime::{CommandStatus, Event, Executor, Output};
use executor::wire;
use iceoryx2::prelude::*;
use ipc_types::base::{BaseCommand, BaseState, GoalStatus};
use ipc_types::channel::{Ipc, Receiver, Sender, SlicePolled, SliceReceiver, SliceSender};
use ipc_types::executor::{
    Control, ControlKind, EXEC_IDLE, EXEC_PAUSED, EXEC_RUNNING, ExecStatus, Progress, RunHeader,
    RunResult, Utterance,
};
use ipc_types::listing::PoolListing;
use ipc_types::pool::{
    ParamArg, PoolCommand, PoolCommandKind, PoolListingHeader, PoolReply, PoolStatus,
};
use ipc_types::ptu::{ImageHeader, PixelFormat, PtuCommand, PtuState, PtuStatus};
use ipc_types::shell::{self, Endpoint, RobotClock};
use ipc_types::world::{
    FACE_FRONT, TextureHeader, WmCommand, WmCommandKind, WmObject, WmReply, WmSnapshotHeader,
};
use ipc_types::{Message, Name, Pose2, Resource, Stamp};
use tasks::model::Document;

#[derive(Debug, Parser)]
#[command(name = "executor", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    #[arg(long, value_parser = parse_resource)]
    resource: Resource,
    /// Robot-clock seconds per wall-clock second (as the simulator runs).
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// The world file whose named places `random_goto` chooses from.
    #[arg(long)]
    world: Option<PathBuf>,
    /// Seed of the executor's random choices.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn parse_resource(s: &str) -> Result<Resource, String> {
    Resource::parse(s).ok_or_else(|| format!("`{s}` is no Resource (base, ptu)"))
}

fn main() -> ExitCode {
    let a = Args::parse();
    ipc_types::log::init(&format!("executor {}", a.resource.as_str()));
    shell::exit("executor", run(a))
}

struct Ports {
    life: u64,
    progress: Sender<Progress>,
    results: Sender<RunResult>,
    status: Sender<ExecStatus>,
    base: Option<Sender<BaseCommand>>,
    ptu: Option<Sender<PtuCommand>>,
    textures: SliceSender<TextureHeader>,
    world_edits: Sender<WmCommand>,
    /// The other pools' command ports (remote Actions), and our name as their sender.
    pools: Vec<(Resource, Sender<PoolCommand>)>,
    sender: String,
    /// The pool this executor serves.
    own: String,
    speech: Sender<Utterance>,
    /// The last pictures ptu-control delivered, by command id.
    pictures: VecDeque<(ImageHeader, Vec<u8>)>,
    /// Picture requests to the world model not answered yet (our ids, untagged), and the
    /// pictures received for them.
    fetching: Vec<u64>,
    fetched: Vec<(TextureHeader, Vec<u8>)>,
    /// Speech synthesisers started and not yet reaped.
    speaking: Vec<std::process::Child>,
    /// Answers the shell gives the executor itself (a picture to store that never came).
    early: Vec<Event>,
}

impl Ports {
    /// Reaps the speech synthesisers that have ended (none is left a zombie).
    fn reap(&mut self) {
        self.speaking
            .retain_mut(|c| !matches!(c.try_wait(), Ok(Some(_)) | Err(_)));
    }
}

/// Pictures kept for a `take_picture` that stores its texture.
const PICTURES_KEPT: usize = 4;

/// How often an ended speech is looked for, while one is spoken.
const SPEECH_CHECK: Duration = Duration::from_secs(1);

fn run(a: Args) -> anyhow::Result<()> {
    ipc_types::shell::catch_stop_signals();
    let r = a.resource;
    let config = a.endpoint.config()?;
    let node_name = format!("executor-{}", r.as_str());
    let (node, names) = a.endpoint.open(&node_name)?;
    let life = Life::random();
    // The pool's process: found when a run comes (the pool just sent it), watched from then on;
    // its death wakes the executor at once, which winds the running plan down.
    let pool_node = format!("action-pool-{}", r.as_str());
    let pool_watch = ipc_types::peers::PeerWatch::new(&[&pool_node])?;
    let places = match &a.world {
        Some(w) => robot::world::named_places(w)?,
        None => Vec::new(),
    };
    let clock = RobotClock::open(&node, &names, a.time_scale)?;
    let runs: SliceReceiver<RunHeader> = SliceReceiver::open(&node, &names.exec_run(r))?;
    let controls: Receiver<Control> = Receiver::open(&node, &names.exec_control(r))?;
    let base_state: Option<Receiver<BaseState>> = match r {
        Resource::Base => Some(Receiver::open(&node, &names.base_state())?),
        Resource::Ptu => None,
    };
    let ptu_state: Option<Receiver<PtuState>> = match r {
        Resource::Ptu => Some(Receiver::open(&node, &names.ptu_state())?),
        Resource::Base => None,
    };
    let presences: Receiver<ipc_types::Presence> = Receiver::open(&node, &names.presence())?;
    let mut ports = Ports {
        life: life.get(),
        progress: Sender::open(&node, &names.exec_progress(r))?,
        results: Sender::open(&node, &names.exec_result(r))?,
        status: Sender::open(&node, &names.exec_status(r))?,
        base: match r {
            Resource::Base => Some(Sender::open(&node, &names.base_command())?),
            Resource::Ptu => None,
        },
        ptu: match r {
            Resource::Ptu => Some(Sender::open(&node, &names.ptu_command())?),
            Resource::Base => None,
        },
        textures: SliceSender::open(&node, &names.wm_texture(), 320 * 240 * 3)?,
        world_edits: Sender::open(&node, &names.wm_command())?,
        pools: Vec::new(),
        sender: node_name.clone(),
        own: r.as_str().to_string(),
        speech: Sender::open(&node, &names.speech())?,
        pictures: VecDeque::new(),
        fetching: Vec::new(),
        fetched: Vec::new(),
        speaking: Vec::new(),
        early: Vec::new(),
    };
    let kept_pictures: SliceReceiver<TextureHeader> =
        SliceReceiver::open(&node, &names.wm_picture())?;
    // Read at each wake-up, never waited on.
    let snapshot: SlicePolled<WmSnapshotHeader, WmObject> =
        SlicePolled::latest(&node, &names.wm_snapshot())?;
    let world_replies: Receiver<WmReply> = Receiver::open(&node, &names.wm_reply())?;
    let images: Option<SliceReceiver<ImageHeader>> = match r {
        Resource::Ptu => Some(SliceReceiver::open(&node, &names.ptu_image())?),
        Resource::Base => None,
    };
    // Every pool, for remote Actions (the others) and added Actions (our own): their answers,
    // running Actions and listings.
    let remotes: Vec<RemotePool> = Resource::ALL
        .into_iter()
        .map(|p| -> anyhow::Result<RemotePool> {
            Ok(RemotePool {
                pool: p,
                replies: Receiver::open(&node, &names.pool_reply(p))?,
                status: Receiver::open(&node, &names.pool_status(p))?,
                listing: SliceReceiver::open(&node, &names.pool_listing(p))?,
            })
        })
        .collect::<anyhow::Result<_>>()?;
    for p in &remotes {
        ports
            .pools
            .push((p.pool, Sender::open(&node, &names.pool_command(p.pool))?));
    }
    let inputs = Inputs {
        runs,
        controls,
        base_state,
        ptu_state,
        presences,
        kept_pictures,
        world_replies,
        images,
        remotes,
    };
    let mut registry = tasks::Registry::new();
    executor::register_utasks(&mut registry);
    let registry_for_xml = {
        let mut reg = registry.clone();
        event_listener::register_el_kinds(&mut reg);
        reg
    };
    let mut exec = Executor::new(registry)
        .with_places(places, a.seed)
        .with_pool(r.as_str())
        .with_life(life);
    let mut lives = Lives::new(r);
    let mut wake: Option<f64> = None;
    // What the status last said: the run, its pool's life, paused.
    let mut told: Option<(u64, u64, bool)> = None;
    let mut run_pool_life = 0u64;

    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let guards = inputs.attach(&waitset)?;
    let g_pool = waitset.attach_notification(&pool_watch)?;
    // A pool's replies, status and listing: attached only while something waits on that pool.
    let mut pool_guards: Vec<PoolGuards> =
        inputs.remotes.iter().map(|_| Default::default()).collect();
    let presence = shell::Presence::open(&node, &names, &node_name, life.get())?;
    publish_status(&ports, &exec, 0, clock.now(), &mut told)?;
    presence.ready()?;
    tracing::info!("ready (life {life})");

    shell::serve_until(&waitset, |woke| {
        let mut events = Vec::new();
        let mut runs_seen: Vec<(u64, u64)> = Vec::new();
        // Whatever came on the inputs that woke it.
        if let Err(e) = inputs.collect(
            &Due::of(&woke, &guards, &pool_guards),
            &mut lives,
            &mut ports,
            &registry_for_xml,
            &mut runs_seen,
            &mut events,
        ) {
            tracing::error!("{e:#}");
        }
        // The pool's death, seen the moment it happens (a run that comes makes its process the
        // one watched). The pool's next life is told by its presence as well (`Lives`).
        let pool_died =
            (woke.by(&g_pool) || !runs_seen.is_empty()) && !pool_watch.dead(&config)?.is_empty();
        let now = clock.now();
        // Two batches: a pool's abort, pause or continue that came first, before the world
        // model's snapshot is read (copying it costs more than carrying them out; none of them
        // reads it); then the rest, with the world read and the deadlines looked at.
        let controls = events
            .iter()
            .take_while(|e| {
                matches!(
                    e,
                    Event::Abort { .. } | Event::Pause { .. } | Event::Continue { .. }
                )
            })
            .count();
        let rest = events.split_off(controls);
        for (second, mut batch) in [(false, events), (true, rest)] {
            if second {
                // The world model as it is now, for the world-model uTasks.
                let mut latest: Option<Vec<WmObject>> = None;
                snapshot.drain(|_, objects| latest = Some(objects.to_vec()))?;
                if let Some(objects) = latest {
                    exec.set_world(&objects);
                    if exec.waits_for_world() {
                        batch.push(Event::Tick);
                    }
                }
                if wake.is_some_and(|t| now >= t) || exec.poll_timeout().is_some_and(|t| now >= t) {
                    if wake.is_some_and(|t| now >= t) {
                        wake = None;
                    }
                    batch.push(Event::Tick);
                }
                // Before a run that came with it: that one is from the pool's next life.
                if exec.running().is_some() && pool_died {
                    tracing::warn!("the pool is gone; winding the plan down");
                    batch.insert(0, Event::PoolGone);
                }
            }
            for e in batch {
                step_event(
                    e,
                    &mut exec,
                    &mut ports,
                    &mut wake,
                    now,
                    &mut run_pool_life,
                    &runs_seen,
                )?;
            }
        }
        publish_status(&ports, &exec, run_pool_life, now, &mut told)?;
        // After the result went out: the ended run's plan is freed off the pool's path.
        exec.tidy();
        for (p, g) in inputs.remotes.iter().zip(&mut pool_guards) {
            let wanted = exec.waits_on_pool(p.pool.as_str());
            for (l, g) in p.listeners().into_iter().zip(g) {
                shell::attach_while(&waitset, l, wanted, g)?;
            }
        }
        ports.reap();
        presence.refresh();
        // The WaitSet's own deadline: until the next uTask timer or request deadline (robot time),
        // or an event; while a speech is spoken, at least every SPEECH_CHECK to see it end.
        let due = [wake, exec.poll_timeout()]
            .into_iter()
            .flatten()
            .reduce(f64::min);
        let mut timeout = due.map_or(Duration::MAX, |t| clock.until(t));
        if !ports.speaking.is_empty() {
            timeout = timeout.min(SPEECH_CHECK);
        }
        Ok(ControlFlow::Continue(timeout))
    })?;
    let _ = presence.stopping();
    for mut child in ports.speaking.drain(..) {
        let _ = child.wait();
    }
    tracing::info!("stopped");
    Ok(())
}

/// Steps the runtime with `e` and carries out what it says, then the answers the shell gave
/// itself on the way (a picture that is not here).
fn step_event(
    e: Event,
    exec: &mut Executor,
    ports: &mut Ports,
    wake: &mut Option<f64>,
    now: f64,
    run_pool_life: &mut u64,
    runs_seen: &[(u64, u64)],
) -> anyhow::Result<()> {
    if let Event::Run { run, .. } = &e
        && exec.running() != Some(*run)
        && let Some((_, l)) = runs_seen.iter().find(|(id, _)| id == run)
    {
        *run_pool_life = *l;
    }
    let mut outs = exec.step(e, now);
    // A step's progress reports after everything else it says: the pool waits on the result
    // (an aborted uTask's report would wake it once more first; it reads reports only to see its
    // run taken up, which the run's first report has shown).
    outs.sort_by_key(|o| matches!(o, Output::Progress { .. }));
    for o in outs {
        carry_out(o, ports, wake, now)?;
    }
    for e in std::mem::take(&mut ports.early) {
        for o in exec.step(e, now) {
            carry_out(o, ports, wake, now)?;
        }
    }
    Ok(())
}

/// Publishes what runs when it changed (a state topic: the pool learns from it that the run it
/// asked for was taken).
fn publish_status(
    p: &Ports,
    exec: &Executor,
    pool_life: u64,
    now: f64,
    told: &mut Option<(u64, u64, bool)>,
) -> anyhow::Result<()> {
    let now_state = (exec.running().unwrap_or(0), pool_life, exec.paused());
    if *told == Some(now_state) {
        let _ = p.status.refresh();
        return Ok(());
    }
    *told = Some(now_state);
    p.status.send(ExecStatus {
        life: p.life,
        stamp: Stamp::from_secs_f64(now),
        run_id: now_state.0,
        pool_life: if now_state.0 == 0 { 0 } else { pool_life },
        state: match (now_state.0, now_state.2) {
            (0, _) => EXEC_IDLE,
            (_, true) => EXEC_PAUSED,
            (_, false) => EXEC_RUNNING,
        },
    })?;
    Ok(())
}

/// The lives of the executor's peers, from their messages and presence announcements.
struct Lives(Peers);

impl Lives {
    fn new(r: Resource) -> Self {
        Self(Peers::new(r.as_str()))
    }

    /// False when the message is from a life that ended (ignored); a new life's events are queued.
    fn seen(&mut self, node: &str, life: u64, events: &mut Vec<Event>) -> bool {
        match self.0.heard(node, life) {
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
}

/// The run request as an event: the Action's XML read with the same validation pools use.
fn decode_run(h: &RunHeader, xml: &[u8], registry: &tasks::Registry) -> Result<Event, String> {
    let mut loader =
        tasks::Loader::new(tasks::Library::default(), registry).without_following_references();
    let file = std::path::PathBuf::from(format!("run {} ({})", h.run_id, h.action_file.as_str()));
    let doc = loader.load_bytes(&file, xml);
    let Some(Document::Action(action)) = doc.filter(|_| loader.diagnostics().is_empty()) else {
        return Err(loader.diagnostics().to_string().trim().to_string());
    };
    let params = h
        .params
        .iter()
        .map(|p: &ParamArg| (p.name.as_str().to_string(), p.value.as_str().to_string()))
        .collect();
    Ok(Event::Run {
        run: h.run_id,
        action: Box::new(action),
        params,
        object: (h.object != 0).then_some(h.object),
        task: h.task_id,
    })
}

fn carry_out(o: Output, p: &mut Ports, wake: &mut Option<f64>, now: f64) -> anyhow::Result<()> {
    // Progress and results are stamped with the robot's time, like everything the pools see.
    let stamp = Stamp::from_secs_f64(now);
    match o {
        Output::Progress {
            run,
            node,
            kind,
            event,
        } => {
            p.progress.send(Progress {
                life: p.life,
                stamp,
                run_id: run,
                utask_id: node,
                utask: Name::new(&kind),
                event: event.into(),
            })?;
        }
        Output::Result {
            run,
            end,
            elapsed_s,
        } => {
            p.results
                .send(wire::run_result(p.life, stamp, run, end, elapsed_s))?;
        }
        Output::Base(req) => {
            if let Some(s) = &p.base {
                s.send(wire::base_command(p.life, req))?;
            }
        }
        Output::Ptu(req) => {
            if let Some(s) = &p.ptu {
                s.send(wire::ptu_command(p.life, req))?;
            }
        }
        Output::Say { phrase, person } => {
            p.speech.send(Utterance {
                life: p.life,
                stamp,
                person,
                phrase: Message::new(&phrase),
            })?;
            if let Some(child) = say(&phrase) {
                p.speaking.push(child);
            }
        }
        Output::AddRemote {
            id,
            attempt,
            pool,
            file,
            object,
            location,
            params,
        } => {
            let mut cmd = add_action(p, id, attempt, &file);
            cmd.event_object = object;
            if let Some(l) = location {
                cmd.has_location = true.into();
                cmd.location = Pose2 {
                    x: l[0],
                    y: l[1],
                    theta: l[2],
                };
            }
            push_params(&mut cmd, &params)?;
            pool_port(p, &pool)?.send(cmd)?;
        }
        Output::AddOwn {
            id,
            attempt,
            task,
            file,
            location,
            params,
        } => {
            let mut cmd = PoolCommand {
                task_id: task,
                join_set: true.into(),
                has_location: true.into(),
                location: Pose2 {
                    x: location[0],
                    y: location[1],
                    theta: location[2],
                },
                ..add_action(p, id, attempt, &file)
            };
            push_params(&mut cmd, &params)?;
            pool_port(p, p.own.as_str())?.send(cmd)?;
        }
        Output::FetchPictures { id, object } => {
            if !p.fetching.contains(&id) {
                p.fetching.push(id);
            }
            p.world_edits.send(WmCommand {
                life: p.life,
                id,
                kind: WmCommandKind::SendPictures.into(),
                fields: 0,
                object: WmObject {
                    id: object,
                    ..Default::default()
                },
            })?;
        }
        Output::SaveTexture {
            id,
            object,
            width,
            height,
            pixels,
        } => {
            p.textures.send(
                TextureHeader {
                    life: p.life,
                    request: id,
                    object,
                    face: FACE_FRONT,
                    width,
                    height,
                    format: PixelFormat::Rgb8.into(),
                    ..Default::default()
                },
                &pixels,
            )?;
        }
        Output::RemoveRemote {
            id,
            attempt,
            pool,
            action,
        } => {
            let cmd = PoolCommand {
                life: p.life,
                id,
                attempt,
                sender: Name::new(&p.sender),
                kind: PoolCommandKind::RemoveAction.into(),
                action_id: action,
                ..Default::default()
            };
            pool_port(p, &pool)?.send(cmd)?;
        }
        Output::WorldEdit { id, object, fields } => {
            p.world_edits.send(WmCommand {
                life: p.life,
                id,
                kind: WmCommandKind::Set.into(),
                fields,
                object: *object,
            })?;
        }
        Output::StoreTexture {
            id,
            picture,
            object,
            face,
            index,
        } => {
            let Some((h, px)) = p.pictures.iter().find(|(h, _)| h.command_id == picture) else {
                p.early.push(Event::WorldReply {
                    id,
                    result: Err(format!("picture {picture} never came from the PTU")),
                });
                return Ok(());
            };
            p.textures.send(
                TextureHeader {
                    life: p.life,
                    request: id,
                    id: picture,
                    object,
                    face,
                    index,
                    width: h.width,
                    height: h.height,
                    format: h.format,
                    view: *h,
                },
                px,
            )?;
        }
        Output::WakeAt(t) => *wake = Some(wake.map_or(t, |w| w.min(t))),
        Output::Log(m) => tracing::info!("{m}"),
    }
    Ok(())
}

/// An AddAction of `file` from this executor.
fn add_action(p: &Ports, id: u64, attempt: u32, file: &str) -> PoolCommand {
    PoolCommand {
        life: p.life,
        id,
        attempt,
        sender: Name::new(&p.sender),
        kind: PoolCommandKind::AddAction.into(),
        file: file.into(),
        ..Default::default()
    }
}

/// Fills a pool command's parameter overrides (at most `MAX_PARAMS`).
fn push_params(cmd: &mut PoolCommand, params: &[(String, String)]) -> anyhow::Result<()> {
    for (name, value) in params {
        let arg = ParamArg {
            name: Name::new(name),
            value: value.as_str().into(),
        };
        if cmd.params.push(arg).is_err() {
            bail!(
                "more than {} parameters for one Action",
                cmd.params.capacity()
            );
        }
    }
    Ok(())
}

/// The command port of pool `name`.
fn pool_port<'a>(p: &'a Ports, name: &str) -> anyhow::Result<&'a Sender<PoolCommand>> {
    p.pools
        .iter()
        .find(|(r, _)| r.as_str() == name)
        .map(|(_, s)| s)
        .ok_or_else(|| anyhow::anyhow!("no pool `{name}` to send a remote Action to"))
}

/// Every input of the executor but the world model's snapshot (read after the others, so the
/// uTasks see the latest world).
struct Inputs {
    runs: SliceReceiver<RunHeader>,
    controls: Receiver<Control>,
    base_state: Option<Receiver<BaseState>>,
    ptu_state: Option<Receiver<PtuState>>,
    presences: Receiver<ipc_types::Presence>,
    kept_pictures: SliceReceiver<TextureHeader>,
    world_replies: Receiver<WmReply>,
    images: Option<SliceReceiver<ImageHeader>>,
    remotes: Vec<RemotePool>,
}

/// A pool's replies, status and listing as attached to the WaitSet: only while something waits
/// on that pool ([`Executor::waits_on_pool`], [`shell::attach_while`]).
type PoolGuards<'w> = [Option<WaitSetGuard<'w, 'w, Ipc>>; 3];

/// Which of [`Inputs`] a notification is for (a pool's three channels are one input).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Input {
    Runs,
    Controls,
    Presences,
    World,
    BaseState,
    PtuState,
    Pool(usize),
}

/// The inputs a wake-up is for: those whose notification came, or every one when it came for
/// none of them (a deadline; a wait a signal cut short), so a sample whose notification was lost
/// waits at most until the next deadline. A pool whose channels are not attached (nothing waits
/// on it) is never due: what it published meanwhile stays in the queue (the oldest overwritten).
struct Due {
    fired: Option<Vec<Input>>,
    pools: Vec<bool>,
}

impl Due {
    fn of(
        woke: &shell::Woke<'_, Ipc>,
        guards: &[(Input, WaitSetGuard<'_, '_, Ipc>)],
        pool_guards: &[PoolGuards],
    ) -> Self {
        let pools = pool_guards.iter().enumerate().flat_map(|(i, g)| {
            g.iter()
                .flatten()
                .filter(|g| woke.by(g))
                .map(move |_| Input::Pool(i))
        });
        let fired: Vec<Input> = (guards.iter())
            .filter(|(_, g)| woke.by(g))
            .map(|(i, _)| *i)
            .chain(pools)
            .collect();
        Self {
            fired: (!fired.is_empty()).then_some(fired),
            pools: (pool_guards.iter())
                .map(|g| g.iter().any(Option::is_some))
                .collect(),
        }
    }

    fn has(&self, input: Input) -> bool {
        if let Input::Pool(i) = input
            && !self.pools.get(i).copied().unwrap_or(false)
        {
            return false;
        }
        self.fired.as_ref().is_none_or(|f| f.contains(&input))
    }
}

impl Inputs {
    /// Attaches every input's notification to `waitset`; the guards keep them attached.
    fn attach<'w>(
        &'w self,
        waitset: &'w WaitSet<Ipc>,
    ) -> anyhow::Result<Vec<(Input, WaitSetGuard<'w, 'w, Ipc>)>> {
        let mut listeners = vec![
            (Input::Runs, self.runs.listener()),
            (Input::Controls, self.controls.listener()),
            (Input::Presences, self.presences.listener()),
            (Input::World, self.kept_pictures.listener()),
            (Input::World, self.world_replies.listener()),
        ];
        listeners.extend(
            self.base_state
                .as_ref()
                .map(|r| (Input::BaseState, r.listener())),
        );
        listeners.extend(
            self.ptu_state
                .as_ref()
                .map(|r| (Input::PtuState, r.listener())),
        );
        listeners
            .into_iter()
            .map(|(i, l)| Ok((i, waitset.attach_notification(l)?)))
            .collect()
    }

    /// What came since the last look on the inputs `due`, as the runtime's events: peers' lives,
    /// runs, the pools' answers and state, the world model's replies (pictures first), controls,
    /// the HAL's state. Only the inputs a notification came for are looked at: each look is a
    /// system call, and a dozen of them stood between a pool's abort and the executor acting on it.
    fn collect(
        &self,
        due: &Due,
        lives: &mut Lives,
        ports: &mut Ports,
        registry: &tasks::Registry,
        runs_seen: &mut Vec<(u64, u64)>,
        events: &mut Vec<Event>,
    ) -> anyhow::Result<()> {
        if due.has(Input::Presences) {
            self.presences.drain(|p| {
                if p.ready() == Some(true) {
                    lives.seen(p.node.as_str(), p.life, events);
                }
            })?;
        }
        if due.has(Input::Runs) {
            self.runs
                .drain(|h, xml| match decode_run(h, xml, registry) {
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
        for (i, p) in self.remotes.iter().enumerate() {
            if !due.has(Input::Pool(i)) {
                continue;
            }
            let pool = p.pool.as_str().to_string();
            let node = format!("action-pool-{pool}");
            p.replies.drain(|rep| {
                if rep.sender.as_str() != ports.sender {
                    return;
                }
                if !lives.seen(&node, rep.life, events) {
                    return;
                }
                events.push(Event::PoolReply {
                    id: rep.id,
                    task: rep.task_ids.as_slice().first().copied().unwrap_or(0),
                    result: match rep.status.known() {
                        ipc_types::ReplyStatus::Rejected => Err(rep.message.as_str().to_string()),
                        _ => Ok(rep.action_id),
                    },
                });
            })?;
            p.status.drain(|st| {
                if !lives.seen(&node, st.life, events) {
                    return;
                }
                // Its plan runs: the reservation (a context switch) is no run yet.
                let runs = matches!(
                    st.stage.known(),
                    ipc_types::pool::ActionStage::Plan | ipc_types::pool::ActionStage::ElFinal
                );
                events.push(Event::PoolRunning {
                    pool: pool.clone(),
                    action: if runs { st.running_action } else { 0 },
                })
            })?;
            p.listing.drain(|h, bytes| {
                if !lives.seen(&node, h.life, events) {
                    return;
                }
                if let Ok(l) = ipc_types::codec::decode::<PoolListing>(bytes) {
                    events.push(Event::PoolActions {
                        pool: pool.clone(),
                        actions: l.actions.iter().map(|a| a.id).collect(),
                        ended: (l.ended.iter())
                            .map(|e| (e.task, e.outcome == "completed"))
                            .collect(),
                    });
                }
            })?;
        }
        if due.has(Input::World) {
            // Pictures come before the reply that counts them: take them first.
            self.kept_pictures.drain(|h, px| {
                if ports.fetching.contains(&h.id) {
                    ports.fetched.push((*h, px.to_vec()));
                }
            })?;
            self.world_replies.drain(|w| {
                if !lives.seen("world-model", w.life, events) {
                    return;
                }
                if let Some(at) = ports.fetching.iter().position(|f| *f == w.id) {
                    ports.fetching.remove(at);
                    let (mine, rest): (Vec<_>, Vec<_>) = std::mem::take(&mut ports.fetched)
                        .into_iter()
                        .partition(|(h, _)| h.id == w.id);
                    ports.fetched = rest;
                    events.push(Event::Pictures {
                        id: w.id,
                        pictures: mine.into_iter().map(|(h, px)| (h.view, px)).collect(),
                    });
                    return;
                }
                events.push(Event::WorldReply {
                    id: w.id,
                    result: match w.status.known() {
                        ipc_types::ReplyStatus::Rejected => Err(w.message.as_str().to_string()),
                        _ => Ok(()),
                    },
                })
            })?;
        }
        if due.has(Input::Controls) {
            self.controls.drain(|c| {
                events.push(match c.kind.known() {
                    ControlKind::Pause => Event::Pause { run: c.run_id },
                    ControlKind::Continue => Event::Continue { run: c.run_id },
                    ControlKind::Abort => Event::Abort { run: c.run_id },
                })
            })?;
        }
        if let Some(rx) = self
            .base_state
            .as_ref()
            .filter(|_| due.has(Input::BaseState))
        {
            rx.drain(|s| {
                if !lives.seen("base-control", s.life, events) {
                    return;
                }
                events.push(Event::HalState { command: s.goal_id });
                match s.goal_status.known() {
                    GoalStatus::Reached => events.push(Event::Command {
                        id: s.goal_id,
                        status: CommandStatus::Reached,
                    }),
                    GoalStatus::Failed => events.push(Event::Command {
                        id: s.goal_id,
                        status: CommandStatus::Failed(s.message.as_str().to_string()),
                    }),
                    _ => {}
                }
            })?;
        }
        if let Some(rx) = self.ptu_state.as_ref().filter(|_| due.has(Input::PtuState)) {
            // A picture arrives before the state that says it was taken.
            if let Some(images) = &self.images {
                images.drain(|h, px| {
                    if ports.pictures.len() == PICTURES_KEPT {
                        ports.pictures.pop_front();
                    }
                    ports.pictures.push_back((*h, px.to_vec()));
                })?;
            }
            rx.drain(|s| {
                if !lives.seen("ptu-control", s.life, events) {
                    return;
                }
                events.push(Event::HalState {
                    command: s.command_id,
                });
                match s.status.known() {
                    PtuStatus::OnTarget | PtuStatus::Tracking => events.push(Event::Command {
                        id: s.command_id,
                        status: CommandStatus::Reached,
                    }),
                    PtuStatus::Failed => events.push(Event::Command {
                        id: s.command_id,
                        status: CommandStatus::Failed(s.message.as_str().to_string()),
                    }),
                    _ => {}
                }
            })?;
        }
        Ok(())
    }
}

/// Another pool's answers and notices.
struct RemotePool {
    pool: Resource,
    replies: Receiver<PoolReply>,
    status: Receiver<PoolStatus>,
    listing: SliceReceiver<PoolListingHeader>,
}

impl RemotePool {
    fn listeners(&self) -> [&iceoryx2::port::listener::Listener<Ipc>; 3] {
        [
            self.replies.listener(),
            self.status.listener(),
            self.listing.listener(),
        ]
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

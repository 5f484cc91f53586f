//! The executor of one Resource as a state machine with no IO (thesis §6.2.2): it runs the aPlan
//! its pool sends through the [`Interpreter`], drives each uTask by the events that concern it,
//! reports progress and the result, and pauses, continues and aborts on command. It reaches the
//! hardware only through the real-time services' protocols ([`Output::Base`], [`Output::Ptu`]).
//!
//! Its conversations outlive their peers (ARCHITECTURE.md, "Conversations"): request ids are
//! unique across lives ([`RequestIds`]); what it asks the world model and the pools is sent again
//! until answered (the same id: the receiver sees a repeat), and given up — the waiting uTask's
//! recoverable error — when no answer comes; a motion the HAL has not taken up is sent again, and
//! so is the one in progress when the HAL has a new life; a run the pool asks for twice runs once.

pub(crate) mod utask;

use std::collections::{BTreeMap, VecDeque};

use peer_protocol::{Due, Life, Pending, RequestIds, Retry};

use tasks::model::Action;
use tasks::registry::Registry;

use ipc_types::ptu::ImageHeader;
use ipc_types::world::{FACE_FRONT, FACE_PICTURE, WallGeometry, WmObject};

use crate::interp::{Call, Interpreter, Routine, Severity, Step, UTaskOutcome};

/// What happened to one uTask, as progress reports say: the wire's own enum.
pub use ipc_types::executor::UTaskEvent;

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEnd {
    Succeeded(BTreeMap<String, String>),
    Failed { message: String, severity: Severity },
    Aborted,
}

/// A base command the executor asks base-control for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BaseRequest {
    Goto {
        id: u64,
        x: f64,
        y: f64,
        theta: Option<f64>,
        tolerance: f64,
    },
    GotoObject {
        id: u64,
        object: u64,
        distance: f64,
    },
    Stop {
        id: u64,
    },
}

/// A PTU command the executor asks ptu-control for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PtuRequest {
    Point {
        id: u64,
        pan: f64,
        tilt: f64,
        zoom: f64,
    },
    PointObject {
        id: u64,
        object: u64,
    },
    Track {
        id: u64,
        object: u64,
    },
    /// Point at a world point.
    PointAt {
        id: u64,
        x: f64,
        y: f64,
        z: f64,
    },
    /// Take a picture where the PTU points.
    Picture {
        id: u64,
    },
    Stop {
        id: u64,
    },
}

/// An arm command the executor asks arm-control for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArmRequest {
    /// Move the joints to these angles [rad].
    Joints {
        id: u64,
        joints: [f64; ipc_types::arm::ARM_JOINTS],
    },
    /// Put the tool's tip at a world point.
    To {
        id: u64,
        x: f64,
        y: f64,
        z: f64,
    },
    /// Point the tool at a world point.
    At {
        id: u64,
        x: f64,
        y: f64,
        z: f64,
    },
    /// Point the tool at a world-model object.
    Object {
        id: u64,
        object: u64,
    },
    Stop {
        id: u64,
    },
}

/// The command a motion waits on, to the HAL of its Resource.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HalRequest {
    Base(BaseRequest),
    Ptu(PtuRequest),
    Arm(ArmRequest),
}

impl HalRequest {
    /// It, to be sent.
    pub fn output(self) -> Output {
        match self {
            Self::Base(b) => Output::Base(b),
            Self::Ptu(p) => Output::Ptu(p),
            Self::Arm(a) => Output::Arm(a),
        }
    }

    /// A stop, with command id `id`, of the HAL it goes to.
    pub fn stop(self, id: u64) -> Output {
        match self {
            Self::Base(_) => Output::Base(BaseRequest::Stop { id }),
            Self::Ptu(_) => Output::Ptu(PtuRequest::Stop { id }),
            Self::Arm(_) => Output::Arm(ArmRequest::Stop { id }),
        }
    }
}

/// What the Resource reported about a command.
#[derive(Debug, Clone, PartialEq)]
pub enum CommandStatus {
    Reached,
    Failed(String),
}

#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// Run an Action's aPlan; `params` from the pool override the Action's values.
    Run {
        run: u64,
        action: Box<Action>,
        params: Vec<(String, String)>,
        object: Option<u64>,
        /// The Task the Action belongs to (Actions a uTask adds join it).
        task: u64,
    },
    Pause {
        run: u64,
    },
    Continue {
        run: u64,
    },
    Abort {
        run: u64,
    },
    /// A base or PTU command ended.
    Command {
        id: u64,
        status: CommandStatus,
    },
    /// A run request that could not be read: answered with its problem (recoverable: a fixed file
    /// can be sent again).
    Refuse {
        run: u64,
        message: String,
    },
    /// The world model answered edit `id`.
    WorldReply {
        id: u64,
        result: Result<(), String>,
    },
    /// A pool answered command `id`: the Action it added (in its Task `task`; 0: not said), or
    /// why not.
    PoolReply {
        id: u64,
        task: u64,
        result: Result<u64, String>,
    },
    /// A pool's running Action whose plan runs (0: none, or it is still being reserved) changed.
    PoolRunning {
        pool: String,
        action: u64,
    },
    /// A pool's Actions now, and the Tasks it lists as ended: each with whether it completed
    /// (every set ran) or was removed (from its listing).
    PoolActions {
        pool: String,
        actions: Vec<u64>,
        ended: Vec<(u64, bool)>,
    },
    /// The world model's answer to [`Output::FetchPictures`] `id`: every picture it keeps.
    Pictures {
        id: u64,
        pictures: Vec<(ImageHeader, Vec<u8>)>,
    },
    /// The pool is gone: wind the plan down (§5.1.1: it will find the Action undone).
    PoolGone,
    /// The HAL's current command (from its published state): a motion it shows has been taken up.
    HalState {
        command: u64,
    },
    /// A peer has a new life: what it was asked and has not answered is asked again.
    PeerRestarted(Peer),
    Tick,
}

/// Who the executor asks things.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Peer {
    /// Its Resource's HAL (base-control, ptu-control).
    Hal,
    World,
    /// A pool, by name.
    Pool(String),
}

/// How long a motion may go without the HAL showing it taken up before it is sent again [robot s].
pub const MOTION_ACK_S: f64 = 2.0;
/// Requests to the world model: sent again after 2 s, doubling to 16 s, given up after a minute.
pub const WORLD_RETRY: Retry = Retry::backoff(2.0, 16.0).giving_up(60.0);
/// Commands to pools: the same, given up after two minutes.
pub const POOL_RETRY: Retry = Retry::backoff(2.0, 16.0).giving_up(120.0);
/// Runs that ended whose results a repeated run request gets again.
const FINISHED_KEPT: usize = 16;
/// How long a uTask that reads the world model waits for its first snapshot (a restarted
/// executor has not heard from the world model yet) before it runs anyway [robot s].
pub const WORLD_WAIT_S: f64 = 30.0;

/// The uTask kinds that read the world model's snapshot themselves.
fn reads_world(kind: &str) -> bool {
    matches!(
        kind,
        "wm_read" | "wm_write" | "wm_query" | "texture_image_poses" | "texture_stitch"
    )
}

#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    Progress {
        run: u64,
        node: u32,
        kind: String,
        event: UTaskEvent,
    },
    Result {
        run: u64,
        end: RunEnd,
        elapsed_s: f64,
    },
    Base(BaseRequest),
    Ptu(PtuRequest),
    Arm(ArmRequest),
    /// A phrase to say (greet) to world-model object `person` (0: nobody in particular):
    /// published, and spoken where a speech synthesiser is installed.
    Say {
        phrase: String,
        person: u64,
    },
    /// Store the picture taken by PTU command `picture` with world-model object `object`: as its
    /// texture (`face` front or back), or kept for stitching (`FACE_PICTURE`, at `index`).
    /// Request `id`: answered by [`Event::WorldReply`] once stored.
    StoreTexture {
        id: u64,
        picture: u64,
        object: u64,
        face: u32,
        index: u32,
    },
    /// Add Action file `file` to pool `pool` (a remote Action, §5.6.1), at world-model object
    /// `object` (0: none) or at `location`, with `params` overriding its values.
    AddRemote {
        id: u64,
        /// 0 the first time, then 1, 2, … for the sends again.
        attempt: u32,
        pool: String,
        file: String,
        object: u64,
        location: Option<[f64; 3]>,
        params: Vec<(String, String)>,
    },
    /// Add Action file `file` to this executor's own pool, into Task `task`'s current set (so the
    /// set waits for it), reserving at `location` (the picture Actions of §7.2.2).
    AddOwn {
        id: u64,
        attempt: u32,
        task: u64,
        file: String,
        location: [f64; 3],
        params: Vec<(String, String)>,
    },
    /// Ask the world model for the pictures it keeps of `object` (answered by
    /// [`Event::Pictures`]).
    FetchPictures {
        id: u64,
        object: u64,
    },
    /// Store a stitched texture (RGB8) as `object`'s front texture; request `id`, answered by
    /// [`Event::WorldReply`] once stored.
    SaveTexture {
        id: u64,
        object: u64,
        width: u32,
        height: u32,
        pixels: Vec<u8>,
    },
    /// Remove Action `action` from pool `pool` (the remote Action of an aborted uTask).
    RemoveRemote {
        id: u64,
        attempt: u32,
        pool: String,
        action: u64,
    },
    /// Edit a world-model object (`fields` say which attributes of `object` to take).
    WorldEdit {
        id: u64,
        object: Box<WmObject>,
        fields: u64,
    },
    /// When the next tick is needed (a sleeping uTask's end), pool time [s].
    WakeAt(f64),
    /// For a person reading the log (a request given up, …).
    Log(String),
}

/// A uTask in progress.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Active {
    /// Sleeping until `until`; when paused, `left` seconds remain.
    Sleep { until: f64, left: Option<f64> },
    /// Waiting for command `id` (a reservation-like motion); `request` resent on continue. On
    /// success the uTask returns `returns`, after the store `then` asks for (if any) is answered.
    /// `acked`: the HAL showed it taken up; until then it is sent again every [`MOTION_ACK_S`].
    Motion {
        id: u64,
        hal: HalRequest,
        returns: BTreeMap<String, String>,
        then: Option<Output>,
        acked: bool,
        sent_at: f64,
    },
    /// A uTask that reads the world model, waiting (since `since`) for the executor's first
    /// snapshot of it: an object missing from no snapshot at all proves nothing.
    WaitWorld { since: f64 },
    /// Waiting for the world model to answer store `id` (a picture, a texture), then returns
    /// `returns`; an answer that came while paused waits in `done`.
    Storing {
        id: u64,
        returns: BTreeMap<String, String>,
        done: Option<Result<(), String>>,
    },
    /// A remote Action sent with command `id`: waiting for the pool's answer, then (monitored,
    /// mutual) until it ran.
    Remote {
        id: u64,
        pool: String,
        monitored: bool,
        action: Option<u64>,
        /// The Task the pool put it in (0: not yet known).
        task: u64,
        /// Seen running, or its Task listed as completed.
        ran: bool,
        /// It left its pool (seen while paused: the outcome waits for the continue).
        gone: bool,
    },
    /// Waiting for the world model to answer edit `id`; an answer that came while paused waits
    /// in `done` for the continue.
    Edit {
        id: u64,
        done: Option<Result<(), String>>,
    },
    /// Keeping the camera on an object (command `id`, sent again on continue) until `until`
    /// (robot time; `None`: until aborted); when paused, `left` seconds remain. The PTU saying it
    /// tracks is no end: tracking is what this uTask does.
    Track {
        id: u64,
        request: PtuRequest,
        until: Option<f64>,
        left: Option<f64>,
    },
    /// Waiting for this executor's own pool to take the Actions added with `ids`; `count` were
    /// added in all, `refused` says why one was not.
    Adding {
        ids: Vec<u64>,
        count: usize,
        refused: Option<String>,
    },
    /// Waiting for the pictures of a wall segment (request `id`) to stitch into a `size` texture;
    /// pictures that came while paused wait in `got`.
    Stitch {
        id: u64,
        segment: u64,
        wall: WallGeometry,
        size: (u32, u32),
        got: Option<Vec<(ImageHeader, Vec<u8>)>>,
    },
}

#[derive(Debug, Clone)]
struct RunState {
    run: u64,
    interp: Interpreter,
    call: Option<Call>,
    active: Option<Active>,
    started: f64,
    /// The uTask in `active` is paused.
    paused: bool,
    /// While the plan's pause or continue routine runs (§5.7.2): the plan's own paused uTask,
    /// set aside; `call` and `active` are the routine's.
    parked: Option<(Option<Call>, Option<Active>)>,
    /// A pause or continue asked for while the other routine ran, carried out at its end.
    queued: Option<Routine>,
    object: Option<u64>,
    task: u64,
    /// It waited [`WORLD_WAIT_S`] for the world model's first snapshot in vain: no more waiting.
    world_waited: bool,
}

/// The executor of one Resource.
#[derive(Debug, Clone)]
pub struct Executor {
    registry: Registry,
    current: Option<RunState>,
    ids: RequestIds,
    /// What the world model and the pools were asked and have not answered, by id.
    requests: Pending<u64, Output>,
    /// The latest runs that ended, with their results (a repeated run request gets it again).
    finished: VecDeque<(u64, Output)>,
    /// The world's named free places (random goto), x, y, θ.
    places: Vec<(String, [f64; 3])>,
    rng: seeded_rng::SplitMix64,
    /// The world model's latest snapshot (wm_read, wm_query, wm_write).
    world: Vec<WmObject>,
    /// Whether a snapshot came at all (in this life).
    world_known: bool,
    /// What a uTask that ended at once returned.
    immediate: Option<BTreeMap<String, String>>,
    /// This executor's own pool (a remote Action goes to another).
    own_pool: Option<String>,
    /// The robot's pools, when told: a remote Action goes to one of them.
    pub(crate) pools: Option<Vec<String>>,
    /// The run that ended last, its plan not yet freed: freeing a plan's graph is most of an
    /// abort's work, and the pool waits on the result ([`Executor::tidy`]).
    retired: Option<RunState>,
}

fn num(params: &BTreeMap<String, String>, name: &str) -> Result<Option<f64>, String> {
    match params.get(name).map(|v| v.trim()) {
        None | Some("") => Ok(None),
        Some(v) => v
            .parse::<f64>()
            .map(Some)
            .map_err(|_| format!("parameter `{name}` = `{v}` is not a number")),
    }
}

fn need(params: &BTreeMap<String, String>, name: &str) -> Result<f64, String> {
    num(params, name)?.ok_or_else(|| format!("missing parameter `{name}`"))
}

impl Executor {
    pub fn new(registry: Registry) -> Self {
        Self {
            registry,
            current: None,
            ids: RequestIds::sequential(),
            requests: Pending::new(),
            finished: VecDeque::new(),
            places: Vec::new(),
            rng: seeded_rng::SplitMix64::seeded(0),
            world: Vec::new(),
            world_known: false,
            immediate: None,
            own_pool: None,
            pools: None,
            retired: None,
        }
    }

    /// Frees what the last steps left for later (the plan of the run that ended): to be called
    /// once their outputs went out. Without it, a run's plan is freed when the next run ends.
    pub fn tidy(&mut self) {
        self.retired = None;
    }

    /// Request ids of life `life` (unique across the executor's lives).
    pub fn with_life(mut self, life: Life) -> Self {
        self.ids = RequestIds::new(life);
        self
    }

    /// Whether the run in progress is paused (or on its way in or out of a pause: its pause or
    /// continue routine runs).
    pub fn paused(&self) -> bool {
        self.current
            .as_ref()
            .is_some_and(|r| r.paused || r.parked.is_some())
    }

    /// Whether the uTask in progress is paused (a routine's uTask runs while the plan is paused).
    fn active_paused(&self) -> bool {
        self.current.as_ref().is_some_and(|r| r.paused)
    }

    /// When the executor wants a [`Event::Tick`] [robot s]: its requests' deadlines, a motion's
    /// acknowledgement, the end of the uTask's own time (a sleep, a bounded track). Read from the
    /// state, so a time that moved (a sleep paused and continued) is never missed.
    pub fn poll_timeout(&self) -> Option<f64> {
        let paused = self.active_paused();
        let own = match self.current.as_ref().and_then(|r| r.active.as_ref()) {
            Some(Active::Motion {
                acked: false,
                sent_at,
                ..
            }) if !paused => Some(sent_at + MOTION_ACK_S),
            Some(
                Active::Sleep { until, left: None }
                | Active::Track {
                    until: Some(until),
                    left: None,
                    ..
                },
            ) if !paused => Some(*until),
            Some(Active::WaitWorld { since }) if !paused => Some(since + WORLD_WAIT_S),
            _ => None,
        };
        [self.requests.poll_timeout(), own]
            .into_iter()
            .flatten()
            .reduce(f64::min)
    }

    /// The pool this executor serves.
    pub fn with_pool(mut self, pool: &str) -> Self {
        self.own_pool = Some(pool.to_string());
        self
    }

    /// The robot's pools (its Resources' names): where a remote Action may go.
    pub fn with_pools(mut self, pools: Vec<String>) -> Self {
        self.pools = Some(pools);
        self
    }

    /// The world model as it is now (the shell passes each snapshot).
    pub fn set_world(&mut self, objects: &[WmObject]) {
        self.world.clear();
        self.world.extend_from_slice(objects);
        self.world_known = true;
    }

    /// Whether a uTask waits for the world model's first snapshot (the shell then ticks the
    /// executor when one comes).
    pub fn waits_for_world(&self) -> bool {
        matches!(
            self.current.as_ref().and_then(|r| r.active.as_ref()),
            Some(Active::WaitWorld { .. })
        )
    }

    /// The named free places `random_goto` chooses from, and the seed of its choices.
    pub fn with_places(mut self, places: Vec<(String, [f64; 3])>, seed: u64) -> Self {
        self.places = places;
        self.rng = seeded_rng::SplitMix64::seeded(seed);
        self
    }

    /// Whether something here waits on pool `pool` (`base`, `ptu`): a request it has not
    /// answered, or a uTask waiting on a remote Action there or on Actions added to it. Only then
    /// does the shell listen to that pool's replies, status and listing: every pool's status
    /// changes at every step of every Action, and an executor woken with nothing to learn from it
    /// takes the core the reaction chain runs on.
    pub fn waits_on_pool(&self, pool: &str) -> bool {
        let own = self.own_pool.as_deref() == Some(pool);
        let active_waits = |a: Option<&Active>| match a {
            Some(Active::Remote { pool: p, .. }) => p == pool,
            Some(Active::Adding { .. }) => own,
            _ => false,
        };
        let run_waits = self.current.as_ref().is_some_and(|r| {
            active_waits(r.active.as_ref())
                || active_waits(r.parked.as_ref().and_then(|(_, a)| a.as_ref()))
        });
        run_waits
            || self.requests.iter().any(|(_, o)| match o {
                Output::AddRemote { pool: p, .. } | Output::RemoveRemote { pool: p, .. } => {
                    p == pool
                }
                Output::AddOwn { .. } => own,
                _ => false,
            })
    }

    /// The run in progress, if any.
    pub fn running(&self) -> Option<u64> {
        self.current.as_ref().map(|r| r.run)
    }

    pub fn step(&mut self, event: Event, now: f64) -> Vec<Output> {
        let mut out = self.step_inner(event, now);
        for o in &mut out {
            if let Output::Result { run, .. } = o
                && self.finished_result(*run).is_none()
            {
                if self.finished.len() == FINISHED_KEPT {
                    self.finished.pop_front();
                }
                self.finished.push_back((*run, o.clone()));
            }
        }
        out
    }

    /// The result of run `run`, when it ended lately.
    fn finished_result(&self, run: u64) -> Option<Output> {
        self.finished
            .iter()
            .find(|(r, _)| *r == run)
            .map(|(_, o)| o.clone())
    }

    fn step_inner(&mut self, event: Event, now: f64) -> Vec<Output> {
        let mut out = Vec::new();
        if self.for_parked(&event) {
            // An answer for the paused uTask set aside while a routine runs: kept for its
            // continue, as any answer a paused uTask gets. (A pool's news may concern both.)
            let both = matches!(event, Event::PoolRunning { .. } | Event::PoolActions { .. });
            out = self.with_parked(|x| x.step_inner(event.clone(), now));
            if !both {
                return out;
            }
        }
        match event {
            Event::Run {
                run,
                action,
                params,
                object,
                task,
            } => {
                // A repeat (the pool had no sign the run was taken): it runs once; one that ended
                // is answered with its result again.
                if self.running() == Some(run) {
                    return out;
                }
                if let Some(r) = self.finished_result(run) {
                    return vec![r];
                }
                self.start(run, &action, &params, object, task, now, &mut out)
            }
            Event::Pause { run } => self.pause(run, now, &mut out),
            Event::Continue { run } => self.resume(run, now, &mut out),
            Event::Abort { run } => {
                if self.running() == Some(run) {
                    self.abort(now, &mut out);
                } else if let Some(r) = self.finished_result(run) {
                    // It ended before the abort came (or its result was lost): the result again.
                    return vec![r];
                }
            }
            Event::Refuse { run, message } => out.push(Output::Result {
                run,
                end: RunEnd::Failed {
                    message,
                    severity: Severity::Recoverable,
                },
                elapsed_s: 0.0,
            }),
            Event::PoolGone => {
                if self.current.is_some() {
                    self.abort(now, &mut out);
                }
            }
            Event::Command { id, status } => self.on_command(id, status, now, &mut out),
            // A second answer (to a repeat), or one to a request given up: nothing waits on it.
            Event::PoolReply { id, task, result } => {
                if self.requests.answered(id).is_some()
                    && !self.on_added(id, &result, now, &mut out)
                {
                    self.on_remote(Some((id, task, result)), None, now, &mut out)
                }
            }
            Event::Pictures { id, pictures } => {
                if self.requests.answered(id).is_some() {
                    self.on_pictures(id, pictures, now, &mut out)
                }
            }
            Event::PoolRunning { pool, action } => {
                self.on_remote(None, Some((pool, PoolNews::Running(action))), now, &mut out)
            }
            Event::PoolActions {
                pool,
                actions,
                ended,
            } => self.on_remote(
                None,
                Some((pool, PoolNews::Listing { actions, ended })),
                now,
                &mut out,
            ),
            Event::WorldReply { id, result } => {
                if self.requests.answered(id).is_some() {
                    self.on_world_reply(id, result, now, &mut out);
                }
            }
            Event::HalState { command } => {
                if let Some(Active::Motion { id, acked, .. }) =
                    self.current.as_mut().and_then(|r| r.active.as_mut())
                    && *id == command
                {
                    *acked = true;
                }
            }
            Event::PeerRestarted(peer) => self.peer_restarted(peer, now, &mut out),
            Event::Tick => {
                self.on_tick(now, &mut out);
                self.deadlines(now, &mut out);
            }
        }
        out
    }

    /// The world model's answer to the edit or the store the active uTask waits on (kept for
    /// its continue while it is paused).
    fn on_world_reply(
        &mut self,
        id: u64,
        result: Result<(), String>,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some(r) = self.current.as_mut() else {
            return;
        };
        let paused = r.paused;
        match &mut r.active {
            Some(Active::Edit { id: a, done }) if *a == id => {
                if paused {
                    *done = Some(result);
                } else {
                    self.complete_active(edit_outcome(result), now, out);
                }
            }
            Some(Active::Storing {
                id: a,
                done,
                returns,
            }) if *a == id => {
                if paused {
                    *done = Some(result);
                } else {
                    let outcome = store_outcome(result, returns.clone());
                    self.complete_active(outcome, now, out);
                }
            }
            _ => {}
        }
    }

    /// A peer has a new life: the requests it had not answered are sent again now, and for the
    /// HAL the motion in progress (the new life knows nothing of it).
    fn peer_restarted(&mut self, peer: Peer, now: f64, out: &mut Vec<Output>) {
        if peer == Peer::Hal {
            let paused = self.active_paused();
            match self.current.as_mut().and_then(|r| r.active.as_mut()) {
                Some(Active::Motion {
                    hal,
                    acked,
                    sent_at,
                    ..
                }) if !paused => {
                    *acked = false;
                    *sent_at = now;
                    out.push(hal.output());
                    out.push(Output::WakeAt(now + MOTION_ACK_S));
                }
                Some(Active::Track { request, .. }) if !paused => {
                    out.push(Output::Ptu(*request));
                }
                _ => {}
            }
            return;
        }
        let keys: Vec<u64> = self
            .requests
            .iter()
            .filter(|(_, o)| peer_of(o, &self.own_pool).as_ref() == Some(&peer))
            .map(|(k, _)| k)
            .collect();
        for k in keys {
            if let Some(attempt) = self.requests.again(k, now)
                && let Some(o) = self.requests.get(k)
            {
                out.push(with_attempt(o.clone(), attempt));
            }
        }
    }

    /// The requests' deadlines: sent again, or given up (the waiting uTask's recoverable error);
    /// a motion the HAL has not taken up is sent again.
    fn deadlines(&mut self, now: f64, out: &mut Vec<Output>) {
        for due in self.requests.due(now) {
            match due {
                Due::Resend { key, attempt } => {
                    if let Some(o) = self.requests.get(key) {
                        out.push(with_attempt(o.clone(), attempt));
                    }
                }
                Due::GaveUp { key, value, waited } => {
                    let who = match peer_of(&value, &self.own_pool) {
                        Some(Peer::Pool(p)) => format!("the {p} pool"),
                        _ => "the world model".to_string(),
                    };
                    let message = format!("{who} did not answer request {key} in {waited:.0} s");
                    out.push(Output::Log(message.clone()));
                    if self.waits_on(key) {
                        let outcome = UTaskOutcome::Failed {
                            message,
                            severity: Severity::Recoverable,
                        };
                        self.complete_active(outcome, now, out);
                    }
                }
            }
        }
        let paused = self.active_paused();
        if let Some(Active::Motion {
            hal,
            acked: false,
            sent_at,
            ..
        }) = self.current.as_mut().and_then(|r| r.active.as_mut())
            && !paused
            && now - *sent_at >= MOTION_ACK_S
        {
            *sent_at = now;
            out.push(hal.output());
            out.push(Output::WakeAt(now + MOTION_ACK_S));
        }
    }

    /// Whether `event` is news for the paused uTask set aside while a routine runs.
    fn for_parked(&self, event: &Event) -> bool {
        let Some((_, Some(parked))) = self.current.as_ref().and_then(|r| r.parked.as_ref()) else {
            return false;
        };
        match event {
            Event::WorldReply { id, .. }
            | Event::PoolReply { id, .. }
            | Event::Pictures { id, .. } => waits_on(Some(parked), *id),
            Event::PoolRunning { .. } | Event::PoolActions { .. } => {
                matches!(parked, Active::Remote { .. })
            }
            _ => false,
        }
    }

    /// Runs `f` with the set-aside uTask in progress again (paused, so what answers it waits for
    /// its continue), then sets it aside again.
    fn with_parked(&mut self, f: impl FnOnce(&mut Self) -> Vec<Output>) -> Vec<Output> {
        let Some(r) = &mut self.current else {
            return Vec::new();
        };
        let Some((call, active)) = r.parked.take() else {
            return Vec::new();
        };
        let routine_call = std::mem::replace(&mut r.call, call);
        let routine_active = std::mem::replace(&mut r.active, active);
        r.paused = true;
        let out = f(self);
        if let Some(r) = &mut self.current {
            let call = std::mem::replace(&mut r.call, routine_call);
            let active = std::mem::replace(&mut r.active, routine_active);
            r.parked = Some((call, active));
            r.paused = false;
        }
        out
    }

    /// Whether the uTask in progress waits on the answer to request `id`.
    fn waits_on(&self, id: u64) -> bool {
        waits_on(self.current.as_ref().and_then(|r| r.active.as_ref()), id)
    }

    #[allow(clippy::too_many_arguments)]
    fn start(
        &mut self,
        run: u64,
        action: &Action,
        params: &[(String, String)],
        object: Option<u64>,
        task: u64,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        if self.current.is_some() {
            // One aPlan per Resource: a new run pre-empts a stale one (its pool has moved on).
            self.abort(now, out);
            self.current = None;
        }
        let Some(plan) = &action.plan else {
            out.push(Output::Result {
                run,
                end: RunEnd::Succeeded(BTreeMap::new()),
                elapsed_s: 0.0,
            });
            return;
        };
        let interp = match Interpreter::new(plan, &action.parameters, params, &self.registry) {
            Ok(i) => i,
            Err(Step::Failed {
                message, severity, ..
            }) => {
                out.push(Output::Result {
                    run,
                    end: RunEnd::Failed { message, severity },
                    elapsed_s: 0.0,
                });
                return;
            }
            Err(_) => return,
        };
        self.current = Some(RunState {
            run,
            interp,
            call: None,
            active: None,
            started: now,
            paused: false,
            parked: None,
            queued: None,
            object,
            task,
            world_waited: false,
        });
        let step = self.current.as_mut().map(|r| r.interp.start());
        if let Some(step) = step {
            self.follow(step, now, out);
        }
    }

    /// Acts on what the interpreter wants next.
    fn follow(&mut self, mut step: Step, now: f64, out: &mut Vec<Output>) {
        loop {
            let Some(r) = &mut self.current else { return };
            match step {
                Step::Run(call) => {
                    out.push(Output::Progress {
                        run: r.run,
                        node: call.node,
                        kind: call.kind.clone(),
                        event: UTaskEvent::Started,
                    });
                    r.call = Some(call.clone());
                    if reads_world(&call.kind) && !self.world_known && !r.world_waited {
                        r.active = Some(Active::WaitWorld { since: now });
                        out.push(Output::WakeAt(now + WORLD_WAIT_S));
                        return;
                    }
                    match self.begin(&call, now, out) {
                        Ok(Some(active)) => {
                            if let Some(r) = &mut self.current {
                                r.active = Some(active);
                            }
                            return;
                        }
                        Ok(None) => {
                            // Done at once (template, greet, …).
                            let returns = self.immediate.take().unwrap_or_default();
                            let Some(r) = &mut self.current else { return };
                            out.push(Output::Progress {
                                run: r.run,
                                node: call.node,
                                kind: call.kind.clone(),
                                event: UTaskEvent::Succeeded,
                            });
                            step = r.interp.complete(UTaskOutcome::Succeeded(returns));
                        }
                        Err((message, severity)) => {
                            let Some(r) = &mut self.current else { return };
                            out.push(Output::Progress {
                                run: r.run,
                                node: call.node,
                                kind: call.kind.clone(),
                                event: UTaskEvent::Failed,
                            });
                            step = r
                                .interp
                                .complete(UTaskOutcome::Failed { message, severity });
                        }
                    }
                }
                Step::Done(returns) => return self.finish(RunEnd::Succeeded(returns), now, out),
                Step::Failed {
                    message, severity, ..
                } => {
                    return self.finish(RunEnd::Failed { message, severity }, now, out);
                }
                Step::Aborted => return self.finish(RunEnd::Aborted, now, out),
                Step::RoutineDone { routine, failure } => {
                    return self.routine_done(routine, failure, now, out);
                }
            }
        }
    }

    /// The plan's pause or continue routine ended: its paused uTask is back, and goes on after a
    /// continue routine (or stays paused when a pause was asked for meanwhile).
    fn routine_done(
        &mut self,
        routine: Routine,
        failure: Option<String>,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some(r) = &mut self.current else { return };
        if let Some(f) = failure {
            out.push(Output::Log(format!(
                "run {}: the aPlan's {} routine failed: {f}",
                r.run,
                routine.work_task()
            )));
        }
        let (call, active) = r.parked.take().unwrap_or_default();
        r.call = call;
        r.active = active;
        r.paused = true;
        let run = r.run;
        match (routine, r.queued.take()) {
            (Routine::Pause, Some(Routine::Continue)) => self.resume(run, now, out),
            (Routine::Pause, _) => {}
            (Routine::Continue, Some(Routine::Pause)) => {
                // Paused again before it went on: the pause routine once more.
                self.begin_routine(Routine::Pause, now, out);
            }
            (Routine::Continue, _) => self.resume_active(run, now, out),
        }
    }

    /// Runs the plan's pause or continue routine with its paused uTask set aside; false when the
    /// plan has no such routine.
    fn begin_routine(&mut self, routine: Routine, now: f64, out: &mut Vec<Output>) -> bool {
        let Some(r) = &mut self.current else {
            return false;
        };
        let step = match routine {
            Routine::Pause => r.interp.pause(),
            Routine::Continue => r.interp.resume(),
        };
        let Some(step) = step else { return false };
        r.parked = Some((r.call.take(), r.active.take()));
        r.paused = false;
        self.follow(step, now, out);
        true
    }

    fn finish(&mut self, end: RunEnd, now: f64, out: &mut Vec<Output>) {
        // Actions it was adding belong to the run that ended: not asked for again. (What it stores
        // and removes still goes.)
        self.requests
            .retain(|_, o| !matches!(o, Output::AddOwn { .. } | Output::AddRemote { .. }));
        if let Some(r) = self.current.take() {
            out.push(Output::Result {
                run: r.run,
                end,
                elapsed_s: (now - r.started).max(0.0),
            });
            self.retired = Some(r);
        }
    }

    fn command_id(&mut self) -> u64 {
        self.ids.next_id()
    }

    /// Sends `o`, a request to the world model or a pool, and keeps it until it is answered.
    fn request(&mut self, o: Output, now: f64, out: &mut Vec<Output>) {
        let (id, retry) = match &o {
            Output::WorldEdit { id, .. }
            | Output::FetchPictures { id, .. }
            | Output::StoreTexture { id, .. }
            | Output::SaveTexture { id, .. } => (*id, WORLD_RETRY),
            Output::AddRemote { id, .. }
            | Output::AddOwn { id, .. }
            | Output::RemoveRemote { id, .. } => (*id, POOL_RETRY),
            _ => {
                out.push(o);
                return;
            }
        };
        self.requests.sent(id, o.clone(), now, retry);
        out.push(o);
    }

    /// Starts a uTask through its kind's entry in the catalogue (`runtime/utask/`): `Ok(None)`
    /// when it is already done.
    fn begin(
        &mut self,
        call: &Call,
        now: f64,
        out: &mut Vec<Output>,
    ) -> Result<Option<Active>, (String, Severity)> {
        match crate::catalogue::kind(&call.kind) {
            Some(k) => (k.begin)(self, call, now, out),
            None => Err((
                format!("uTask `{}` cannot run in this executor yet", call.kind),
                Severity::Unrecoverable,
            )),
        }
    }

    /// The geometry of wall segment `id` as the world model has it.
    fn wall(&self, id: u64) -> Result<WallGeometry, String> {
        let o = self
            .world
            .iter()
            .find(|o| o.id == id)
            .ok_or_else(|| format!("object {id} is not in the world model"))?;
        WallGeometry::of(o).ok_or_else(|| {
            format!(
                "object {id} (`{}`, {}) is no wall segment",
                o.name.as_str(),
                o.kind.as_str()
            )
        })
    }

    /// `texture_image_poses` (Fig. 7.13): the image-taking poses of a wall segment, each added
    /// to this pool as a base Action at its location that sends the picture Action to the PTU.
    fn begin_image_poses(
        &mut self,
        p: &BTreeMap<String, String>,
        now: f64,
        out: &mut Vec<Output>,
    ) -> Result<Option<Active>, (String, Severity)> {
        let bad = |m: String| (m, Severity::Recoverable);
        let segment = need(p, "segment").map_err(bad)? as u64;
        let wall = self.wall(segment).map_err(bad)?;
        let get = |k: &str, d: f64| num(p, k).map(|v| v.unwrap_or(d));
        let hfov = get("hfov", 48.8f64.to_radians()).map_err(bad)?;
        let aspect = get("aspect", 0.75).map_err(bad)?;
        let camera = crate::texture::Camera {
            hfov,
            vfov: 2.0 * ((hfov / 2.0).tan() * aspect).atan(),
            height: get("camera_height", 1.15).map_err(bad)?,
        };
        let zoom = get("zoom", 1.0).map_err(bad)?;
        let poses = crate::texture::image_poses(
            &segment_of(&wall),
            &camera,
            get("overlap_i", 0.2).map_err(bad)?,
            get("overlap_j", 0.2).map_err(bad)?,
            get("distance", 1.5).map_err(bad)?,
        )
        .map_err(|e| bad(e.to_string()))?;
        let file = |k: &str, d: &str| {
            p.get(k)
                .map(|v| v.trim())
                .filter(|v| !v.is_empty())
                .unwrap_or(d)
                .to_string()
        };
        let take = file("take_action", "TakeWallImage.xml");
        let picture = file("picture_action", "WallPicture.xml");
        let task = self.current.as_ref().map_or(0, |r| r.task);
        let mut ids = Vec::with_capacity(poses.len());
        for (k, pose) in poses.iter().enumerate() {
            let id = self.command_id();
            ids.push(id);
            let (x, y, z) = pose.centre;
            self.request(
                Output::AddOwn {
                id,
                attempt: 0,
                task,
                file: take.clone(),
                location: [pose.robot.0, pose.robot.1, pose.robot.2],
                params: vec![
                    ("segment".into(), segment.to_string()),
                    ("var_picture".into(), picture.clone()),
                    (
                        "var_remote_params".into(),
                        format!(
                            "segment={segment}; var_index={k}; var_x={x:.4}; var_y={y:.4}; var_z={z:.4}"
                        ),
                    ),
                    (
                        "var_remote_location".into(),
                        format!("{:.4}, {:.4}, {zoom}", pose.pan, pose.tilt),
                    ),
                ],
                },
                now,
                out,
            );
        }
        Ok(Some(Active::Adding {
            count: ids.len(),
            ids,
            refused: None,
        }))
    }

    /// Own-pool answers for Actions a uTask added; `false` when `id` is not one of them.
    fn on_added(
        &mut self,
        id: u64,
        result: &Result<u64, String>,
        now: f64,
        out: &mut Vec<Output>,
    ) -> bool {
        let Some(r) = self.current.as_mut() else {
            return false;
        };
        let Some(Active::Adding {
            ids,
            count,
            refused,
        }) = &mut r.active
        else {
            return false;
        };
        let Some(at) = ids.iter().position(|i| *i == id) else {
            return false;
        };
        ids.remove(at);
        if let Err(e) = result {
            refused.get_or_insert_with(|| e.clone());
        }
        if !ids.is_empty() {
            return true;
        }
        let outcome = match refused.take() {
            Some(message) => UTaskOutcome::Failed {
                message: format!("the pool refused an added Action: {message}"),
                severity: Severity::Recoverable,
            },
            None => {
                UTaskOutcome::Succeeded(BTreeMap::from([("count".to_string(), count.to_string())]))
            }
        };
        self.complete_active(outcome, now, out);
        true
    }

    fn on_pictures(
        &mut self,
        id: u64,
        pictures: Vec<(ImageHeader, Vec<u8>)>,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some(r) = self.current.as_mut() else {
            return;
        };
        let paused = r.paused;
        let Some(Active::Stitch { id: want, got, .. }) = &mut r.active else {
            return;
        };
        if *want != id {
            return;
        }
        *got = Some(pictures);
        if !paused {
            self.finish_stitch(now, out);
        }
    }

    /// Stitches the pictures a `texture_stitch` received and stores the texture.
    fn finish_stitch(&mut self, now: f64, out: &mut Vec<Output>) {
        let Some(r) = self.current.as_mut() else {
            return;
        };
        let Some(Active::Stitch {
            segment,
            wall,
            size,
            got,
            ..
        }) = &mut r.active
        else {
            return;
        };
        let Some(pictures) = got.take() else { return };
        let (segment, seg, (w, h)) = (*segment, segment_of(wall), *size);
        if pictures.is_empty() {
            let outcome = UTaskOutcome::Failed {
                message: format!("no pictures of wall segment {segment} to stitch"),
                severity: Severity::Recoverable,
            };
            return self.complete_active(outcome, now, out);
        }
        let list: Vec<crate::stitch::Picture> = pictures
            .iter()
            .map(|(view, pixels)| crate::stitch::Picture { view, pixels })
            .collect();
        let t = crate::stitch::stitch(&seg, &list, w, h);
        let returns = BTreeMap::from([
            ("pictures".to_string(), pictures.len().to_string()),
            ("covered".to_string(), format!("{:.4}", t.covered)),
            ("width".to_string(), t.width.to_string()),
            ("height".to_string(), t.height.to_string()),
        ]);
        let id = self.command_id();
        self.request(
            Output::SaveTexture {
                id,
                object: segment,
                width: t.width,
                height: t.height,
                pixels: t.pixels,
            },
            now,
            out,
        );
        // Done once the texture is stored.
        if let Some(r) = self.current.as_mut() {
            r.active = Some(Active::Storing {
                id,
                returns,
                done: None,
            });
        }
    }

    fn complete_active(&mut self, outcome: UTaskOutcome, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &mut self.current else { return };
        r.active = None;
        if let Some(call) = r.call.take() {
            out.push(Output::Progress {
                run: r.run,
                node: call.node,
                kind: call.kind,
                event: match outcome {
                    UTaskOutcome::Succeeded(_) => UTaskEvent::Succeeded,
                    UTaskOutcome::Failed { .. } => UTaskEvent::Failed,
                },
            });
        }
        let step = r.interp.complete(outcome);
        self.follow(step, now, out);
    }

    fn on_tick(&mut self, now: f64, out: &mut Vec<Output>) {
        let paused = self.active_paused();
        if let Some(r) = &mut self.current
            && let Some(Active::WaitWorld { since }) = r.active
            && !paused
            && (self.world_known || now - since >= WORLD_WAIT_S)
            && let Some(call) = r.call.take()
        {
            // The world model's snapshot is here (or will not come): the uTask starts.
            r.active = None;
            r.world_waited = !self.world_known;
            return self.follow(Step::Run(call), now, out);
        }
        let due = matches!(
            self.current.as_ref().and_then(|r| if r.paused { None } else { r.active.as_ref() }),
            Some(Active::Sleep { until, left: None }) if now >= *until
        ) || matches!(
            self.current.as_ref().and_then(|r| if r.paused { None } else { r.active.as_ref() }),
            Some(Active::Track { until: Some(until), left: None, .. }) if now >= *until
        );
        if due {
            self.complete_active(UTaskOutcome::Succeeded(BTreeMap::new()), now, out);
        }
    }

    fn on_command(&mut self, id: u64, status: CommandStatus, now: f64, out: &mut Vec<Output>) {
        if let Some(Active::Track { id: a, .. }) =
            self.current.as_ref().and_then(|r| r.active.as_ref())
        {
            // On target or tracking: go on. Lost or out of reach: the uTask fails.
            if *a == id
                && let CommandStatus::Failed(message) = status
                && !self.current.as_ref().is_some_and(|r| r.paused)
            {
                let outcome = UTaskOutcome::Failed {
                    message,
                    severity: Severity::Recoverable,
                };
                self.complete_active(outcome, now, out);
            }
            return;
        }
        let (returns, then) = match self.current.as_ref().and_then(|r| r.active.as_ref()) {
            Some(Active::Motion {
                id: a,
                returns,
                then,
                ..
            }) if *a == id => (returns.clone(), then.clone()),
            _ => return,
        };
        if self.current.as_ref().is_some_and(|r| r.paused) {
            return;
        }
        let outcome = match status {
            CommandStatus::Reached => {
                if let Some(mut store) = then {
                    // The uTask's effect is the stored picture: done once the world model has it.
                    let id = self.command_id();
                    if let Output::StoreTexture { id: s, .. } = &mut store {
                        *s = id;
                    }
                    self.request(store, now, out);
                    if let Some(r) = self.current.as_mut() {
                        r.active = Some(Active::Storing {
                            id,
                            returns,
                            done: None,
                        });
                    }
                    return;
                }
                UTaskOutcome::Succeeded(returns)
            }
            CommandStatus::Failed(message) => UTaskOutcome::Failed {
                message,
                severity: Severity::Unrecoverable,
            },
        };
        self.complete_active(outcome, now, out);
    }

    /// A pool's answer (command id, Task, Action or refusal), running Action or listing, for a
    /// waiting remote Action.
    fn on_remote(
        &mut self,
        reply: Option<(u64, u64, Result<u64, String>)>,
        seen: Option<(String, PoolNews)>,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some(r) = self.current.as_mut() else {
            return;
        };
        let Some(Active::Remote {
            id,
            pool,
            monitored,
            action,
            task,
            ran,
            gone,
        }) = &mut r.active
        else {
            return;
        };
        let mut end: Option<UTaskOutcome> = None;
        if let Some((reply_id, in_task, result)) = reply {
            if reply_id != *id || action.is_some() {
                return;
            }
            match result {
                Err(message) => {
                    end = Some(UTaskOutcome::Failed {
                        message: format!("the {pool} pool refused the Action: {message}"),
                        severity: Severity::Unrecoverable,
                    })
                }
                Ok(a) => {
                    *action = Some(a);
                    *task = in_task;
                    if !*monitored {
                        end = Some(UTaskOutcome::Succeeded(BTreeMap::from([(
                            "action".to_string(),
                            a.to_string(),
                        )])));
                    }
                }
            }
        }
        if let (Some((p, news)), Some(a)) = (seen, *action)
            && p == *pool
        {
            match news {
                PoolNews::Running(running) => *ran |= running == a,
                PoolNews::Listing { actions, ended } if !actions.contains(&a) => {
                    // Gone once the listing says how its Task ended; it ran if the Task
                    // completed. (Its running status may never have reached this executor: a
                    // short Action's statuses can outrun the status channel's queue.) A listing
                    // that knows nothing of the Task was made before the pool took the Action.
                    let how = ended.iter().find(|(t, _)| *t == *task).map(|(_, c)| *c);
                    if *task == 0 || how.is_some() {
                        *ran |= how == Some(true);
                        *gone = true;
                        end = Some(remote_outcome(pool, a, *ran));
                    }
                }
                PoolNews::Listing { .. } => {}
            }
        }
        if r.paused {
            // Seen while paused: `gone` keeps it for the continue.
            return;
        }
        if let Some(outcome) = end {
            self.complete_active(outcome, now, out);
        }
    }

    /// Pauses the run (§5.7.2): its uTask pauses safely, then the plan's pause routine runs.
    fn pause(&mut self, run: u64, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &mut self.current else { return };
        if r.run != run {
            return;
        }
        match r.interp.routine() {
            // Pausing already; a continue asked for meanwhile is taken back.
            Some(Routine::Pause) => return r.queued = None,
            Some(Routine::Continue) => return r.queued = Some(Routine::Pause),
            None if r.paused => return,
            None => {}
        }
        self.pause_active(run, now, out);
        self.begin_routine(Routine::Pause, now, out);
    }

    /// Continues the run: the plan's continue routine runs, then its uTask goes on.
    fn resume(&mut self, run: u64, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &mut self.current else { return };
        if r.run != run {
            return;
        }
        match r.interp.routine() {
            Some(Routine::Pause) => return r.queued = Some(Routine::Continue),
            // Continuing already; a pause asked for meanwhile is taken back.
            Some(Routine::Continue) => return r.queued = None,
            None if !r.paused => return,
            None => {}
        }
        if !self.begin_routine(Routine::Continue, now, out) {
            self.resume_active(run, now, out);
        }
    }

    /// The uTask in progress pauses, leaving its Resource safe.
    fn pause_active(&mut self, run: u64, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &mut self.current else { return };
        if r.run != run || r.paused {
            return;
        }
        r.paused = true;
        match &mut r.active {
            Some(Active::Sleep { until, left }) => *left = Some((*until - now).max(0.0)),
            Some(Active::Motion { hal, .. }) => {
                // A safe pause: the Resource stops; continuing sends the command again.
                out.push(hal.stop(0));
            }
            Some(Active::Track { until, left, .. }) => {
                *left = until.map(|t| (t - now).max(0.0));
                out.push(Output::Ptu(PtuRequest::Stop { id: 0 }));
            }
            // An edit cannot be taken back; its answer waits for the continue. A remote Action
            // goes on in its own pool; so do added Actions and the world model's pictures.
            Some(
                Active::Edit { .. }
                | Active::Storing { .. }
                | Active::WaitWorld { .. }
                | Active::Remote { .. }
                | Active::Adding { .. }
                | Active::Stitch { .. },
            )
            | None => {}
        }
        if let Some(call) = &r.call {
            out.push(Output::Progress {
                run,
                node: call.node,
                kind: call.kind.clone(),
                event: UTaskEvent::Paused,
            });
        }
    }

    /// The paused uTask goes on.
    fn resume_active(&mut self, run: u64, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &mut self.current else { return };
        if r.run != run || !r.paused {
            return;
        }
        r.paused = false;
        match &mut r.active {
            Some(Active::Sleep { until, left }) => {
                if let Some(rest) = left.take() {
                    // The pause stopped the sleep's clock: what was left of it remains.
                    *until = now + rest;
                    out.push(Output::WakeAt(*until));
                }
            }
            Some(Active::Motion { hal, .. }) => out.push(hal.output()),
            Some(Active::Track {
                request,
                until,
                left,
                ..
            }) => {
                out.push(Output::Ptu(*request));
                if let Some(rest) = left.take() {
                    *until = Some(now + rest);
                    out.push(Output::WakeAt(now + rest));
                }
            }
            Some(
                Active::Edit { .. }
                | Active::Storing { .. }
                | Active::WaitWorld { .. }
                | Active::Remote { .. }
                | Active::Adding { .. }
                | Active::Stitch { .. },
            )
            | None => {}
        }
        let stitch_ready = matches!(&r.active, Some(Active::Stitch { got: Some(_), .. }));
        let answered = match &mut r.active {
            Some(Active::Edit { done, .. }) => done.take().map(edit_outcome),
            Some(Active::Storing { done, returns, .. }) => {
                let returns = returns.clone();
                done.take().map(|d| store_outcome(d, returns))
            }
            Some(Active::Remote {
                pool,
                action: Some(a),
                ran,
                gone: true,
                ..
            }) => Some(remote_outcome(pool, *a, *ran)),
            _ => None,
        };
        if let Some(call) = &r.call {
            out.push(Output::Progress {
                run,
                node: call.node,
                kind: call.kind.clone(),
                event: UTaskEvent::Continued,
            });
        }
        if let Some(outcome) = answered {
            self.complete_active(outcome, now, out);
            return;
        }
        if stitch_ready {
            return self.finish_stitch(now, out);
        }
        self.on_tick(now, out);
    }

    /// Interrupts the running uTask (leaving the Resource safe) and runs the plan's cancel routine.
    /// A pause or continue routine in progress is interrupted first, then the uTask it set aside.
    fn abort(&mut self, now: f64, out: &mut Vec<Output>) {
        self.interrupt_active(now, out);
        let Some(r) = &mut self.current else { return };
        r.queued = None;
        if let Some((call, active)) = r.parked.take() {
            r.call = call;
            r.active = active;
            self.interrupt_active(now, out);
        }
        let Some(r) = &mut self.current else { return };
        let step = r.interp.abort();
        self.follow(step, now, out);
    }

    /// Ends the uTask in `active` as aborted, leaving its Resource safe.
    fn interrupt_active(&mut self, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &mut self.current else { return };
        r.paused = false;
        match r.active.take() {
            Some(Active::Motion { hal, .. }) => {
                let id = self.command_id();
                out.push(hal.stop(id));
            }
            Some(Active::Track { .. }) => {
                let id = self.command_id();
                out.push(Output::Ptu(PtuRequest::Stop { id }));
            }
            Some(Active::Remote {
                pool,
                monitored: true,
                action: Some(action),
                ..
            }) => {
                // Removing the waiting uTask removes the remote Action it waits for (§5.6.1).
                let id = self.command_id();
                self.request(
                    Output::RemoveRemote {
                        id,
                        attempt: 0,
                        pool,
                        action,
                    },
                    now,
                    out,
                );
            }
            // Actions already added stay in the pool, in the Task (its own removal takes them); a
            // store asked for goes on.
            Some(
                Active::Sleep { .. }
                | Active::Storing { .. }
                | Active::WaitWorld { .. }
                | Active::Edit { .. }
                | Active::Remote { .. }
                | Active::Adding { .. }
                | Active::Stitch { .. },
            )
            | None => {}
        }
        let Some(r) = &mut self.current else { return };
        if let Some(call) = r.call.take() {
            out.push(Output::Progress {
                run: r.run,
                node: call.node,
                kind: call.kind,
                event: UTaskEvent::Aborted,
            });
        }
    }
}

/// Whether `active` waits on the answer to request `id`.
fn waits_on(active: Option<&Active>, id: u64) -> bool {
    match active {
        Some(
            Active::Edit { id: a, .. }
            | Active::Storing { id: a, .. }
            | Active::Stitch { id: a, .. }
            | Active::Remote { id: a, .. },
        ) => *a == id,
        Some(Active::Adding { ids, .. }) => ids.contains(&id),
        _ => false,
    }
}

/// Largest stitched texture [bytes]: what the world model's texture channel carries unsplit.
const MAX_TEXTURE: usize = 320 * 240 * 3;

/// The wall as the image-pose and stitching code takes it.
fn segment_of(w: &WallGeometry) -> crate::texture::WallSegment {
    crate::texture::WallSegment {
        start: (w.from[0], w.from[1]),
        end: (w.to[0], w.to[1]),
        bottom: w.bottom,
        height: w.height,
    }
}

/// Three numbers "a, b, c" (a location).
fn triple(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("location `{s}` is not three numbers \"a, b, c\""))?;
    <[f64; 3]>::try_from(v).map_err(|_| format!("location `{s}` is not three numbers \"a, b, c\""))
}

/// Parameter overrides "name=value; name=value" for a remote Action.
fn pairs(s: &str) -> Result<Vec<(String, String)>, String> {
    s.split(';')
        .map(str::trim)
        .filter(|kv| !kv.is_empty())
        .map(|kv| {
            kv.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .filter(|(k, _)| !k.is_empty())
                .ok_or_else(|| format!("`{kv}` in params is not name=value"))
        })
        .collect()
}

/// What a pool's status or listing says to a waiting remote Action.
enum PoolNews {
    /// Its running Action (0: none).
    Running(u64),
    /// Its Actions, and the Tasks it lists as ended (completed: true; removed: false).
    Listing {
        actions: Vec<u64>,
        ended: Vec<(u64, bool)>,
    },
}

/// How a monitored remote Action that left its pool ended for the uTask waiting on it.
fn remote_outcome(pool: &str, action: u64, ran: bool) -> UTaskOutcome {
    if ran {
        UTaskOutcome::Succeeded(BTreeMap::from([("action".to_string(), action.to_string())]))
    } else {
        UTaskOutcome::Failed {
            message: format!("remote Action {action} left the {pool} pool without running"),
            severity: Severity::Unrecoverable,
        }
    }
}

fn edit_outcome(result: Result<(), String>) -> UTaskOutcome {
    match result {
        Ok(()) => UTaskOutcome::Succeeded(BTreeMap::new()),
        Err(message) => UTaskOutcome::Failed {
            message,
            severity: Severity::Recoverable,
        },
    }
}

/// Who a request goes to.
fn peer_of(o: &Output, own: &Option<String>) -> Option<Peer> {
    match o {
        Output::WorldEdit { .. }
        | Output::FetchPictures { .. }
        | Output::StoreTexture { .. }
        | Output::SaveTexture { .. } => Some(Peer::World),
        Output::AddRemote { pool, .. } | Output::RemoveRemote { pool, .. } => {
            Some(Peer::Pool(pool.clone()))
        }
        Output::AddOwn { .. } => own.clone().map(Peer::Pool),
        _ => None,
    }
}

/// A request as sent again: pool commands carry the attempt.
fn with_attempt(mut o: Output, n: u32) -> Output {
    if let Output::AddRemote { attempt, .. }
    | Output::AddOwn { attempt, .. }
    | Output::RemoveRemote { attempt, .. } = &mut o
    {
        *attempt = n;
    }
    o
}

fn store_outcome(result: Result<(), String>, returns: BTreeMap<String, String>) -> UTaskOutcome {
    match result {
        Ok(()) => UTaskOutcome::Succeeded(returns),
        Err(message) => UTaskOutcome::Failed {
            message: format!("the world model did not store it: {message}"),
            severity: Severity::Recoverable,
        },
    }
}

/// A uTask waiting for HAL command `id`.
fn motion(id: u64, hal: HalRequest, now: f64) -> Active {
    Active::Motion {
        id,
        hal,
        returns: BTreeMap::new(),
        then: None,
        acked: false,
        sent_at: now,
    }
}

//! The EL host (thesis §5.3, Fig. 5.3) as a state machine with no IO: it holds the EL instances
//! the pools start and stop, evaluates each against the world model, with hysteresis so one event
//! fires once, and turns a firing into the EL's RESPONSE commands for any pool.
//!
//! The thesis's ELs are processes that poll the world model at their loop frequency. Here the
//! world model announces its changes, so an EL that watches the world looks at every change the
//! moment it arrives (a person crossing a threshold is noticed in microseconds, not in up to one
//! period); its frequency is how often it looks when nothing changes, which matters to the kinds
//! that depend on time passing ("human stopped" for a threshold of seconds, timers, the random
//! test EL, which look only at their frequency).
//!
//! An EL a pool starts is a *root*; ELs that its responses start (`addEL`) belong to its lineage.
//! A pool that cannot be sure what runs (its own restart, the event-listener's) sends the whole
//! set of roots it wants ([`Event::Sync`]): lineages of other roots stop, wanted roots with no
//! lineage left start — so a restarted event-listener is rebuilt in one round trip, and a
//! restarted pool disturbs nothing that runs as it should (ARCHITECTURE.md, "Conversations").

pub(crate) mod kind;

use self::kind::Look;

use std::collections::{BTreeMap, BTreeSet};

use ipc_types::Resource;
use tasks::model::{ElDef, ErrorSeverity, ObjectRef, ResponseCommand};

/// Loop frequency of an EL that gives none [Hz].
pub const DEFAULT_FREQUENCY: f64 = 10.0;
/// A condition that fired must clear by this factor of its threshold before it fires again.
pub const HYSTERESIS: f64 = 1.2;
/// Existence below which a world-model object is not taken for a human.
pub const HUMAN_EXISTENCE: f64 = 0.5;
/// The world-model id of the robot itself (Table A.2).
pub const ROBOT_ID: u64 = 1;
/// Share of an object's place belief its Gaussian must hold for the ELs that measure from its
/// place (distances, motion) to take (x, y) for where it is (§5.4).
pub const LOCATED: f64 = 0.5;
/// Speed under which a human counts as standing still [m/s].
pub const STILL_SPEED: f64 = 0.15;

/// Who owns an EL instance: the pool whose Task it is (Task ids are each pool's own), its Task,
/// its Action (0: independent of it) and its id in the Task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ElKey {
    pub pool: Resource,
    pub task: u64,
    pub action: u64,
    pub el_id: u64,
}

impl ElKey {
    fn order(&self) -> (Resource, u64, u64, u64) {
        (self.pool, self.task, self.action, self.el_id)
    }
}

impl PartialOrd for ElKey {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for ElKey {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.order().cmp(&other.order())
    }
}

/// One world-model object, as ELs see it.
#[derive(Debug, Clone, PartialEq)]
pub struct Obj {
    pub id: u64,
    pub kind: String,
    pub x: f64,
    pub y: f64,
    pub speed: f64,
    pub existence: f64,
    /// How much of the belief in its place is the Gaussian at (x, y) (§5.4: the rest is
    /// "somewhere in a region"): below [`LOCATED`], (x, y) says too little to measure from.
    pub located: f64,
}

/// The world model as of one snapshot: its objects and where the robot is.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct World {
    pub robot: (f64, f64),
    pub objects: Vec<Obj>,
}

impl World {
    fn humans(&self) -> impl Iterator<Item = &Obj> {
        self.objects
            .iter()
            .filter(|o| o.kind == "human" && o.existence >= HUMAN_EXISTENCE)
    }

    /// The humans whose place is known well enough to measure from (see [`LOCATED`]).
    fn located_humans(&self) -> impl Iterator<Item = &Obj> {
        self.humans().filter(|h| h.located >= LOCATED)
    }

    fn distance(&self, o: &Obj) -> f64 {
        (o.x - self.robot.0).hypot(o.y - self.robot.1)
    }

    fn object(&self, id: u64) -> Option<&Obj> {
        self.objects.iter().find(|o| o.id == id)
    }
}

/// A pool command an EL response sends.
#[derive(Debug, Clone, PartialEq)]
pub struct PoolOrder {
    pub pool: String,
    pub command: ResponseCommand,
    pub file: Option<String>,
    pub task: u64,
    pub action: u64,
    /// The pool whose Task `task` is (the EL's own): a Task id means something only there.
    pub owner: Resource,
    /// The object whose event fired the EL (the added Action's `event` Target).
    pub event_object: Option<u64>,
    /// For `error`: how bad, and the error string (§5.7.4).
    pub error: Option<(ErrorSeverity, String)>,
}

/// One EL a pool wants running, for [`Event::Sync`].
#[derive(Debug, Clone, PartialEq)]
pub struct Wanted {
    pub key: ElKey,
    pub def: ElDef,
    pub object: Option<u64>,
    pub file: String,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    Start {
        key: ElKey,
        pool: String,
        def: Box<ElDef>,
        /// The object of the Action that starts it, used when the EL names none.
        object: Option<u64>,
        file: String,
        /// The root of its lineage when another EL's response starts it; `None` when a pool
        /// does (it is a root).
        root: Option<ElKey>,
    },
    /// Every EL pool `pool` wants running (the roots): the pool's instances are made equal to it.
    Sync {
        pool: Resource,
        wanted: Vec<Wanted>,
    },
    Stop(ElKey),
    /// Stop every EL of Task `task` of `pool`.
    StopTask {
        pool: Resource,
        task: u64,
    },
    World(World),
    Tick,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    Started(ElKey),
    Stopped(ElKey),
    Fired {
        key: ElKey,
        object: Option<u64>,
    },
    Order(PoolOrder),
    /// An EL that another's response adds: the shell loads the file and starts it (in the
    /// lineage of `root`).
    StartFromFile {
        key: ElKey,
        pool: String,
        file: String,
        object: Option<u64>,
        root: ElKey,
    },
    Error {
        key: ElKey,
        message: String,
    },
}

/// What each kind remembers between loops, for hysteresis.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Memory {
    /// Objects it has fired for and that have not cleared yet.
    fired: BTreeSet<u64>,
    /// Since when each object has been still [s].
    still_since: BTreeMap<u64, f64>,
    /// Where the watched object was first seen.
    first_seen: Option<(f64, f64)>,
    last_fire: Option<f64>,
    rng: u64,
}

/// One EL instance.
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    pub key: ElKey,
    /// The EL a pool started that this one descends from (itself, for such an EL).
    pub root: ElKey,
    pub pool: String,
    pub def: ElDef,
    pub file: String,
    pub object: Option<u64>,
    pub started: f64,
    pub fired: u64,
    last_eval: Option<f64>,
    memory: Memory,
}

impl Instance {
    fn period(&self) -> f64 {
        1.0 / self.def.frequency.unwrap_or(DEFAULT_FREQUENCY).max(1e-3)
    }

    /// The object this EL watches: its own `objectID`, else its Action's object.
    fn watched(&self) -> Option<u64> {
        match &self.def.object {
            Some(ObjectRef::Id(id)) => Some(*id),
            _ => self.object,
        }
    }
}

/// Every EL instance of one robot.
#[derive(Debug, Clone, Default)]
pub struct ElHost {
    instances: BTreeMap<ElKey, Instance>,
    /// Roots whose lineage ended by the ELs' own responses (no instance left): a sync does not
    /// start them again; a pool's start of that key does.
    retired: BTreeSet<ElKey>,
    /// The latest world-model snapshot; none until the first arrives.
    world: Option<World>,
    seed: u64,
}

fn kind(def: &ElDef) -> &str {
    match def.kind.as_str() {
        "test_EL.py" => "random_test",
        k => k,
    }
}

impl ElHost {
    pub fn new(seed: u64) -> Self {
        Self {
            seed,
            ..Self::default()
        }
    }

    pub fn instances(&self) -> impl Iterator<Item = &Instance> {
        self.instances.values()
    }

    /// When the next loop of any instance is due (for the shell's WaitSet deadline).
    pub fn next_due(&self) -> Option<f64> {
        self.instances
            .values()
            .map(|i| i.last_eval.map_or(i.started, |t| t + i.period()))
            .reduce(f64::min)
    }

    pub fn step(&mut self, event: Event, now: f64) -> Vec<Output> {
        let mut out = Vec::new();
        match event {
            Event::Start {
                key,
                pool,
                def,
                object,
                file,
                root,
            } => {
                if root.is_none() {
                    self.retired.remove(&key);
                }
                // A repeat of a start (a pool that had no answer sends it again) changes nothing:
                // the instance keeps what it remembers, so it does not fire a second time.
                if let Some(i) = self.instances.get(&key)
                    && i.def == *def
                    && i.object == object
                {
                    return out;
                }
                self.insert(key, root.unwrap_or(key), pool, *def, object, file, now);
                out.push(Output::Started(key));
                self.evaluate(now, false, &mut out);
            }
            Event::Sync { pool, wanted } => {
                let roots: BTreeSet<ElKey> = wanted.iter().map(|w| w.key).collect();
                let unwanted: Vec<ElKey> = self
                    .instances
                    .values()
                    .filter(|i| i.key.pool == pool && !roots.contains(&i.root))
                    .map(|i| i.key)
                    .collect();
                for k in unwanted {
                    self.instances.remove(&k);
                    out.push(Output::Stopped(k));
                }
                self.retired.retain(|k| k.pool != pool || roots.contains(k));
                let mut started = false;
                for w in wanted {
                    let living = self.instances.values().any(|i| i.root == w.key);
                    if living || self.retired.contains(&w.key) {
                        continue;
                    }
                    let pool_name = pool.as_str().to_string();
                    self.insert(w.key, w.key, pool_name, w.def, w.object, w.file, now);
                    out.push(Output::Started(w.key));
                    started = true;
                }
                if started {
                    self.evaluate(now, false, &mut out);
                }
            }
            Event::Stop(key) => {
                self.retired.remove(&key);
                if self.instances.remove(&key).is_some() {
                    out.push(Output::Stopped(key));
                }
            }
            Event::StopTask { pool, task } => {
                self.retired.retain(|k| !(k.pool == pool && k.task == task));
                let keys: Vec<ElKey> = self
                    .instances
                    .keys()
                    .filter(|k| k.pool == pool && k.task == task)
                    .copied()
                    .collect();
                for k in keys {
                    self.instances.remove(&k);
                    out.push(Output::Stopped(k));
                }
            }
            Event::World(w) => {
                self.world = Some(w);
                self.evaluate(now, true, &mut out);
            }
            Event::Tick => self.evaluate(now, false, &mut out),
        }
        out
    }

    #[allow(clippy::too_many_arguments)]
    fn insert(
        &mut self,
        key: ElKey,
        root: ElKey,
        pool: String,
        def: ElDef,
        object: Option<u64>,
        file: String,
        now: f64,
    ) {
        let rng = self.seed ^ key.task.rotate_left(17) ^ key.el_id.rotate_left(41) ^ 0x9E37_79B9;
        self.instances.insert(
            key,
            Instance {
                key,
                root,
                pool,
                def,
                file,
                object,
                started: now,
                fired: 0,
                last_eval: None,
                memory: Memory {
                    rng,
                    ..Memory::default()
                },
            },
        );
    }

    /// Evaluates the instances that are due, and with `world_changed` every one that watches the
    /// world.
    fn evaluate(&mut self, now: f64, world_changed: bool, out: &mut Vec<Output>) {
        let empty = World::default();
        for (key, inst) in self.instances.iter_mut() {
            let key = *key;
            let due = inst
                .last_eval
                .is_none_or(|t| now - t >= inst.period() - 1e-9);
            let looks = due || (world_changed && needs_world(&inst.def));
            if !looks {
                continue;
            }
            // Kinds that watch the world wait for its first snapshot (an empty model is not news).
            let world = match (&self.world, needs_world(&inst.def)) {
                (Some(w), _) => w,
                (None, false) => &empty,
                (None, true) => continue,
            };
            inst.last_eval = Some(now);
            let fired = condition(inst, world, now);
            for object in fired {
                inst.fired += 1;
                out.push(Output::Fired { key, object });
                respond(inst, object, out);
            }
        }
        // Responses that stop ELs (rmEL) act here at once, not in a pool.
        let removals: Vec<ElKey> = std::mem::take(out)
            .into_iter()
            .filter_map(|o| match o {
                Output::Order(PoolOrder {
                    command: ResponseCommand::RemoveEl,
                    task,
                    action,
                    file,
                    owner,
                    ..
                }) => {
                    let el_id = file.and_then(|f| f.parse().ok()).unwrap_or(0);
                    let key = ElKey {
                        pool: owner,
                        task,
                        action,
                        el_id,
                    };
                    // Either this exact instance, or the Task's EL of that id.
                    self.instances
                        .keys()
                        .find(|k| {
                            **k == key || (k.pool == owner && k.task == task && k.el_id == el_id)
                        })
                        .copied()
                }
                other => {
                    out.push(other);
                    None
                }
            })
            .collect();
        // A lineage whose last instance an EL's own response stopped, with no successor being
        // started, is over: its root is retired.
        let continuing: BTreeSet<ElKey> = out
            .iter()
            .filter_map(|o| match o {
                Output::StartFromFile { root, .. } => Some(*root),
                _ => None,
            })
            .collect();
        for k in removals {
            if let Some(gone) = self.instances.remove(&k) {
                out.push(Output::Stopped(k));
                let root = gone.root;
                if !continuing.contains(&root) && !self.instances.values().any(|i| i.root == root) {
                    self.retired.insert(root);
                }
            }
        }
    }
}

fn needs_world(def: &ElDef) -> bool {
    crate::catalogue::kind(kind(def)).is_none_or(|k| k.watches_world)
}

/// The objects (or `None` for object-less kinds) for which the EL fires now: its kind's
/// condition (`host/kind/`).
fn condition(inst: &mut Instance, world: &World, now: f64) -> Vec<Option<u64>> {
    let Some(k) = crate::catalogue::kind(kind(&inst.def)) else {
        return Vec::new();
    };
    let watched = inst.watched();
    // Human kinds watch one person only when the watched object is one (an Action reserving at
    // the robot itself, or at a wall, leaves them watching everyone). A person the model has lost
    // counts as watched: "too far" then fires.
    let watched_human = watched.filter(|id| {
        world.object(*id).is_none_or(|o| o.kind == "human") && *id != crate::host::ROBOT_ID
    });
    let look = Look {
        threshold: inst.def.threshold.unwrap_or(0.0),
        watched,
        watched_human,
        world,
        now,
        started: inst.started,
    };
    (k.fires)(&look, &mut inst.memory)
}

/// The EL's RESPONSE commands for one firing.
fn respond(inst: &Instance, object: Option<u64>, out: &mut Vec<Output>) {
    for r in &inst.def.responses {
        let pool = r.pool.clone().unwrap_or_else(|| inst.pool.clone());
        let task = r.task_id.unwrap_or(inst.key.task);
        let action = r.action_id.unwrap_or(inst.key.action);
        match r.command {
            ResponseCommand::AddEl => {
                if let Some(file) = &r.filename {
                    out.push(Output::StartFromFile {
                        key: ElKey {
                            pool: inst.key.pool,
                            task,
                            action: inst.key.action,
                            el_id: r.el_id.unwrap_or(0),
                        },
                        pool,
                        file: file.clone(),
                        object: object.or(inst.object),
                        root: inst.root,
                    });
                }
            }
            ResponseCommand::RemoveEl => out.push(Output::Order(PoolOrder {
                pool,
                command: ResponseCommand::RemoveEl,
                // The EL's id travels in `file` for this internal order; a removal of no id is itself.
                file: Some(r.el_id.unwrap_or(inst.key.el_id).to_string()),
                task,
                action: inst.key.action,
                owner: inst.key.pool,
                event_object: object,
                error: None,
            })),
            ResponseCommand::Error => {
                // §5.7.4: an error noticed outside the control process, raised for the EL's
                // Action (or the one `actionID` names) in the pool that holds it.
                let severity = r.severity.unwrap_or(ErrorSeverity::Recoverable);
                let message = r.comment.clone().unwrap_or_else(|| {
                    format!(
                        "EL `{}` fired",
                        inst.def.name.as_deref().unwrap_or(&inst.file)
                    )
                });
                out.push(Output::Error {
                    key: inst.key,
                    message: format!("{} error: {message}", severity.as_str()),
                });
                if action != 0 {
                    out.push(Output::Order(PoolOrder {
                        pool: inst.key.pool.as_str().to_string(),
                        command: ResponseCommand::Error,
                        file: None,
                        task,
                        action,
                        owner: inst.key.pool,
                        event_object: object,
                        error: Some((severity, message)),
                    }));
                }
            }
            command => out.push(Output::Order(PoolOrder {
                pool,
                command,
                file: r.filename.clone(),
                task,
                action,
                owner: inst.key.pool,
                event_object: object,
                error: None,
            })),
        }
    }
}

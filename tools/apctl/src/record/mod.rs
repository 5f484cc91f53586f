//! `apctl record -o run.mcap`: records a launched robot into an MCAP file that Foxglove opens
//! (ARCHITECTURE.md, "Recordings"). It subscribes to the robot's channels like any other onlooker,
//! waits in one WaitSet on their notifications, and writes each sample as a JSON message with
//! robot-time log times, on the topics of [`topics`], each with its JSON Schema
//! ([`messages`]). SIGINT or SIGTERM ends it: the file is finished (summary and index) and what was
//! recorded is printed. The chunks are flushed every second, so a recorder killed outright loses at
//! most that second: readers stop at the cut.
//!
//! Every `apctl experiment` runs one beside the robot and writes `run.mcap`; `apctl timeline` and
//! `apctl monitor --replay` read it back ([`crate::recording`]).

pub mod messages;

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use iceoryx2::prelude::*;
use ipc_types::Resource;
use ipc_types::arm::ArmState;
use ipc_types::base::BaseState;
use ipc_types::common::Stamp;
use ipc_types::el::ElEvent;
use ipc_types::executor::Utterance;
use ipc_types::listing::{ElListing, PoolListing};
use ipc_types::pool::{PoolListingHeader, PoolStatus};
use ipc_types::ptu::{ImageHeader, PtuState};
use ipc_types::resources::{HalKind, Resources};
use ipc_types::sim::{LaserScan, SimClock, SimTruth};
use ipc_types::world::{WmObject, WmSnapshotHeader};
use messages::*;
use runtime::channel::{Ipc, Receiver, SliceReceiver};
use serde::Serialize;

use crate::connect::{Robot, RobotArgs};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The MCAP file to write.
    #[arg(short, long, default_value = "run.mcap")]
    pub out: PathBuf,
    /// The topics to record, comma-separated; a name ending in `*` takes every topic it begins.
    /// Default: all but `/camera` (the raw camera stream). `--list` shows them.
    #[arg(long, value_delimiter = ',')]
    pub topics: Vec<String>,
    /// Print the topics with their schemas and exit.
    #[arg(long)]
    pub list: bool,
    /// Stop after this many wall-clock seconds (default: at SIGINT or SIGTERM).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// At the end, print the summary as one JSON line instead of a table.
    #[arg(long)]
    pub json: bool,
    /// End when the process of this id is gone (as `apctl experiment` starts it).
    #[arg(long, value_name = "PID")]
    pub parent: Option<i32>,
}

/// Whether the process `pid` is still there.
fn alive(pid: i32) -> bool {
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), None).is_ok()
}

/// A topic of a recording: its name, what it carries, and whether it is recorded by default.
#[derive(Debug, Clone, Copy)]
pub struct Topic {
    pub name: &'static str,
    pub what: &'static str,
    pub default: bool,
    schema: fn() -> (String, Vec<u8>),
}

macro_rules! topics {
    ($( $name:literal : $ty:ty, $default:literal, $what:literal; )*) => {
        /// The robot's own topics; each pool's are added to them by [`topics`].
        pub const TOPICS: &[Topic] = &[$(
            Topic { name: $name, what: $what, default: $default, schema: schema::<$ty> },
        )*];
    };
}

topics! {
    "/tf": FrameTransform, true, "world → base_link (the base's believed pose), base_link → ptu (pan, tilt), base_link → arm_tool (an arm's tool tip)";
    "/base/pose": PoseInFrame, true, "the base's believed pose (localisation)";
    "/truth/pose": PoseInFrame, true, "the simulator's true pose of the robot";
    "/laser": messages::LaserScan, true, "the laser scans, placed where the sensor was";
    "/ptu/image": CompressedImage, true, "the pictures ptu-control took on command, as PNG";
    "/camera": CompressedImage, false, "every raw camera frame, as PNG (heavy: off by default)";
    "/world/scene": SceneUpdate, true, "the world model's objects: wall segments, people, objects";
    "/el/events": ElEventMsg, true, "EL lives and firings";
    "/el/listing": ElListing, true, "every EL instance with its owners";
    "/speech": UtteranceMsg, true, "what the robot said, to whom";
}

/// A topic's JSON Schema: its name and bytes.
type Schema = fn() -> (String, Vec<u8>);

/// What each pool's topics carry: `/pool/<name>/<suffix>`, the schema, what it is.
const POOL_TOPICS: [(&str, Schema, &str); 4] = [
    ("status", schema::<PoolStatusMsg>, "status"),
    (
        "listing",
        schema::<PoolListing>,
        "Tasks, Actions and latest selections",
    ),
    (
        "selection",
        schema::<SelectionMsg>,
        "selections, eq. 5.1's terms of every candidate",
    ),
    (
        "events",
        schema::<PoolEventMsg>,
        "Tasks and Actions added, started, ended, removed",
    ),
];

/// Every topic a recording of a robot with these pools can have: the robot's own ([`TOPICS`]),
/// then each pool's status, listing, selections and events. Made once per recording; the pools'
/// topic names live as long as the process.
pub fn topics(pools: &[Resource]) -> &'static [Topic] {
    let leak = |s: String| -> &'static str { Box::leak(s.into_boxed_str()) };
    let mut all: Vec<Topic> = TOPICS.to_vec();
    let at = (all.iter().position(|t| t.name.starts_with("/el/"))).unwrap_or(all.len());
    let per_pool = POOL_TOPICS.iter().flat_map(|(suffix, schema, what)| {
        pools.iter().map(move |r| Topic {
            name: leak(format!("/pool/{r}/{suffix}")),
            what: leak(format!("the {r} pool's {what}")),
            default: true,
            schema: *schema,
        })
    });
    all.splice(at..at, per_pool.collect::<Vec<_>>());
    Box::leak(all.into_boxed_slice())
}

/// The topics `patterns` choose of `all` (all default topics when empty); an unknown name is an
/// error.
pub fn choose(all: &'static [Topic], patterns: &[String]) -> anyhow::Result<Vec<&'static Topic>> {
    if patterns.is_empty() {
        return Ok(all.iter().filter(|t| t.default).collect());
    }
    let mut out: Vec<&'static Topic> = Vec::new();
    for p in patterns.iter().map(|p| p.trim()).filter(|p| !p.is_empty()) {
        let found: Vec<&'static Topic> = match p.strip_suffix('*') {
            Some(prefix) => (all.iter())
                .filter(|t| t.name.starts_with(prefix))
                .collect(),
            None => all.iter().filter(|t| t.name == p).collect(),
        };
        if found.is_empty() {
            bail!(
                "no topic `{p}`; the topics are: {}",
                all.iter().map(|t| t.name).collect::<Vec<_>>().join(", ")
            );
        }
        for t in found {
            if !out.iter().any(|o| o.name == t.name) {
                out.push(t);
            }
        }
    }
    Ok(out)
}

/// One channel's share of a recording.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct ChannelCount {
    pub topic: String,
    pub schema: String,
    pub messages: u64,
}

/// What a recording holds, as the recorder prints it at the end.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct RecordSummary {
    pub file: String,
    pub bytes: u64,
    pub messages: u64,
    pub channels: Vec<ChannelCount>,
    /// Robot time of the first and last message [s].
    pub from_s: f64,
    pub to_s: f64,
    /// The recorder's own CPU time (user + system) and wall time [s].
    pub cpu_s: f64,
    pub wall_s: f64,
    /// Samples whose bytes meant nothing or that could not be encoded, dropped.
    pub dropped: u64,
}

impl RecordSummary {
    /// The summary as a table a person reads.
    pub fn table(&self) -> String {
        let mut out = format!(
            "{}: {} messages, {} bytes, robot time {:.1}–{:.1} s; recorder CPU {:.2} s in {:.1} s\n",
            self.file, self.messages, self.bytes, self.from_s, self.to_s, self.cpu_s, self.wall_s
        );
        for c in &self.channels {
            out.push_str(&format!(
                "  {:<22} {:<26} {:>8}\n",
                c.topic, c.schema, c.messages
            ));
        }
        out
    }
}

/// The MCAP writer and the channels of the chosen topics.
struct Sink<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    /// Topic → (channel id, schema name, messages, sequence).
    channels: BTreeMap<&'static str, (u16, String, u64)>,
    sequence: u32,
    first: Option<u64>,
    last: u64,
    dropped: u64,
}

impl<W: Write + Seek> Sink<W> {
    fn new(w: W, topics: &[&'static Topic]) -> anyhow::Result<Self> {
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library(concat!(
                "actionpool apctl record ",
                env!("CARGO_PKG_VERSION")
            ));
        let mut mcap = options.create(w).context("starting the MCAP file")?;
        let mut channels = BTreeMap::new();
        for t in topics {
            let (name, schema) = (t.schema)();
            let schema_id = mcap.add_schema(&name, "jsonschema", &schema)?;
            let id = mcap.add_channel(schema_id, t.name, "json", &BTreeMap::new())?;
            channels.insert(t.name, (id, name, 0));
        }
        Ok(Self {
            mcap,
            channels,
            sequence: 0,
            first: None,
            last: 0,
            dropped: 0,
        })
    }

    fn wants(&self, topic: &str) -> bool {
        self.channels.contains_key(topic)
    }

    /// Writes `value` on `topic` at robot time `t` (nanoseconds); a topic not chosen is skipped.
    fn put(&mut self, topic: &str, t: u64, data: &[u8]) -> anyhow::Result<()> {
        let Some((id, _, n)) = self.channels.get_mut(topic) else {
            return Ok(());
        };
        *n += 1;
        self.sequence = self.sequence.wrapping_add(1);
        self.mcap.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: *id,
                sequence: self.sequence,
                log_time: t,
                publish_time: t,
            },
            data,
        )?;
        self.first = Some(self.first.map_or(t, |f| f.min(t)));
        self.last = self.last.max(t);
        Ok(())
    }
}

/// The last of each pool's listings, for what changed since.
#[derive(Debug, Default)]
struct PoolMemory {
    life: u64,
    seq: Option<u64>,
    listing: Option<PoolListing>,
    /// Robot time of the latest selection recorded [s].
    last_selection: f64,
}

/// What changed between two listings of a pool, as events.
pub fn pool_events(pool: &str, old: Option<&PoolListing>, new: &PoolListing) -> Vec<PoolEventMsg> {
    use ipc_types::listing::{ActionRow, TaskRow};
    let ev = |event: &str, task: u64, action: u64, name: &str, detail: String| PoolEventMsg {
        pool: pool.into(),
        event: event.into(),
        task,
        action,
        name: name.into(),
        detail,
    };
    let task_ev =
        |event: &str, t: &TaskRow| ev(event, t.id, 0, &t.name, format!("priority {}", t.priority));
    let action_ev = |event: &str, a: &ActionRow| ev(event, a.task, a.id, &a.name, a.file.clone());
    let mut out = Vec::new();
    let Some(old) = old else {
        out.extend(new.tasks.iter().map(|t| task_ev("task present", t)));
        out.extend(new.actions.iter().map(|a| action_ev("action present", a)));
        return out;
    };
    let old_tasks: BTreeMap<u64, &TaskRow> = old.tasks.iter().map(|t| (t.id, t)).collect();
    let new_tasks: BTreeSet<u64> = new.tasks.iter().map(|t| t.id).collect();
    let old_actions: BTreeMap<u64, &ActionRow> = old.actions.iter().map(|a| (a.id, a)).collect();
    let new_actions: BTreeSet<u64> = new.actions.iter().map(|a| a.id).collect();
    for t in new.tasks.iter().filter(|t| !old_tasks.contains_key(&t.id)) {
        out.push(task_ev("task added", t));
    }
    for a in &new.actions {
        let was_running = match old_actions.get(&a.id) {
            None => {
                out.push(action_ev("action added", a));
                // Added and chosen in the same wake-up: it started too.
                false
            }
            Some(was) => was.running.is_some(),
        };
        if !was_running && a.running.is_some() {
            out.push(action_ev("action started", a));
        }
    }
    for a in old_actions
        .values()
        .filter(|a| !new_actions.contains(&a.id))
    {
        let event = if a.running.is_some() {
            "action ended"
        } else {
            "action removed"
        };
        out.push(action_ev(event, a));
    }
    for (id, t) in old_tasks.iter().filter(|(id, _)| !new_tasks.contains(id)) {
        let ended = new.ended.iter().rev().find(|e| e.task == *id);
        let (event, detail) = match ended {
            Some(e) if e.outcome == "completed" => {
                ("task completed", format!("{} failed", e.failed))
            }
            _ => ("task removed", String::new()),
        };
        out.push(ev(event, *id, 0, &t.name, detail));
    }
    out
}

/// Every port the chosen topics need, and the recording's memory of what it saw.
struct Recorder {
    clock: Receiver<SimClock>,
    base: Option<Receiver<BaseState>>,
    ptu: Option<Receiver<PtuState>>,
    arm: Option<Receiver<ArmState>>,
    truth: Option<Receiver<SimTruth>>,
    laser: Option<Receiver<LaserScan>>,
    image: Option<SliceReceiver<ImageHeader>>,
    camera: Option<SliceReceiver<ImageHeader>>,
    scene: Option<SliceReceiver<WmSnapshotHeader, WmObject>>,
    statuses: Vec<(Resource, Receiver<PoolStatus>)>,
    listings: Vec<(Resource, SliceReceiver<PoolListingHeader>)>,
    el_events: Option<Receiver<ElEvent>>,
    el_listing: Option<SliceReceiver<PoolListingHeader>>,
    speech: Option<Receiver<Utterance>>,
}

/// What the recorder remembers between wake-ups.
#[derive(Debug)]
struct Seen {
    /// Robot time as the clock last said [ns].
    now: u64,
    camera_height: f64,
    pools: BTreeMap<Resource, PoolMemory>,
    status_seq: BTreeMap<Resource, (u64, u64)>,
    scene_seq: Option<(u64, u64)>,
    scene_ids: BTreeSet<u64>,
    el_seq: Option<(u64, u64)>,
}

impl Default for Seen {
    fn default() -> Self {
        Self {
            now: 0,
            camera_height: 1.2,
            pools: BTreeMap::new(),
            status_seq: BTreeMap::new(),
            scene_seq: None,
            scene_ids: BTreeSet::new(),
            el_seq: None,
        }
    }
}

impl Seen {
    /// A sample's robot time: its own stamp, or the clock's when it has none.
    fn at(&self, s: Stamp) -> u64 {
        if s.nanos > 0 { s.nanos } else { self.now }
    }
}

impl Recorder {
    fn open(robot: &Robot, want: impl Fn(&str) -> bool) -> anyhow::Result<Self> {
        let n = &robot.names;
        let node = &robot.node;
        let reach = |what: &str, e: runtime::channel::ChannelError| {
            anyhow::anyhow!("{}: {e}", robot.not_running(what))
        };
        let opt =
            |on: bool, name: String| -> anyhow::Result<Option<String>> { Ok(on.then_some(name)) };
        macro_rules! open {
            ($kind:ident, $on:expr, $name:expr) => {
                match opt($on, $name)? {
                    Some(name) => Some($kind::open(node, &name).map_err(|e| reach(&name, e))?),
                    None => None,
                }
            };
        }
        let pool_topics = |r: Resource| {
            ["listing", "selection", "events"]
                .iter()
                .any(|k| want(&format!("/pool/{}/{k}", r.as_str())))
        };
        Ok(Self {
            clock: Receiver::open(node, &n.clock()).map_err(|e| reach("the robot's clock", e))?,
            base: open!(Receiver, want("/tf") || want("/base/pose"), n.base_state()),
            ptu: open!(Receiver, want("/tf"), n.ptu_state()),
            arm: open!(
                Receiver,
                want("/tf")
                    && (robot.target.resources.as_ref())
                        .is_some_and(|t| t.of_kind(HalKind::Arm).is_some()),
                n.arm_state()
            ),
            truth: open!(Receiver, want("/truth/pose"), n.truth()),
            laser: open!(Receiver, want("/laser"), n.laser()),
            image: open!(
                SliceReceiver,
                want("/ptu/image") || want("/tf"),
                n.ptu_image()
            ),
            camera: open!(SliceReceiver, want("/camera"), n.camera()),
            scene: open!(SliceReceiver, want("/world/scene"), n.wm_snapshot()),
            statuses: (robot.pools().into_iter())
                .filter(|r| want(&format!("/pool/{}/status", r.as_str())))
                .map(|r| {
                    let name = n.pool_status(r);
                    Ok((r, Receiver::open(node, &name).map_err(|e| reach(&name, e))?))
                })
                .collect::<anyhow::Result<_>>()?,
            listings: (robot.pools().into_iter())
                .filter(|r| pool_topics(*r))
                .map(|r| {
                    let name = n.pool_listing(r);
                    Ok((
                        r,
                        SliceReceiver::open(node, &name).map_err(|e| reach(&name, e))?,
                    ))
                })
                .collect::<anyhow::Result<_>>()?,
            el_events: open!(Receiver, want("/el/events"), n.el_event()),
            el_listing: open!(SliceReceiver, want("/el/listing"), n.el_listing()),
            speech: open!(Receiver, want("/speech"), n.speech()),
        })
    }

    /// Every listener the WaitSet wakes on.
    fn listeners(&self) -> Vec<&iceoryx2::port::listener::Listener<Ipc>> {
        let mut out = vec![self.clock.listener()];
        macro_rules! add {
            ($($f:ident),*) => { $( if let Some(r) = &self.$f { out.push(r.listener()); } )* };
        }
        add!(
            base, ptu, arm, truth, laser, image, camera, scene, el_events, el_listing, speech
        );
        out.extend(self.statuses.iter().map(|(_, r)| r.listener()));
        out.extend(self.listings.iter().map(|(_, r)| r.listener()));
        out
    }

    /// Takes every sample that came and writes it.
    fn drain<W: Write + Seek>(&self, seen: &mut Seen, sink: &mut Sink<W>) -> anyhow::Result<()> {
        let mut now = seen.now;
        self.clock.drain(|c| now = now.max(c.now.nanos))?;
        seen.now = now;
        let mut o = Out {
            wanted: sink.channels.keys().copied().collect(),
            out: Vec::new(),
            unencoded: 0,
        };
        self.drain_robot(seen, &mut o)?;
        self.drain_scene(seen, &mut o)?;
        self.drain_pools(seen, &mut o, &mut sink.dropped)?;
        self.drain_els(seen, &mut o, &mut sink.dropped)?;
        sink.dropped += o.unencoded;
        for (topic, t, v) in o.out {
            sink.put(topic, t, &v)?;
        }
        Ok(())
    }

    /// The robot's body: pictures, poses, the PTU's joints, the laser, the camera's frames.
    fn drain_robot(&self, seen: &mut Seen, o: &mut Out) -> anyhow::Result<()> {
        if let Some(rx) = &self.image {
            let mut height = seen.camera_height;
            let pictures = o.wanted.contains("/ptu/image");
            rx.drain(|h, px| {
                height = h.camera_height;
                if let Some(img) = pictures.then(|| CompressedImage::png(h, px)).flatten() {
                    o.put("/ptu/image", seen.at(h.stamp), &img);
                }
            })?;
            seen.camera_height = height;
        }
        if let Some(rx) = &self.base {
            rx.drain(|s| {
                let t = seen.at(s.stamp);
                o.put("/tf", t, &FrameTransform::base(s));
                o.put("/base/pose", t, &PoseInFrame::world(s.stamp, s.pose.pose));
            })?;
        }
        if let Some(rx) = &self.ptu {
            rx.drain(|s| {
                o.put(
                    "/tf",
                    seen.at(s.stamp),
                    &FrameTransform::ptu(s, seen.camera_height),
                );
            })?;
        }
        if let Some(rx) = &self.arm {
            rx.drain(|s| o.put("/tf", seen.at(s.stamp), &FrameTransform::arm(s)))?;
        }
        if let Some(rx) = &self.truth {
            rx.drain(|s| {
                o.put(
                    "/truth/pose",
                    seen.at(s.stamp),
                    &PoseInFrame::world(s.stamp, s.robot),
                )
            })?;
        }
        if let Some(rx) = &self.laser {
            rx.drain(|s| o.put("/laser", seen.at(s.stamp), &messages::LaserScan::of(s)))?;
        }
        if let Some(rx) = &self.camera {
            rx.drain(|h, px| {
                if let Some(img) = CompressedImage::png(h, px) {
                    o.put("/camera", seen.at(h.stamp), &img);
                }
            })?;
        }
        Ok(())
    }

    /// The world model's objects as a scene, with the deletions of those gone.
    fn drain_scene(&self, seen: &mut Seen, o: &mut Out) -> anyhow::Result<()> {
        if let Some(rx) = &self.scene {
            let (last, ids) = (&mut seen.scene_seq, &mut seen.scene_ids);
            let now = seen.now;
            rx.drain(|h, objects| {
                if *last == Some((h.life, h.seq)) {
                    return;
                }
                *last = Some((h.life, h.seq));
                let t = if h.stamp.nanos > 0 {
                    h.stamp.nanos
                } else {
                    now
                };
                let mut update = SceneUpdate::default();
                let mut seen = BTreeSet::new();
                for o in objects {
                    if let Some(e) = entity(o, h.stamp) {
                        seen.insert(o.id);
                        update.entities.push(e);
                    }
                }
                for gone in ids.difference(&seen) {
                    update.deletions.push(SceneEntityDeletion {
                        timestamp: Time::of(h.stamp),
                        kind: 0,
                        id: format!("wm/{gone}"),
                    });
                }
                *ids = seen;
                o.put("/world/scene", t, &update);
            })?;
        }
        Ok(())
    }

    /// Each pool's status, and its listing with the events and selections derived from it;
    /// listings that do not decode counted in `dropped_total`.
    fn drain_pools(
        &self,
        seen: &mut Seen,
        o: &mut Out,
        dropped_total: &mut u64,
    ) -> anyhow::Result<()> {
        for (r, rx) in &self.statuses {
            let last = seen.status_seq.entry(*r).or_default();
            let (now, topic) = (seen.now, pool_topic(&o.wanted, *r, "status"));
            rx.drain(|s| {
                if *last == (s.life, s.seq) {
                    return;
                }
                *last = (s.life, s.seq);
                let t = if s.stamp.nanos > 0 {
                    s.stamp.nanos
                } else {
                    now
                };
                o.put(topic, t, &PoolStatusMsg::of(*r, s));
            })?;
        }
        for (r, rx) in &self.listings {
            let memory = seen.pools.entry(*r).or_default();
            let now = seen.now;
            let topics = ["listing", "selection", "events"].map(|k| pool_topic(&o.wanted, *r, k));
            let mut dropped = 0;
            rx.drain(|h, body| {
                if memory.seq == Some(h.seq) && memory.life == h.life {
                    return;
                }
                let Ok(listing) = ipc_types::codec::decode::<PoolListing>(body) else {
                    dropped += 1;
                    return;
                };
                let t = if h.stamp.nanos > 0 {
                    h.stamp.nanos
                } else {
                    now
                };
                let pool = r.as_str();
                if memory.seq.is_some() && memory.life != h.life {
                    o.put(
                        topics[2],
                        t,
                        &PoolEventMsg {
                            pool: pool.into(),
                            event: "pool restarted".into(),
                            detail: format!("life {:x}", h.life),
                            ..Default::default()
                        },
                    );
                }
                for e in pool_events(pool, memory.listing.as_ref(), &listing) {
                    o.put(topics[2], t, &e);
                }
                for x in listing
                    .explanations
                    .iter()
                    .filter(|x| x.at_s > memory.last_selection)
                {
                    let at = (x.at_s * 1e9) as u64;
                    o.put(
                        topics[1],
                        at.max(1),
                        &SelectionMsg {
                            pool: pool.into(),
                            explanation: x.clone(),
                        },
                    );
                }
                if let Some(x) = listing.explanations.last() {
                    memory.last_selection = memory.last_selection.max(x.at_s);
                }
                o.put(topics[0], t, &listing);
                memory.seq = Some(h.seq);
                memory.life = h.life;
                memory.listing = Some(listing);
            })?;
            *dropped_total += dropped;
        }
        Ok(())
    }

    /// The ELs' events and listing, and what the robot said.
    fn drain_els(
        &self,
        seen: &mut Seen,
        o: &mut Out,
        dropped_total: &mut u64,
    ) -> anyhow::Result<()> {
        if let Some(rx) = &self.el_events {
            rx.drain(|e| o.put("/el/events", seen.at(e.stamp), &ElEventMsg::of(e)))?;
        }
        if let Some(rx) = &self.el_listing {
            let last = &mut seen.el_seq;
            let now = seen.now;
            let mut dropped = 0;
            rx.drain(|h, body| {
                if *last == Some((h.life, h.seq)) {
                    return;
                }
                *last = Some((h.life, h.seq));
                match ipc_types::codec::decode::<ElListing>(body) {
                    Ok(l) => o.put(
                        "/el/listing",
                        if h.stamp.nanos > 0 {
                            h.stamp.nanos
                        } else {
                            now
                        },
                        &l,
                    ),
                    Err(_) => dropped += 1,
                }
            })?;
            *dropped_total += dropped;
        }
        if let Some(rx) = &self.speech {
            rx.drain(|u| o.put("/speech", seen.at(u.stamp), &UtteranceMsg::of(u)))?;
        }
        Ok(())
    }
}

/// The messages of one wake-up, for the topics the recording holds.
struct Out {
    wanted: BTreeSet<&'static str>,
    out: Vec<(&'static str, u64, Vec<u8>)>,
    /// Messages that did not become JSON.
    unencoded: u64,
}

impl Out {
    fn put(&mut self, topic: &'static str, t: u64, v: &dyn erased::Json) {
        if !self.wanted.contains(topic) {
            return;
        }
        match v.json() {
            Some(v) => self.out.push((topic, t, v)),
            None => self.unencoded += 1,
        }
    }
}

/// A value that becomes JSON (so that one closure takes every message type).
mod erased {
    pub trait Json {
        fn json(&self) -> Option<Vec<u8>>;
    }
    impl<T: serde::Serialize> Json for T {
        fn json(&self) -> Option<Vec<u8>> {
            serde_json::to_vec(self).ok()
        }
    }
}

/// The chosen topic `/pool/<r>/<suffix>` as the sink names it; `""` (written nowhere) when it
/// is not chosen.
fn pool_topic(wanted: &BTreeSet<&'static str>, r: Resource, suffix: &str) -> &'static str {
    (wanted.get(format!("/pool/{r}/{suffix}").as_str()))
        .copied()
        .unwrap_or("")
}

/// This process's CPU time so far, user and system [s].
fn cpu_seconds() -> f64 {
    let usage = nix::sys::resource::getrusage(nix::sys::resource::UsageWho::RUSAGE_SELF);
    usage.map_or(0.0, |u| {
        let t = |v: nix::sys::time::TimeVal| v.tv_sec() as f64 + v.tv_usec() as f64 * 1e-6;
        t(u.user_time()) + t(u.system_time())
    })
}

/// How often the open chunk is written out.
const FLUSH: Duration = Duration::from_secs(1);

/// Records until SIGINT, SIGTERM or `--seconds`; the summary of what was written.
pub fn record(args: &RobotArgs, a: &Args) -> anyhow::Result<RecordSummary> {
    runtime::catch_stop_signals();
    let robot = Robot::connect(args)?;
    let topics = choose(topics(&robot.pools()), &a.topics)?;
    let started = Instant::now();
    let cpu0 = cpu_seconds();
    let file =
        std::fs::File::create(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mut sink = Sink::new(BufWriter::new(file), &topics)?;
    let recorder = Recorder::open(&robot, |t| sink.wants(t))?;
    let mut seen = Seen::default();
    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let mut guards = Vec::new();
    for l in recorder.listeners() {
        guards.push(waitset.attach_notification(l)?);
    }
    let tick = waitset.attach_interval(FLUSH)?;
    let end = a
        .seconds
        .map(|s| started + Duration::from_secs_f64(s.max(0.0)));
    let mut flushed = Instant::now();
    let result = runtime::serve_until(&waitset, |woke| {
        recorder.drain(&mut seen, &mut sink)?;
        if woke.by(&tick) || flushed.elapsed() >= FLUSH {
            sink.mcap.flush()?;
            flushed = Instant::now();
            if a.parent.is_some_and(|p| !alive(p)) {
                return Ok(std::ops::ControlFlow::Break(()));
            }
        }
        Ok(match end {
            Some(end) if Instant::now() >= end => std::ops::ControlFlow::Break(()),
            Some(end) => std::ops::ControlFlow::Continue(end - Instant::now()),
            None => std::ops::ControlFlow::Continue(Duration::MAX),
        })
    });
    drop(tick);
    drop(guards);
    // What came last, then the summary and index.
    let drained = recorder.drain(&mut seen, &mut sink);
    sink.mcap.finish().context("finishing the MCAP file")?;
    result?;
    drained?;
    let bytes = std::fs::metadata(&a.out).map_or(0, |m| m.len());
    Ok(RecordSummary {
        file: a.out.display().to_string(),
        bytes,
        messages: sink.channels.values().map(|c| c.2).sum(),
        channels: topics
            .iter()
            .map(|t| {
                let (_, schema, n) = &sink.channels[t.name];
                ChannelCount {
                    topic: t.name.into(),
                    schema: schema.clone(),
                    messages: *n,
                }
            })
            .collect(),
        from_s: sink.first.unwrap_or(0) as f64 * 1e-9,
        to_s: sink.last as f64 * 1e-9,
        cpu_s: cpu_seconds() - cpu0,
        wall_s: started.elapsed().as_secs_f64(),
        dropped: sink.dropped,
    })
}

/// `apctl record`.
pub fn run(args: &RobotArgs, a: &Args) -> anyhow::Result<()> {
    if a.list {
        let mut text = String::new();
        let pools =
            (args.target()?.resources).map_or_else(|| Resources::default().names(), |t| t.names());
        for t in topics(&pools) {
            let (schema, _) = (t.schema)();
            let mark = if t.default { "" } else { " (not by default)" };
            text.push_str(&format!("{:<22} {:<26} {}{mark}\n", t.name, schema, t.what));
        }
        let _ = std::io::stdout().write_all(text.as_bytes());
        return Ok(());
    }
    let summary = record(args, a)?;
    let text = if a.json {
        serde_json::to_string(&summary)? + "\n"
    } else {
        summary.table()
    };
    // The file is finished either way: a reader gone (a killed experiment) is no error.
    let _ = std::io::stdout().write_all(text.as_bytes());
    Ok(())
}

/// Where a run's recording is written in its directory.
pub fn run_file(dir: &Path) -> PathBuf {
    dir.join("run.mcap")
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::listing::{ActionRow, EndedRow, TaskRow};

    #[test]
    fn topics_are_chosen_by_name_or_prefix_and_an_unknown_one_is_refused() {
        let two = topics(&ipc_types::resources::Resources::default().names());
        let all = choose(two, &[]).expect("defaults");
        assert!(all.iter().all(|t| t.name != "/camera"));
        let pools = choose(two, &["/pool/*".into(), "/speech".into()]).expect("known");
        assert_eq!(pools.len(), 9);
        assert_eq!(pools[0].name, "/pool/base/status");
        assert_eq!(pools[1].what, "the ptu pool's status");
        let three = ["base", "ptu", "arm"].map(Resource::named);
        let arm = choose(topics(&three), &["/pool/arm/*".into()]).expect("known");
        let names: Vec<&str> = arm.iter().map(|t| t.name).collect();
        assert_eq!(
            names,
            [
                "/pool/arm/status",
                "/pool/arm/listing",
                "/pool/arm/selection",
                "/pool/arm/events"
            ]
        );
        let e = choose(two, &["/nope".into()]).expect_err("unknown");
        assert!(e.to_string().contains("no topic `/nope`"), "{e}");
    }

    #[test]
    fn a_listing_after_another_says_what_was_added_started_ended_and_removed() {
        let task = |id| TaskRow {
            id,
            name: format!("T{id}"),
            ..Default::default()
        };
        let action = |id, task, running: bool| ActionRow {
            id,
            task,
            name: format!("A{id}"),
            running: running.then(|| "Plan".to_string()),
            ..Default::default()
        };
        let old = PoolListing {
            tasks: vec![task(1), task(2)],
            actions: vec![action(10, 1, false), action(20, 2, true)],
            ..Default::default()
        };
        let new = PoolListing {
            tasks: vec![task(1), task(3)],
            actions: vec![
                action(10, 1, true),
                action(30, 3, false),
                action(40, 3, true),
            ],
            ended: vec![EndedRow {
                task: 2,
                outcome: "completed".into(),
                failed: 0,
            }],
            ..Default::default()
        };
        let events: Vec<(String, u64, u64)> = pool_events("base", Some(&old), &new)
            .into_iter()
            .map(|e| (e.event, e.task, e.action))
            .collect();
        assert_eq!(
            events,
            [
                ("task added".to_string(), 3, 0),
                ("action started".to_string(), 1, 10),
                ("action added".to_string(), 3, 30),
                ("action added".to_string(), 3, 40),
                ("action started".to_string(), 3, 40),
                ("action ended".to_string(), 2, 20),
                ("task completed".to_string(), 2, 0),
            ]
        );
    }
}

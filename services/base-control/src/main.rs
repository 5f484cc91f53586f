//! `base-control --world FILE --model rolloottori|mary`: the base HAL as a process (thesis
//! §6.2.3). One WaitSet: commands and cost requests wake it at once; a fixed-rate interval runs
//! the control loop, which reads the latest odometry and scan, sends one velocity to the drive
//! and publishes the base's state.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::bail;
use base_control::control::{
    Command, ControlConfig, Controller, Cost, GoalStatus as Status, Mode, Twist,
};
use base_control::driver::{BaseDriver, Sensed};
use base_control::localize::{LocalizeConfig, Localizer, WallMap};
use clap::Parser;
use iceoryx2::prelude::*;
use ipc_types::base::{
    BaseCommand, BaseCommandKind, BaseMode, BaseState, CostEstimate, CostReplyHeader,
    CostRequestHeader, CostTarget, GoalStatus,
};
use ipc_types::channel::{Ipc, Polled, Receiver, Sender, SlicePolled, SliceReceiver, SliceSender};
use ipc_types::shell::{self, Endpoint};
use ipc_types::sim::{BodyState, DriveCommand, LaserScan, SimClock};
use ipc_types::world::{WmObject, WmObservation, WmSnapshotHeader};
use ipc_types::{Message, Pose2, PoseWithCovariance, Resource, Stamp, Twist2};
use robot::world::{self, World};

#[derive(Debug, Parser)]
#[command(name = "base-control", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// The map: walls and roadmap (a world file; only those two parts are read).
    #[arg(long)]
    world: PathBuf,
    /// rolloottori (differential drive) or mary (omni-directional).
    #[arg(long, default_value = "rolloottori")]
    model: String,
    /// Robot-clock seconds per wall-clock second (as the simulator runs).
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// Arm on start, and again after every restart.
    #[arg(long)]
    auto_arm: bool,
    /// Deadman deadline [s wall time].
    #[arg(long, default_value_t = 1.5)]
    deadman: f64,
    /// The gap the base keeps between its edge and a person's body [m] (the speed guard,
    /// src/guard.rs; people as the leg detector reports them).
    #[arg(long, default_value_t = base_control::control::DEFAULT_PEOPLE_CLEARANCE)]
    people_clearance: f64,
    /// Believe odometry as it is: no correction by the laser against the wall map
    /// (src/localize.rs).
    #[arg(long)]
    no_localize: bool,
}

fn main() -> ExitCode {
    ipc_types::log::init("base-control");
    shell::exit("base-control", run(Args::parse()))
}

/// The simulator as the base's hardware: odometry, laser and clock in, velocity out.
struct SimDriver {
    life: u64,
    body: Polled<BodyState>,
    laser: Polled<LaserScan>,
    clock: Polled<SimClock>,
    drive: Sender<DriveCommand>,
    seq: u64,
    last: Sensed,
}

impl BaseDriver for SimDriver {
    fn sense(&mut self, c: &mut Controller) -> anyhow::Result<Sensed> {
        let mut body = None;
        self.body.drain(|b| body = Some(*b))?;
        if let Some(b) = body {
            let p = b.odometry.pose;
            c.set_pose([p.x, p.y, p.theta]);
            self.last.velocity = Twist {
                vx: b.velocity.vx,
                vy: b.velocity.vy,
                w: b.velocity.omega,
            };
            self.last.bumper = b.bumper.known();
        }
        let mut scanned_at = None;
        self.laser.drain(|s| {
            c.set_scan(
                f64::from(s.angle_min),
                f64::from(s.angle_increment),
                f64::from(s.range_max),
                &s.ranges,
            );
            let p = s.sensor_pose.pose;
            scanned_at = Some([p.x, p.y, p.theta]);
        })?;
        if let Some(at) = scanned_at {
            c.localize(at);
        }
        self.clock
            .drain(|t| self.last.now = Some(t.now.as_secs_f64()))?;
        Ok(self.last)
    }

    fn drive(&mut self, now: f64, v: Twist) -> anyhow::Result<()> {
        self.seq += 1;
        self.drive.send(DriveCommand {
            life: self.life,
            stamp: Stamp::from_secs_f64(now),
            seq: self.seq,
            velocity: Twist2 {
                vx: v.vx,
                vy: v.vy,
                omega: v.w,
            },
        })?;
        Ok(())
    }
}

/// A human observation (the leg detector's), given to the speed guard: believed while its
/// likelihood is above 0; said with 0, forgotten.
fn see_person(ctl: &mut Controller, o: &WmObservation) {
    if o.kind.as_str() != "human" {
        return;
    }
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    o.name.as_str().hash(&mut h);
    ctl.see_person(
        (o.life, h.finish()),
        [o.place[0], o.place[1]],
        [o.speed[0], o.speed[1]],
        o.stamp.as_secs_f64(),
        o.existence > 0.0,
    );
}

/// World-model objects' positions, by id (for goals and costs given as objects): the mean of each
/// place's whole belief, and the variance of that belief [m², x and y together] (§5.4: a
/// Gaussian and a uniform part; "somewhere in this room" is the room's middle, give or take).
struct Objects {
    snapshot: SlicePolled<WmSnapshotHeader, WmObject>,
    at: Vec<(u64, [f64; 2], f64)>,
    /// A snapshot came: until then an object's absence proves nothing (a restarted base-control
    /// has not heard from the world model yet), so what names an object waits.
    known: bool,
}

impl Objects {
    fn refresh(&mut self) -> anyhow::Result<()> {
        let (at, known) = (&mut self.at, &mut self.known);
        self.snapshot.drain(|_, objects| {
            *known = true;
            at.clear();
            at.extend(objects.iter().map(|o| {
                let (mean, var) = o.place_xy();
                let spread = if o.uniform_weight() > 0.0 {
                    var[0] + var[1]
                } else {
                    0.0
                };
                (o.id, mean, spread)
            }));
        })?;
        Ok(())
    }

    fn get(&self, id: u64) -> Option<[f64; 2]> {
        self.at.iter().find(|(i, ..)| *i == id).map(|(_, p, _)| *p)
    }

    /// The variance of the object's place that a uniform part adds [m²] (0 for a Gaussian
    /// belief: its own small variance is the HAL's to absorb, as before).
    fn spread(&self, id: u64) -> f64 {
        self.at
            .iter()
            .find(|(i, ..)| *i == id)
            .map_or(0.0, |(_, _, v)| *v)
    }
}

fn run(a: Args) -> anyhow::Result<()> {
    ipc_types::shell::catch_stop_signals();
    let mut config = match a.model.as_str() {
        "rolloottori" => ControlConfig::rolloottori(),
        "mary" => ControlConfig::mary(),
        other => bail!("`{other}` is no base model (rolloottori, mary)"),
    };
    if a.time_scale.is_nan() || a.time_scale <= 0.0 {
        bail!("--time-scale must be positive");
    }
    config.auto_arm = a.auto_arm;
    config.deadman_s = a.deadman;
    if !(0.0..=2.0).contains(&a.people_clearance) {
        bail!(
            "--people-clearance must be from 0 to 2 m, not {}",
            a.people_clearance
        );
    }
    config.guard.people_clearance = a.people_clearance;
    let world = World::load(&world::resolve(&a.world))?;
    let planner = base_control::planner(&world, config.avoid.very_very_close)?;
    let started = Instant::now();
    let wall = || started.elapsed().as_secs_f64();
    let cost_speed = config.cost_speed.max(1e-3);
    let mut ctl = Controller::new(config, planner, ipc_types::sim::LASER_BEAMS, wall());
    if !a.no_localize {
        let map = WallMap::new(world.wall_lines());
        ctl = ctl.with_localizer(Localizer::new(LocalizeConfig::default(), map));
    }
    ctl.set_pose(world.start);

    let (node, names) = a.endpoint.open("base-control")?;
    let life = conversation::Life::random();
    let commands: Receiver<BaseCommand> = Receiver::open(&node, &names.base_command())?;
    let cost_requests: SliceReceiver<CostRequestHeader, CostTarget> =
        SliceReceiver::open(&node, &names.cost_request(Resource::Base))?;
    let cost_replies: SliceSender<CostReplyHeader, CostEstimate> =
        SliceSender::open(&node, &names.cost_reply(Resource::Base), 1024)?;
    let state: Sender<BaseState> = Sender::open(&node, &names.base_state())?;
    let mut driver = SimDriver {
        life: life.get(),
        // Read at each tick, never waited on.
        body: Polled::latest(&node, &names.body())?,
        laser: Polled::open(&node, &names.laser())?,
        clock: Polled::latest(&node, &names.clock())?,
        drive: Sender::open(&node, &names.drive())?,
        seq: 0,
        last: Sensed::default(),
    };
    // People as the leg detector reports them, for the speed guard.
    let people: Polled<WmObservation> = Polled::open(&node, &names.wm_observation())?;
    let mut objects = Objects {
        snapshot: SlicePolled::latest(&node, &names.wm_snapshot())?,
        at: Vec::new(),
        known: false,
    };

    let period = ctl.config.period;
    let wall_period = period / a.time_scale;
    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let g_tick = waitset.attach_interval(Duration::from_secs_f64(wall_period))?;
    let g_commands = waitset.attach_notification(commands.listener())?;
    let g_costs = waitset.attach_notification(cost_requests.listener())?;
    let presence = shell::Presence::open(&node, &names, "base-control", life.get())?;
    presence.ready()?;
    tracing::info!(
        "{} drive, {} (period {period} s, ×{} real time, life {life})",
        a.model,
        if ctl.armed() { "armed" } else { "disarmed" },
        a.time_scale
    );

    let mut sensed = Sensed::default();
    let mut last_tick: Option<f64> = None;
    let mut jitter = Jitter::default();
    let mut last_published = (
        f64::NEG_INFINITY,
        BaseMode::Disarmed,
        GoalStatus::None,
        0u64,
    );
    let mut costs: Vec<Option<Cost>> = Vec::new();
    let mut estimates: Vec<CostEstimate> = Vec::new();
    let mut goal_message = Message::default();
    let mut targets: Vec<[f64; 2]> = Vec::new();
    // Commands and cost requests that name an object, waiting for the world model's first
    // snapshot (in order: a later command never overtakes an earlier one).
    let mut held: std::collections::VecDeque<BaseCommand> = Default::default();
    let mut held_costs: Vec<(CostRequestHeader, Vec<CostTarget>)> = Vec::new();

    shell::serve(&waitset, |id| {
        if id.has_event_from(&g_commands) || !held.is_empty() {
            sensed = driver.sense(&mut ctl)?;
            objects.refresh()?;
            commands.drain(|c| {
                if c.kind == BaseCommandKind::Heartbeat {
                    // Only feeds the deadman: never held.
                    ctl.command(Command::Heartbeat, wall());
                } else {
                    held.push_back(*c);
                }
            })?;
            while let Some(c) = held.front().copied() {
                if c.kind == BaseCommandKind::Goto && c.object != 0 && !objects.known {
                    break;
                }
                held.pop_front();
                match decode(&c, &objects) {
                    Some(cmd) => ctl.command(cmd, wall()),
                    None => ctl.refuse(
                        c.id,
                        format!("object {} is not in the world model", c.object),
                        wall(),
                    ),
                }
            }
        }
        if id.has_event_from(&g_costs) || !held_costs.is_empty() {
            sensed = driver.sense(&mut ctl)?;
            objects.refresh()?;
            let p = ctl.pose();
            let mut asked: Vec<(CostRequestHeader, Vec<CostTarget>)> =
                std::mem::take(&mut held_costs);
            cost_requests.drain(|h, t| asked.push((*h, t.to_vec())))?;
            for (h, t) in asked {
                if !objects.known && t.iter().any(|t| t.object != 0) {
                    held_costs.push((h, t));
                    continue;
                }
                targets.clear();
                targets.extend(t.iter().map(|t| {
                    if t.object != 0 {
                        objects.get(t.object).unwrap_or([f64::NAN; 2])
                    } else {
                        [t.target.x, t.target.y]
                    }
                }));
                ctl.costs([p[0], p[1]], &targets, &mut costs);
                estimates.clear();
                estimates.extend(
                    t.iter()
                        .zip(&costs)
                        .zip(&targets)
                        .map(|((t, c), xy)| match c {
                            Some(c) if xy[0].is_finite() => CostEstimate {
                                action_id: t.action_id,
                                mean_s: c.mean,
                                // Where the object may be beyond its mean, at the cost's speed.
                                variance_s2: c.variance
                                    + objects.spread(t.object) / cost_speed.powi(2),
                                reachable: true.into(),
                            },
                            _ => CostEstimate {
                                action_id: t.action_id,
                                reachable: false.into(),
                                ..Default::default()
                            },
                        }),
                );
                cost_replies.send(
                    CostReplyHeader {
                        life: life.get(),
                        id: h.id,
                        stamp: Stamp::from_secs_f64(sensed.now.unwrap_or_default()),
                    },
                    &estimates,
                )?;
            }
        }
        if id.has_event_from(&g_tick) {
            let w = wall();
            if let Some(t) = last_tick {
                jitter.add(w, ((w - t) - wall_period).abs());
            }
            last_tick = Some(w);
            sensed = driver.sense(&mut ctl)?;
            people.drain(|o| see_person(&mut ctl, o))?;
            let now = sensed.now.unwrap_or(w * a.time_scale);
            let v = ctl.tick(now, w);
            driver.drive(now, v)?;
            let stamp = Stamp::from_secs_f64(now);
            let mode = wire_mode(ctl.mode());
            let (goal_id, goal, status) = ctl.goal();
            let (goal_status, text) = wire_status(status);
            let sv = sensed.velocity;
            let moving = sv.vx.abs() + sv.vy.abs() + sv.w.abs() > 1e-4;
            let changed = (mode, goal_status, goal_id)
                != (last_published.1, last_published.2, last_published.3);
            // Publish while moving or on a change; at rest once a second is enough.
            if moving || changed || w - last_published.0 >= 1.0 {
                if changed {
                    goal_message = Message::new(text);
                    if goal_status == GoalStatus::Failed {
                        tracing::warn!("goal {goal_id} failed: {text}");
                    }
                }
                let p = ctl.pose();
                state.send(BaseState {
                    life: life.get(),
                    stamp,
                    pose: PoseWithCovariance {
                        pose: Pose2 {
                            x: p[0],
                            y: p[1],
                            theta: p[2],
                        },
                        covariance: [0.0; 9],
                    },
                    velocity: Twist2 {
                        vx: sv.vx,
                        vy: sv.vy,
                        omega: sv.w,
                    },
                    mode: mode.into(),
                    armed: ctl.armed().into(),
                    bumper: sensed.bumper.into(),
                    stress: ctl.stress() as f32,
                    goal_id,
                    goal: Pose2 {
                        x: goal[0],
                        y: goal[1],
                        theta: goal[2],
                    },
                    goal_status: goal_status.into(),
                    jitter_us: (jitter.worst(w) * 1e6) as f32,
                    message: goal_message,
                })?;
                last_published = (w, mode, goal_status, goal_id);
                presence.refresh();
            }
        }
        Ok(())
    })?;
    // Leave the base standing still.
    let _ = presence.stopping();
    driver.drive(0.0, Twist::default())?;
    if let Some(l) = ctl.localizer() {
        let (fitted, refused) = l.counts();
        tracing::info!("localized {fitted} scans against the wall map, {refused} not believed");
    }
    tracing::info!("stopped");
    Ok(())
}

/// The command for the controller; `None` for a goal object the world model does not know.
fn decode(c: &BaseCommand, objects: &Objects) -> Option<Command> {
    Some(match c.kind.known() {
        BaseCommandKind::Heartbeat => Command::Heartbeat,
        BaseCommandKind::Stop => Command::Stop,
        BaseCommandKind::Arm => Command::Arm,
        BaseCommandKind::Disarm => Command::Disarm,
        BaseCommandKind::Goto => {
            let (target, heading) = if c.object != 0 {
                let p = objects.get(c.object)?;
                ([p[0], p[1], 0.0], None)
            } else {
                let t = c.target;
                (
                    [t.x, t.y, t.theta],
                    (c.tolerance.theta >= 0.0).then_some(t.theta),
                )
            };
            Command::Goto {
                id: c.id,
                target,
                tolerance: c.tolerance.x.max(c.tolerance.y),
                heading,
            }
        }
    })
}

fn wire_mode(m: Mode) -> BaseMode {
    match m {
        Mode::Disarmed => BaseMode::Disarmed,
        Mode::Idle => BaseMode::Idle,
        Mode::Driving => BaseMode::Driving,
        Mode::Avoiding => BaseMode::Avoiding,
        Mode::Panic => BaseMode::Panic,
        Mode::Stopped => BaseMode::Stopped,
    }
}

fn wire_status(s: &Status) -> (GoalStatus, &str) {
    match s {
        Status::None => (GoalStatus::None, ""),
        Status::Active => (GoalStatus::Active, ""),
        Status::Reached => (GoalStatus::Reached, ""),
        Status::Failed(m) => (GoalStatus::Failed, m.as_str()),
    }
}

/// Worst deviation of the loop's period in the last second, from a ring of per-second maxima.
#[derive(Debug, Default)]
struct Jitter {
    second: f64,
    current: f64,
    previous: f64,
}

impl Jitter {
    fn add(&mut self, wall: f64, deviation: f64) {
        let s = wall.floor();
        if s != self.second {
            self.second = s;
            self.previous = self.current;
            self.current = 0.0;
        }
        self.current = self.current.max(deviation);
    }

    fn worst(&self, wall: f64) -> f64 {
        if wall.floor() == self.second {
            self.current.max(self.previous)
        } else {
            0.0
        }
    }
}

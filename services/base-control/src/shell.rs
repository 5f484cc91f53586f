//! base-control's shell. One WaitSet: commands and cost requests wake it at once; a fixed-rate
//! interval runs the control loop, which reads the latest odometry and scan, sends one velocity
//! to the drive and publishes the base's state.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use anyhow::bail;
use base_control::control::{ControlConfig, Controller, Cost, Twist};
use base_control::driver::{BaseDriver, Sensed};
use base_control::jitter::Jitter;
use base_control::localize::{LocalizeConfig, Localizer, WallMap};
use base_control::objects::Objects;
use base_control::wire::{self, Said};
use ipc_types::base::{
    BaseCommand, BaseCommandKind, BaseMode, BaseState, CostEstimate, CostReplyHeader,
    CostRequestHeader, CostTarget, GoalStatus,
};
use ipc_types::sim::{BodyState, DriveCommand, LaserScan, SimClock};
use ipc_types::world::{WmObject, WmObservation, WmSnapshotHeader};
use ipc_types::{Message, Stamp};
use runtime::channel::{Polled, Receiver, Sender, SlicePolled, SliceReceiver, SliceSender};
use runtime::{Context, Next, Service, Source, Woke};
use world_and_bodies::world::{self, World};

use crate::Args;

/// The controller the arguments ask for, at the world's start pose.
pub fn controller(a: &Args) -> anyhow::Result<Controller> {
    let mut config = match a.model.as_str() {
        "rolloottori" => ControlConfig::rolloottori(),
        "mary" => ControlConfig::mary(),
        other => bail!("`{other}` is no base model (rolloottori, mary)"),
    };
    if a.time_scale.is_nan() || a.time_scale <= 0.0 {
        bail!("--time-scale must be positive");
    }
    if !(0.0..=2.0).contains(&a.people_clearance) {
        let c = a.people_clearance;
        bail!("--people-clearance must be from 0 to 2 m, not {c}");
    }
    config.auto_arm = a.auto_arm;
    config.deadman_s = a.deadman;
    config.guard.people_clearance = a.people_clearance;
    let world = World::load(&world::resolve(&a.world))?;
    let planner = base_control::planner(&world, config.avoid.very_very_close)?;
    let mut ctl = Controller::new(config, planner, ipc_types::sim::LASER_BEAMS, 0.0);
    if !a.no_localize {
        let map = WallMap::new(world.wall_lines());
        ctl = ctl.with_localizer(Localizer::new(LocalizeConfig::default(), map));
    }
    ctl.set_pose(world.start);
    Ok(ctl)
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Key {
    Tick,
    Commands,
    Costs,
}

pub struct Ports {
    commands: Receiver<BaseCommand>,
    cost_requests: SliceReceiver<CostRequestHeader, CostTarget>,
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

pub struct BaseControl {
    ctl: Controller,
    driver: SimDriver,
    time_scale: f64,
    started: Instant,
    cost_replies: SliceSender<CostReplyHeader, CostEstimate>,
    state: Sender<BaseState>,
    /// People as the leg detector reports them, for the speed guard; the world model's objects.
    people: Polled<WmObservation>,
    snapshot: SlicePolled<WmSnapshotHeader, WmObject>,
    objects: Objects,
    sensed: Sensed,
    last_tick: Option<f64>,
    jitter: Jitter,
    /// The state last published: when (wall s), its mode, goal status and goal.
    published: (f64, BaseMode, GoalStatus, u64),
    goal_message: Message,
    /// Commands and cost requests that name an object, waiting for the world model's first
    /// snapshot (in order: a later command never overtakes an earlier one).
    held: VecDeque<BaseCommand>,
    held_costs: Vec<(CostRequestHeader, Vec<CostTarget>)>,
    costs: Vec<Option<Cost>>,
}

pub fn open(cx: &Context, ctl: Controller, a: &Args) -> anyhow::Result<(BaseControl, Ports)> {
    let (node, names) = (cx.node(), cx.names());
    let life = cx.life().get();
    let ports = Ports {
        commands: Receiver::open(node, &names.base_command())?,
        cost_requests: SliceReceiver::open(node, &names.cost_request(a.resource))?,
    };
    let driver = SimDriver {
        life,
        // Read at each tick, never waited on.
        body: Polled::latest(node, &names.body())?,
        laser: Polled::open(node, &names.laser())?,
        clock: Polled::latest(node, &names.clock())?,
        drive: Sender::open(node, &names.drive())?,
        seq: 0,
        last: Sensed::default(),
    };
    let armed = if ctl.armed() { "armed" } else { "disarmed" };
    let period = ctl.config.period;
    tracing::info!(
        "{} drive, {armed} (period {period} s, ×{} real time)",
        a.model,
        a.time_scale
    );
    let base = BaseControl {
        ctl,
        driver,
        time_scale: a.time_scale,
        started: Instant::now(),
        cost_replies: SliceSender::open(node, &names.cost_reply(a.resource), 1024)?,
        state: Sender::open(node, &names.base_state())?,
        people: Polled::open(node, &names.wm_observation())?,
        snapshot: SlicePolled::latest(node, &names.wm_snapshot())?,
        objects: Objects::default(),
        sensed: Sensed::default(),
        last_tick: None,
        jitter: Jitter::default(),
        published: (f64::NEG_INFINITY, BaseMode::Disarmed, GoalStatus::None, 0),
        goal_message: Message::default(),
        held: VecDeque::new(),
        held_costs: Vec::new(),
        costs: Vec::new(),
    };
    Ok((base, ports))
}

impl Service for BaseControl {
    type Key = Key;
    type Inputs = Ports;

    fn sources<'a>(&self, p: &'a Ports) -> Vec<(Key, Source<'a>)> {
        let period = self.ctl.config.period / self.time_scale;
        vec![
            (Key::Tick, Source::Every(Duration::from_secs_f64(period))),
            (Key::Commands, Source::Notified(p.commands.listener())),
            (Key::Costs, Source::Notified(p.cost_requests.listener())),
        ]
    }

    fn wake(&mut self, p: &Ports, woke: &Woke<'_, Key>, cx: &Context) -> anyhow::Result<Next> {
        if woke.by(Key::Commands) || !self.held.is_empty() {
            self.sense()?;
            self.on_commands(p)?;
        }
        if woke.by(Key::Costs) || !self.held_costs.is_empty() {
            self.sense()?;
            self.answer_costs(p, cx.life().get())?;
        }
        if woke.by(Key::Tick) {
            self.tick(cx.life().get())?;
        }
        Ok(Next::Wait)
    }

    /// Leaves the base standing still.
    fn stop(&mut self, _: &Ports, _: &Context) -> anyhow::Result<()> {
        self.driver.drive(0.0, Twist::default())?;
        if let Some(l) = self.ctl.localizer() {
            let (fitted, refused) = l.counts();
            tracing::info!("localized {fitted} scans against the wall map, {refused} not believed");
        }
        Ok(())
    }
}

impl BaseControl {
    fn wall(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// The drive's latest odometry, scan and clock, and the world model's objects.
    fn sense(&mut self) -> anyhow::Result<()> {
        self.sensed = self.driver.sense(&mut self.ctl)?;
        let objects = &mut self.objects;
        self.snapshot.drain(|_, o| objects.update(o))?;
        Ok(())
    }

    /// Heartbeats only feed the deadman; every other command is carried out in order, one that
    /// names an object once the world model's objects are known.
    fn on_commands(&mut self, p: &Ports) -> anyhow::Result<()> {
        let wall = self.wall();
        let (ctl, held) = (&mut self.ctl, &mut self.held);
        p.commands.drain(|c| match c.kind.known() {
            BaseCommandKind::Heartbeat => {
                ctl.command(base_control::control::Command::Heartbeat, wall)
            }
            _ => held.push_back(*c),
        })?;
        while let Some(c) = self.held.front().copied() {
            if c.kind == BaseCommandKind::Goto && c.object != 0 && !self.objects.known() {
                break;
            }
            self.held.pop_front();
            match wire::command(&c, &self.objects) {
                Ok(cmd) => self.ctl.command(cmd, wall),
                Err(e) => {
                    tracing::warn!("{e}");
                    self.ctl.refuse(c.id, e.to_string(), wall);
                }
            }
        }
        Ok(())
    }

    /// Every cost request, from where the base believes it is; one that names an object waits
    /// for the world model's first snapshot.
    fn answer_costs(&mut self, p: &Ports, life: u64) -> anyhow::Result<()> {
        let mut asked = std::mem::take(&mut self.held_costs);
        p.cost_requests.drain(|h, t| asked.push((*h, t.to_vec())))?;
        let from = self.ctl.pose();
        let speed = self.ctl.config.cost_speed.max(1e-3);
        for (h, asked) in asked {
            if !self.objects.known() && asked.iter().any(|t| t.object != 0) {
                self.held_costs.push((h, asked));
                continue;
            }
            let targets: Vec<[f64; 2]> = (asked.iter())
                .map(|t| wire::cost_target(t, &self.objects))
                .collect();
            self.ctl
                .costs([from[0], from[1]], &targets, &mut self.costs);
            let estimates: Vec<CostEstimate> = (asked.iter().zip(&self.costs).zip(&targets))
                .map(|((t, c), xy)| wire::estimate(t, c.as_ref(), *xy, &self.objects, speed))
                .collect();
            let header = CostReplyHeader {
                life,
                id: h.id,
                stamp: Stamp::from_secs_f64(self.sensed.now.unwrap_or_default()),
            };
            self.cost_replies.send(header, &estimates)?;
        }
        Ok(())
    }

    /// One period of the control loop: sense, the people, one velocity, the state.
    fn tick(&mut self, life: u64) -> anyhow::Result<()> {
        let w = self.wall();
        let period = self.ctl.config.period / self.time_scale;
        if let Some(t) = self.last_tick {
            self.jitter.add(w, ((w - t) - period).abs());
        }
        self.last_tick = Some(w);
        self.sense()?;
        let ctl = &mut self.ctl;
        self.people.drain(|o| {
            if let Some(p) = wire::person(o) {
                ctl.see_person(p.key, p.at, p.velocity, p.t, p.believed);
            }
        })?;
        let now = self.sensed.now.unwrap_or(w * self.time_scale);
        let v = self.ctl.tick(now, w);
        self.driver.drive(now, v)?;
        self.publish(life, now, w)
    }

    /// The state while moving or on a change; at rest once a second is enough.
    fn publish(&mut self, life: u64, now: f64, w: f64) -> anyhow::Result<()> {
        let mode = wire::mode(self.ctl.mode());
        let (goal_id, _, status) = self.ctl.goal();
        let (goal_status, text) = wire::status(status);
        let sv = self.sensed.velocity;
        let moving = sv.vx.abs() + sv.vy.abs() + sv.w.abs() > 1e-4;
        let (at, last_mode, last_status, last_goal) = self.published;
        let changed = (mode, goal_status, goal_id) != (last_mode, last_status, last_goal);
        if !(moving || changed || w - at >= 1.0) {
            return Ok(());
        }
        if changed {
            self.goal_message = Message::new(text);
            if goal_status == GoalStatus::Failed {
                tracing::warn!("goal {goal_id} failed: {text}");
            }
        }
        let said = Said {
            life,
            now,
            velocity: sv,
            bumper: self.sensed.bumper,
            jitter_s: self.jitter.worst(w),
            message: &self.goal_message,
        };
        self.state.send(wire::state(&self.ctl, &said))?;
        self.published = (w, mode, goal_status, goal_id);
        Ok(())
    }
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
            let (min, inc, max) = (s.angle_min, s.angle_increment, s.range_max);
            c.set_scan(f64::from(min), f64::from(inc), f64::from(max), &s.ranges);
            let p = s.sensor_pose.pose;
            scanned_at = Some([p.x, p.y, p.theta]);
        })?;
        if let Some(at) = scanned_at {
            c.localize(at);
        }
        (self.clock).drain(|t| self.last.now = Some(t.now.as_secs_f64()))?;
        Ok(self.last)
    }

    fn drive(&mut self, now: f64, v: Twist) -> anyhow::Result<()> {
        self.seq += 1;
        self.drive.send(wire::drive(self.life, now, self.seq, v))?;
        Ok(())
    }
}

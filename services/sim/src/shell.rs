//! The simulator's shell. It steps at a fixed simulated period, paced by a WaitSet interval of
//! `period / time_scale` wall time, and publishes the clock and the body every step, the laser at
//! 10 Hz, pictures when asked.
//!
//! With `--state-dir` it writes the world's state there every `--checkpoint-s` of simulated time
//! (a small file, replaced atomically), and a restarted simulator goes on from it: the robot
//! where it was, the people too, the clock never going back (docs/rules.md, "The simulator": a
//! real robot does not teleport when its driver restarts).

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::bail;
use ipc_types::arm::{ArmJointCommand, ArmJointState};
use ipc_types::ptu::ImageHeader;
use ipc_types::sim::{
    BodyState, DriveCommand, LaserScan, PtuJointCommand, PtuJointState, SimClock, SimTruth,
};
use runtime::channel::{Polled, Sender, SliceSender};
use runtime::{Context, Next, Service, Source, Woke};
use sim::body::BodyModel;
use sim::sim::{Sim, SimState};
use sim::wire;
use sim::world::{self, World};

use crate::Args;

pub struct Ports {
    clock: Sender<SimClock>,
    body: Sender<BodyState>,
    truth: Sender<SimTruth>,
    laser: Sender<LaserScan>,
    joints: Sender<PtuJointState>,
    /// The arm's joints, on a body that has one.
    arm: Option<(Sender<ArmJointState>, Polled<ArmJointCommand>)>,
    camera: SliceSender<ImageHeader>,
    /// Read at each step, never waited on.
    drive: Polled<DriveCommand>,
    ptu_commands: Polled<PtuJointCommand>,
}

pub struct Simulator {
    sim: Sim,
    life: u64,
    time_scale: f64,
    camera: (u32, u32),
    /// The picture buffer, made once: a step allocates nothing but the picture's sample.
    image: Vec<u8>,
    scan_seq: u64,
    /// Whether the joints moved at the last step, and when their state was last published.
    joints_moving: bool,
    joints_at: f64,
    /// The same of the arm's joints.
    arm_moving: bool,
    arm_at: f64,
    /// Where the state is kept, how often, and when it was last written (simulated s).
    checkpoint: Option<PathBuf>,
    checkpoint_s: f64,
    saved_at: f64,
}

impl Simulator {
    /// The world of the arguments, gone on from its checkpoint when there is one.
    pub fn new(a: &Args) -> anyhow::Result<Self> {
        let Some(model) = BodyModel::by_name(&a.model) else {
            bail!("`{}` is no body model (rolloottori, mary)", a.model);
        };
        if a.time_scale.is_nan() || a.time_scale <= 0.0 || a.step.is_nan() || a.step <= 0.0 {
            bail!("--time-scale and --step must be positive");
        }
        let world = World::load(&world::resolve(&a.world))?;
        let mut sim = Sim::new(world, model, a.seed, a.step);
        let checkpoint = match &a.state_dir {
            Some(dir) => {
                std::fs::create_dir_all(dir)?;
                Some(dir.join("sim.state"))
            }
            None => None,
        };
        if let Some(path) = &checkpoint
            && let Some(was) = resume(&mut sim, path, a.time_scale)
        {
            let (from, now) = (path.display(), sim.now);
            tracing::info!("went on from {from} (t = {was:.2} s, now {now:.2} s)");
        }
        let (cw, ch) = (a.camera_width, a.camera_height);
        Ok(Self {
            saved_at: sim.now,
            checkpoint_s: a.checkpoint_s.max(sim.dt),
            sim,
            life: 0,
            time_scale: a.time_scale,
            camera: (cw, ch),
            image: vec![0u8; (cw * ch * 3) as usize],
            scan_seq: 0,
            joints_moving: true,
            joints_at: f64::NEG_INFINITY,
            arm_moving: true,
            arm_at: f64::NEG_INFINITY,
            checkpoint,
        })
    }

    pub fn open(mut self, cx: &Context) -> anyhow::Result<(Self, Ports)> {
        let (node, names) = (cx.node(), cx.names());
        let ports = Ports {
            clock: Sender::open(node, &names.clock())?,
            body: Sender::open(node, &names.body())?,
            truth: Sender::open(node, &names.truth())?,
            laser: Sender::open(node, &names.laser())?,
            joints: Sender::open(node, &names.ptu_joint_state())?,
            arm: match self.sim.arm {
                Some(_) => Some((
                    Sender::open(node, &names.arm_joint_state())?,
                    Polled::open(node, &names.arm_joint_command())?,
                )),
                None => None,
            },
            camera: SliceSender::open(node, &names.camera(), self.image.len())?,
            drive: Polled::open(node, &names.drive())?,
            ptu_commands: Polled::open(node, &names.ptu_joint_command())?,
        };
        self.life = cx.life().get();
        let s = &self.sim;
        let (world, body, seed) = (&s.world.name, s.body.model.name, s.seed);
        tracing::info!(
            "world `{world}`, body {body}, seed {seed}, ×{} real time",
            self.time_scale
        );
        Ok((self, ports))
    }

    /// One simulated step: the commands that came, the step, what it produced.
    fn step(&mut self, p: &Ports) -> anyhow::Result<()> {
        let sim = &mut self.sim;
        p.drive.drain(|c| match wire::drive(c) {
            Ok(t) => sim.drive(t),
            Err(e) => tracing::warn!("{e}: dropped"),
        })?;
        p.ptu_commands.drain(|c| match wire::joints(c) {
            Ok((j, capture)) => sim.ptu(j, capture),
            Err(e) => tracing::warn!("{e}: dropped"),
        })?;
        if let Some((_, commands)) = &p.arm {
            commands.drain(|c| match wire::arm_joints(c) {
                Ok(j) => sim.arm(j),
                Err(e) => tracing::warn!("{e}: dropped"),
            })?;
        }
        let due = sim.step();
        p.clock.send(wire::clock(self.life, sim, self.time_scale))?;
        p.body.send(wire::body(self.life, sim))?;
        if due.laser {
            self.scan_seq += 1;
            p.laser.send(wire::laser(self.life, sim, self.scan_seq))?;
        }
        // Joint states while moving and when they stop; at rest once a simulated second.
        let moving = sim.joints.moving();
        if moving || self.joints_moving || sim.now - self.joints_at >= 1.0 {
            p.joints.send(wire::joint_state(self.life, sim))?;
            self.joints_at = sim.now;
        }
        self.joints_moving = moving;
        if let Some(id) = due.capture {
            let header = wire::picture(self.life, sim, id, self.camera, &mut self.image);
            p.camera.send(header, &self.image)?;
        }
        p.truth.send(wire::truth(self.life, sim))?;
        self.send_arm(p)
    }
}

impl Simulator {
    /// The arm's joints while they move and when they stop; at rest once a simulated second.
    fn send_arm(&mut self, p: &Ports) -> anyhow::Result<()> {
        let (Some((tx, _)), Some(state)) = (&p.arm, wire::arm_joint_state(self.life, &self.sim))
        else {
            return Ok(());
        };
        let moving = state.moving.known();
        if moving || self.arm_moving || self.sim.now - self.arm_at >= 1.0 {
            tx.send(state)?;
            self.arm_at = self.sim.now;
        }
        self.arm_moving = moving;
        Ok(())
    }
}

impl Service for Simulator {
    type Key = ();
    type Inputs = Ports;

    fn sources<'a>(&self, _: &'a Ports) -> Vec<((), Source<'a>)> {
        let period = Duration::from_secs_f64(self.sim.dt / self.time_scale);
        vec![((), Source::Every(period))]
    }

    fn wake(&mut self, p: &Ports, woke: &Woke<'_, ()>, _: &Context) -> anyhow::Result<Next> {
        if !woke.by(()) {
            return Ok(Next::Wait);
        }
        self.step(p)?;
        if let Some(path) = &self.checkpoint
            && self.sim.now - self.saved_at >= self.checkpoint_s
        {
            self.saved_at = self.sim.now;
            save(path, self.sim.checkpoint())?;
        }
        Ok(Next::Wait)
    }

    fn stop(&mut self, _: &Ports, _: &Context) -> anyhow::Result<()> {
        if let Some(path) = &self.checkpoint {
            save(path, self.sim.checkpoint())?;
        }
        tracing::info!("at t = {:.2} s", self.sim.now);
        Ok(())
    }
}

/// A checkpoint as the file holds it: the state and when it was written.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Saved {
    format: u32,
    unix_ns: u64,
    state: SimState,
}

/// 2: the arm's joints were added.
const CHECKPOINT_FORMAT: u32 = 2;

fn unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// Writes the state atomically (a temporary file renamed over the last one). A kill loses
/// nothing written; only the machine's crash could, and then the world starts again anyway.
fn save(path: &Path, state: SimState) -> anyhow::Result<()> {
    let bytes = ipc_types::codec::encode(&Saved {
        format: CHECKPOINT_FORMAT,
        unix_ns: unix_ns(),
        state,
    });
    let tmp = path.with_extension("state.tmp");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)?;
    Ok(())
}

/// Takes up the checkpoint at `path`, if there is one of this world; time went on at
/// `time_scale` while the simulator was down.
fn resume(sim: &mut Sim, path: &Path, time_scale: f64) -> Option<f64> {
    let bytes = std::fs::read(path).ok()?;
    let saved: Saved = match ipc_types::codec::decode(&bytes) {
        Ok(s) => s,
        Err(e) => {
            tracing::warn!("{} not taken up: {e}", path.display());
            return None;
        }
    };
    if saved.format != CHECKPOINT_FORMAT {
        tracing::warn!("{} is of another format; not taken up", path.display());
        return None;
    }
    let down = unix_ns().saturating_sub(saved.unix_ns) as f64 * 1e-9;
    match sim.restore(&saved.state, saved.state.now + down * time_scale) {
        Ok(()) => Some(saved.state.now),
        Err(e) => {
            tracing::warn!("{} not taken up: {e}", path.display());
            None
        }
    }
}

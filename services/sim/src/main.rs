//! `sim --world FILE --model rolloottori|mary`: the simulated world and robot body as a process.
//! Steps at a fixed simulated period, paced by a WaitSet interval of `period / time_scale` wall
//! time; publishes the clock and body every step, the laser at 10 Hz, pictures when asked.
//!
//! With `--state-dir` it writes the world's state there every `--checkpoint-s` of simulated time (a
//! small file, replaced atomically), and a restarted simulator goes on from it: the robot where it
//! was, the people too, the clock never going back (docs/rules.md, "The simulator": a real robot
//! does not teleport when its driver restarts).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::bail;
use clap::Parser;
use iceoryx2::prelude::*;
use ipc_types::channel::{Ipc, Polled, Sender, SliceSender};
use ipc_types::ptu::{ImageHeader, PixelFormat};
use ipc_types::shell::{self, Endpoint};
use ipc_types::sim::{
    BodyState, ContactTruth, DriveCommand, LaserScan, MAX_PEOPLE, PersonTruth, PtuJointCommand,
    PtuJointState, SimClock, SimTruth,
};
use ipc_types::{Name, Pose2, PoseWithCovariance, Stamp, Twist2};
use sim::body::{BodyModel, Twist};
use sim::sim::{Sim, SimState};
use sim::world::{self, World};

#[derive(Debug, Parser)]
#[command(name = "sim", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// The world file (TOML).
    #[arg(long)]
    world: PathBuf,
    /// The body: rolloottori (differential drive) or mary (omni-directional).
    #[arg(long, default_value = "rolloottori")]
    model: String,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulated seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// Simulation step [s].
    #[arg(long, default_value_t = 0.02)]
    step: f64,
    /// Camera picture size.
    #[arg(long, default_value_t = 320)]
    camera_width: u32,
    #[arg(long, default_value_t = 240)]
    camera_height: u32,
    /// Where the world's state is kept so a restart goes on from it (`sim.state`).
    #[arg(long)]
    state_dir: Option<PathBuf>,
    /// How often the state is written [simulated s].
    #[arg(long, default_value_t = 0.2)]
    checkpoint_s: f64,
}

/// A checkpoint as the file holds it: the state and when it was written.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Saved {
    format: u32,
    unix_ns: u64,
    state: SimState,
}

const CHECKPOINT_FORMAT: u32 = 1;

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

fn main() -> ExitCode {
    ipc_types::log::init("sim");
    shell::exit("sim", run(Args::parse()))
}

fn stamp(s: f64) -> Stamp {
    Stamp::from_secs_f64(s)
}

fn pose(p: [f64; 3]) -> Pose2 {
    Pose2 {
        x: p[0],
        y: p[1],
        theta: p[2],
    }
}

fn run(a: Args) -> anyhow::Result<()> {
    ipc_types::shell::catch_stop_signals();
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
        tracing::info!(
            "went on from {} (t = {was:.2} s, now {:.2} s)",
            path.display(),
            sim.now
        );
    }
    let mut saved_at = sim.now;
    let checkpoint_s = a.checkpoint_s.max(sim.dt);

    let (node, names) = a.endpoint.open("sim")?;
    let life = conversation::Life::random().get();
    let clock: Sender<SimClock> = Sender::open(&node, &names.clock())?;
    let body: Sender<BodyState> = Sender::open(&node, &names.body())?;
    let truth: Sender<SimTruth> = Sender::open(&node, &names.truth())?;
    let laser: Sender<LaserScan> = Sender::open(&node, &names.laser())?;
    let joints: Sender<PtuJointState> = Sender::open(&node, &names.ptu_joint_state())?;
    let (cw, ch) = (a.camera_width, a.camera_height);
    let camera: SliceSender<ImageHeader> =
        SliceSender::open(&node, &names.camera(), (cw * ch * 3) as usize)?;
    let drive: Polled<DriveCommand> = Polled::open(&node, &names.drive())?;
    // Read at each step, never waited on.
    let ptu_commands: Polled<PtuJointCommand> = Polled::open(&node, &names.ptu_joint_command())?;

    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let period = Duration::from_secs_f64(a.step / a.time_scale);
    let g_tick = waitset.attach_interval(period)?;
    // The picture buffer is made once: a step allocates nothing but the picture's sample.
    let mut image = vec![0u8; (cw * ch * 3) as usize];
    let mut scan_seq = 0u64;
    tracing::info!(
        "world `{}`, body {}, seed {}, ×{} real time",
        sim.world.name,
        sim.body.model.name,
        a.seed,
        a.time_scale
    );

    let mut joints_moving = true;
    let mut joints_at = f64::NEG_INFINITY;
    let mut on_tick =
        |sim: &mut Sim, image: &mut Vec<u8>, scan_seq: &mut u64| -> anyhow::Result<()> {
            let (joints_moving, joints_at) = (&mut joints_moving, &mut joints_at);
            drive.drain(|c| {
                sim.drive(Twist {
                    vx: c.velocity.vx,
                    vy: c.velocity.vy,
                    w: c.velocity.omega,
                })
            })?;
            ptu_commands.drain(|c| sim.ptu([c.pan, c.tilt, c.zoom], c.capture_id))?;
            let due = sim.step();
            let now = stamp(sim.now);
            clock.send(SimClock {
                life,
                now,
                time_scale: a.time_scale,
                step: sim.steps,
                seed: sim.seed,
            })?;
            let (odo, var) = sim.body.odometry();
            let mut covariance = [0.0; 9];
            covariance[0] = var[0];
            covariance[4] = var[1];
            covariance[8] = var[2];
            let odometry = PoseWithCovariance {
                pose: pose(odo),
                covariance,
            };
            let v = sim.body.velocity;
            let velocity = Twist2 {
                vx: v.vx,
                vy: v.vy,
                omega: v.w,
            };
            body.send(BodyState {
                life,
                stamp: now,
                odometry,
                velocity,
                bumper: sim.body.bumper.into(),
            })?;
            if due.laser {
                *scan_seq += 1;
                let mut ranges = [0f32; ipc_types::sim::LASER_BEAMS];
                sim.scan(&mut ranges);
                laser.send(LaserScan {
                    life,
                    stamp: now,
                    seq: *scan_seq,
                    sensor_pose: odometry,
                    angle_min: sim.laser.angle_min() as f32,
                    angle_increment: sim.laser.increment() as f32,
                    range_min: sim.laser.range_min as f32,
                    range_max: sim.laser.range_max as f32,
                    ranges,
                })?;
            }
            let j = sim.joints.now;
            let moving = sim.joints.moving();
            // Joint states while moving and when they stop; at rest once a simulated second.
            if moving || *joints_moving || sim.now - *joints_at >= 1.0 {
                joints.send(PtuJointState {
                    life,
                    stamp: now,
                    pan: j[0],
                    tilt: j[1],
                    zoom: j[2],
                    moving: moving.into(),
                })?;
                *joints_at = sim.now;
            }
            *joints_moving = moving;
            if let Some(id) = due.capture {
                let view = sim.picture(cw, ch, image);
                camera.send(
                    ImageHeader {
                        life,
                        stamp: now,
                        id,
                        command_id: id,
                        robot_pose: pose(odo),
                        pan: j[0],
                        tilt: j[1],
                        zoom: j[2],
                        hfov: view.hfov,
                        camera_height: view.height,
                        width: cw,
                        height: ch,
                        format: PixelFormat::Rgb8.into(),
                    },
                    image,
                )?;
            }
            let mut t = SimTruth {
                life,
                stamp: now,
                robot: pose(sim.body.pose),
                velocity,
                wall_contacts: sim.body.wall_contacts,
                other_contacts: sim.body.other_contacts,
                last_contact: sim
                    .last_contact
                    .as_ref()
                    .map_or_else(Default::default, |c| ContactTruth {
                        stamp: Stamp::from_secs_f64(c.t),
                        with: Name::new(&c.with),
                        kind: Name::new(c.kind),
                        robot_speed: c.robot_speed,
                        robot_at: c.robot_at,
                    }),
                ptu: j,
                ..Default::default()
            };
            for (slot, p) in t.people.iter_mut().zip(&sim.people).take(MAX_PEOPLE) {
                *slot = PersonTruth {
                    name: Name::new(&p.spec.name),
                    pose: Pose2 {
                        x: p.x,
                        y: p.y,
                        theta: p.heading,
                    },
                    speed: p.speed,
                    present: p.present(sim.now).into(),
                };
            }
            t.people_len = sim.people.len().min(MAX_PEOPLE) as u32;
            truth.send(t)?;
            Ok(())
        };

    let presence = shell::Presence::open(&node, &names, "sim", life)?;
    presence.ready()?;
    shell::serve(&waitset, |id| {
        if id.has_event_from(&g_tick) {
            on_tick(&mut sim, &mut image, &mut scan_seq)?;
            if let Some(path) = &checkpoint
                && sim.now - saved_at >= checkpoint_s
            {
                saved_at = sim.now;
                save(path, sim.checkpoint())?;
                presence.refresh();
            }
        }
        Ok(())
    })?;
    let _ = presence.stopping();
    if let Some(path) = &checkpoint {
        save(path, sim.checkpoint())?;
    }
    tracing::info!("stopped at t = {:.2} s", sim.now);
    Ok(())
}

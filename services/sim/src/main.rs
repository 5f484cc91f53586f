//! `sim --world FILE --model rolloottori|mary`: the simulated world and robot body as a process.
//! Steps at a fixed simulated period, paced by a WaitSet interval of `period / time_scale` wall
//! time; publishes the clock and body every step, the laser at 10 Hz, pictures when asked.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::bail;
use clap::Parser;
use iceoryx2::prelude::*;
use ipc_types::channel::{Ipc, Receiver, Sender, SliceSender};
use ipc_types::ptu::{ImageHeader, PixelFormat};
use ipc_types::shell::{self, Endpoint};
use ipc_types::sim::{
    BodyState, DriveCommand, LaserScan, MAX_PEOPLE, PersonTruth, PtuJointCommand, PtuJointState,
    SimClock, SimTruth,
};
use ipc_types::{Name, Pose2, PoseWithCovariance, Stamp, Twist2};
use sim::body::{BodyModel, Twist};
use sim::sim::Sim;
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
}

fn main() -> ExitCode {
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

    let (node, names) = a.endpoint.open("sim")?;
    let clock: Sender<SimClock> = Sender::open(&node, &names.clock())?;
    let body: Sender<BodyState> = Sender::open(&node, &names.body())?;
    let truth: Sender<SimTruth> = Sender::open(&node, &names.truth())?;
    let laser: Sender<LaserScan> = Sender::open(&node, &names.laser())?;
    let joints: Sender<PtuJointState> = Sender::open(&node, &names.ptu_joint_state())?;
    let (cw, ch) = (a.camera_width, a.camera_height);
    let camera: SliceSender<ImageHeader> =
        SliceSender::open(&node, &names.camera(), (cw * ch * 3) as usize)?;
    let drive: Receiver<DriveCommand> = Receiver::open(&node, &names.drive())?;
    let ptu_commands: Receiver<PtuJointCommand> =
        Receiver::open(&node, &names.ptu_joint_command())?;

    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let period = Duration::from_secs_f64(a.step / a.time_scale);
    let g_tick = waitset.attach_interval(period)?;
    // The picture buffer is made once: a step allocates nothing but the picture's sample.
    let mut image = vec![0u8; (cw * ch * 3) as usize];
    let mut scan_seq = 0u64;
    eprintln!(
        "sim: world `{}`, body {}, seed {}, ×{} real time",
        sim.world.name, sim.body.model.name, a.seed, a.time_scale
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
                stamp: now,
                odometry,
                velocity,
                bumper: sim.body.bumper,
            })?;
            if due.laser {
                *scan_seq += 1;
                let mut ranges = [0f32; ipc_types::sim::LASER_BEAMS];
                sim.scan(&mut ranges);
                laser.send(LaserScan {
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
                    stamp: now,
                    pan: j[0],
                    tilt: j[1],
                    zoom: j[2],
                    moving,
                })?;
                *joints_at = sim.now;
            }
            *joints_moving = moving;
            if let Some(id) = due.capture {
                let view = sim.picture(cw, ch, image);
                camera.send(
                    ImageHeader {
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
                        format: PixelFormat::Rgb8,
                    },
                    image,
                )?;
            }
            let mut t = SimTruth {
                stamp: now,
                robot: pose(sim.body.pose),
                velocity,
                wall_contacts: sim.body.wall_contacts,
                other_contacts: sim.body.other_contacts,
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
                    present: p.present(sim.now),
                };
            }
            t.people_len = sim.people.len().min(MAX_PEOPLE) as u32;
            truth.send(t)?;
            Ok(())
        };

    shell::serve(&waitset, |id| {
        if id.has_event_from(&g_tick) {
            on_tick(&mut sim, &mut image, &mut scan_seq)?;
        }
        Ok(())
    })?;
    eprintln!("sim: stopped at t = {:.2} s", sim.now);
    Ok(())
}

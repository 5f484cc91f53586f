//! `ptu-control --model rolloottori|mary`: the PTU HAL as a process (thesis §6.2.3). Commands,
//! cost requests, joint states and camera pictures wake it; a slow interval re-aims while tracking.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::bail;
use clap::Parser;
use iceoryx2::prelude::*;
use ipc_types::base::{BaseState, CostEstimate, CostReplyHeader, CostRequestHeader, CostTarget};
use ipc_types::channel::{Ipc, Polled, Receiver, Sender, SlicePolled, SliceReceiver, SliceSender};
use ipc_types::ptu::{ImageHeader, PtuCommand, PtuCommandKind, PtuState, PtuStatus};
use ipc_types::shell::{self, Endpoint};
use ipc_types::sim::{PtuJointCommand, PtuJointState, SimClock};
use ipc_types::world::{WmObject, WmSnapshotHeader};
use ipc_types::{Message, Pose2, Resource, Stamp};
use ptu_control::{Command, JointCommand, Ptu, PtuModel};

#[derive(Debug, Parser)]
#[command(name = "ptu-control", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// The robot the unit sits on (its camera height): rolloottori or mary.
    #[arg(long, default_value = "rolloottori")]
    model: String,
    /// Robot-clock seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
}

fn main() -> ExitCode {
    ipc_types::log::init("ptu-control");
    shell::exit("ptu-control", run(Args::parse()))
}

fn decode(c: &PtuCommand) -> Command {
    match c.kind.known() {
        PtuCommandKind::Stop => Command::Stop,
        PtuCommandKind::PointAngles => Command::Angles {
            to: [c.pan, c.tilt, c.zoom],
            within: [c.tolerance.x, c.tolerance.y, c.tolerance.z],
        },
        PtuCommandKind::PointAt => Command::At([c.point.x, c.point.y, c.point.z]),
        PtuCommandKind::PointObject => Command::Object {
            id: c.object,
            track: false,
        },
        PtuCommandKind::Track => Command::Object {
            id: c.object,
            track: true,
        },
        PtuCommandKind::TakePicture => Command::Picture,
    }
}

fn run(a: Args) -> anyhow::Result<()> {
    ipc_types::shell::catch_stop_signals();
    let Some(body) = robot::models::BodyModel::by_name(&a.model) else {
        bail!("`{}` is no robot model (rolloottori, mary)", a.model);
    };
    if a.time_scale.is_nan() || a.time_scale <= 0.0 {
        bail!("--time-scale must be positive");
    }
    let mut ptu = Ptu::new(PtuModel::default(), body.camera_height);
    let (node, names) = a.endpoint.open("ptu-control")?;
    let life = conversation::Life::random();
    // The simulator's (or the driver's) life: a new one is told the joints' target again.
    let mut sim = conversation::Peer::new();
    let commands: Receiver<PtuCommand> = Receiver::open(&node, &names.ptu_command())?;
    let cost_requests: SliceReceiver<CostRequestHeader, CostTarget> =
        SliceReceiver::open(&node, &names.cost_request(Resource::Ptu))?;
    let cost_replies: SliceSender<CostReplyHeader, CostEstimate> =
        SliceSender::open(&node, &names.cost_reply(Resource::Ptu), 1024)?;
    let joints: Receiver<PtuJointState> = Receiver::open(&node, &names.ptu_joint_state())?;
    let camera: SliceReceiver<ImageHeader> = SliceReceiver::open(&node, &names.camera())?;
    // Read at each wake-up, never waited on.
    let base: Polled<BaseState> = Polled::latest(&node, &names.base_state())?;
    let snapshot: SlicePolled<WmSnapshotHeader, WmObject> =
        SlicePolled::latest(&node, &names.wm_snapshot())?;
    let clock: Polled<SimClock> = Polled::latest(&node, &names.clock())?;
    let joint_commands: Sender<PtuJointCommand> = Sender::open(&node, &names.ptu_joint_command())?;
    let state: Sender<PtuState> = Sender::open(&node, &names.ptu_state())?;
    let images: SliceSender<ImageHeader> =
        SliceSender::open(&node, &names.ptu_image(), 320 * 240 * 3)?;

    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let g_commands = waitset.attach_notification(commands.listener())?;
    let g_costs = waitset.attach_notification(cost_requests.listener())?;
    let g_joints = waitset.attach_notification(joints.listener())?;
    let g_camera = waitset.attach_notification(camera.listener())?;
    let g_tick = waitset.attach_interval(Duration::from_secs_f64(0.1 / a.time_scale))?;
    let presence = shell::Presence::open(&node, &names, "ptu-control", life.get())?;
    presence.ready()?;
    tracing::info!("ready (camera at {} m, life {life})", body.camera_height);

    let started = Instant::now();
    let mut objects: Vec<(u64, [f64; 3])> = Vec::new();
    let mut now: Option<Stamp> = None;
    let mut seq = 0u64;
    let mut published: (f64, u64, PtuStatus) = (f64::NEG_INFINITY, 0, PtuStatus::Idle);
    let mut estimates: Vec<CostEstimate> = Vec::new();
    let mut held_costs: Vec<(CostRequestHeader, Vec<CostTarget>)> = Vec::new();
    let mut world_known = false;
    // Where the base believes the robot is (odometry corrected by the laser): what a picture is
    // stamped with, rather than the camera driver's own odometry; `None` until the base said.
    let mut believed: Option<Pose2> = None;

    // One pass per wake-up, whatever woke it: the latest robot pose, objects, time and joints
    // first, then the cost requests (a pool waits on them to decide), commands, pictures, tick.
    shell::serve_until(&waitset, |woke| {
        base.drain(|b| {
            let p = b.pose.pose;
            ptu.set_robot([p.x, p.y, p.theta]);
            believed = Some(p);
        })?;
        let mut known = false;
        snapshot.drain(|_, o| {
            known = true;
            objects.clear();
            objects.extend(
                o.iter()
                    // The mean of the whole place belief, its uniform part too (§5.4).
                    .map(|o| {
                        let (xy, _) = o.place_xy();
                        (o.id, [xy[0], xy[1], o.place[2]])
                    }),
            );
        })?;
        if known {
            world_known = true;
            ptu.set_world_known();
        }
        let mut sim_restarted = false;
        clock.drain(|c| {
            now = Some(c.now);
            sim_restarted |= sim.observe(conversation::Life::from_raw(c.life))
                == (conversation::Seen::New { restarted: true });
        })?;
        let t = now.map_or_else(
            || started.elapsed().as_secs_f64() * a.time_scale,
            |s| s.as_secs_f64(),
        );
        let object = |o: u64| objects.iter().find(|(i, _)| *i == o).map(|(_, p)| *p);
        let mut send = |j: JointCommand| -> anyhow::Result<()> {
            seq += 1;
            joint_commands.send(PtuJointCommand {
                life: life.get(),
                stamp: Stamp::from_secs_f64(t),
                seq,
                pan: j.joints[0],
                tilt: j.joints[1],
                zoom: j.joints[2],
                capture_id: j.capture,
            })?;
            Ok(())
        };
        // A command that waited for the robot's pose or the objects goes now, if it can.
        if let Some(j) = ptu.take_pending(object) {
            send(j)?;
        }
        if sim_restarted {
            tracing::info!("the joints' driver has a new life: their target sent again");
            send(ptu.reassert())?;
        }
        if woke.by(&g_joints) {
            joints.drain(|j| ptu.joint_state([j.pan, j.tilt, j.zoom], j.moving.known(), t))?;
        }
        if woke.by(&g_costs) || !held_costs.is_empty() {
            let mut asked: Vec<(CostRequestHeader, Vec<CostTarget>)> =
                std::mem::take(&mut held_costs);
            cost_requests.drain(|h, t| asked.push((*h, t.to_vec())))?;
            for (h, targets) in asked {
                // An object's angles need the robot's pose and the world model's objects: a
                // restarted ptu-control answers once it has heard both.
                if targets.iter().any(|t| t.object != 0) && !(believed.is_some() && world_known) {
                    held_costs.push((h, targets));
                    continue;
                }
                estimates.clear();
                estimates.extend(targets.iter().map(|c| {
                    let angles = if c.object != 0 {
                        object(c.object).and_then(|p| ptu.angles_to(p))
                    } else {
                        Some([c.target.x, c.target.y, c.target.theta.max(1.0)])
                    };
                    let in_range = angles.filter(|a| {
                        let m = ptu.model.clamp(*a);
                        (0..2).all(|i| (m[i] - a[i]).abs() < 1e-6)
                    });
                    match in_range {
                        Some(a) => {
                            let (mean_s, variance_s2) = ptu.cost(a);
                            CostEstimate {
                                action_id: c.action_id,
                                mean_s,
                                variance_s2,
                                reachable: true.into(),
                            }
                        }
                        None => CostEstimate {
                            action_id: c.action_id,
                            reachable: false.into(),
                            ..Default::default()
                        },
                    }
                }));
                cost_replies.send(
                    CostReplyHeader {
                        life: life.get(),
                        id: h.id,
                        stamp: Stamp::from_secs_f64(t),
                    },
                    &estimates,
                )?;
            }
        }
        if woke.by(&g_commands) {
            let mut got = Vec::new();
            commands.drain(|c| got.push(*c))?;
            for c in got {
                if let Some(j) = ptu.command(c.id, decode(&c), object) {
                    send(j)?;
                }
            }
        }
        if woke.by(&g_camera) {
            let mut taken = Vec::new();
            camera.drain(|h, px| {
                if ptu.picture_taken(h.id) {
                    taken.push((*h, px.to_vec()));
                }
            })?;
            for (mut h, px) in taken {
                h.life = life.get();
                if let Some(p) = believed {
                    h.robot_pose = p;
                }
                images.send(h, &px)?;
            }
        }
        if woke.by(&g_tick)
            && let Some(j) = ptu.tick(t, object)
        {
            send(j)?;
        }
        let (cid, status, message) = ptu.status();
        let w = started.elapsed().as_secs_f64();
        if (cid, status) != (published.1, published.2) || w - published.0 >= 1.0 {
            let j = ptu.joints();
            state.send(PtuState {
                life: life.get(),
                stamp: Stamp::from_secs_f64(t),
                pan: j[0],
                tilt: j[1],
                zoom: j[2],
                command_id: cid,
                status: status.into(),
                tracking_object: ptu.tracking().unwrap_or(0),
                message: Message::new(message),
            })?;
            published = (w, cid, status);
            presence.refresh();
        }
        Ok(std::ops::ControlFlow::Continue(Duration::MAX))
    })?;
    let _ = presence.stopping();
    tracing::info!("stopped");
    Ok(())
}

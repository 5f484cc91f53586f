//! ptu-control's shell: commands, cost requests, joint states and camera pictures wake it, and a
//! slow interval re-aims while tracking. Each wake-up reads the latest robot pose, objects and
//! time first, then answers the cost requests (a pool waits on them to decide), then carries out
//! commands, passes pictures on and ticks; the state goes out when it changed, or each second.

use std::time::Duration;

use ipc_types::base::{BaseState, CostEstimate, CostReplyHeader, CostRequestHeader, CostTarget};
use ipc_types::ptu::{ImageHeader, PtuCommand, PtuState, PtuStatus};
use ipc_types::sim::{PtuJointCommand, PtuJointState, SimClock};
use ipc_types::world::{WmObject, WmSnapshotHeader};
use ipc_types::{Pose2, Resource, Stamp};
use ptu_control::{JointCommand, Ptu, PtuModel, wire};
use runtime::channel::{Polled, Receiver, Sender, SlicePolled, SliceReceiver, SliceSender};
use runtime::hal_view::HalView;
use runtime::{Context, Next, Service, Source, Woke};

/// What wakes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Key {
    Commands,
    Costs,
    Joints,
    Camera,
    Tick,
}

pub struct Ports {
    commands: Receiver<PtuCommand>,
    cost_requests: SliceReceiver<CostRequestHeader, CostTarget>,
    joints: Receiver<PtuJointState>,
    camera: SliceReceiver<ImageHeader>,
    /// Read at each wake-up, never waited on.
    base: Polled<BaseState>,
    snapshot: SlicePolled<WmSnapshotHeader, WmObject>,
    clock: Polled<SimClock>,
    cost_replies: SliceSender<CostReplyHeader, CostEstimate>,
    joint_commands: Sender<PtuJointCommand>,
    state: Sender<PtuState>,
    images: SliceSender<ImageHeader>,
}

pub struct PtuControl {
    ptu: Ptu,
    life: u64,
    /// The robot's time, the simulator's lives (a new one is told the joints' target again),
    /// the objects.
    view: HalView,
    seq: u64,
    /// The state last published: when (wall s), its command and status.
    published: (f64, u64, PtuStatus),
    /// Cost requests that need the robot's pose and the objects, held until both are known.
    held_costs: Vec<(CostRequestHeader, Vec<CostTarget>)>,
    /// Where the base believes the robot is (odometry corrected by the laser): what a picture is
    /// stamped with, rather than the camera driver's own odometry; `None` until the base said.
    believed: Option<Pose2>,
}

pub fn open(
    cx: &Context,
    resource: Resource,
    camera_height: f64,
    time_scale: f64,
) -> anyhow::Result<(PtuControl, Ports)> {
    let (node, names) = (cx.node(), cx.names());
    let ports = Ports {
        commands: Receiver::open(node, &names.ptu_command())?,
        cost_requests: SliceReceiver::open(node, &names.cost_request(resource))?,
        joints: Receiver::open(node, &names.ptu_joint_state())?,
        camera: SliceReceiver::open(node, &names.camera())?,
        base: Polled::latest(node, &names.base_state())?,
        snapshot: SlicePolled::latest(node, &names.wm_snapshot())?,
        clock: Polled::latest(node, &names.clock())?,
        cost_replies: SliceSender::open(node, &names.cost_reply(resource), 1024)?,
        joint_commands: Sender::open(node, &names.ptu_joint_command())?,
        state: Sender::open(node, &names.ptu_state())?,
        images: SliceSender::open(node, &names.ptu_image(), 320 * 240 * 3)?,
    };
    tracing::info!("camera at {camera_height} m");
    let service = PtuControl {
        ptu: Ptu::new(PtuModel::default(), camera_height),
        life: cx.life().get(),
        view: HalView::new(time_scale),
        seq: 0,
        published: (f64::NEG_INFINITY, 0, PtuStatus::Idle),
        held_costs: Vec::new(),
        believed: None,
    };
    Ok((service, ports))
}

impl Service for PtuControl {
    type Key = Key;
    type Inputs = Ports;

    fn sources<'a>(&self, p: &'a Ports) -> Vec<(Key, Source<'a>)> {
        vec![
            (Key::Commands, Source::Notified(p.commands.listener())),
            (Key::Costs, Source::Notified(p.cost_requests.listener())),
            (Key::Joints, Source::Notified(p.joints.listener())),
            (Key::Camera, Source::Notified(p.camera.listener())),
            (
                Key::Tick,
                Source::Every(Duration::from_secs_f64(0.1 / self.view.time_scale())),
            ),
        ]
    }

    fn wake(&mut self, p: &Ports, woke: &Woke<'_, Key>, _: &Context) -> anyhow::Result<Next> {
        let sim_restarted = self.read_world(p)?;
        let t = self.view.time();
        if let Some(j) = self.ptu.take_pending(|o| self.view.find(o)) {
            self.send(p, t, j)?;
        }
        if sim_restarted {
            tracing::info!("the joints' driver has a new life: their target sent again");
            let j = self.ptu.reassert();
            self.send(p, t, j)?;
        }
        if woke.by(Key::Joints) {
            let ptu = &mut self.ptu;
            p.joints
                .drain(|j| ptu.joint_state([j.pan, j.tilt, j.zoom], j.moving.known(), t))?;
        }
        if woke.by(Key::Costs) || !self.held_costs.is_empty() {
            self.answer_costs(p, t)?;
        }
        if woke.by(Key::Commands) {
            self.on_commands(p, t)?;
        }
        if woke.by(Key::Camera) {
            self.pass_pictures(p)?;
        }
        if woke.by(Key::Tick)
            && let Some(j) = self.ptu.tick(t, |o| self.view.find(o))
        {
            self.send(p, t, j)?;
        }
        self.publish_state(p, t)?;
        Ok(Next::Wait)
    }
}

impl PtuControl {
    /// The latest robot pose, objects and time; whether the joints' driver has a new life.
    fn read_world(&mut self, p: &Ports) -> anyhow::Result<bool> {
        p.base.drain(|b| {
            let q = b.pose.pose;
            self.ptu.set_robot([q.x, q.y, q.theta]);
            self.believed = Some(q);
        })?;
        if self.view.read_objects(&p.snapshot)? {
            self.ptu.set_world_known();
        }
        Ok(self.view.read_clock(&p.clock)?)
    }

    fn send(&mut self, p: &Ports, t: f64, j: JointCommand) -> anyhow::Result<()> {
        self.seq += 1;
        p.joint_commands
            .send(wire::joint_command(self.life, t, self.seq, j))?;
        Ok(())
    }

    /// Answers every cost request. An object's angles need the robot's pose and the world
    /// model's objects: a restarted ptu-control holds such a request until it has heard both.
    fn answer_costs(&mut self, p: &Ports, t: f64) -> anyhow::Result<()> {
        let mut asked = std::mem::take(&mut self.held_costs);
        p.cost_requests
            .drain(|h, targets| asked.push((*h, targets.to_vec())))?;
        let ready = self.believed.is_some() && self.view.world_known;
        for (h, targets) in asked {
            if targets.iter().any(|t| t.object != 0) && !ready {
                self.held_costs.push((h, targets));
                continue;
            }
            let estimates: Vec<CostEstimate> = (targets.iter())
                .map(|c| wire::estimate(&self.ptu, c, |o| self.view.find(o)))
                .collect();
            let header = CostReplyHeader {
                life: self.life,
                id: h.id,
                stamp: Stamp::from_secs_f64(t),
            };
            p.cost_replies.send(header, &estimates)?;
        }
        Ok(())
    }

    fn on_commands(&mut self, p: &Ports, t: f64) -> anyhow::Result<()> {
        let mut got = Vec::new();
        p.commands.drain(|c| got.push(*c))?;
        for c in got {
            let command = match wire::command(&c) {
                Ok(command) => command,
                Err(e) => {
                    tracing::warn!("{e}");
                    continue;
                }
            };
            if let Some(j) = (self.ptu).command(c.id, command, |o| self.view.find(o)) {
                self.send(p, t, j)?;
            }
        }
        Ok(())
    }

    /// Pictures the PTU asked for go on, stamped with this life and the believed robot pose.
    fn pass_pictures(&mut self, p: &Ports) -> anyhow::Result<()> {
        let mut taken = Vec::new();
        p.camera.drain(|h, px| {
            if self.ptu.picture_taken(h.id) {
                taken.push((*h, px.to_vec()));
            }
        })?;
        for (mut h, px) in taken {
            h.life = self.life;
            if let Some(q) = self.believed {
                h.robot_pose = q;
            }
            p.images.send(h, &px)?;
        }
        Ok(())
    }

    /// The state, when its command or status changed, or a second after the last.
    fn publish_state(&mut self, p: &Ports, t: f64) -> anyhow::Result<()> {
        let (cid, status, _) = self.ptu.status();
        let w = self.view.wall_s();
        let (at, last_cid, last_status) = self.published;
        if (cid, status) != (last_cid, last_status) || w - at >= 1.0 {
            p.state.send(wire::state(self.life, t, &self.ptu))?;
            self.published = (w, cid, status);
        }
        Ok(())
    }
}

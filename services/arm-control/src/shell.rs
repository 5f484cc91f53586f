//! arm-control's shell: commands, cost requests and joint states wake it, and a slow interval
//! runs the deadman. Each wake-up reads the latest robot pose, objects and time first, then
//! answers the cost requests (a pool waits on them to decide), then carries out commands; the
//! state goes out when it changed, or each second.

use std::time::Duration;

use arm_control::{Arm, JOINTS, Status, wire};
use ipc_types::arm::{ArmCommand, ArmJointCommand, ArmJointState, ArmState};
use ipc_types::base::{BaseState, CostEstimate, CostReplyHeader, CostRequestHeader, CostTarget};
use ipc_types::sim::SimClock;
use ipc_types::world::{WmObject, WmSnapshotHeader};
use ipc_types::{Resource, Stamp};
use runtime::channel::{Polled, Receiver, Sender, SlicePolled, SliceReceiver, SliceSender};
use runtime::hal_view::HalView;
use runtime::{Context, Next, Service, Source, Woke};

/// What wakes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Key {
    Commands,
    Costs,
    Joints,
    Tick,
}

pub struct Ports {
    commands: Receiver<ArmCommand>,
    cost_requests: SliceReceiver<CostRequestHeader, CostTarget>,
    joints: Receiver<ArmJointState>,
    /// Read at each wake-up, never waited on.
    base: Polled<BaseState>,
    snapshot: SlicePolled<WmSnapshotHeader, WmObject>,
    clock: Polled<SimClock>,
    cost_replies: SliceSender<CostReplyHeader, CostEstimate>,
    joint_commands: Sender<ArmJointCommand>,
    state: Sender<ArmState>,
}

pub struct ArmControl {
    arm: Arm,
    life: u64,
    /// The robot's time, the simulator's lives (a new one is told the joints' target again),
    /// the objects.
    view: HalView,
    seq: u64,
    /// The state last published: when (wall s), its command and status.
    published: (f64, u64, Status),
}

pub fn open(
    cx: &Context,
    arm: Arm,
    resource: Resource,
    time_scale: f64,
) -> anyhow::Result<(ArmControl, Ports)> {
    let (node, names) = (cx.node(), cx.names());
    let ports = Ports {
        commands: Receiver::open(node, &names.arm_command())?,
        cost_requests: SliceReceiver::open(node, &names.cost_request(resource))?,
        joints: Receiver::open(node, &names.arm_joint_state())?,
        base: Polled::latest(node, &names.base_state())?,
        snapshot: SlicePolled::latest(node, &names.wm_snapshot())?,
        clock: Polled::latest(node, &names.clock())?,
        cost_replies: SliceSender::open(node, &names.cost_reply(resource), 1024)?,
        joint_commands: Sender::open(node, &names.arm_joint_command())?,
        state: Sender::open(node, &names.arm_state())?,
    };
    tracing::info!(
        "{} joints, reach {:.2} m, moves Resource `{resource}`",
        JOINTS,
        arm.model.reach()
    );
    let service = ArmControl {
        arm,
        life: cx.life().get(),
        view: HalView::new(time_scale),
        seq: 0,
        published: (f64::NEG_INFINITY, 0, Status::Idle),
    };
    Ok((service, ports))
}

impl Service for ArmControl {
    type Key = Key;
    type Inputs = Ports;

    fn sources<'a>(&self, p: &'a Ports) -> Vec<(Key, Source<'a>)> {
        vec![
            (Key::Commands, Source::Notified(p.commands.listener())),
            (Key::Costs, Source::Notified(p.cost_requests.listener())),
            (Key::Joints, Source::Notified(p.joints.listener())),
            (
                Key::Tick,
                Source::Every(Duration::from_secs_f64(0.1 / self.view.time_scale())),
            ),
        ]
    }

    fn wake(&mut self, p: &Ports, woke: &Woke<'_, Key>, _: &Context) -> anyhow::Result<Next> {
        let sim_restarted = self.read_world(p)?;
        let t = self.view.time();
        if sim_restarted {
            tracing::info!("the joints' driver has a new life: their target sent again");
            self.send(p, t, self.arm.reassert())?;
        }
        if woke.by(Key::Joints) {
            let arm = &mut self.arm;
            p.joints.drain(|j| arm.joint_state(j.joints, t))?;
        }
        if woke.by(Key::Costs) {
            self.answer_costs(p, t)?;
        }
        if woke.by(Key::Commands) {
            self.on_commands(p, t)?;
        }
        if woke.by(Key::Tick)
            && let Some(q) = self.arm.tick(t)
        {
            self.send(p, t, q)?;
        }
        self.publish_state(p, t)?;
        Ok(Next::Wait)
    }
}

impl ArmControl {
    /// The latest robot pose, objects and time; whether the joints' driver has a new life.
    fn read_world(&mut self, p: &Ports) -> anyhow::Result<bool> {
        p.base.drain(|b| {
            let q = b.pose.pose;
            self.arm.set_robot([q.x, q.y, q.theta]);
        })?;
        self.view.read_objects(&p.snapshot)?;
        Ok(self.view.read_clock(&p.clock)?)
    }

    fn send(&mut self, p: &Ports, t: f64, q: [f64; JOINTS]) -> anyhow::Result<()> {
        self.seq += 1;
        p.joint_commands
            .send(wire::joint_command(self.life, t, self.seq, q))?;
        Ok(())
    }

    fn answer_costs(&mut self, p: &Ports, t: f64) -> anyhow::Result<()> {
        let mut asked = Vec::new();
        p.cost_requests
            .drain(|h, targets| asked.push((*h, targets.to_vec())))?;
        for (h, targets) in asked {
            let estimates: Vec<CostEstimate> = (targets.iter())
                .map(|c| wire::estimate(&self.arm, c, |o| self.view.find(o)))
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
            if let Some(q) = (self.arm).command(c.id, command, |o| self.view.find(o), t) {
                self.send(p, t, q)?;
            }
        }
        Ok(())
    }

    /// The state, when its command or status changed, or a second after the last.
    fn publish_state(&mut self, p: &Ports, t: f64) -> anyhow::Result<()> {
        let (cid, status, _) = self.arm.status();
        let w = self.view.wall_s();
        let (at, last_cid, last_status) = self.published;
        let moving = status == Status::Moving;
        if (cid, status) != (last_cid, last_status) || w - at >= 1.0 || moving {
            p.state.send(wire::state(self.life, t, &self.arm))?;
            self.published = (w, cid, status);
        }
        Ok(())
    }
}

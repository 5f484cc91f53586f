//! `pose-forwarder`: the base's pose → the world model's robot object (id 1), and on a robot
//! with an arm its tool tip → the object `arm-tool`, as a perception agent (§5.5). Each
//! state wakes it; [`perception::forward`] says which are posted.

use std::process::ExitCode;

use clap::Parser;
use ipc_types::arm::ArmState;
use ipc_types::base::BaseState;
use ipc_types::resources::{HalKind, Resources};
use ipc_types::world::WmObservation;
use perception::forward::Forwarder;
use perception::wire;
use runtime::channel::{Receiver, Sender};
use runtime::{Context, Endpoint, Next, Process, Service, Source, Woke};

#[derive(Debug, Parser)]
#[command(name = "pose-forwarder", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// The robot's Resources, `name=hal[@parent],…` (as the launcher passes them): with an arm,
    /// its tool tip is forwarded too.
    #[arg(long, default_value_t = Resources::default())]
    resources: Resources,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let with_arm = a.resources.of_kind(HalKind::Arm).is_some();
    runtime::run(Process::named("pose-forwarder", a.endpoint), |cx| {
        let (node, names) = (cx.node(), cx.names());
        let ports = Ports {
            states: Receiver::open(node, &names.base_state())?,
            arm: (with_arm)
                .then(|| Receiver::open(node, &names.arm_state()))
                .transpose()?,
            observations: Sender::open(node, &names.wm_observation())?,
        };
        Ok((PoseForwarder::default(), ports))
    })
}

struct Ports {
    states: Receiver<BaseState>,
    arm: Option<Receiver<ArmState>>,
    observations: Sender<WmObservation>,
}

/// When the base's pose, and the arm's tool tip (x, y and z as the third value), were last
/// posted.
#[derive(Default)]
struct PoseForwarder {
    base: Forwarder,
    arm: Forwarder,
}

impl Service for PoseForwarder {
    type Key = ();
    type Inputs = Ports;

    fn sources<'a>(&self, p: &'a Ports) -> Vec<((), Source<'a>)> {
        let mut s = vec![((), Source::Notified(p.states.listener()))];
        s.extend((p.arm.iter()).map(|rx| ((), Source::Notified(rx.listener()))));
        s
    }

    fn wake(&mut self, p: &Ports, _: &Woke<'_, ()>, cx: &Context) -> anyhow::Result<Next> {
        let life = cx.life().get();
        let mut latest = None;
        p.states.drain(|s| latest = Some(*s))?;
        if let Some(s) = latest {
            match wire::base_pose(&s) {
                Ok((pose, t)) if self.base.post(pose, t) => {
                    p.observations.send(wire::robot_observation(life, &s))?;
                }
                Ok(_) => {}
                Err(e) => tracing::warn!("{e}: dropped"),
            }
        }
        let mut tool = None;
        if let Some(rx) = &p.arm {
            rx.drain(|s| tool = Some(*s))?;
        }
        if let Some(s) = tool {
            match wire::arm_tool(&s) {
                Ok((at, t)) if self.arm.post(at, t) => {
                    p.observations.send(wire::arm_observation(life, &s))?;
                }
                Ok(_) => {}
                Err(e) => tracing::warn!("{e}: dropped"),
            }
        }
        Ok(Next::Wait)
    }
}

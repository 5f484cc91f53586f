//! `pose-forwarder`: the base's pose → the world model's robot object (id 1), as a perception
//! agent (§5.5). Each base state wakes it; [`perception::forward`] says which are posted.

use std::process::ExitCode;

use clap::Parser;
use ipc_types::base::BaseState;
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
}

fn main() -> ExitCode {
    let a = Args::parse();
    runtime::run(Process::named("pose-forwarder", a.endpoint), |cx| {
        let ports = Ports {
            states: Receiver::open(cx.node(), &cx.names().base_state())?,
            observations: Sender::open(cx.node(), &cx.names().wm_observation())?,
        };
        Ok((PoseForwarder(Forwarder::default()), ports))
    })
}

struct Ports {
    states: Receiver<BaseState>,
    observations: Sender<WmObservation>,
}

struct PoseForwarder(Forwarder);

impl Service for PoseForwarder {
    type Key = ();
    type Inputs = Ports;

    fn sources<'a>(&self, p: &'a Ports) -> Vec<((), Source<'a>)> {
        vec![((), Source::Notified(p.states.listener()))]
    }

    fn wake(&mut self, p: &Ports, _: &Woke<'_, ()>, cx: &Context) -> anyhow::Result<Next> {
        let mut latest = None;
        p.states.drain(|s| latest = Some(*s))?;
        let Some(s) = latest else {
            return Ok(Next::Wait);
        };
        match wire::base_pose(&s) {
            Ok((pose, t)) if self.0.post(pose, t) => {
                p.observations
                    .send(wire::robot_observation(cx.life().get(), &s))?;
            }
            Ok(_) => {}
            Err(e) => tracing::warn!("{e}: dropped"),
        }
        Ok(Next::Wait)
    }
}

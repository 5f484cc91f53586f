//! `pose-forwarder`: the base's pose → the world model's robot object (id 1), as a perception
//! agent (§5.5): each base state wakes it; a pose that moved more than 1 cm or 0.01 rad, or a
//! second after the last, is posted.

use std::process::ExitCode;

use clap::Parser;
use iceoryx2::prelude::*;
use ipc_types::Name;
use ipc_types::base::BaseState;
use ipc_types::channel::{Ipc, Receiver, Sender};
use ipc_types::shell::{self, Endpoint};
use ipc_types::world::{Gaussian, ROBOT, WmObservation};

#[derive(Debug, Parser)]
#[command(name = "pose-forwarder", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
}

fn main() -> ExitCode {
    ipc_types::log::init("pose-forwarder");
    shell::exit("pose-forwarder", run(Args::parse()))
}

fn run(a: Args) -> anyhow::Result<()> {
    ipc_types::shell::catch_stop_signals();
    let (node, names) = a.endpoint.open("pose-forwarder")?;
    let life = conversation::Life::random().get();
    let presence = shell::Presence::open(&node, &names, "pose-forwarder", life)?;
    let states: Receiver<BaseState> = Receiver::open(&node, &names.base_state())?;
    let observations: Sender<WmObservation> = Sender::open(&node, &names.wm_observation())?;
    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let g_state = waitset.attach_notification(states.listener())?;
    let mut last: Option<([f64; 3], f64)> = None;
    presence.ready()?;
    tracing::info!("ready");
    shell::serve(&waitset, |id| {
        if !id.has_event_from(&g_state) {
            return Ok(());
        }
        let mut latest = None;
        states.drain(|s| latest = Some(*s))?;
        let Some(s) = latest else { return Ok(()) };
        let p = s.pose.pose;
        let pose = [p.x, p.y, p.theta];
        let t = s.stamp.as_secs_f64();
        let moved = last.is_none_or(|(q, at)| {
            (q[0] - pose[0]).hypot(q[1] - pose[1]) > 0.01
                || (q[2] - pose[2]).abs() > 0.01
                || t - at >= 1.0
        });
        if !moved {
            return Ok(());
        }
        last = Some((pose, t));
        let c = s.pose.covariance;
        observations.send(WmObservation {
            life,
            stamp: s.stamp,
            source: Name::new("pose-forwarder"),
            object: ROBOT,
            kind: Name::new("robot"),
            name: Name::new("robot"),
            parent: ipc_types::world::WORLD,
            place: [p.x, p.y, 0.0, 0.0, 0.0, p.theta],
            place_var: [
                c[0].max(1e-4),
                c[4].max(1e-4),
                0.0,
                0.0,
                0.0,
                c[8].max(1e-4),
            ],
            speed: [s.velocity.vx, s.velocity.vy, s.velocity.omega],
            size: Gaussian {
                mean: 0.42,
                var: 0.0,
            },
            existence: 1.0,
        })?;
        Ok(())
    })?;
    let _ = presence.stopping();
    tracing::info!("stopped");
    Ok(())
}

//! `leg-detector`: the laser human detector (thesis Algorithm 3) as a perception agent. Each scan
//! wakes it; every human believed (likelihood ≥ `--threshold`) is posted to the world model as an
//! observation of kind `human` with its pose, velocity and likelihood; a human forgotten is posted
//! once more with likelihood 0.

use std::process::ExitCode;

use clap::Parser;
use iceoryx2::prelude::*;
use ipc_types::channel::{Ipc, Receiver, Sender};
use ipc_types::shell::{self, Endpoint};
use ipc_types::sim::LaserScan;
use ipc_types::world::{Gaussian, WmObservation};
use ipc_types::{Name, Stamp};
use perception::legs::{Detector, LegConfig, Scan};

#[derive(Debug, Parser)]
#[command(name = "leg-detector", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// Likelihood from which a human is posted.
    #[arg(long, default_value_t = 0.5)]
    threshold: f64,
}

fn main() -> ExitCode {
    ipc_types::log::init("leg-detector");
    shell::exit("leg-detector", run(Args::parse()))
}

fn run(a: Args) -> anyhow::Result<()> {
    ipc_types::shell::catch_stop_signals();
    let (node, names) = a.endpoint.open("leg-detector")?;
    let life = conversation::Life::random().get();
    let presence = shell::Presence::open(&node, &names, "leg-detector", life)?;
    let scans: Receiver<LaserScan> = Receiver::open(&node, &names.laser())?;
    let observations: Sender<WmObservation> = Sender::open(&node, &names.wm_observation())?;
    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let g_scan = waitset.attach_notification(scans.listener())?;
    let mut det = Detector::new(LegConfig::default());
    // Tracks posted last time, with where they were.
    let mut posted: Vec<(u64, [f64; 2])> = Vec::new();
    tracing::info!("ready");
    presence.ready()?;
    shell::serve(&waitset, |id| {
        if !id.has_event_from(&g_scan) {
            return Ok(());
        }
        let mut latest = None;
        scans.drain(|s| latest = Some(*s))?;
        let Some(s) = latest else { return Ok(()) };
        let p = s.sensor_pose.pose;
        let now = s.stamp.as_secs_f64();
        let scan = Scan {
            pose: [p.x, p.y, p.theta],
            angle_min: f64::from(s.angle_min),
            increment: f64::from(s.angle_increment),
            range_max: f64::from(s.range_max),
            ranges: &s.ranges,
        };
        let humans = det.step(now, &scan);
        let mut now_posted = Vec::new();
        for h in humans.iter().filter(|h| h.existence() >= a.threshold) {
            now_posted.push((h.id, [h.x, h.y]));
            observations.send(with_life(
                life,
                observation(
                    s.stamp,
                    (life, h.id),
                    [h.x, h.y],
                    [h.vx, h.vy],
                    h.existence(),
                ),
            ))?;
        }
        // Forgotten or no longer believed: said once, where it was last, so the world model
        // lets go of it.
        for (gone, at) in posted
            .iter()
            .filter(|(id, _)| !now_posted.iter().any(|(n, _)| n == id))
        {
            observations.send(with_life(
                life,
                observation(s.stamp, (life, *gone), *at, [0.0, 0.0], 0.0),
            ))?;
        }
        posted = now_posted;
        Ok(())
    })?;
    let _ = presence.stopping();
    tracing::info!("stopped");
    Ok(())
}

/// Height of a person's centre of gravity [m].
const PERSON_CENTRE: f64 = 0.9;

fn observation(
    stamp: Stamp,
    track: (u64, u64),
    at: [f64; 2],
    v: [f64; 2],
    existence: f64,
) -> WmObservation {
    WmObservation {
        life: 0,
        stamp,
        source: Name::new("leg-detector"),
        object: 0,
        kind: Name::new("human"),
        // Track numbers start again in each life of the detector: the life's first hex digits
        // keep a new life's "human-1" from being taken for the old one's.
        name: Name::new(&format!("human-{:04x}-{}", track.0 >> 48, track.1)),
        parent: ipc_types::world::WORLD,
        // At the height of a person's centre of gravity, not on the floor: what the PTU aims at
        // when it tracks or photographs them (the floor point right in front of the robot is
        // beyond the PTU's tilt).
        place: [at[0], at[1], PERSON_CENTRE, 0.0, 0.0, v[1].atan2(v[0])],
        place_var: [0.01, 0.01, 0.0, 0.0, 0.0, 0.1],
        speed: [v[0], v[1], 0.0],
        size: Gaussian {
            mean: 0.5,
            var: 0.01,
        },
        existence,
    }
}

/// An observation as this life of the agent sends it.
fn with_life(life: u64, o: WmObservation) -> WmObservation {
    WmObservation { life, ..o }
}

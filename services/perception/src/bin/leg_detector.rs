//! `leg-detector`: the laser human detector (thesis Algorithm 3) as a perception agent. Each scan
//! wakes it; every human believed (likelihood ≥ `--threshold`) is posted to the world model as an
//! observation of kind `human` with its pose, velocity and likelihood; a human forgotten is posted
//! once more with likelihood 0 ([`perception::legs::Posted`]).

use std::process::ExitCode;

use clap::Parser;
use ipc_types::sim::LaserScan;
use ipc_types::world::WmObservation;
use perception::legs::{Detector, LegConfig, Posted};
use perception::wire;
use runtime::channel::{Receiver, Sender};
use runtime::{Context, Endpoint, Next, Process, Service, Source, Woke};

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
    let a = Args::parse();
    runtime::run(Process::named("leg-detector", a.endpoint), |cx| {
        let ports = Ports {
            scans: Receiver::open(cx.node(), &cx.names().laser())?,
            observations: Sender::open(cx.node(), &cx.names().wm_observation())?,
        };
        let detector = LegDetector {
            detector: Detector::new(LegConfig::default()),
            posted: Posted::default(),
            threshold: a.threshold,
        };
        Ok((detector, ports))
    })
}

struct Ports {
    scans: Receiver<LaserScan>,
    observations: Sender<WmObservation>,
}

struct LegDetector {
    detector: Detector,
    posted: Posted,
    threshold: f64,
}

impl Service for LegDetector {
    type Key = ();
    type Inputs = Ports;

    fn sources<'a>(&self, p: &'a Ports) -> Vec<((), Source<'a>)> {
        vec![((), Source::Notified(p.scans.listener()))]
    }

    fn wake(&mut self, p: &Ports, _: &Woke<'_, ()>, cx: &Context) -> anyhow::Result<Next> {
        let mut latest = None;
        p.scans.drain(|s| latest = Some(*s))?;
        let Some(s) = latest else {
            return Ok(Next::Wait);
        };
        let scan = match wire::scan(&s) {
            Ok(scan) => scan,
            Err(e) => {
                tracing::warn!("{e}: dropped");
                return Ok(Next::Wait);
            }
        };
        let humans = self.detector.step(s.stamp.as_secs_f64(), &scan);
        for post in self.posted.update(humans, self.threshold) {
            p.observations
                .send(wire::human_observation(cx.life().get(), s.stamp, &post))?;
        }
        Ok(Next::Wait)
    }
}

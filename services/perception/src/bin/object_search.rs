//! `object-search --objects FILE`: the search for known objects (§7.1.2) as a perception agent.
//! Every picture the PTU takes (`ptu/image`) wakes it; each known object found in it is posted to
//! the world model by its name, at the place its distance and bearing give, with an uncertainty
//! that grows with the distance.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use iceoryx2::prelude::*;
use ipc_types::channel::{Ipc, Sender, SliceReceiver};
use ipc_types::ptu::ImageHeader;
use ipc_types::shell::{self, Endpoint};
use ipc_types::world::{Gaussian, WmObservation};
use ipc_types::{Name, Stamp};
use perception::search::{Found, Known, load, search};

#[derive(Debug, Parser)]
#[command(name = "object-search", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// The catalogue of known objects (TOML: `[[object]]` name, kind, colour, width, height).
    #[arg(long)]
    objects: PathBuf,
}

fn main() -> ExitCode {
    ipc_types::log::init("object-search");
    shell::exit("object-search", run(Args::parse()))
}

fn run(a: Args) -> anyhow::Result<()> {
    ipc_types::shell::catch_stop_signals();
    let known = load(&a.objects)?;
    let (node, names) = a.endpoint.open("object-search")?;
    let life = conversation::Life::random().get();
    let presence = shell::Presence::open(&node, &names, "object-search", life)?;
    let pictures: SliceReceiver<ImageHeader> = SliceReceiver::open(&node, &names.ptu_image())?;
    let observations: Sender<WmObservation> = Sender::open(&node, &names.wm_observation())?;
    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let g_picture = waitset.attach_notification(pictures.listener())?;
    tracing::info!(
        "ready, knows {}",
        known
            .iter()
            .map(|k| k.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    presence.ready()?;
    shell::serve(&waitset, |id| {
        if !id.has_event_from(&g_picture) {
            return Ok(());
        }
        let mut found: Vec<(Stamp, Found, f64)> = Vec::new();
        pictures.drain(|h, px| {
            for f in search(h, px, &known) {
                let height = known
                    .iter()
                    .find(|k| k.name == f.name)
                    .map_or(0.0, |k: &Known| k.height);
                found.push((h.stamp, f, height));
            }
        })?;
        for (stamp, f, height) in found {
            tracing::info!(
                "{} at ({:.2}, {:.2}), {:.2} m away",
                f.name,
                f.x,
                f.y,
                f.distance
            );
            observations.send(with_life(life, observation(stamp, &f, height)))?;
        }
        Ok(())
    })?;
    let _ = presence.stopping();
    tracing::info!("stopped");
    Ok(())
}

fn observation(stamp: Stamp, f: &Found, height: f64) -> WmObservation {
    // A pixel of width error is a few per cent of the distance; the bearing is better known.
    let along = (0.05 * f.distance).powi(2) + 0.01;
    WmObservation {
        life: 0,
        stamp,
        source: Name::new("object-search"),
        object: 0,
        kind: Name::new(&f.kind),
        name: Name::new(&f.name),
        parent: ipc_types::world::WORLD,
        place: [f.x, f.y, height / 2.0, 0.0, 0.0, 0.0],
        place_var: [along, along, 0.01, 0.0, 0.0, 0.0],
        speed: [0.0; 3],
        size: Gaussian {
            mean: height,
            var: 0.01,
        },
        existence: 0.9,
    }
}

/// An observation as this life of the agent sends it.
fn with_life(life: u64, o: WmObservation) -> WmObservation {
    WmObservation { life, ..o }
}

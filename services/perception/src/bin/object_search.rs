//! `object-search --objects FILE`: the search for known objects (§7.1.2) as a perception agent.
//! Every picture the PTU takes (`ptu/image`) wakes it; each known object found in it is posted to
//! the world model by its name, at the place its distance and bearing give.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use ipc_types::ptu::ImageHeader;
use ipc_types::world::WmObservation;
use perception::search::{Known, load, search};
use perception::wire;
use runtime::channel::{Sender, SliceReceiver};
use runtime::{Context, Endpoint, Next, Process, Service, Source, Woke};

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
    let a = Args::parse();
    runtime::run(Process::named("object-search", a.endpoint), |cx| {
        let known = load(&a.objects)?;
        let names: Vec<&str> = known.iter().map(|k| k.name.as_str()).collect();
        tracing::info!("knows {}", names.join(", "));
        let ports = Ports {
            pictures: SliceReceiver::open(cx.node(), &cx.names().ptu_image())?,
            observations: Sender::open(cx.node(), &cx.names().wm_observation())?,
        };
        Ok((ObjectSearch { known }, ports))
    })
}

struct Ports {
    pictures: SliceReceiver<ImageHeader>,
    observations: Sender<WmObservation>,
}

struct ObjectSearch {
    known: Vec<Known>,
}

impl Service for ObjectSearch {
    type Key = ();
    type Inputs = Ports;

    fn sources<'a>(&self, p: &'a Ports) -> Vec<((), Source<'a>)> {
        vec![((), Source::Notified(p.pictures.listener()))]
    }

    fn wake(&mut self, p: &Ports, _: &Woke<'_, ()>, cx: &Context) -> anyhow::Result<Next> {
        let mut found = Vec::new();
        p.pictures.drain(|h, px| {
            for f in search(h, px, &self.known) {
                let height = (self.known.iter())
                    .find(|k| k.name == f.name)
                    .map_or(0.0, |k| k.height);
                tracing::info!(
                    "{} at ({:.2}, {:.2}), {:.2} m away",
                    f.name,
                    f.x,
                    f.y,
                    f.distance
                );
                found.push(wire::object_observation(
                    cx.life().get(),
                    h.stamp,
                    &f,
                    height,
                ));
            }
        })?;
        for o in found {
            p.observations.send(o)?;
        }
        Ok(Next::Wait)
    }
}

//! `world-model`: the robot's world model as its own process (thesis §5.4). Perception agents post
//! observations, people and uTasks edit; every change is announced, the whole model published in
//! shared memory as a `[WmObject]` slice, and stored in SQLite (an edit before its reply, sensor
//! updates together a moment later: `world_model::store::SAVE_AFTER`).

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Parser;
use iceoryx2::prelude::*;
use ipc_types::channel::{Ipc, Receiver, Sender, SliceReceiver, SliceSender};
use ipc_types::services::ServiceNames;
use ipc_types::world::{
    FACE_FRONT, FACE_PICTURE, TextureHeader, WALL_SEGMENT, WallGeometry, WmChange, WmCommand,
    WmCommandKind, WmObject, WmObservation, WmReply, WmSnapshotHeader,
};
use ipc_types::{Message, ReplyStatus, Stamp};
use world_model::answers::Answers;
use world_model::model::{Change, WorldModel};
use world_model::store::{Picture, Store, Texture, Unsaved};

#[derive(Debug, Parser)]
#[command(name = "world-model", version, about)]
struct Args {
    #[arg(long, default_value = "rolloottori")]
    robot: String,
    #[arg(long, default_value = "actionpool")]
    domain: String,
    #[arg(long, default_value = "/tmp/actionpool")]
    domain_root: PathBuf,
    /// The SQLite database (created if missing).
    #[arg(long, default_value = "/tmp/actionpool/world.db")]
    db: PathBuf,
    /// A world file (TOML): its wall segments are added as `wall_segment` objects when the model
    /// has none of that name (the map given to the robot, §7.2.2 reads segment sizes from it).
    #[arg(long)]
    world: Option<PathBuf>,
    /// Robot-clock seconds per wall-clock second: the model's own stamps (edits, snapshots) are
    /// robot time, so they go on where they were when the model restarts.
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
}

/// Late readers get the latest snapshot at least this often.
const REFRESH: Duration = Duration::from_secs(1);

fn main() -> ExitCode {
    ipc_types::log::init("world-model");
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(a: Args) -> anyhow::Result<()> {
    ipc_types::shell::catch_stop_signals();
    let config = ipc_types::domain::config(&a.domain, &a.domain_root)?;
    let names = ServiceNames::new(&a.robot)?;
    let node = NodeBuilder::new()
        .name(&NodeName::new("world-model").context("node name")?)
        .config(&config)
        .create::<Ipc>()
        .context("creating the iceoryx2 node")?;
    if let Some(dir) = a.db.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let life = conversation::Life::random();
    let clock = ipc_types::shell::RobotClock::open(&node, &names, a.time_scale)?;
    let stamp = || Stamp::from_secs_f64(clock.now());
    let store = Store::open(&a.db)?;
    let mut model = WorldModel::from_objects(store.load()?);
    tracing::info!(
        "{} object(s) from {}",
        model.objects().count(),
        a.db.display()
    );
    if let Some(path) = &a.world {
        let world = robot::world::World::load(path).map_err(|e| anyhow::anyhow!("{e}"))?;
        for c in seed_segments(&mut model, &world, stamp())? {
            store.save(model.get(c.object).context("a seeded segment")?)?;
        }
    }
    let observations: Receiver<WmObservation> = Receiver::open(&node, &names.wm_observation())?;
    let commands: Receiver<WmCommand> = Receiver::open(&node, &names.wm_command())?;
    let replies: Sender<WmReply> = Sender::open(&node, &names.wm_reply())?;
    let changes: Sender<WmChange> = Sender::open(&node, &names.wm_change())?;
    let textures: SliceReceiver<TextureHeader> = SliceReceiver::open(&node, &names.wm_texture())?;
    let pictures: SliceSender<TextureHeader> =
        SliceSender::open(&node, &names.wm_picture(), 320 * 240 * 3)?;
    let snapshot: SliceSender<WmSnapshotHeader, WmObject> =
        SliceSender::open(&node, &names.wm_snapshot(), 256)?;
    let publish = |model: &WorldModel| -> anyhow::Result<()> {
        let objects: Vec<WmObject> = model.objects().copied().collect();
        snapshot.send(
            WmSnapshotHeader {
                life: life.get(),
                stamp: stamp(),
                seq: model.seq(),
                count: objects.len() as u64,
            },
            &objects,
        )?;
        Ok(())
    };
    publish(&model)?;

    let mut answers = Answers::new(256);
    let mut unsaved = Unsaved::default();
    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let g_obs = waitset.attach_notification(observations.listener())?;
    let g_cmd = waitset.attach_notification(commands.listener())?;
    let g_tex = waitset.attach_notification(textures.listener())?;
    let presence = ipc_types::shell::Presence::open(&node, &names, "world-model", life.get())?;
    presence.ready()?;
    tracing::info!("ready (life {life})");
    ipc_types::shell::serve_until(&waitset, |woke| {
        let mut obs = Vec::new();
        let mut cmds = Vec::new();
        let mut texs: Vec<(TextureHeader, Vec<u8>)> = Vec::new();
        if woke.by(&g_obs) {
            let _ = observations.drain(|o| obs.push(*o));
        }
        if woke.by(&g_cmd) {
            let _ = commands.drain(|c| cmds.push(*c));
        }
        if woke.by(&g_tex) {
            let _ = textures.drain(|h, px| texs.push((*h, px.to_vec())));
        }
        // Edits' replies, sent once the edits are on disk.
        let mut answered: Vec<WmReply> = Vec::new();
        let mut changed: Vec<Change> = obs.iter().map(|o| model.observe(o)).collect();
        // People whose evidence stopped coming are let go (a lost "gone" heals itself).
        changed.extend(model.expire(stamp()));
        for c in &cmds {
            // Reading the pictures changes nothing: a repeat is answered afresh.
            if c.kind == WmCommandKind::SendPictures {
                let reply = send_pictures(&store, &pictures, c, life.get())?;
                replies.send(reply)?;
                continue;
            }
            if let Some(before) = answers.get(c.id) {
                answered.push(before);
                continue;
            }
            let reply = match model.edit(c, stamp()) {
                Ok(change) => {
                    changed.push(change);
                    WmReply {
                        life: life.get(),
                        id: c.id,
                        status: ReplyStatus::Ok.into(),
                        object: change.object,
                        ..Default::default()
                    }
                }
                Err(e) => WmReply {
                    life: life.get(),
                    id: c.id,
                    status: ReplyStatus::Rejected.into(),
                    object: c.object.id,
                    message: Message::new(&e.to_string()),
                },
            };
            answers.record(reply);
            answered.push(reply);
        }
        // A texture (a picture of an object, §7.2.2): stored, and named by the object's
        // pic_front (face 0) or pic_back (face 1); a picture for stitching is kept beside it.
        // Each is answered (when its sender asked, `request`) once it is on disk.
        let mut stored: Vec<WmReply> = Vec::new();
        for (h, px) in &texs {
            let Some(mut o) = model.get(h.object).copied() else {
                tracing::warn!("texture for unknown object {} dropped", h.object);
                if h.request != 0 {
                    stored.push(WmReply {
                        life: life.get(),
                        id: h.request,
                        status: ReplyStatus::Rejected.into(),
                        object: h.object,
                        message: Message::new(&format!("no object {} in the model", h.object)),
                    });
                }
                continue;
            };
            if h.request != 0 {
                stored.push(WmReply {
                    life: life.get(),
                    id: h.request,
                    status: ReplyStatus::Ok.into(),
                    object: h.object,
                    ..Default::default()
                });
            }
            if h.face == FACE_PICTURE {
                let picture = Picture {
                    object: h.object,
                    index: h.index,
                    view: h.view,
                    pixels: px.clone(),
                };
                store.save_picture(&picture, stamp())?;
                continue;
            }
            let format = match h.format.known() {
                ipc_types::ptu::PixelFormat::Rgb8 => "rgb8",
                ipc_types::ptu::PixelFormat::Gray8 => "gray8",
            };
            let texture = Texture {
                id: 0,
                object: h.object,
                face: h.face,
                width: h.width,
                height: h.height,
                format: format.into(),
                pixels: px.clone(),
            };
            let id = store.save_texture(&texture, stamp())?;
            if h.face == FACE_FRONT {
                o.texture_front = id;
            } else {
                o.texture_back = id;
            }
            let cmd = WmCommand {
                life: life.get(),
                id: 0,
                kind: WmCommandKind::Set.into(),
                fields: ipc_types::world::fields::TEXTURES,
                object: o,
            };
            match model.edit(&cmd, stamp()) {
                Ok(change) => changed.push(change),
                Err(e) => tracing::warn!("texture {id} not attached: {e}"),
            }
        }
        // Announced first: whoever reacts (an EL, a uTask) need not wait for the disk.
        if !changed.is_empty() {
            publish(&model)?;
        }
        for c in &changed {
            changes.send(WmChange {
                life: life.get(),
                stamp: stamp(),
                seq: model.seq(),
                object: c.object,
                kind: c.kind.into(),
            })?;
        }
        let now = Instant::now();
        for c in &changed {
            unsaved.note(c, now);
        }
        // Then stored, in one transaction: at once when someone waits for an answer (an edit) or
        // a picture came (its row is written already; the object naming it goes with it), else
        // in a wake-up of its own a while later (`SAVE_AFTER`).
        let at_once = !answered.is_empty() || !texs.is_empty();
        if at_once || unsaved.due().is_some_and(|t| now >= t) {
            unsaved.save(&store, &model)?;
        }
        for r in answered.into_iter().chain(stored) {
            replies.send(r)?;
        }
        snapshot.refresh()?;
        presence.refresh();
        let timeout = unsaved
            .due()
            .map_or(REFRESH, |t| t.saturating_duration_since(now).min(REFRESH));
        Ok(ControlFlow::Continue(timeout))
    })?;
    let _ = presence.stopping();
    unsaved.save(&store, &model)?;
    tracing::info!("stopped");
    Ok(())
}

/// Publishes the pictures kept of `c.object.id` with the command's id; the reply, sent after
/// them, counts them (so a reader that has the reply has every picture in its queue).
fn send_pictures(
    store: &Store,
    out: &SliceSender<TextureHeader>,
    c: &WmCommand,
    life: u64,
) -> anyhow::Result<WmReply> {
    let pictures = store.pictures(c.object.id)?;
    for p in &pictures {
        out.send(
            TextureHeader {
                life,
                id: c.id,
                request: 0,
                object: p.object,
                face: FACE_PICTURE,
                index: p.index,
                width: p.view.width,
                height: p.view.height,
                format: p.view.format,
                view: p.view,
            },
            &p.pixels,
        )?;
    }
    Ok(WmReply {
        life,
        id: c.id,
        status: ReplyStatus::Ok.into(),
        object: pictures.len() as u64,
        message: Message::new(&format!("{} picture(s)", pictures.len())),
    })
}

/// Adds the world's wall segments the model does not have yet (by name).
fn seed_segments(
    model: &mut WorldModel,
    world: &robot::world::World,
    now: Stamp,
) -> anyhow::Result<Vec<Change>> {
    let mut added = Vec::new();
    for s in &world.segments {
        let known = model
            .objects()
            .any(|o| o.kind.as_str() == WALL_SEGMENT && o.name.as_str() == s.name);
        if known {
            continue;
        }
        let geometry = WallGeometry {
            from: s.from,
            to: s.to,
            bottom: s.bottom,
            height: s.top - s.bottom,
        };
        let cmd = WmCommand {
            life: 0,
            id: 0,
            kind: WmCommandKind::Add.into(),
            fields: ipc_types::world::fields::ALL,
            object: geometry.to_object(&s.name),
        };
        added.push(model.edit(&cmd, now)?);
    }
    if !added.is_empty() {
        tracing::info!("{} wall segment(s) from the world file", added.len());
    }
    Ok(added)
}

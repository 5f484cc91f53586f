//! The world model's shell: observations, edits and textures wake it. Each wake-up applies them
//! to the model, announces what changed (the snapshot first: whoever reacts, an EL or a uTask,
//! need not wait for the disk), stores it in one transaction — at once when someone waits for an
//! answer (an edit) or a picture came, else in a wake-up of its own a moment later
//! ([`world_model::store::SAVE_AFTER`]) — and then answers.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use ipc_types::Stamp;
use ipc_types::world::{
    FACE_PICTURE, TextureHeader, WALL_SEGMENT, WmChange, WmCommand, WmCommandKind, WmObject,
    WmObservation, WmReply, WmSnapshotHeader,
};
use runtime::RobotClock;
use runtime::channel::{Receiver, Sender, SliceReceiver, SliceSender};
use runtime::{Context, Next, Service, Source, Woke};
use world_model::answers::Answers;
use world_model::model::{Change, WorldModel};
use world_model::store::{Store, Unsaved};
use world_model::wire::{self, Stored};

/// Late readers get the latest snapshot at least this often.
const REFRESH: Duration = Duration::from_secs(1);
/// Edits whose answers are kept for repeats.
const ANSWERS_KEPT: usize = 256;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Key {
    Observations,
    Commands,
    Textures,
}

pub struct Ports {
    observations: Receiver<WmObservation>,
    commands: Receiver<WmCommand>,
    textures: SliceReceiver<TextureHeader>,
    replies: Sender<WmReply>,
    changes: Sender<WmChange>,
    pictures: SliceSender<TextureHeader>,
    snapshot: SliceSender<WmSnapshotHeader, WmObject>,
}

pub struct WorldModelService {
    model: WorldModel,
    store: Store,
    clock: RobotClock,
    life: u64,
    answers: Answers,
    unsaved: Unsaved,
}

/// What one wake-up did: the changes to announce, the answers to send once on disk, and
/// whether to store at once.
#[derive(Default)]
struct Step {
    changed: Vec<Change>,
    replies: Vec<WmReply>,
    at_once: bool,
}

pub fn open(
    cx: &Context,
    db: &Path,
    world: Option<&Path>,
    time_scale: f64,
) -> anyhow::Result<(WorldModelService, Ports)> {
    let (node, names) = (cx.node(), cx.names());
    if let Some(dir) = db.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let store = Store::open(db)?;
    let model = WorldModel::from_objects(store.load()?);
    tracing::info!(
        "{} object(s) from {}",
        model.objects().count(),
        db.display()
    );
    let mut service = WorldModelService {
        model,
        store,
        clock: RobotClock::open(node, names, time_scale)?,
        life: cx.life().get(),
        answers: Answers::new(ANSWERS_KEPT),
        unsaved: Unsaved::default(),
    };
    if let Some(path) = world {
        service.seed_segments(path)?;
    }
    let ports = Ports {
        observations: Receiver::open(node, &names.wm_observation())?,
        commands: Receiver::open(node, &names.wm_command())?,
        textures: SliceReceiver::open(node, &names.wm_texture())?,
        replies: Sender::open(node, &names.wm_reply())?,
        changes: Sender::open(node, &names.wm_change())?,
        pictures: SliceSender::open(node, &names.wm_picture(), 320 * 240 * 3)?,
        snapshot: SliceSender::open(node, &names.wm_snapshot(), 256)?,
    };
    service.publish(&ports)?;
    Ok((service, ports))
}

impl Service for WorldModelService {
    type Key = Key;
    type Inputs = Ports;

    fn sources<'a>(&self, p: &'a Ports) -> Vec<(Key, Source<'a>)> {
        vec![
            (
                Key::Observations,
                Source::Notified(p.observations.listener()),
            ),
            (Key::Commands, Source::Notified(p.commands.listener())),
            (Key::Textures, Source::Notified(p.textures.listener())),
        ]
    }

    fn wake(&mut self, p: &Ports, woke: &Woke<'_, Key>, _: &Context) -> anyhow::Result<Next> {
        let mut step = Step::default();
        if woke.by(Key::Observations) {
            let mut obs = Vec::new();
            let _ = p.observations.drain(|o| obs.push(*o));
            step.changed = obs.iter().map(|o| self.model.observe(o)).collect();
        }
        // People whose evidence stopped coming are let go (a lost "gone" heals itself).
        step.changed.extend(self.model.expire(self.stamp()));
        if woke.by(Key::Commands) {
            let mut cmds = Vec::new();
            let _ = p.commands.drain(|c| cmds.push(*c));
            for c in &cmds {
                self.on_command(p, c, &mut step)?;
            }
        }
        if woke.by(Key::Textures) {
            let mut texs = Vec::new();
            let _ = p.textures.drain(|h, px| texs.push((*h, px.to_vec())));
            step.at_once |= !texs.is_empty();
            for (h, px) in &texs {
                self.on_texture(h, px, &mut step)?;
            }
        }
        self.announce(p, &step.changed)?;
        let now = Instant::now();
        for c in &step.changed {
            self.unsaved.note(c, now);
        }
        if step.at_once || self.unsaved.due().is_some_and(|t| now >= t) {
            self.unsaved.save(&self.store, &self.model)?;
        }
        for r in step.replies {
            p.replies.send(r)?;
        }
        p.snapshot.refresh()?;
        let due = self.unsaved.due().map(|t| t.saturating_duration_since(now));
        Ok(Next::WaitAtMost(due.map_or(REFRESH, |d| d.min(REFRESH))))
    }

    fn stop(&mut self, _: &Ports, _: &Context) -> anyhow::Result<()> {
        self.unsaved.save(&self.store, &self.model)?;
        Ok(())
    }
}

impl WorldModelService {
    fn stamp(&self) -> Stamp {
        Stamp::from_secs_f64(self.clock.now())
    }

    /// An edit, answered once it is on disk (a repeat gets the first answer again); reading the
    /// pictures changes nothing and is answered at once, afresh.
    fn on_command(&mut self, p: &Ports, c: &WmCommand, step: &mut Step) -> anyhow::Result<()> {
        if c.kind == WmCommandKind::SendPictures {
            let pictures = self.store.pictures(c.object.id)?;
            for pic in &pictures {
                (p.pictures).send(wire::picture_sent(self.life, c.id, pic), &pic.pixels)?;
            }
            p.replies
                .send(wire::pictures_sent(self.life, c.id, pictures.len()))?;
            return Ok(());
        }
        step.at_once = true;
        if let Some(before) = self.answers.get(c.id) {
            step.replies.push(before);
            return Ok(());
        }
        let reply = match self.model.edit(c, self.stamp()) {
            Ok(change) => {
                step.changed.push(change);
                wire::reply(self.life, c.id, change.object, Ok(()))
            }
            Err(e) => wire::reply(self.life, c.id, c.object.id, Err(e.to_string())),
        };
        self.answers.record(reply);
        step.replies.push(reply);
        Ok(())
    }

    /// A texture (a picture of an object, §7.2.2) stored and named by the object's pic_front or
    /// pic_back, or a picture for stitching kept beside it; answered (when its sender asked,
    /// `request`) once it is on disk.
    fn on_texture(&mut self, h: &TextureHeader, px: &[u8], step: &mut Step) -> anyhow::Result<()> {
        let answer = |outcome| wire::reply(self.life, h.request, h.object, outcome);
        let Some(object) = self.model.get(h.object).copied() else {
            tracing::warn!("texture for unknown object {} dropped", h.object);
            let why = format!("no object {} in the model", h.object);
            step.replies
                .extend((h.request != 0).then(|| answer(Err(why))));
            return Ok(());
        };
        let stored = match wire::stored(h, px) {
            Ok(s) => s,
            Err(e) => {
                tracing::warn!("{e}: dropped");
                step.replies
                    .extend((h.request != 0).then(|| answer(Err(e.to_string()))));
                return Ok(());
            }
        };
        step.replies
            .extend((h.request != 0).then(|| answer(Ok(()))));
        match stored {
            Stored::Picture(picture) => self.store.save_picture(&picture, self.stamp())?,
            Stored::Texture(texture) => {
                debug_assert_ne!(h.face, FACE_PICTURE);
                let id = self.store.save_texture(&texture, self.stamp())?;
                let edit = wire::attach_texture(self.life, object, h.face, id);
                match self.model.edit(&edit, self.stamp()) {
                    Ok(change) => step.changed.push(change),
                    Err(e) => tracing::warn!("texture {id} not attached: {e}"),
                }
            }
        }
        Ok(())
    }

    /// The whole model, then each change, when something changed.
    fn announce(&self, p: &Ports, changed: &[Change]) -> anyhow::Result<()> {
        if changed.is_empty() {
            return Ok(());
        }
        self.publish(p)?;
        for c in changed {
            (p.changes).send(wire::change(self.life, self.stamp(), self.model.seq(), c))?;
        }
        Ok(())
    }

    fn publish(&self, p: &Ports) -> anyhow::Result<()> {
        let objects: Vec<WmObject> = self.model.objects().copied().collect();
        let header = wire::snapshot(self.life, self.stamp(), self.model.seq(), objects.len());
        p.snapshot.send(header, &objects)?;
        Ok(())
    }

    /// Adds the world file's wall segments the model does not have yet (by name).
    fn seed_segments(&mut self, path: &Path) -> anyhow::Result<()> {
        let world =
            world_and_bodies::world::World::load(path).map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut added = 0;
        for s in &world.segments {
            let known = (self.model.objects())
                .any(|o| o.kind.as_str() == WALL_SEGMENT && o.name.as_str() == s.name);
            if known {
                continue;
            }
            let change = self.model.edit(&wire::add_segment(s), self.stamp())?;
            let object = self.model.get(change.object).context("a seeded segment")?;
            self.store.save(object)?;
            added += 1;
        }
        if added > 0 {
            tracing::info!("{added} wall segment(s) from the world file");
        }
        Ok(())
    }
}

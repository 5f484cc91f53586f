//! Experiment 2 (§7.1.2, Fig. 7.4): on MARY, "photograph a human" and "search for an object"
//! time-share the PTU. The search is permanent and of low priority: it turns the camera somewhere
//! at random and takes a picture, again and again, and the object search agent looks for the
//! known objects in each. "Photograph a human" holds its Task open with a placeholder whose
//! "human entered" EL adds an "Update texture" Action for every person who appears: the PTU turns
//! to them, takes a picture, and the picture becomes their texture.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::bail;
use ipc_types::Resource;
use ipc_types::pool::{PoolCommand, PoolCommandKind};
use ipc_types::world::{WmObject, WmSnapshotHeader};
use runtime::channel::SliceReceiver;
use serde::Serialize;

use super::{Args, Config, Follow, Runs, Summary, launch, write_artefacts};

/// A person photographed: the human object and what its texture shows.
#[derive(Debug, Clone, Serialize)]
pub struct Photographed {
    pub object: u64,
    pub texture: u64,
    /// Share of the picture that is a person's shirt or skin (someone is in it).
    pub person_share: f64,
    /// The file it is written to.
    pub file: String,
}

/// What experiment 2 measured.
#[derive(Debug, Clone, Serialize)]
pub struct PhotoReport {
    /// Times each Action kind ran on the PTU pool: the runs the pool sent its executor (each run
    /// once, however often it was sent; the pool's status, sampled, could miss a short one).
    pub searches: usize,
    pub photographs: usize,
    /// Times a person appeared (a new human believed in, the EL's view).
    pub people_seen: usize,
    pub photographed: Vec<Photographed>,
    /// Where the object search placed each known object, and how far that is from where it is.
    pub found: Vec<(String, [f64; 2], f64)>,
}

/// Share of pixels within 40 of `colours`.
fn share_of(pixels: &[u8], colours: &[[u8; 3]]) -> f64 {
    let n = pixels.len() / 3;
    let hits = pixels
        .chunks_exact(3)
        .filter(|p| {
            colours
                .iter()
                .any(|c| p.iter().zip(c).all(|(a, b)| a.abs_diff(*b) <= 40))
        })
        .count();
    hits as f64 / n.max(1) as f64
}

pub fn run(
    a: &Args,
    config: &Config,
    world: &sim::world::World,
    dir: &Path,
    world_file: Option<&Path>,
) -> anyhow::Result<Summary> {
    let graph = launch(a, config, dir, &world.name, world_file)?;
    let robot = &graph.robot;
    let mut follow = Follow::open(robot)?;
    follow.start_chaos(a, robot)?;
    let snapshots: SliceReceiver<WmSnapshotHeader, WmObject> =
        SliceReceiver::open(&robot.node, &robot.names.wm_snapshot())?;
    let mut runs = Runs::open(robot, Resource::named("ptu"))?;
    add_tasks(robot, &follow)?;
    // The known objects in this world, read once (the catalogue is a file).
    let known = known_objects(world);
    let deadline = graph.started + Duration::from_secs_f64(a.timeout);
    let mut report = PhotoReport {
        searches: 0,
        photographs: 0,
        people_seen: 0,
        photographed: Vec::new(),
        found: Vec::new(),
    };
    let mut latest: Vec<WmObject> = Vec::new();
    let mut textured: Vec<(u64, u64)> = Vec::new();
    let mut believed: Vec<u64> = Vec::new();
    while follow.now() < a.duration && Instant::now() < deadline {
        follow.step(Duration::from_millis(200))?;
        runs.drain(|h| {
            let file = h.action_file.as_str();
            if file.ends_with("LookAround.xml") {
                report.searches += 1;
            } else if file.ends_with("UpdateTexture.xml") {
                report.photographs += 1;
                eprintln!(
                    "  [{:7.1} s] PTU pool runs \"Update texture\": photographing a person",
                    follow.now()
                );
            }
        })?;
        snapshots.drain(|_, objects| latest = objects.to_vec())?;
        note(
            &latest,
            &known,
            follow.now(),
            &mut report,
            &mut textured,
            &mut believed,
        );
    }
    follow.step(Duration::ZERO)?;
    let chaos = follow.end_chaos(robot)?;
    // Where the object is now (the search fuses every look into it).
    for f in &mut report.found {
        if let (Some(o), Some(k)) = (
            latest.iter().find(|o| o.name.as_str() == f.0),
            known.iter().find(|k| k.0 == f.0),
        ) {
            f.1 = [o.place[0], o.place[1]];
            f.2 = (o.place[0] - k.1[0]).hypot(o.place[1] - k.1[1]);
        }
    }
    let store = world_model::store::Store::open(&graph.root.join("world.db"))?;
    photographs(&store, world, dir, &textured, &mut report)?;
    apctl::world::write_x3d(&latest, Some(&store), &dir.join("world.x3d"))?;
    drop(store);
    let wall_time = graph.started.elapsed().as_secs_f64();
    drop((snapshots, runs));
    let ended = follow.finish();
    let truth = &ended.truth;
    let recorded = graph.stop();

    let (problems, with_person) = judge(&report, &known);
    let headline = format!(
        "{} search look(s) and {} photograph(s) shared the PTU; {with_person} texture(s) show a person; found {}; {:.0} s robot time in {wall_time:.0} s",
        report.searches,
        report.photographs,
        report
            .found
            .iter()
            .map(|f| format!("`{}` {:.2} m off", f.0, f.2))
            .collect::<Vec<_>>()
            .join(", "),
        truth.stamp.as_secs_f64()
    );
    let summary = Summary {
        photo: Some(report),
        ..Summary::new(a, headline, &ended, wall_time, problems)
    }
    .with_chaos(chaos);
    write_artefacts(dir, summary, recorded, a.name.slug())
}

/// The experiment's two Tasks on the PTU pool.
fn add_tasks(robot: &apctl::connect::Robot, follow: &Follow) -> anyhow::Result<()> {
    for (file, what) in [
        ("SearchObject.xml", "search for an object"),
        ("PhotographHuman.xml", "photograph a human"),
    ] {
        let cmd = PoolCommand {
            kind: PoolCommandKind::AddTask.into(),
            file: file.into(),
            instances: 1,
            ..Default::default()
        };
        let reply = apctl::command::send(robot, Resource::named("ptu"), cmd)?;
        if reply.status != ipc_types::ReplyStatus::Ok {
            bail!("the PTU pool refused {file}: {}", reply.message.as_str());
        }
        eprintln!(
            "  [{:7.1} s] Task \"{what}\" added to the PTU pool",
            follow.now()
        );
    }
    Ok(())
}

/// What one snapshot of the world shows: people newly believed, new textures of people, and
/// known objects the search found for the first time.
fn note(
    latest: &[WmObject],
    known: &[(String, [f64; 2])],
    now: f64,
    report: &mut PhotoReport,
    textured: &mut Vec<(u64, u64)>,
    believed: &mut Vec<u64>,
) {
    for o in latest {
        if o.kind.as_str() == "human" && o.existence >= 0.7 && !believed.contains(&o.id) {
            believed.push(o.id);
            report.people_seen += 1;
        }
        if o.kind.as_str() == "human"
            && o.texture_front != 0
            && !textured
                .iter()
                .any(|(id, t)| *id == o.id && *t == o.texture_front)
        {
            textured.push((o.id, o.texture_front));
            eprintln!(
                "  [{:7.1} s] person {} has a new texture ({})",
                now, o.id, o.texture_front
            );
        }
        if let Some(k) = known.iter().find(|k| k.0 == o.name.as_str())
            && !report.found.iter().any(|f| f.0 == k.0)
        {
            let off = (o.place[0] - k.1[0]).hypot(o.place[1] - k.1[1]);
            eprintln!(
                "  [{:7.1} s] the object search found `{}` at ({:.2}, {:.2}), {off:.2} m from where it is",
                now, k.0, o.place[0], o.place[1]
            );
            report
                .found
                .push((k.0.clone(), [o.place[0], o.place[1]], off));
        }
    }
}

/// Each person's texture as a PNG in `dir`, with the share of it that shows a person.
fn photographs(
    store: &world_model::store::Store,
    world: &sim::world::World,
    dir: &Path,
    textured: &[(u64, u64)],
    report: &mut PhotoReport,
) -> anyhow::Result<()> {
    let colours = super::textures::person_colours(world);
    for (object, texture) in textured {
        let Some(t) = store.texture(*texture)? else {
            continue;
        };
        let file = format!("person-{object}-texture{texture}.png");
        apctl::hal::write_png(
            &dir.join(&file),
            &super::textures::rgb(t.width, t.height),
            &t.pixels,
        )?;
        report.photographed.push(Photographed {
            object: *object,
            texture: *texture,
            person_share: share_of(&t.pixels, &colours),
            file,
        });
    }
    Ok(())
}

/// What fails the run: no search, nobody photographed, a known object never found or placed
/// more than 0.5 m from where it is; and how many textures show a person.
fn judge(report: &PhotoReport, known: &[(String, [f64; 2])]) -> (Vec<String>, usize) {
    let mut problems = Vec::new();
    if report.searches == 0 {
        problems.push("the search never ran".into());
    }
    let with_person = report
        .photographed
        .iter()
        .filter(|p| p.person_share >= 0.05)
        .count();
    if with_person == 0 {
        problems.push("nobody was photographed (no human's texture shows a person)".into());
    }
    for (name, _) in known {
        match report.found.iter().find(|f| f.0 == *name) {
            None => problems.push(format!("`{name}` was never found")),
            Some(f) if f.2 > 0.5 => {
                problems.push(format!("`{name}` was placed {:.2} m from where it is", f.2))
            }
            Some(_) => {}
        }
    }
    (problems, with_person)
}

/// The objects the search knows (the catalogue the robot's object-search reads) that are in the
/// world, with where they are.
fn known_objects(world: &sim::world::World) -> Vec<(String, [f64; 2])> {
    let catalogue = perception_catalogue();
    world
        .objects
        .iter()
        .filter(|o| catalogue.contains(&o.name))
        .map(|o| (o.name.clone(), o.at))
        .collect()
}

/// Names in `launch/objects/known.toml` (what the shipped robots' object-search knows).
fn perception_catalogue() -> Vec<String> {
    perception::search::load(Path::new("launch/objects/known.toml"))
        .map(|v| v.into_iter().map(|k| k.name).collect())
        .unwrap_or_default()
}

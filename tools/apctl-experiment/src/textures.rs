//! Experiments 4, 5 and 6 (§7.2.2–7.2.4): wall segments texture mapped by the base and the PTU,
//! with or without the "human too close" exception, and — in 6 — the "greet humans" Task sharing
//! the PTU while the base pool works through the segments.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail};
use ipc_types::executor::Utterance;
use ipc_types::pool::{PoolCommand, PoolCommandKind, TargetArg};
use ipc_types::world::{WALL_SEGMENT, WmObject, WmSnapshotHeader};
use ipc_types::{Name as WireName, Resource};
use runtime::channel::{Receiver, SliceReceiver};
use serde::Serialize;

use super::{Args, Config, Follow, Name, Runs, Summary, launch, write_artefacts};

/// How the stitched texture of a segment compares with the simulator's ground truth.
#[derive(Debug, Clone, Serialize)]
pub struct TextureReport {
    pub segment: String,
    pub object: u64,
    pub width: u32,
    pub height: u32,
    /// Mean absolute difference per channel (0–255), and the share of texels within 24 of it.
    pub mean_abs_error: f64,
    pub within_24: f64,
    /// Share of texels no picture saw (mid grey).
    pub unseen: f64,
    /// Share of texels that show a person (a shirt's or skin colour where the wall is another).
    pub person_share: f64,
    /// Pictures kept of the segment (written as `picture-<segment>-<index>.png`).
    pub pictures: usize,
    /// Robot time the texture was stored [s].
    pub textured_s: Option<f64>,
}

/// What the PTU pool did in a texturing run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PtuReport {
    /// Picture Actions the PTU pool ran, and how often it sent one to its executor (an
    /// interrupted one runs again). Every count here is of runs sent, each once.
    pub pictures: usize,
    pub picture_runs: usize,
    /// Times it ran the plan of "Track human" (the exception) and of "Greet human".
    pub tracks: usize,
    pub greets: usize,
}

/// A greeting the robot said (experiment 6), and what the base pool was doing then.
#[derive(Debug, Clone, Serialize)]
pub struct Greeting {
    pub t_s: f64,
    pub person: u64,
    pub phrase: String,
    /// The base pool's running Action when it was said ("" when it ran none).
    pub base_running: String,
}

/// Robot time the texture Tasks are added at [s] (later, if the graph took longer to start):
/// people walk on the simulator's clock, so where they are while the pictures are taken does not
/// depend on how long the graph took to start.
const TASK_AT_S: f64 = 20.0;

/// Above this share of person texels, a person is in the texture.
const PERSON_SHARE_MAX: f64 = 0.002;

/// Below this share of texels within 24 of the truth, the texture does not match.
const WITHIN_24_MIN: f64 = 0.8;

/// The share of texels that show a person: within 30 of a shirt colour of one of the world's
/// people, or of skin, where the truth is more than 60 away from it — and so is every texel
/// within two of it. A wall cell whose colour happens to be near a shirt's blurs into a thin
/// seam where it meets the next; a person is a patch some tens of texels across.
fn person_share(texture: &[u8], truth: &[u8], width: u32, world: &sim::world::World) -> f64 {
    let colours = person_colours(world);
    let near = |a: &[u8], c: &[u8; 3], d: u8| a.iter().zip(c).all(|(x, y)| x.abs_diff(*y) <= d);
    let n = texture.len().min(truth.len()) / 3;
    let mask: Vec<bool> = texture
        .chunks_exact(3)
        .zip(truth.chunks_exact(3))
        .map(|(t, w)| colours.iter().any(|c| near(t, c, 30) && !near(w, c, 60)))
        .collect();
    let w = width.max(1) as usize;
    let h = n / w;
    let solid = |x: usize, y: usize| {
        (y.saturating_sub(2)..(y + 3).min(h))
            .all(|yy| (x.saturating_sub(2)..(x + 3).min(w)).all(|xx| mask[yy * w + xx]))
    };
    let hits = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| mask[y * w + x] && solid(x, y))
        .count();
    hits as f64 / n.max(1) as f64
}

/// The colours a person shows the camera: each of the world's people's shirts, and skin.
pub(super) fn person_colours(world: &sim::world::World) -> Vec<[u8; 3]> {
    let mut colours: Vec<[u8; 3]> = world.people.iter().map(|p| p.colour).collect();
    colours.push(sim::camera::SKIN);
    colours
}

/// The header `hal::write_png` needs for an RGB8 picture of `width × height`.
pub(super) fn rgb(width: u32, height: u32) -> ipc_types::ptu::ImageHeader {
    ipc_types::ptu::ImageHeader {
        width,
        height,
        format: ipc_types::ptu::PixelFormat::Rgb8.into(),
        ..Default::default()
    }
}

/// Reads segment `seg`'s texture `texture` (0: none yet) and pictures from the world database,
/// compares it with the truth and writes `texture-<name>.png`, `truth-<name>.png` and the
/// pictures into `dir`.
fn analyse(
    store: &world_model::store::Store,
    seg: &sim::world::Segment,
    object: u64,
    texture: Option<(f64, u64)>,
    world: &sim::world::World,
    dir: &Path,
    follow: &Follow,
) -> anyhow::Result<TextureReport> {
    let pictures = store.pictures(object)?;
    let mut views = Vec::new();
    for p in &pictures {
        let name = format!("picture-{}-{:02}.png", seg.name, p.index);
        apctl::hal::write_png(&dir.join(&name), &p.view, &p.pixels)?;
        let v = &p.view;
        let t = v.stamp.as_secs_f64();
        // How far the pose it was projected with was from the truth then.
        let truth = follow.true_pose(t);
        let off = truth.map(|r| {
            (
                (r[0] - v.robot_pose.x).hypot(r[1] - v.robot_pose.y),
                sim::body::wrap(r[2] - v.robot_pose.theta).to_degrees(),
            )
        });
        views.push(serde_json::json!({
            "file": name, "index": p.index, "stamp_s": t,
            "robot": [v.robot_pose.x, v.robot_pose.y, v.robot_pose.theta],
            "true_robot": truth,
            "pose_error_m": off.map(|o| o.0), "heading_error_deg": off.map(|o| o.1),
            "pan": v.pan, "tilt": v.tilt, "zoom": v.zoom, "hfov": v.hfov,
            "camera_height": v.camera_height,
        }));
    }
    // Where each picture was taken from, as the robot believed: what the stitch projected with.
    std::fs::write(
        dir.join(format!("pictures-{}.json", seg.name)),
        serde_json::to_string_pretty(&views)? + "\n",
    )?;
    let mut report = TextureReport {
        segment: seg.name.clone(),
        object,
        width: 0,
        height: 0,
        mean_abs_error: f64::NAN,
        within_24: 0.0,
        unseen: 1.0,
        person_share: 0.0,
        pictures: pictures.len(),
        textured_s: texture.map(|t| t.0),
    };
    let Some((_, id)) = texture else {
        return Ok(report);
    };
    let tex = store
        .texture(id)?
        .ok_or_else(|| anyhow!("texture {id} is not in the world database"))?;
    let (w, h, truth) = seg.texture_image(f64::from(tex.width) / seg.length());
    if (w, h) != (tex.width, tex.height) {
        bail!(
            "`{}`'s texture is {}×{}, the segment at its resolution {w}×{h}",
            seg.name,
            tex.width,
            tex.height
        );
    }
    let (mae, close) = executor::stitch::compare(&tex.pixels, &truth, 24);
    report.width = tex.width;
    report.height = tex.height;
    report.mean_abs_error = mae;
    report.within_24 = close;
    report.unseen = tex
        .pixels
        .chunks_exact(3)
        .filter(|p| *p == [128, 128, 128])
        .count() as f64
        / f64::from((tex.width * tex.height).max(1));
    report.person_share = person_share(&tex.pixels, &truth, tex.width, world);
    apctl::hal::write_png(
        &dir.join(format!("texture-{}.png", seg.name)),
        &rgb(tex.width, tex.height),
        &tex.pixels,
    )?;
    apctl::hal::write_png(
        &dir.join(format!("truth-{}.png", seg.name)),
        &rgb(w, h),
        &truth,
    )?;
    Ok(report)
}

/// Runs one texturing experiment: Task `task` for each of `segments`, and (`greet`) the "greet
/// humans" Task on the PTU pool beside them.
#[allow(clippy::too_many_arguments)]
pub fn run(
    a: &Args,
    config: &Config,
    world: &sim::world::World,
    dir: &Path,
    world_file: Option<&Path>,
    task: &str,
    segments: &[&sim::world::Segment],
    greet: bool,
) -> anyhow::Result<Summary> {
    let graph = launch(a, config, dir, &world.name, world_file)?;
    let robot = &graph.robot;
    let mut follow = Follow::open(robot)?;
    follow.start_chaos(a, robot)?;
    let snapshots: SliceReceiver<WmSnapshotHeader, WmObject> =
        SliceReceiver::open(&robot.node, &robot.names.wm_snapshot())?;
    let speech: Receiver<Utterance> = Receiver::open(&robot.node, &robot.names.speech())?;
    let ids = segment_ids(&apctl::world::snapshot(robot)?, segments)?;
    while follow.now() < TASK_AT_S && Instant::now() < graph.started + Duration::from_secs(60) {
        follow.step(Duration::from_millis(50))?;
    }
    add_tasks(robot, &follow, task, segments, &ids, greet)?;
    let deadline = graph.started + Duration::from_secs_f64(a.timeout);
    let mut ptu_runs = Runs::open(robot, Resource::named("ptu"))?;
    let watched = watch(
        &mut follow,
        &mut ptu_runs,
        &snapshots,
        &speech,
        segments,
        deadline,
    )?;
    let chaos = follow.end_chaos(robot)?;

    let store = world_model::store::Store::open(&graph.root.join("world.db"))?;
    let mut reports = Vec::new();
    for ((seg, id), t) in segments.iter().zip(&ids).zip(&watched.textured) {
        let r = analyse(&store, seg, *id, *t, world, dir, &follow)?;
        if let Some(t) = r.textured_s {
            eprintln!(
                "  [{t:7.1} s] `{}`: {}×{} px from {} pictures; mean abs error {:.1}/255, {:.1} % of texels within 24, {:.1} % unseen, {:.2} % a person",
                seg.name,
                r.width,
                r.height,
                r.pictures,
                r.mean_abs_error,
                r.within_24 * 100.0,
                r.unseen * 100.0,
                r.person_share * 100.0
            );
        }
        reports.push(r);
    }
    let problems = judge(a, task, greet, &reports, &watched);
    let Watched { ptu, greetings, .. } = watched;
    let objects = apctl::world::snapshot(robot).unwrap_or_default();
    apctl::world::write_x3d(&objects, Some(&store), &dir.join("world.x3d"))?;
    drop(store);
    let wall_time = graph.started.elapsed().as_secs_f64();
    drop((snapshots, speech, ptu_runs));
    let ended = follow.finish();
    let truth = &ended.truth;
    let recorded = graph.stop();
    let names: Vec<&str> = segments.iter().map(|s| s.name.as_str()).collect();
    let worst = reports
        .iter()
        .map(|r| r.within_24)
        .fold(f64::INFINITY, f64::min);
    let people = reports.iter().map(|r| r.person_share).fold(0.0, f64::max);
    let headline = format!(
        "{} textured from {} pictures ({} runs, {} \"Track human\", {} greeting(s)), the worst {:.1} % within 24/255 of the truth, {:.2} % a person at most, {:.0} s robot time in {wall_time:.0} s",
        names.join(", "),
        ptu.pictures,
        ptu.picture_runs,
        ptu.tracks,
        greetings.len(),
        worst * 100.0,
        people * 100.0,
        truth.stamp.as_secs_f64()
    );
    let summary = Summary {
        textures: reports,
        ptu: Some(ptu),
        greetings,
        ..Summary::new(a, headline, &ended, wall_time, problems)
    }
    .with_chaos(chaos);
    write_artefacts(dir, summary, recorded, a.name.slug())
}

/// The world model's ids of `segments`.
fn segment_ids(
    objects: &[WmObject],
    segments: &[&sim::world::Segment],
) -> anyhow::Result<Vec<u64>> {
    segments
        .iter()
        .map(|s| {
            find_segment(objects, &s.name)
                .map(|o| o.id)
                .ok_or_else(|| anyhow!("the world model has no wall segment `{}`", s.name))
        })
        .collect()
}

/// The wall segment `name` among `objects`.
fn find_segment(objects: &[WmObject], name: &str) -> Option<WmObject> {
    objects
        .iter()
        .find(|o| o.kind.as_str() == WALL_SEGMENT && o.name.as_str() == name)
        .copied()
}

/// The experiment's Tasks: "greet humans" on the PTU pool (`greet`), then `task` on the base pool
/// for each segment.
fn add_tasks(
    robot: &apctl::connect::Robot,
    follow: &Follow,
    task: &str,
    segments: &[&sim::world::Segment],
    ids: &[u64],
    greet: bool,
) -> anyhow::Result<()> {
    if greet {
        let cmd = PoolCommand {
            kind: PoolCommandKind::AddTask.into(),
            file: "GreetHumans.xml".into(),
            instances: 1,
            ..Default::default()
        };
        let reply = apctl::command::send(robot, Resource::named("ptu"), cmd)?;
        if reply.status != ipc_types::ReplyStatus::Ok {
            bail!(
                "the PTU pool refused GreetHumans: {}",
                reply.message.as_str()
            );
        }
        eprintln!(
            "  [{:7.1} s] Task \"greet humans\" added to the PTU pool",
            follow.now()
        );
    }
    for (seg, id) in segments.iter().zip(ids) {
        let mut cmd = PoolCommand {
            kind: PoolCommandKind::AddTask.into(),
            file: task.into(),
            instances: 1,
            ..Default::default()
        };
        let _ = cmd.targets.push(TargetArg {
            name: WireName::new("segment"),
            object: *id,
        });
        let reply = apctl::command::send(robot, Resource::named("base"), cmd)?;
        if reply.status != ipc_types::ReplyStatus::Ok {
            bail!("the pool refused the Task: {}", reply.message.as_str());
        }
        eprintln!(
            "  [{:7.1} s] Task \"{}\" added for `{}` (object {id})",
            follow.now(),
            task.trim_end_matches(".xml"),
            seg.name
        );
    }

    Ok(())
}

/// What the run showed until every segment was textured or time ran out.
struct Watched {
    /// Each segment's texture: when [robot s] and its id.
    textured: Vec<Option<(f64, u64)>>,
    ptu: PtuReport,
    greetings: Vec<Greeting>,
}

/// Follows the run until every segment is textured or `deadline`: prints what the pools run,
/// counts the PTU's runs, and notes the greetings and the textures as they come.
fn watch(
    follow: &mut Follow,
    ptu_runs: &mut Runs,
    snapshots: &SliceReceiver<WmSnapshotHeader, WmObject>,
    speech: &Receiver<Utterance>,
    segments: &[&sim::world::Segment],
    deadline: Instant,
) -> anyhow::Result<Watched> {
    let mut textured: Vec<Option<(f64, u64)>> = vec![None; segments.len()];
    let mut ptu = PtuReport::default();
    let mut picture_ids: Vec<u64> = Vec::new();
    let mut greetings: Vec<Greeting> = Vec::new();
    let mut running: std::collections::BTreeMap<Resource, u64> = Default::default();
    let mut base_running = String::new();
    while textured.iter().any(Option::is_none) && Instant::now() < deadline {
        for (pool, s) in follow.step(Duration::from_millis(200))? {
            if pool == Resource::named("base") {
                base_running = if s.running_action == 0 {
                    String::new()
                } else {
                    s.running_name.as_str().to_string()
                };
            }
            if running.insert(pool, s.running_action) == Some(s.running_action) {
                continue;
            }
            if s.running_action == 0 {
                continue;
            }
            eprintln!(
                "  [{:7.1} s] {} pool runs {} \"{}\" ({} Actions in it)",
                s.stamp.as_secs_f64(),
                pool.as_str(),
                s.running_action,
                s.running_name.as_str(),
                s.actions
            );
        }
        ptu_runs.drain(|h| {
            let file = h.action_file.as_str();
            if file.ends_with("WallPicture.xml") || file.ends_with("WallPictureGuarded.xml") {
                ptu.picture_runs += 1;
                if !picture_ids.contains(&h.action_id) {
                    picture_ids.push(h.action_id);
                }
            } else if file.ends_with("TrackHuman.xml") {
                ptu.tracks += 1;
            } else if file.ends_with("GreetHuman.xml") {
                ptu.greets += 1;
            }
        })?;
        speech.drain(|u| {
            let g = Greeting {
                t_s: u.stamp.as_secs_f64(),
                person: u.person,
                phrase: u.phrase.as_str().to_string(),
                base_running: base_running.clone(),
            };
            eprintln!(
                "  [{:7.1} s] said \"{}\" to object {} while the base pool ran \"{}\"",
                g.t_s, g.phrase, g.person, g.base_running
            );
            greetings.push(g);
        })?;
        snapshots.drain(|_, objects| {
            for (k, seg) in segments.iter().enumerate() {
                if textured[k].is_none()
                    && let Some(o) =
                        find_segment(objects, &seg.name).filter(|o| o.texture_front != 0)
                {
                    textured[k] = Some((follow.now(), o.texture_front));
                    eprintln!("  [{:7.1} s] `{}` textured", follow.now(), seg.name);
                }
            }
        })?;
    }
    ptu.pictures = picture_ids.len();
    follow.step(Duration::ZERO)?;
    Ok(Watched {
        textured,
        ptu,
        greetings,
    })
}

/// What fails the run: a segment without texture, a person in one, a texture far from the
/// truth (experiments 4 and 5), an exception that never ran, no greeting while the base worked.
fn judge(a: &Args, task: &str, greet: bool, reports: &[TextureReport], w: &Watched) -> Vec<String> {
    let (ptu, greetings) = (&w.ptu, &w.greetings);
    let mut problems = Vec::new();
    for r in reports.iter().filter(|r| r.textured_s.is_none()) {
        problems.push(format!(
            "`{}` got no texture within {:.0} s",
            r.segment, a.timeout
        ));
    }
    let exception = task == "TextureWallSegmentWithException.xml";
    for r in reports.iter().filter(|r| r.textured_s.is_some()) {
        if exception && r.person_share > PERSON_SHARE_MAX {
            problems.push(format!(
                "a person is in `{}`'s texture ({:.2} % of it) despite \"human too close\"",
                r.segment,
                r.person_share * 100.0
            ));
        }
        // Experiments 4 and 5 judge the texture against the truth; 6 asks every segment textured
        // (and person-free), and reports how well each matches.
        let judged = matches!(a.name, Name::TextureSegment)
            || (a.name == Name::TextureException && exception);
        if judged && r.within_24 < WITHIN_24_MIN {
            problems.push(format!(
                "only {:.1} % of `{}`'s texture matches the truth (within 24 of 255)",
                r.within_24 * 100.0,
                r.segment
            ));
        }
    }
    if a.name == Name::TextureException && exception && ptu.tracks == 0 {
        problems.push(
            "nobody came too close while a picture was taken: the exception never ran".into(),
        );
    }
    if greet {
        if greetings.is_empty() {
            problems.push("nobody was greeted".into());
        } else if greetings.iter().all(|g| g.base_running.is_empty()) {
            problems.push("every greeting came while the base pool was idle".into());
        }
    }
    problems
}

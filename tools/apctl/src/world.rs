//! `apctl world list | add | set | rm`: a person views and edits the robot's world model (thesis
//! §5.4: "manually input objects into the world model, i.e. tell the robot where something is").

use std::time::Duration;

use anyhow::{anyhow, bail};
use ipc_types::world::{WmCommand, WmCommandKind, WmObject, WmReply, WmSnapshotHeader, fields};
use ipc_types::{Name, ReplyStatus};
use runtime::channel::{Receiver, Sender, SliceReceiver};

use crate::connect::{Robot, RobotArgs};

#[derive(Debug, clap::Subcommand)]
pub enum WorldCmd {
    /// Every object: id, name, kind, parent, place, existence.
    List {
        #[arg(long)]
        json: bool,
    },
    /// Add an object; prints its id.
    Add(Fields),
    /// Change some attributes of an object.
    Set {
        id: u64,
        #[command(flatten)]
        f: Fields,
    },
    /// Remove an object.
    Rm { id: u64 },
    /// Write the world model as an X3D scene (thesis Fig. 5.4): a node per object, its stored
    /// texture as a PNG beside the scene when `--db` names the world model's database.
    X3d {
        out: std::path::PathBuf,
        #[arg(long)]
        db: Option<std::path::PathBuf>,
    },
}

#[derive(Debug, clap::Args)]
pub struct Fields {
    #[arg(long)]
    pub name: Option<String>,
    #[arg(long)]
    pub kind: Option<String>,
    /// The frame it is placed in (0 = world).
    #[arg(long)]
    pub parent: Option<u64>,
    #[arg(long, allow_hyphen_values = true)]
    pub x: Option<f64>,
    #[arg(long, allow_hyphen_values = true)]
    pub y: Option<f64>,
    #[arg(long, allow_hyphen_values = true)]
    pub z: Option<f64>,
    /// Variance of the place (all coordinates) [m²].
    #[arg(long)]
    pub var: Option<f64>,
    /// "Somewhere in this region" (§5.4): the uniform part of the place belief, over x0,y0,x1,y1
    /// [m] (with `--uniform 1` unless given).
    #[arg(long, value_parser = parse_region, allow_hyphen_values = true)]
    pub region: Option<[f64; 4]>,
    /// How much of the place belief is the uniform part over `--region`, 0 to 1.
    #[arg(long, value_parser = parse_weight)]
    pub uniform: Option<f64>,
    #[arg(long)]
    pub existence: Option<f64>,
}

pub fn snapshot(robot: &Robot) -> anyhow::Result<Vec<WmObject>> {
    let rx: SliceReceiver<WmSnapshotHeader, WmObject> =
        SliceReceiver::open(&robot.node, &robot.names.wm_snapshot())
            .map_err(|e| anyhow!("{}: {e}", robot.not_running("the world model")))?;
    let mut objects = None;
    rx.wait_until(Duration::from_secs(3), |_, o| {
        objects = Some(o.to_vec());
        true
    })?;
    objects.ok_or_else(|| {
        anyhow!(
            "{} (no snapshot within 3 s)",
            robot.not_running("the world model")
        )
    })
}

/// The X3D scene of `objects` (z up: the scene is turned so); `textures` names the PNG of an
/// object's front texture.
pub fn x3d(objects: &[WmObject], textures: &dyn Fn(&WmObject) -> Option<String>) -> String {
    use ipc_types::world::Shape;
    use std::fmt::Write as _;
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<X3D profile=\"Interchange\" version=\"3.3\">\n<Scene>\n<WorldInfo title=\"ActionPool world model\"/>\n<Transform rotation=\"1 0 0 -1.5708\">\n",
    );
    for o in objects.iter().filter(|o| o.id != ipc_types::world::WORLD) {
        let kind = o.kind.as_str();
        let size = if o.size.mean > 0.0 { o.size.mean } else { 0.3 };
        let (geometry, lift, colour) = match (kind, o.shape.known()) {
            // A person's place is at their centre (the leg detector's) or on the floor.
            ("human", _) => (
                "<Cylinder radius=\"0.22\" height=\"1.75\"/>".to_string(),
                (0.875 - o.place[2]).max(0.0),
                "0.8 0.3 0.3",
            ),
            ("robot", _) => (
                "<Cylinder radius=\"0.21\" height=\"0.6\"/>".to_string(),
                0.3,
                "0.3 0.3 0.8",
            ),
            (_, Shape::Ball) => (
                format!("<Sphere radius=\"{}\"/>", size / 2.0),
                size / 2.0,
                "0.6 0.6 0.2",
            ),
            (_, Shape::Cylinder | Shape::Cone) => (
                format!("<Cylinder radius=\"{}\" height=\"{size}\"/>", size / 2.0),
                size / 2.0,
                "0.5 0.5 0.5",
            ),
            // A wall segment: its base line's length by its height, standing on its lower edge.
            ("wall_segment", _) => {
                let h = o.shape_ratio * size;
                (
                    format!("<Box size=\"{size} 0.02 {h}\"/>"),
                    h / 2.0,
                    "0.85 0.85 0.8",
                )
            }
            (_, Shape::Plane) => (
                format!("<Box size=\"{size} 0.02 {size}\"/>"),
                size / 2.0,
                "0.7 0.7 0.7",
            ),
            _ => (
                format!("<Box size=\"{size} {size} {size}\"/>"),
                size / 2.0,
                "0.6 0.5 0.4",
            ),
        };
        // Placed in the world frame: each object's place composed through its parents.
        let at = world_model::model::world_pose(objects, o.id)
            .unwrap_or([o.place[0], o.place[1], o.place[2], o.place[5]]);
        let texture = textures(o)
            .map(|url| format!("<ImageTexture url='\"{}\"'/>", crate::xml_text(&url)))
            .unwrap_or_default();
        // A cylinder's axis is X3D's y: turn it upright in the z-up frame.
        let upright = if geometry.starts_with("<Cylinder") {
            " rotation=\"1 0 0 1.5708\""
        } else {
            ""
        };
        let _ = writeln!(
            s,
            "<Transform DEF=\"obj{id}\" translation=\"{x} {y} {z}\" rotation=\"0 0 1 {yaw}\">\n  <MetadataString name=\"object\" value='\"{id}\" \"{name}\" \"{kind}\" \"existence {e:.2}\"'/>\n  <Transform{upright}><Shape><Appearance><Material diffuseColor=\"{colour}\" transparency=\"{t:.2}\"/>{texture}</Appearance>{geometry}</Shape></Transform>\n</Transform>",
            id = o.id,
            x = at[0],
            y = at[1],
            z = at[2] + lift,
            yaw = at[3],
            name = crate::xml_text(o.name.as_str()),
            kind = crate::xml_text(kind),
            e = o.existence,
            t = (1.0 - o.existence).clamp(0.0, 0.8),
        );
    }
    s.push_str("</Transform>\n</Scene>\n</X3D>\n");
    s
}

fn edit(robot: &Robot, mut cmd: WmCommand) -> anyhow::Result<WmReply> {
    let tx: Sender<WmCommand> = Sender::open(&robot.node, &robot.names.wm_command())
        .map_err(|e| anyhow!("{}: {e}", robot.not_running("the world model")))?;
    let rx: Receiver<WmReply> = Receiver::open(&robot.node, &robot.names.wm_reply())?;
    cmd.life = robot.life;
    cmd.id = robot.next_id();
    let r = crate::command::exchange(robot, &tx, &rx, &cmd, "the world model", |r: &WmReply| {
        r.id == cmd.id
    })?;
    if r.status == ReplyStatus::Rejected {
        bail!("refused: {}", r.message);
    }
    Ok(r)
}

/// Fills `o` from the given fields; returns which field groups were given.
fn apply(f: &Fields, o: &mut WmObject) -> u64 {
    let mut set = 0;
    if let Some(n) = &f.name {
        o.name = Name::new(n);
        set |= fields::NAME;
    }
    if let Some(k) = &f.kind {
        o.kind = Name::new(k);
        set |= fields::KIND;
    }
    if let Some(p) = f.parent {
        o.parent = p;
        set |= fields::PARENT;
    }
    if f.x.is_some() || f.y.is_some() || f.z.is_some() || f.var.is_some() {
        o.place[0] = f.x.unwrap_or(o.place[0]);
        o.place[1] = f.y.unwrap_or(o.place[1]);
        o.place[2] = f.z.unwrap_or(o.place[2]);
        if let Some(v) = f.var {
            o.place_var = [v; 6];
        }
        set |= fields::PLACE;
    }
    if f.region.is_some() || f.uniform.is_some() {
        if let Some(r) = f.region {
            o.place_region = r;
        }
        o.place_uniform = f.uniform.unwrap_or(1.0);
        set |= fields::PLACE;
    }
    if let Some(e) = f.existence {
        o.existence = e;
        set |= fields::EXISTENCE;
    }
    set
}

/// `x0,y0,x1,y1` with x0 < x1 and y0 < y1.
fn parse_region(s: &str) -> Result<[f64; 4], String> {
    let bad = || format!("`{s}` is not a region x0,y0,x1,y1 [m] with x0 < x1 and y0 < y1");
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(bad)?;
    match v.as_slice() {
        [x0, y0, x1, y1] if x0 < x1 && y0 < y1 => Ok([*x0, *y0, *x1, *y1]),
        _ => Err(bad()),
    }
}

fn parse_weight(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(w) if (0.0..=1.0).contains(&w) => Ok(w),
        _ => Err(format!("`{s}` is not a weight from 0 to 1")),
    }
}

/// Writes the X3D scene of `objects` to `out`, each front texture `store` has as a PNG beside it;
/// returns how many objects and textures it holds.
pub fn write_x3d(
    objects: &[WmObject],
    store: Option<&world_model::store::Store>,
    out: &std::path::Path,
) -> anyhow::Result<(usize, usize)> {
    let stem = out
        .file_stem()
        .map_or("world".into(), |s| s.to_string_lossy().into_owned());
    let dir = out.parent().unwrap_or(std::path::Path::new("."));
    let textures = |o: &WmObject| -> Option<String> {
        let store = store?;
        if o.texture_front == 0 {
            return None;
        }
        let t = store.texture(o.texture_front).ok()??;
        let file = format!("{stem}-texture{}.png", t.id);
        let header = ipc_types::ptu::ImageHeader {
            width: t.width,
            height: t.height,
            format: if t.format == "gray8" {
                ipc_types::ptu::PixelFormat::Gray8.into()
            } else {
                ipc_types::ptu::PixelFormat::Rgb8.into()
            },
            ..Default::default()
        };
        crate::hal::write_png(&dir.join(&file), &header, &t.pixels).ok()?;
        Some(file)
    };
    let scene = x3d(objects, &textures);
    let textured = scene.matches("<ImageTexture").count();
    std::fs::write(out, scene)?;
    Ok((objects.iter().filter(|o| o.id != 0).count(), textured))
}

pub fn run(args: &RobotArgs, cmd: &WorldCmd) -> anyhow::Result<()> {
    let robot = Robot::connect(args)?;
    match cmd {
        WorldCmd::X3d { out, db } => {
            let objects = snapshot(&robot)?;
            let store = db
                .as_ref()
                .map(|p| world_model::store::Store::open(p))
                .transpose()?;
            let (count, textured) = write_x3d(&objects, store.as_ref(), out)?;
            println!(
                "{}: {count} object(s), {textured} texture(s)",
                out.display()
            );
        }
        WorldCmd::List { json } => {
            let objects = snapshot(&robot)?;
            if *json {
                let rows: Vec<serde_json::Value> = objects
                    .iter()
                    .map(|o| {
                        serde_json::json!({
                            "id": o.id, "name": o.name.as_str(), "kind": o.kind.as_str(), "parent": o.parent,
                            "place": o.place, "place_var": o.place_var, "speed": o.speed,
                            "place_uniform": o.uniform_weight(), "place_region": o.place_region,
                            "existence": o.existence, "time_s": o.time.as_secs_f64(),
                            "texture_front": o.texture_front, "texture_back": o.texture_back,
                            "world_place": world_model::model::world_pose(&objects, o.id),
                        })
                    })
                    .collect();
                println!("{}", serde_json::to_string_pretty(&rows)?);
                return Ok(());
            }
            println!(
                "{:>6} {:<16} {:<14} {:>6} {:>8} {:>8} {:>8} {:>9}",
                "id", "name", "kind", "parent", "x", "y", "z", "existence"
            );
            for o in &objects {
                println!(
                    "{:>6} {:<16} {:<14} {:>6} {:>8.2} {:>8.2} {:>8.2} {:>9.2}",
                    o.id, o.name, o.kind, o.parent, o.place[0], o.place[1], o.place[2], o.existence
                );
            }
        }
        WorldCmd::Add(f) => {
            let mut o = world_model_blank();
            apply(f, &mut o);
            let r = edit(
                &robot,
                WmCommand {
                    kind: WmCommandKind::Add.into(),
                    fields: fields::ALL,
                    object: o,
                    ..Default::default()
                },
            )?;
            println!("added object {}", r.object);
        }
        WorldCmd::Set { id, f } => {
            let mut o = snapshot(&robot)?
                .into_iter()
                .find(|o| o.id == *id)
                .ok_or_else(|| anyhow!("no object {id}"))?;
            let set = apply(f, &mut o);
            edit(
                &robot,
                WmCommand {
                    kind: WmCommandKind::Set.into(),
                    fields: set,
                    object: o,
                    ..Default::default()
                },
            )?;
            println!("changed object {id}");
        }
        WorldCmd::Rm { id } => {
            let o = WmObject {
                id: *id,
                ..Default::default()
            };
            edit(
                &robot,
                WmCommand {
                    kind: WmCommandKind::Remove.into(),
                    object: o,
                    ..Default::default()
                },
            )?;
            println!("removed object {id}");
        }
    }
    Ok(())
}

/// Table A.2's defaults for a new object, placed in the world.
fn world_model_blank() -> WmObject {
    WmObject {
        place_var: [0.01; 6],
        existence: 0.95,
        kind: Name::new("object"),
        ..Default::default()
    }
}

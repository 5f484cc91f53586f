//! The world model as a person uses it (thesis §5.4): objects added, listed, changed and removed
//! with apctl, kept in SQLite across a restart.

use e2e::standin::*;
use runtime::domain::OwnedDomain;

fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `apctl ARGS`, tried again until the world model answers (it may still be starting).
fn once_up(d: &OwnedDomain, args: &[&str]) -> std::process::Output {
    for _ in 0..40 {
        let out = apctl_in(d, args);
        if out.status.success() {
            return out;
        }
        std::thread::sleep(std::time::Duration::from_millis(250));
    }
    panic!("the world model never answered `apctl {}`", args.join(" "));
}

fn list(d: &OwnedDomain) -> serde_json::Value {
    serde_json::from_str(&ok(&apctl_in(d, &["world", "list", "--json"]))).expect("JSON")
}

#[test]
fn a_person_edits_the_world_model_and_it_survives_a_restart() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("world", root.path()).expect("domain");
    let (_node, _services, _names) = robot_services(&d);
    let db = root.path().join("world.db");
    let wm = spawn_world_model(&d, &db);

    let added = ok(&once_up(
        &d,
        &[
            "world",
            "add",
            "--name",
            "cup",
            "--kind",
            "object",
            "--x",
            "1.5",
            "--y",
            "-2",
            "--existence",
            "0.8",
        ],
    ));
    assert_eq!(
        added.trim(),
        "added object 2",
        "ids 0 and 1 are the world and the robot"
    );
    ok(&apctl_in(&d, &["world", "set", "2", "--x", "3"]));
    let objects = list(&d);
    let cup = objects
        .as_array()
        .expect("objects")
        .iter()
        .find(|o| o["id"] == 2)
        .expect("the cup")
        .clone();
    assert_eq!(
        (
            cup["name"].as_str(),
            cup["place"][0].as_f64(),
            cup["place"][1].as_f64()
        ),
        (Some("cup"), Some(3.0), Some(-2.0))
    );
    let refused = apctl_in(&d, &["world", "set", "2", "--region", "4,0,0,4"]);
    assert!(!refused.status.success(), "a region with x0 > x1");

    // The robot cannot be removed; a refusal says why.
    let refused = apctl_in(&d, &["world", "rm", "1"]);
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("reserved"));

    // §5.4: "somewhere in this room" — the uniform part of the place belief.
    ok(&apctl_in(
        &d,
        &[
            "world",
            "set",
            "2",
            "--region",
            "0,-4,4,0",
            "--uniform",
            "0.5",
        ],
    ));
    // Killed (SIGKILL) as soon as that edit was answered, and restarted: an edit is answered
    // only once it is on disk, so the model comes back from its database with it.
    drop(wm);
    let _wm = spawn_world_model(&d, &db);
    let again: serde_json::Value =
        serde_json::from_slice(&once_up(&d, &["world", "list", "--json"]).stdout).expect("JSON");
    let names: Vec<&str> = again
        .as_array()
        .expect("objects")
        .iter()
        .filter_map(|o| o["name"].as_str())
        .collect();
    assert_eq!(names, ["world", "robot", "cup"]);
    let cup = &again.as_array().expect("objects")[2];
    assert_eq!(
        (
            cup["place_uniform"].as_f64(),
            cup["place_region"][2].as_f64()
        ),
        (Some(0.5), Some(4.0)),
        "the uniform part survives the restart: {cup}"
    );
    ok(&apctl_in(&d, &["world", "rm", "2"]));
    assert_eq!(list(&d).as_array().map(Vec::len), Some(2));
}

#[test]
fn the_x3d_snapshot_is_well_formed_xml_with_a_node_per_object() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("x3d", root.path()).expect("domain");
    let (_node, _services, _names) = robot_services(&d);
    let _wm = spawn_world_model(&d, &root.path().join("world.db"));
    let mut added = 0;
    for (name, kind, x) in [
        ("cup", "object", "1"),
        ("anna", "human", "2"),
        ("a & b", "chair", "3"),
    ] {
        for _ in 0..40 {
            let out = apctl_in(
                &d,
                &["world", "add", "--name", name, "--kind", kind, "--x", x],
            );
            if out.status.success() {
                added += 1;
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(250));
        }
    }
    assert_eq!(added, 3);
    let x3d = root.path().join("world.x3d");
    let out = ok(&apctl_in(
        &d,
        &["world", "x3d", x3d.to_str().expect("utf-8")],
    ));
    let objects = list(&d)
        .as_array()
        .expect("list")
        .iter()
        .filter(|o| o["id"] != 0)
        .count();
    assert!(out.contains(&format!("{objects} object(s)")), "{out}");
    let elements = e2e::xml_elements(&x3d);
    assert_eq!(elements.first().map(|e| e.0.as_str()), Some("X3D"));
    let nodes: Vec<&String> = elements
        .iter()
        .filter(|(n, _)| n == "Transform")
        .filter_map(|(_, a)| a.iter().find(|(k, _)| k == "DEF").map(|(_, v)| v))
        .collect();
    assert_eq!(nodes.len(), objects, "a node per object: {nodes:?}");
    assert!(nodes.iter().all(|n| n.starts_with("obj")));
}

/// The world file's wall segments become `wall_segment` objects (the map, §7.2.2 reads segment
/// sizes from the DB); pictures kept for stitching come back on request, a retake replacing the
/// picture at its index, and they survive a restart.
#[test]
fn wall_segments_are_seeded_and_their_pictures_kept_and_sent_back() {
    use ipc_types::world::{TextureHeader, WmCommand, WmReply};
    use runtime::channel::{Receiver, Sender, SliceReceiver, SliceSender};

    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("wmpics", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let db = root.path().join("world.db");
    let world = e2e::repo().join("launch/worlds/office.toml");
    let args = |w: bool| -> Vec<std::ffi::OsString> {
        let mut v = vec!["--db".into(), db.clone().into_os_string()];
        if w {
            v.push("--world".into());
            v.push(world.clone().into_os_string());
        }
        v
    };
    let spawn = |w: bool| {
        let a = args(w);
        let refs: Vec<&std::ffi::OsStr> = a.iter().map(|s| s.as_os_str()).collect();
        e2e::standin::spawn_service(&d, "world-model", &refs)
    };
    let segments = || -> Vec<serde_json::Value> {
        let out = once_up(&d, &["world", "list", "--json"]);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
        (v.as_array().expect("list").iter())
            .filter(|o| o["kind"] == "wall_segment")
            .cloned()
            .collect()
    };

    let wm = spawn(true);
    let segs = segments();
    let names_of: Vec<&str> = segs.iter().filter_map(|s| s["name"].as_str()).collect();
    assert_eq!(names_of, ["E-north", "B-south", "D-west"]);
    let e_north = segs[0]["id"].as_u64().expect("id");
    let geometry = segment_geometry(&segs[0]);
    assert_eq!(
        (geometry.from, geometry.to, geometry.bottom),
        ([8.5, 12.0], [11.5, 12.0], 0.6)
    );

    let pictures: SliceSender<TextureHeader> =
        SliceSender::open(&node, &names.wm_texture(), 64).expect("texture port");
    for (index, pan, value) in [(0, 0.1, 10), (1, 0.2, 20), (1, 0.3, 30)] {
        send_picture(&pictures, e_north, index, pan, value);
    }

    let commands: Sender<WmCommand> = Sender::open(&node, &names.wm_command()).expect("cmd");
    let replies: Receiver<WmReply> = Receiver::open(&node, &names.wm_reply()).expect("reply");
    let back: SliceReceiver<TextureHeader> =
        SliceReceiver::open(&node, &names.wm_picture()).expect("pictures");
    let ask = |id: u64| ask_pictures(&commands, &replies, &back, e_north, id);
    assert_eq!(ask(1001), [(0, 0.1, 10), (1, 0.3, 30)]);
    drop(wm);
    // Restarted without the world file: the segments and their pictures are still there.
    let _wm = spawn(false);
    assert_eq!(segments().len(), 3);
    assert_eq!(ask(1002), [(0, 0.1, 10), (1, 0.3, 30)]);
}

/// The wall a `wall_segment` object of `apctl world list --json` stands for.
fn segment_geometry(seg: &serde_json::Value) -> ipc_types::world::WallGeometry {
    let place: Vec<f64> = (seg["place"].as_array().expect("place").iter())
        .filter_map(|v| v.as_f64())
        .collect();
    ipc_types::world::WallGeometry::of(&ipc_types::world::WmObject {
        kind: ipc_types::Name::new("wall_segment"),
        place: [place[0], place[1], place[2], place[3], place[4], place[5]],
        size: ipc_types::world::Gaussian {
            mean: 3.0,
            var: 0.0,
        },
        shape_ratio: 0.4,
        ..Default::default()
    })
    .expect("geometry")
}

/// A 4×2 picture of one colour `value`, taken at `pan`, kept at `index` for stitching `object`.
fn send_picture(
    pictures: &runtime::channel::SliceSender<ipc_types::world::TextureHeader>,
    object: u64,
    index: u32,
    pan: f64,
    value: u8,
) {
    use ipc_types::ptu::{ImageHeader, PixelFormat};
    use ipc_types::world::{FACE_PICTURE, TextureHeader};
    let view = ImageHeader {
        pan,
        hfov: 0.85,
        camera_height: 1.15,
        width: 4,
        height: 2,
        format: PixelFormat::Rgb8.into(),
        ..Default::default()
    };
    pictures
        .send(
            TextureHeader {
                object,
                face: FACE_PICTURE,
                index,
                width: 4,
                height: 2,
                format: PixelFormat::Rgb8.into(),
                view,
                ..Default::default()
            },
            &[value; 24],
        )
        .expect("send");
}

/// The pictures kept for `object`, asked for with request `id` (again until some come): each
/// one's index, pan and colour.
fn ask_pictures(
    commands: &runtime::channel::Sender<ipc_types::world::WmCommand>,
    replies: &runtime::channel::Receiver<ipc_types::world::WmReply>,
    back: &runtime::channel::SliceReceiver<ipc_types::world::TextureHeader>,
    object: u64,
    id: u64,
) -> Vec<(u32, f64, u8)> {
    use ipc_types::world::{WmCommand, WmCommandKind, WmObject};
    use std::time::Duration;
    let mut got = Vec::new();
    let mut count = None;
    for _ in 0..20 {
        commands
            .send(WmCommand {
                life: 0,
                id,
                kind: WmCommandKind::SendPictures.into(),
                fields: 0,
                object: WmObject {
                    id: object,
                    ..Default::default()
                },
            })
            .expect("ask");
        replies
            .wait_until(Duration::from_millis(500), |r| {
                if r.id == id {
                    count = Some(r.object as usize);
                }
                r.id == id
            })
            .expect("reply");
        if count.is_some_and(|n| n > 0) {
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    // A repeated request is answered afresh: the same pictures again.
    let mut by_index = std::collections::BTreeMap::new();
    back.drain(|h, px| {
        if h.id == id {
            by_index.insert(h.index, (h.view.pan, px[0]));
        }
    })
    .expect("drain");
    got.extend(by_index.into_iter().map(|(i, (pan, v))| (i, pan, v)));
    assert_eq!(Some(got.len()), count, "the reply counts the pictures sent");
    got
}

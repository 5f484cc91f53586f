//! The real-time layer on the simulator, through the real processes (thesis §6.2.3–6.2.4,
//! §7.1.1): `sim`, `base-control` and `ptu-control` in a test domain, ten times faster than real
//! time, driven as an executor or a person would drive them.

use std::path::{Path, PathBuf};
use std::time::Duration;

use e2e::simulated::*;
use e2e::standin::robot_services;
use ipc_types::Point3;
use ipc_types::Pose2;
use ipc_types::base::{BaseMode, GoalStatus};
use ipc_types::ptu::{PtuCommand, PtuCommandKind, PtuStatus};
use runtime::domain::OwnedDomain;

fn office() -> PathBuf {
    e2e::repo().join("launch/worlds/office.toml")
}

fn write_world(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("world");
    sim::world::World::load(&p).expect("the test's world is valid");
    p
}

fn pose(p: [f64; 3]) -> Pose2 {
    Pose2 {
        x: p[0],
        y: p[1],
        theta: p[2],
    }
}

#[test]
fn the_robot_reaches_every_named_place_of_the_office_without_touching_a_wall() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("places", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let world = sim::world::World::load(&office()).expect("office");
    let _sim = spawn_sim(&d, &office(), "rolloottori", 3);
    let _base = spawn_base_control(&d, &office(), "rolloottori");
    let body = Body::open(&node, &names);
    body.wait_ready();
    assert!(
        world.places.len() >= 10,
        "the office has its ten free places"
    );
    let mut report = Vec::new();
    for place in &world.places {
        let drive = body.drive(pose(place.pose), 0.2, true, 240.0);
        let t = drive.truth.robot;
        let off = (t.x - place.pose[0]).hypot(t.y - place.pose[1]);
        report.push(format!(
            "{}: {:?} in {:.1} s, {off:.2} m off, {}",
            place.name, drive.status, drive.took_s, drive.message
        ));
        assert_eq!(
            drive.status,
            GoalStatus::Reached,
            "{}: {} (truly at ({:.2}, {:.2}) after {:.1} s; modes {:?})\n{}",
            place.name,
            drive.message,
            t.x,
            t.y,
            drive.took_s,
            drive.modes,
            report.join("\n")
        );
        assert!(off < 0.3, "{}: truly {off:.2} m away", place.name);
        assert_eq!(
            drive.truth.wall_contacts,
            0,
            "a wall was touched on the way to {}\n{}",
            place.name,
            report.join("\n")
        );
    }
    eprintln!("{}", report.join("\n"));
}

/// A corridor 14 m × 3 m; a person steps into the robot's line at x = 7 and stands there.
const CORRIDOR: &str = r#"
name = "corridor"
start = [1.0, 1.5, 0.0]
[[wall]]
points = [[0.0, 0.0], [14.0, 0.0], [14.0, 3.0], [0.0, 3.0], [0.0, 0.0]]
[roadmap]
nodes = [[1.0, 1.5], [13.0, 1.5]]
edges = [[0, 1]]
[[person]]
name = "stepper"
path = [[7.0, 2.8], [7.0, 1.5]]
speed = 0.8
start_s = 3.0
"#;

#[test]
fn a_person_stepping_into_the_path_is_avoided_and_the_robot_still_arrives() {
    let root = tempfile::tempdir().expect("tmp");
    let world = write_world(root.path(), "corridor.toml", CORRIDOR);
    let d = OwnedDomain::unique("person", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let _sim = spawn_sim(&d, &world, "rolloottori", 1);
    let _base = spawn_base_control(&d, &world, "rolloottori");
    let body = Body::open(&node, &names);
    body.wait_ready();
    let drive = body.drive(pose([13.0, 1.5, 0.0]), 0.2, true, 120.0);
    assert_eq!(drive.status, GoalStatus::Reached, "{}", drive.message);
    assert_eq!(
        drive.truth.other_contacts, 0,
        "the robot touched the person"
    );
    assert_eq!(drive.truth.wall_contacts, 0, "the robot touched a wall");
    assert!(
        drive.modes.contains(&BaseMode::Avoiding),
        "it avoided: {:?}",
        drive.modes
    );
    let swerve = drive
        .track
        .iter()
        .filter(|(x, _)| (6.0..8.0).contains(x))
        .map(|(_, y)| (y - 1.5).abs())
        .fold(0.0, f64::max);
    let trail: Vec<String> = drive
        .track
        .iter()
        .step_by(10)
        .filter(|(x, _)| (5.0..9.0).contains(x))
        .map(|(x, y)| format!("({x:.2},{y:.2})"))
        .collect();
    assert!(
        swerve > 0.4,
        "it went around the person ({swerve:.2} m aside): {}",
        trail.join(" ")
    );
    eprintln!(
        "passed the person {:.2} m apart (centres), {swerve:.2} m aside, in {:.1} s; modes {:?}",
        drive.closest_person, drive.took_s, drive.modes
    );
}

/// An open room with a pocket of boxes (unknown to the map) between the robot and its goal.
const DEAD_END: &str = r#"
name = "dead-end"
start = [2.0, 4.0, 0.0]
[[wall]]
points = [[0.0, 0.0], [12.0, 0.0], [12.0, 8.0], [0.0, 8.0], [0.0, 0.0]]
[roadmap]
nodes = [[2.0, 4.0], [10.0, 4.0]]
edges = [[0, 1]]
[[object]]
name = "back"
kind = "box"
shape = "box"
at = [5.1, 4.0]
size = [0.2, 2.2]
[[object]]
name = "left"
kind = "box"
shape = "box"
at = [4.5, 5.0]
size = [1.2, 0.2]
[[object]]
name = "right"
kind = "box"
shape = "box"
at = [4.5, 3.0]
size = [1.2, 0.2]
"#;

#[test]
fn a_panic_reaction_gets_the_robot_out_of_a_dead_end() {
    let root = tempfile::tempdir().expect("tmp");
    let world = write_world(root.path(), "dead-end.toml", DEAD_END);
    let d = OwnedDomain::unique("panic", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let _sim = spawn_sim(&d, &world, "rolloottori", 1);
    let _base = spawn_base_control(&d, &world, "rolloottori");
    let body = Body::open(&node, &names);
    body.wait_ready();
    let drive = body.drive(pose([10.0, 4.0, 0.0]), 0.2, true, 300.0);
    let first_panic = drive.modes.iter().position(|m| *m == BaseMode::Panic);
    assert!(
        first_panic.is_some(),
        "a panic reaction ran: {:?}",
        drive.modes
    );
    let inside = |(x, y): &(f64, f64)| (3.9..5.0).contains(x) && (3.1..4.9).contains(y);
    let entered = drive
        .track
        .iter()
        .position(inside)
        .expect("it drove into the pocket");
    let left = drive.track[entered..].iter().any(|p| !inside(p));
    let trail: Vec<String> = drive
        .track
        .iter()
        .step_by(20)
        .map(|(x, y)| format!("({x:.1},{y:.1})"))
        .collect();
    assert!(
        left,
        "it got out of the pocket: {:?} {} modes {:?}\n{}",
        drive.status,
        drive.message,
        drive.modes,
        trail.join(" ")
    );
    assert_eq!(
        drive.truth.wall_contacts + drive.truth.other_contacts,
        0,
        "no touch"
    );
    let panics = drive
        .modes
        .iter()
        .filter(|m| **m == BaseMode::Panic)
        .count();
    eprintln!(
        "dead end: {:?} after {:.1} s ({}), {panics} panic reactions seen",
        drive.status, drive.took_s, drive.message
    );
}

#[test]
fn cost_estimates_grow_with_path_length_and_agree_with_the_time_taken() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("costs", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let world = sim::world::World::load(&office()).expect("office");
    let _sim = spawn_sim(&d, &office(), "rolloottori", 5);
    let _base = spawn_base_control(&d, &office(), "rolloottori");
    let body = Body::open(&node, &names);
    body.wait_ready();
    // From the start, in order of their path length through the office.
    let order = ["D-door", "E-wall", "corridor-east", "F-corner"];
    let targets: Vec<Pose2> = order
        .iter()
        .map(|n| pose(world.place(n).expect("place").pose))
        .collect();
    let estimates = body.costs(&targets);
    let means: Vec<f64> = estimates.iter().map(|e| e.mean_s).collect();
    assert!(estimates.iter().all(|e| e.reachable.known()));
    assert!(
        means.windows(2).all(|w| w[0] < w[1]),
        "estimates grow with the path: {means:?}"
    );
    let mut report = Vec::new();
    for (name, target) in order.iter().zip(&targets) {
        let e = body.costs(&[*target])[0];
        let drive = body.drive(*target, 0.2, true, 300.0);
        assert_eq!(
            drive.status,
            GoalStatus::Reached,
            "{name}: {}",
            drive.message
        );
        let sigma = e.variance_s2.sqrt();
        report.push(format!(
            "{name}: estimated {:.1} ± {sigma:.1} s, took {:.1} s",
            e.mean_s, drive.took_s
        ));
        assert!(
            (drive.took_s - e.mean_s).abs() <= 2.0 * sigma,
            "{}",
            report.join("\n")
        );
    }
    eprintln!("{}", report.join("\n"));
}

#[test]
fn the_deadman_stops_the_base_when_commands_stop() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("deadman", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let _sim = spawn_sim(&d, &office(), "rolloottori", 1);
    let _base = spawn_base_control(&d, &office(), "rolloottori");
    let body = Body::open(&node, &names);
    body.wait_ready();
    // No heartbeat after the goal: the deadman fires 1.5 s (wall) later, 15 s simulated.
    let drive = body.drive(pose([18.5, 6.0, 0.0]), 0.2, false, 200.0);
    assert_eq!(drive.status, GoalStatus::Failed);
    assert!(drive.message.contains("deadman"), "{}", drive.message);
    assert!(
        drive.modes.contains(&BaseMode::Stopped),
        "{:?}",
        drive.modes
    );
    // It stands, short of the goal.
    std::thread::sleep(Duration::from_millis(500));
    let t = body.truth_now();
    assert!(t.velocity.vx.abs() < 1e-6, "still moving: {:?}", t.velocity);
    assert!(
        t.robot.x < 17.0,
        "stopped short of the goal at x = {:.2}",
        t.robot.x
    );
}

#[test]
fn the_ptu_reaches_its_target_within_the_estimated_slew_time() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("slew", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let _sim = spawn_sim(&d, &office(), "rolloottori", 1);
    let _ptu = spawn_ptu_control(&d, "rolloottori");
    let body = Body::open(&node, &names);
    body.truth_now();
    for (pan, tilt, zoom) in [
        (60.0f64, 10.0f64, 1.0),
        (-90.0, -20.0, 4.0),
        (0.0, 0.0, 1.0),
    ] {
        let (pan, tilt) = (pan.to_radians(), tilt.to_radians());
        let estimate = body.ptu_cost(Pose2 {
            x: pan,
            y: tilt,
            theta: zoom,
        });
        assert!(estimate.reachable);
        let id = body.id();
        let start = body.truth_now().stamp.as_secs_f64();
        body.ptu
            .send(PtuCommand {
                id,
                kind: PtuCommandKind::PointAngles.into(),
                pan,
                tilt,
                zoom,
                ..Default::default()
            })
            .expect("command");
        let mut done = None;
        assert!(
            body.ptu_state
                .wait_until(Duration::from_secs(20), |s| {
                    if s.command_id == id && s.status == PtuStatus::OnTarget {
                        done = Some(*s);
                        true
                    } else {
                        false
                    }
                })
                .expect("state"),
            "the PTU reports it is on target"
        );
        let s = done.expect("state");
        let took = s.stamp.as_secs_f64() - start;
        eprintln!(
            "pan {:.0}° tilt {:.0}° zoom {zoom}: estimated {:.2} s, took {took:.2} s",
            pan.to_degrees(),
            tilt.to_degrees(),
            estimate.mean_s
        );
        assert!((s.pan - pan).abs() < 1e-3 && (s.tilt - tilt).abs() < 1e-3);
        assert!(
            took <= estimate.mean_s,
            "took {took:.2} s > {:.2} s",
            estimate.mean_s
        );
    }
}

/// A wall 3 m ahead of the robot with a textured segment on it.
const TEXTURED: &str = r#"
name = "textured"
start = [2.0, 1.5, 0.0]
[[wall]]
points = [[0.0, 0.0], [5.0, 0.0], [5.0, 3.0], [0.0, 3.0], [0.0, 0.0]]
[[segment]]
name = "target"
from = [5.0, 2.5]
to = [5.0, 0.5]
bottom = 0.6
top = 1.8
seed = 42
"#;

#[test]
fn a_picture_shows_the_wall_texture_where_the_geometry_says() {
    let root = tempfile::tempdir().expect("tmp");
    let path = write_world(root.path(), "textured.toml", TEXTURED);
    let world = sim::world::World::load(&path).expect("world");
    let segment = world.segment("target").expect("segment").clone();
    let d = OwnedDomain::unique("picture", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let _sim = spawn_sim(&d, &path, "rolloottori", 1);
    let _base = spawn_base_control(&d, &path, "rolloottori");
    let _ptu = spawn_ptu_control(&d, "rolloottori");
    let body = Body::open(&node, &names);
    body.wait_ready();
    let centre = segment.point(segment.length() / 2.0, 1.2);
    let id = body.id();
    body.ptu
        .send(PtuCommand {
            id,
            kind: PtuCommandKind::PointAt.into(),
            point: Point3 {
                x: centre[0],
                y: centre[1],
                z: centre[2],
            },
            ..Default::default()
        })
        .expect("point");
    assert!(
        body.ptu_state
            .wait_until(Duration::from_secs(20), |s| s.command_id == id
                && s.status == PtuStatus::OnTarget)
            .expect("state")
    );
    let shot = body.id();
    body.ptu
        .send(PtuCommand {
            id: shot,
            kind: PtuCommandKind::TakePicture.into(),
            ..Default::default()
        })
        .expect("picture");
    let mut picture = None;
    assert!(
        body.images
            .wait_until(Duration::from_secs(20), |h, px| {
                if h.command_id == shot {
                    picture = Some((*h, px.to_vec()));
                    true
                } else {
                    false
                }
            })
            .expect("images"),
        "the picture arrives"
    );
    let (h, px) = picture.expect("picture");
    assert_eq!(px.len(), h.payload_len());
    // Project every texture cell's centre with a pinhole model of the header's view.
    let (w, hh) = (f64::from(h.width), f64::from(h.height));
    let f = (w / 2.0) / (h.hfov / 2.0).tan();
    let yaw = h.robot_pose.theta + h.pan;
    let cam = [h.robot_pose.x, h.robot_pose.y, 1.15];
    let (mut seen, mut matched) = (0, 0);
    let cells_u = (segment.length() / segment.cell) as usize;
    let cells_v = ((segment.top - segment.bottom) / segment.cell) as usize;
    for i in 0..cells_u {
        for j in 0..cells_v {
            let (u, v) = (
                (i as f64 + 0.5) * segment.cell,
                (j as f64 + 0.5) * segment.cell,
            );
            let p = segment.point(u, segment.bottom + v);
            let (dx, dy, dz) = (p[0] - cam[0], p[1] - cam[1], p[2] - cam[2]);
            let x1 = yaw.cos() * dx + yaw.sin() * dy;
            let y1 = -yaw.sin() * dx + yaw.cos() * dy;
            let xc = h.tilt.cos() * x1 + h.tilt.sin() * dz;
            let zc = -h.tilt.sin() * x1 + h.tilt.cos() * dz;
            let col = w / 2.0 - f * y1 / xc;
            let row = hh / 2.0 - f * zc / xc;
            if !(0.0..w).contains(&col) || !(0.0..hh).contains(&row) {
                continue;
            }
            seen += 1;
            let k = (row as usize * h.width as usize + col as usize) * 3;
            let truth = segment.texture(u, v).expect("inside");
            if (0..3).all(|c| px[k + c].abs_diff(truth[c]) <= 2) {
                matched += 1;
            }
        }
    }
    eprintln!("picture: {matched} of {seen} texture cells where the geometry puts them");
    assert!(
        seen >= 100,
        "the segment fills the picture ({seen} cells seen)"
    );
    assert!(
        matched * 100 >= seen * 95,
        "{matched} of {seen} cells match"
    );
}

#[test]
fn a_person_drives_the_base_and_the_ptu_with_apctl() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("apctl-hal", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let _sim = spawn_sim(&d, &office(), "rolloottori", 1);
    let _base = spawn_base_control(&d, &office(), "rolloottori");
    let _ptu = spawn_ptu_control(&d, "rolloottori");
    Body::open(&node, &names).wait_ready();
    let run = |args: &[&str]| {
        let out = e2e::standin::apctl_in(&d, args);
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, out, err) = run(&["base", "goto", "4", "6", "--theta", "90"]);
    assert_eq!(code, Some(0), "{out}{err}");
    let x: f64 = out
        .strip_prefix("reached (")
        .and_then(|r| r.split(',').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("{out}"));
    assert!((x - 4.0).abs() <= 0.2, "{out}");
    let (_, out, _) = run(&["base", "state", "--json"]);
    let s: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(s["mode"], "Idle");
    assert!(
        (s["pose"]["x"].as_f64().expect("x") - 4.0).abs() < 0.25,
        "{s}"
    );
    assert!(
        (s["pose"]["theta"].as_f64().expect("theta") - std::f64::consts::FRAC_PI_2).abs() < 0.1,
        "{s}"
    );
    // Into a wall: no path, a clear failure and exit 1.
    let (code, out, _) = run(&["base", "goto", "30", "6"]);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("failed: no path"), "{out}");

    let (code, out, err) = run(&["ptu", "point", "30", "5"]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(out.starts_with("OnTarget: pan 30.0° tilt 5.0°"), "{out}");
    let (code, out, _) = run(&["ptu", "point", "150", "0"]);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("outside the unit's range"), "{out}");
    let png = root.path().join("shot.png");
    let (code, out, err) = run(&["ptu", "snapshot", png.to_str().expect("utf-8")]);
    assert_eq!(code, Some(0), "{out}{err}");
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&png).expect("png written"),
    ));
    let reader = decoder.read_info().expect("a PNG");
    assert_eq!((reader.info().width, reader.info().height), (320, 240));
}

/// A restarted simulator goes on with the world where it was (docs/rules.md, "The simulator";
/// ARCHITECTURE.md, "Conversations"): killed while the robot drives, the next life starts where the
/// robot and the people were, and its clock does not go back.
#[test]
fn a_simulator_killed_while_the_robot_drives_goes_on_where_the_world_was() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("simrestart", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let state = root.path().join("state");
    let sim_args = |seed: &str| -> Vec<std::ffi::OsString> {
        [
            "--world".into(),
            office().into_os_string(),
            "--model".into(),
            "rolloottori".into(),
            "--seed".into(),
            seed.into(),
            "--state-dir".into(),
            state.clone().into_os_string(),
        ]
        .into()
    };
    let args = sim_args("4");
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    let mut sim = spawn_scaled(&d, "sim", &refs);
    let _base = spawn_base_control(&d, &office(), "rolloottori");
    let body = Body::open(&node, &names);
    body.wait_ready();
    // Drive away from the start; part of the way there, the simulator is killed.
    let id = body.id();
    body.base
        .send(ipc_types::base::BaseCommand {
            id,
            kind: ipc_types::base::BaseCommandKind::Goto.into(),
            target: pose([6.0, 2.0, 0.0]),
            tolerance: pose([0.1, 0.1, -1.0]),
            ..Default::default()
        })
        .expect("goto");
    let start = body.truth_now();
    let mut before = start;
    assert!(
        body.truth
            .wait_until(Duration::from_secs(30), |t| {
                before = *t;
                (t.robot.x - start.robot.x).hypot(t.robot.y - start.robot.y) > 0.5
            })
            .expect("truth"),
        "the robot drives: {before:?}"
    );
    sim.0.kill().expect("kill -9");
    sim.0.wait().expect("reaped");
    body.truth.drain(|t| before = *t).expect("truth");
    let old_life = before.life;
    let mut sim = spawn_scaled(&d, "sim", &refs);
    let mut after = None;
    assert!(
        body.truth
            .wait_until(Duration::from_secs(30), |t| {
                after = Some(*t);
                t.life != old_life
            })
            .expect("truth"),
        "the simulator's new life publishes"
    );
    let after = after.expect("a sample");
    assert!(
        after.stamp >= before.stamp,
        "the clock goes on: {:.2} s after {:.2} s",
        after.stamp.as_secs_f64(),
        before.stamp.as_secs_f64()
    );
    // Where the robot was when the state was last written (every 0.2 s of robot time).
    let moved = (after.robot.x - before.robot.x).hypot(after.robot.y - before.robot.y);
    assert!(
        moved < 0.25,
        "the robot goes on from where it was, not its start: {:?} then {:?}",
        before.robot,
        after.robot
    );
    assert_eq!(after.people_len, before.people_len);
    for (a, b) in after
        .people
        .iter()
        .zip(&before.people)
        .take(after.people_len as usize)
    {
        let d = (a.pose.x - b.pose.x).hypot(a.pose.y - b.pose.y);
        assert!(
            d < 0.5,
            "{} goes on from where they were ({d:.2} m)",
            a.name
        );
    }
    let _ = sim.0.kill();
}

//! Algorithm 3 on scripted simulator runs, in one process: people walking are detected and
//! tracked with their likelihood above the threshold; chairs and table legs are not. Precision
//! and recall are measured over the run (and printed: `-- --nocapture`).

use std::path::Path;

use perception::legs::{Detector, LegConfig, Scan};
use sim::body::BodyModel;
use sim::sim::Sim;
use sim::world::World;

/// A room with furniture and two people walking, one crossing in front of the robot.
const ROOM: &str = r#"
name = "room"
start = [1.0, 4.0, 0.0]
[[wall]]
points = [[0.0, 0.0], [9.0, 0.0], [9.0, 8.0], [0.0, 8.0], [0.0, 0.0]]
[[object]]
name = "chair"
kind = "chair"
shape = "legs"
at = [3.0, 5.5]
size = [0.45, 0.45]
[[object]]
name = "table"
kind = "table"
shape = "legs"
at = [4.5, 2.5]
size = [1.2, 0.7]
[[object]]
name = "bin"
kind = "bin"
shape = "disc"
at = [2.5, 1.5]
size = [0.35, 0.35]
[[person]]
name = "walker"
path = [[5.0, 7.0], [5.0, 1.0]]
repeat = true
speed = 0.6
pause_s = 2.0
[[person]]
name = "diagonal"
path = [[7.5, 1.5], [3.0, 6.5]]
repeat = true
speed = 0.45
"#;

struct Score {
    tp: u32,
    fp: u32,
    fn_: u32,
}

fn run(seconds: f64) -> Score {
    let world = World::parse(ROOM, Path::new("room.toml")).expect("world");
    let mut sim = Sim::new(world, BodyModel::rolloottori(), 4, 0.02);
    let mut det = Detector::new(LegConfig::default());
    let mut ranges = vec![0f32; sim.laser.beams];
    let mut s = Score {
        tp: 0,
        fp: 0,
        fn_: 0,
    };
    while sim.now < seconds {
        if !sim.step().laser {
            continue;
        }
        sim.scan(&mut ranges);
        let scan = Scan {
            pose: sim.body.odometry().0,
            angle_min: sim.laser.angle_min(),
            increment: sim.laser.increment(),
            range_max: sim.laser.range_max,
            ranges: &ranges,
        };
        let humans: Vec<(f64, f64)> = det
            .step(sim.now, &scan)
            .iter()
            .filter(|h| h.existence() >= 0.5)
            .map(|h| (h.x, h.y))
            .collect();
        if sim.now < 3.0 {
            continue; // the filter's first seconds: nothing is believed yet
        }
        // Ground truth: every person present may be detected (the laser reaches 5.6 m); one
        // within 5 m and the laser's 240° must be.
        let (rx, ry, rth) = (sim.body.pose[0], sim.body.pose[1], sim.body.pose[2]);
        let present: Vec<(f64, f64, bool)> = sim
            .people
            .iter()
            .filter(|p| p.present(sim.now))
            .map(|p| {
                let bearing = sim::body::wrap((p.y - ry).atan2(p.x - rx) - rth);
                let expected =
                    (p.x - rx).hypot(p.y - ry) < 5.0 && bearing.abs() < 110f64.to_radians();
                (p.x, p.y, expected)
            })
            .collect();
        let mut matched = vec![false; present.len()];
        for h in &humans {
            match present
                .iter()
                .enumerate()
                .filter(|(k, _)| !matched[*k])
                .find(|(_, v)| (v.0 - h.0).hypot(v.1 - h.1) < 0.5)
            {
                Some((k, _)) => {
                    matched[k] = true;
                    s.tp += 1;
                }
                None => {
                    s.fp += 1;
                    if std::env::var_os("LEGS_DEBUG").is_some() {
                        eprintln!(
                            "fp at {:.1} s: ({:.2}, {:.2}) truth {present:?}",
                            sim.now, h.0, h.1
                        );
                    }
                }
            }
        }
        s.fn_ += matched
            .iter()
            .zip(&present)
            .filter(|(m, p)| !**m && p.2)
            .count() as u32;
    }
    s
}

#[test]
fn walking_people_are_detected_and_furniture_is_not() {
    let s = run(120.0);
    let precision = f64::from(s.tp) / f64::from((s.tp + s.fp).max(1));
    let recall = f64::from(s.tp) / f64::from((s.tp + s.fn_).max(1));
    eprintln!(
        "leg detector, 120 s scripted run, 10 Hz: precision {precision:.3}, recall {recall:.3} (tp {}, fp {}, fn {})",
        s.tp, s.fp, s.fn_
    );
    assert!(precision >= 0.95, "precision {precision:.3}");
    assert!(recall >= 0.9, "recall {recall:.3}");
}

#[test]
fn furniture_alone_is_never_a_human() {
    let world = World::parse(
        ROOM.split("[[person]]").next().expect("room"),
        Path::new("room.toml"),
    )
    .expect("world");
    let mut sim = Sim::new(world, BodyModel::rolloottori(), 4, 0.02);
    let mut det = Detector::new(LegConfig::default());
    let mut ranges = vec![0f32; sim.laser.beams];
    for _ in 0..1500 {
        if sim.step().laser {
            sim.scan(&mut ranges);
            let scan = Scan {
                pose: sim.body.odometry().0,
                angle_min: sim.laser.angle_min(),
                increment: sim.laser.increment(),
                range_max: sim.laser.range_max,
                ranges: &ranges,
            };
            let believed = det
                .step(sim.now, &scan)
                .iter()
                .filter(|h| h.existence() >= 0.5)
                .count();
            assert_eq!(believed, 0, "at {:.1} s", sim.now);
        }
    }
}

/// A visitor walks up to the robot and stands 1.2 m in front of it for half a minute (the
/// "greet humans" case of §7.2.4): they stay believed a human all the while, and the track's
/// speed falls below what "human stopped" calls still.
#[test]
fn a_person_standing_by_the_robot_stays_a_human_and_is_still() {
    const VISIT: &str = r#"
name = "hall"
start = [1.0, 4.0, 0.0]
[[wall]]
points = [[0.0, 0.0], [9.0, 0.0], [9.0, 8.0], [0.0, 8.0], [0.0, 0.0]]
[[person]]
name = "visitor"
path = [[6.0, 4.2], [2.2, 4.2], [6.0, 4.2]]
pauses = [0.0, 30.0]
speed = 0.6
"#;
    let world = World::parse(VISIT, Path::new("hall.toml")).expect("world");
    let mut sim = Sim::new(world, BodyModel::rolloottori(), 4, 0.02);
    let mut det = Detector::new(LegConfig::default());
    let mut ranges = vec![0f32; sim.laser.beams];
    let (mut believed, mut standing, mut still, mut fastest) = (0, 0, 0, 0.0f64);
    while sim.now < 45.0 {
        if !sim.step().laser {
            continue;
        }
        sim.scan(&mut ranges);
        let scan = Scan {
            pose: sim.body.odometry().0,
            angle_min: sim.laser.angle_min(),
            increment: sim.laser.increment(),
            range_max: sim.laser.range_max,
            ranges: &ranges,
        };
        let humans = det.step(sim.now, &scan).to_vec();
        // Standing: from arriving (6.3 s) to leaving (36.3 s), a second's margin either side.
        if (7.5..35.0).contains(&sim.now) {
            standing += 1;
            if let Some(h) = humans.iter().find(|h| h.existence() >= 0.5) {
                believed += 1;
                let speed = h.vx.hypot(h.vy);
                fastest = fastest.max(speed);
                if speed < 0.15 {
                    still += 1;
                }
            }
        }
    }
    eprintln!(
        "standing visitor: believed in {believed} of {standing} scans, still in {still}, fastest {fastest:.3} m/s"
    );
    assert_eq!(believed, standing, "believed all the while");
    assert!(still * 10 >= standing * 9, "still in {still} of {standing}");
}

//! The shipped world files (launch/worlds/) and the `sim` binary's refusal of bad ones.

use std::path::{Path, PathBuf};
use std::process::Command;

use sim::body::BodyModel;
use sim::sim::Sim;
use sim::world::World;

fn worlds() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/worlds");
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("launch/worlds")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    out.sort();
    out
}

#[test]
fn every_shipped_world_reads_and_its_places_are_free_for_both_robots() {
    let all = worlds();
    assert!(all.len() >= 2, "{all:?}");
    for path in all {
        let world = World::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(world.places.len() >= 8, "{}: free places", path.display());
        for model in [BodyModel::rolloottori(), BodyModel::mary()] {
            for place in &world.places {
                let mut w = world.clone();
                w.people.clear();
                w.start = place.pose;
                let mut sim = Sim::new(w, model.clone(), 1, 0.02);
                sim.step();
                assert!(
                    !sim.body.bumper,
                    "{}: {} touches something at {}",
                    path.display(),
                    model.name,
                    place.name
                );
            }
        }
    }
}

#[test]
fn the_office_has_what_the_experiments_need() {
    let office = worlds()
        .into_iter()
        .find(|p| p.ends_with("office.toml"))
        .expect("office");
    let w = World::load(&office).expect("office");
    assert!(w.places.len() >= 10, "ten free places for Random goto");
    assert!(w.segments.len() >= 2, "wall segments to texture");
    assert!(
        w.people.iter().any(|p| !p.path.is_empty()),
        "a person walking the corridor"
    );
}

#[test]
fn the_sim_binary_refuses_a_bad_world_naming_its_line() {
    let dir = std::env::temp_dir().join(format!("sim-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\nstart = [0.0, 0.0]\n").expect("write");
    let out = Command::new(env!("CARGO_BIN_EXE_sim"))
        .arg("--world")
        .arg(&bad)
        .output()
        .expect("run sim");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml:2:"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

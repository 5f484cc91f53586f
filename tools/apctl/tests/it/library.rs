//! The shipped task library (tasks/library): the Tasks, Actions and ELs of the six experiments of
//! Table 7.1 all validate, round-trip, and break loudly when broken.

use crate::common::{apctl, library_dir, load, round_trip};
use tasks::Document;

fn library_files() -> Vec<std::path::PathBuf> {
    let mut files: Vec<_> = std::fs::read_dir(library_dir())
        .expect("library dir")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "xml"))
        .collect();
    files.sort();
    files
}

#[test]
fn apctl_validate_passes_on_the_shipped_library() {
    let out = apctl(&["validate", library_dir().to_str().expect("utf-8 path")]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{}{stderr}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(
        stderr.contains(&format!(
            "{} file(s) checked: 0 problem(s)",
            library_files().len()
        )),
        "{stderr}"
    );
}

#[test]
fn every_library_file_round_trips() {
    for file in library_files() {
        let doc = load(&file);
        assert_eq!(round_trip(&doc), *doc, "{}", file.display());
    }
}

#[test]
fn each_experiment_has_its_task() {
    let tasks: Vec<String> = library_files()
        .iter()
        .filter_map(|f| match &*load(f) {
            Document::Task(t) => Some(t.name.clone()),
            _ => None,
        })
        .collect();
    for name in [
        "PoseReservation",                 // experiments 1 and 3
        "PhotographHuman",                 // experiment 2
        "SearchObject",                    // experiment 2
        "TextureWallSegment",              // experiment 4
        "TextureWallSegmentWithException", // experiment 5
        "GreetHumans",                     // experiment 6, with the exception Task's instances
    ] {
        assert!(
            tasks.iter().any(|t| t == name),
            "{name} missing from {tasks:?}"
        );
    }
}

#[test]
fn search_object_is_replayed_below_photograph_human() {
    let task = |name: &str| match &*load(&library_dir().join(name)) {
        Document::Task(t) => t.clone(),
        _ => panic!("{name} is not a Task"),
    };
    let (search, photo) = (task("SearchObject.xml"), task("PhotographHuman.xml"));
    assert!(search.replay && photo.permanent);
    assert!(search.priority < photo.priority);
}

#[test]
fn a_broken_copy_of_the_library_reports_each_problem_with_its_position() {
    let dir = tempfile::tempdir().expect("tmp");
    for file in library_files() {
        std::fs::copy(&file, dir.path().join(file.file_name().expect("name"))).expect("copy");
    }
    std::fs::remove_file(dir.path().join("HumanTooFar.xml")).expect("rm");
    let stitch = dir.path().join("StitchTexture.xml");
    let text = std::fs::read_to_string(&stitch).expect("read");
    std::fs::write(&stitch, text.replace("texture_stitch", "/bin/stitch")).expect("write");

    let out = apctl(&["validate", dir.path().to_str().expect("utf-8 path")]);
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 2, "{stdout}");
    let tracked = dir.path().join("TrackHuman.xml");
    assert!(
        lines.iter().any(|l| l.starts_with(&format!(
            "{}:3:20: referenced file `HumanTooFar.xml` is not in the library",
            tracked.display()
        ))),
        "{stdout}"
    );
    assert!(
        lines.iter().any(|l| l.starts_with(&format!(
            "{}:5:17: unknown uTask kind `/bin/stitch`",
            stitch.display()
        ))),
        "{stdout}"
    );
}

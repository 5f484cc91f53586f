//! Every input the fuzzers kept (`fuzz/corpus/<target>/`) and every one that once broke something
//! (`fuzz/regressions/<target>/`) goes through its target again on stable, in the ordinary test
//! run: what was found stays found.

use std::path::{Path, PathBuf};

fn inputs(target: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let mut files = Vec::new();
    for dir in ["corpus", "regressions"] {
        let Ok(entries) = std::fs::read_dir(root.join(dir).join(target)) else {
            continue;
        };
        files.extend(entries.flatten().map(|e| e.path()).filter(|p| p.is_file()));
    }
    files.sort();
    files
}

fn replay(target: &str, f: fn(&[u8])) {
    let files = inputs(target);
    assert!(!files.is_empty(), "no corpus for {target} under fuzz/");
    for path in files {
        let data = std::fs::read(&path).expect("read");
        let run = std::panic::catch_unwind(|| f(&data));
        assert!(run.is_ok(), "{target} fails on {}", path.display());
    }
}

#[test]
fn task_files() {
    replay("task_file", fuzzing::task_file);
}

#[test]
fn pool_states() {
    replay("pool_state", fuzzing::pool_state);
}

#[test]
fn world_files() {
    replay("world_file", fuzzing::world_file);
}

#[test]
fn robot_configs() {
    replay("robot_config", fuzzing::robot_config);
}

#[test]
fn listings() {
    replay("listing", fuzzing::listing);
}

#[test]
fn payloads() {
    replay("payloads", fuzzing::payloads);
}

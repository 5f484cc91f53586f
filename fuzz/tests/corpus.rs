//! Every input the fuzzers kept (`fuzz/corpus/<target>/`) and every one that once broke something
//! (`fuzz/regressions/<target>/`) goes through its target again on stable, in the ordinary test
//! run: what was found stays found.

use std::path::{Path, PathBuf};

fn inputs(target: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf();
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

fn replay(target: &str, f: fuzz::Target) {
    let files = inputs(target);
    assert!(!files.is_empty(), "no corpus for {target} under fuzz/");
    for path in files {
        let data = std::fs::read(&path).expect("read");
        let run = std::panic::catch_unwind(|| f(&data));
        assert!(run.is_ok(), "{target} fails on {}", path.display());
    }
}

/// Each target over its whole corpus and its regressions.
#[test]
fn every_target_replays_what_its_fuzzers_kept() {
    for (name, f) in fuzz::TARGETS {
        replay(name, *f);
    }
    let _ = std::fs::remove_dir_all(fuzz::scratch_dir());
}

#[test]
fn every_target_has_its_corpus_and_its_cargo_fuzz_binary_and_every_corpus_its_target() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf();
    let names: Vec<&str> = fuzz::TARGETS.iter().map(|(n, _)| *n).collect();
    for dir in ["corpus", "regressions"] {
        for entry in std::fs::read_dir(root.join(dir))
            .into_iter()
            .flatten()
            .flatten()
        {
            let name = entry.file_name().to_string_lossy().into_owned();
            assert!(
                names.contains(&name.as_str()),
                "fuzz/{dir}/{name} has no target"
            );
        }
    }
    for (name, _) in fuzz::TARGETS {
        assert!(!inputs(name).is_empty(), "no corpus for {name} under fuzz/");
        let bin = root
            .join("libfuzzer/fuzz_targets")
            .join(format!("{name}.rs"));
        assert!(bin.is_file(), "no cargo-fuzz target {}", bin.display());
    }
}

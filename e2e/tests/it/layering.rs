//! The crate layering ARCHITECTURE.md states as absences, checked in the manifests: no process
//! above the HAL links the simulator (a build for real hardware carries none), and
//! `world-and-bodies`, `seeded-rng`, `percentile`, `peer-protocol` and `tasks` stay free of IPC.

use e2e::repo;

/// The names of `[dependencies]` (not dev- or build-) in a manifest.
fn dependencies(manifest: &str) -> Vec<String> {
    let text = std::fs::read_to_string(repo().join(manifest)).expect("manifest");
    let table: toml::Table = toml::from_str(&text).expect("TOML");
    table
        .get("dependencies")
        .and_then(|d| d.as_table())
        .map(|d| d.keys().cloned().collect())
        .unwrap_or_default()
}

#[test]
fn no_service_but_the_simulator_links_the_simulator() {
    for service in [
        "action-pool",
        "executor",
        "event-listener",
        "world-model",
        "base-control",
        "ptu-control",
        "perception",
    ] {
        let deps = dependencies(&format!("services/{service}/Cargo.toml"));
        assert!(!deps.iter().any(|d| d == "sim"), "{service}: {deps:?}");
    }
    assert!(!dependencies("launch/Cargo.toml").iter().any(|d| d == "sim"));
}

#[test]
fn the_pure_crates_know_nothing_of_ipc() {
    for krate in [
        "world-and-bodies",
        "seeded-rng",
        "percentile",
        "peer-protocol",
        "tasks",
    ] {
        let deps = dependencies(&format!("{krate}/Cargo.toml"));
        for ipc in ["iceoryx2", "ipc-types", "sim"] {
            assert!(
                !deps.iter().any(|d| d == ipc),
                "{krate} imports {ipc}: {deps:?}"
            );
        }
    }
}

/// "Writing a service" in ARCHITECTURE.md: every service process runs through `runtime::run`,
/// so none of their `main.rs`, `shell.rs` or agent binaries makes its iceoryx2 node or WaitSet
/// itself (the pool's state writer, a thread of its own, makes a node for its notifier).
#[test]
fn every_service_runs_through_the_runtime() {
    let services = repo().join("services");
    let mut shells = Vec::new();
    for service in std::fs::read_dir(&services).expect("services/") {
        let src = service.expect("entry").path().join("src");
        for name in ["main.rs", "shell.rs"] {
            if src.join(name).is_file() {
                shells.push(src.join(name));
            }
        }
        if let Ok(bins) = std::fs::read_dir(src.join("bin")) {
            shells.extend(bins.map(|b| b.expect("entry").path()));
        }
    }
    assert!(shells.len() >= 16, "found only {shells:?}");
    let mut run_through_runtime = 0;
    for shell in &shells {
        let text = std::fs::read_to_string(shell).expect("source");
        for builder in ["NodeBuilder", "WaitSetBuilder"] {
            assert!(
                !text.contains(builder),
                "{} builds its own {builder}",
                shell.display()
            );
        }
        if text.contains("runtime::run") {
            run_through_runtime += 1;
        }
    }
    // One `runtime::run` per process: each service's main.rs (ap-bridge included) and each perception agent.
    assert_eq!(run_through_runtime, 12, "{shells:?}");
}

/// `cargo test --workspace` builds a package's binaries only for that package's own integration
/// tests; the end-to-end tests here run them all (`e2e::binary`), so every workspace package with a
/// binary has at least one test of its own under `tests/`.
#[test]
fn every_binary_the_end_to_end_tests_run_is_built_by_the_test_command() {
    let text = std::fs::read_to_string(repo().join("Cargo.toml")).expect("manifest");
    let table: toml::Table = toml::from_str(&text).expect("TOML");
    let members = table["workspace"]["members"].as_array().expect("members");
    let mut with_binaries = 0;
    for member in members {
        let dir = repo().join(member.as_str().expect("member"));
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).expect("member manifest");
        let has_binary = manifest.contains("[[bin]]")
            || dir.join("src/main.rs").is_file()
            || dir.join("src/bin").is_dir();
        if !has_binary {
            continue;
        }
        with_binaries += 1;
        let tests = std::fs::read_dir(dir.join("tests"))
            .map(|d| d.count())
            .unwrap_or(0);
        assert!(
            tests > 0,
            "{} has a binary but no tests/: `cargo test --workspace` would not build it",
            dir.display()
        );
    }
    assert!(
        with_binaries >= 12,
        "only {with_binaries} packages with binaries"
    );
}

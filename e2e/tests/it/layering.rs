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

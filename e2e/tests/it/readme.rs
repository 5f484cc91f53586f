//! The README's commands do what the README says, from the repository root.

use e2e::{repo, run};

#[test]
fn readme_main_command_runs_an_experiment_the_tests_also_run() {
    let readme = std::fs::read_to_string(repo().join("README.md")).expect("README.md");
    assert!(
        readme.contains(
            "cargo build --release --workspace && target/release/apctl experiment texture-segments"
        ),
        "the README's main command changed; update this test with it"
    );
    // tests/experiments.rs runs that experiment; here, that apctl knows it.
    let out = run("apctl", &["experiment", "--help"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("texture-segments"));
}

#[test]
fn readme_validate_command_validates_the_shipped_library() {
    let readme = std::fs::read_to_string(repo().join("README.md")).expect("README.md");
    assert!(readme.contains("cargo run -p apctl -- validate tasks/library"));
    let out = run("apctl", &["validate", "tasks/library"]);
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("0 problem(s)"));
}

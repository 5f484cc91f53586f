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

/// Every `apctl` line of the README's "Commanding a robot" names a command apctl has, with
/// options that command takes.
#[test]
fn readme_commands_for_a_running_robot_exist_with_their_options() {
    let readme = std::fs::read_to_string(repo().join("README.md")).expect("README.md");
    let section = readme
        .split("## Commanding a robot")
        .nth(1)
        .and_then(|s| s.split("\n## ").next())
        .expect("a section \"Commanding a robot\"");
    let lines: Vec<&str> = section
        .lines()
        .filter_map(|l| l.strip_prefix("apctl "))
        .map(|l| l.split('#').next().unwrap_or(l).trim())
        .collect();
    assert!(lines.len() >= 8, "{lines:?}");
    for line in lines {
        let words: Vec<&str> = line.split_whitespace().collect();
        let command: Vec<&str> = words
            .iter()
            .take_while(|w| w.chars().all(|c| c.is_ascii_lowercase()))
            .take(2)
            .copied()
            .collect();
        let mut args = command.clone();
        args.push("--help");
        let out = run("apctl", &args);
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "apctl {}: {help}", command.join(" "));
        for option in words.iter().filter(|w| w.starts_with("--")) {
            assert!(
                help.contains(option),
                "`apctl {line}`: {option} is no option of `apctl {}`",
                command.join(" ")
            );
        }
    }
}

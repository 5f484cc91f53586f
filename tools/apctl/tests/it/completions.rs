//! `apctl completions SHELL` prints a completion script that knows apctl's subcommands.

use std::process::Command;

#[test]
fn completion_scripts_name_every_top_level_command() {
    for shell in ["bash", "zsh", "fish"] {
        let out = Command::new(env!("CARGO_BIN_EXE_apctl"))
            .args(["completions", shell])
            .output()
            .expect("run apctl");
        assert!(out.status.success(), "{shell}");
        let script = String::from_utf8_lossy(&out.stdout);
        for sub in [
            "validate",
            "pool",
            "task",
            "base",
            "ptu",
            "world",
            "experiment",
            "timeline",
        ] {
            assert!(script.contains(sub), "{shell} script lacks `{sub}`");
        }
    }
}

//! `apctl`: the ActionPool command line (thesis §6.2.4 "User Interface").

use std::process::ExitCode;

use clap::Parser;

use apctl::validate;

/// Command and inspect an ActionPool robot.
#[derive(Debug, Parser)]
#[command(name = "apctl", version, about)]
enum Cli {
    /// Check Task, Action and EL files; print every problem as file:line:col: message.
    Validate(validate::Args),
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("apctl: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run() -> anyhow::Result<ExitCode> {
    match Cli::parse() {
        Cli::Validate(args) => validate::run(&args),
    }
}

//! `apctl`: the ActionPool command line (thesis §6.2.4 "User Interface").

use std::process::ExitCode;

use clap::Parser;

use apctl::{connect, el, pool, validate};

/// Command and inspect an ActionPool robot.
#[derive(Debug, Parser)]
#[command(name = "apctl", version, about)]
struct Cli {
    #[command(flatten)]
    robot: connect::RobotArgs,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, clap::Subcommand)]
enum Cmd {
    /// Check Task, Action and EL files; print every problem as file:line:col: message.
    Validate(validate::Args),
    /// Inspect an Action pool.
    #[command(subcommand)]
    Pool(pool::PoolCmd),
    /// Inspect the Event Listeners.
    #[command(subcommand)]
    El(el::ElCmd),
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
    let cli = Cli::parse();
    match &cli.cmd {
        Cmd::Validate(args) => validate::run(args),
        Cmd::Pool(cmd) => pool::run(&cli.robot, cmd).map(|()| ExitCode::SUCCESS),
        Cmd::El(cmd) => el::run(&cli.robot, cmd).map(|()| ExitCode::SUCCESS),
    }
}

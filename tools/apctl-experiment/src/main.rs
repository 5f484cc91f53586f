//! `apctl-experiment`: what `apctl experiment` runs (the harness is in the library beside this).

use std::process::ExitCode;

use clap::Parser;

/// Run one of the thesis's experiments on the simulated robot and write its artefacts.
#[derive(Debug, Parser)]
#[command(name = "apctl experiment", version, about)]
struct Cli {
    #[command(flatten)]
    args: apctl_experiment::Args,
}

fn main() -> ExitCode {
    match apctl_experiment::run(&Cli::parse().args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("apctl experiment: {e:#}");
            ExitCode::from(2)
        }
    }
}

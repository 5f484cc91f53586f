//! `arm-control --model mary`: the arm HAL as a process (thesis §5.1, MARY's arm); its shell is
//! [`shell::ArmControl`].

use std::process::ExitCode;

use anyhow::bail;
use clap::Parser;
use runtime::{Endpoint, Process};

mod shell;

#[derive(Debug, Parser)]
#[command(name = "arm-control", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// The robot the arm is mounted on: mary.
    #[arg(long, default_value = "mary")]
    model: String,
    /// Robot-clock seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// A move stops when neither a command nor a heartbeat came for this long [robot s].
    #[arg(long, default_value_t = 1.5)]
    deadman: f64,
    /// The Resource this HAL moves: its pool's cost requests are answered (the launcher passes
    /// the robot's `[[resource]]` of kind `arm`).
    #[arg(long, default_value = "arm")]
    resource: ipc_types::Resource,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let process = Process::named("arm-control", a.endpoint.clone());
    let model = match model(&a) {
        Ok(m) => m,
        Err(e) => return runtime::refuse(&process, e),
    };
    let arm = arm_control::Arm::new(model, a.deadman);
    runtime::run(process, |cx| shell::open(cx, arm, a.resource, a.time_scale))
}

/// The arm of the robot `--model` names, once the arguments are known good.
fn model(a: &Args) -> anyhow::Result<arm_control::ArmModel> {
    let Some(model) = arm_control::ArmModel::by_name(&a.model) else {
        bail!("robot model `{}` has no arm (mary has)", a.model);
    };
    if a.time_scale.is_nan() || a.time_scale <= 0.0 {
        bail!("--time-scale must be positive");
    }
    if !(a.deadman.is_finite() && a.deadman > 0.0) {
        bail!("--deadman must be a positive number of seconds");
    }
    Ok(model)
}

//! `ptu-control --model rolloottori|mary`: the PTU HAL as a process (thesis §6.2.3); its shell is
//! [`shell::PtuControl`].

use std::process::ExitCode;

use anyhow::bail;
use clap::Parser;
use runtime::{Endpoint, Process};

mod shell;

#[derive(Debug, Parser)]
#[command(name = "ptu-control", version, about)]
struct Args {
    #[command(flatten)]
    endpoint: Endpoint,
    /// The robot the unit sits on (its camera height): rolloottori or mary.
    #[arg(long, default_value = "rolloottori")]
    model: String,
    /// Robot-clock seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// The Resource this HAL moves: its pool's cost requests are answered (the launcher passes
    /// the robot's `[[resource]]` of kind `ptu`).
    #[arg(long, default_value = "ptu")]
    resource: ipc_types::Resource,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let process = Process::named("ptu-control", a.endpoint.clone());
    let camera_height = match camera_height(&a) {
        Ok(h) => h,
        Err(e) => return runtime::refuse(&process, e),
    };
    runtime::run(process, |cx| {
        shell::open(cx, a.resource, camera_height, a.time_scale)
    })
}

/// The unit's camera height on the robot `--model` names, once the arguments are known good.
fn camera_height(a: &Args) -> anyhow::Result<f64> {
    let Some(body) = world_and_bodies::models::BodyModel::by_name(&a.model) else {
        bail!("`{}` is no robot model (rolloottori, mary)", a.model);
    };
    if a.time_scale.is_nan() || a.time_scale <= 0.0 {
        bail!("--time-scale must be positive");
    }
    Ok(body.camera_height)
}

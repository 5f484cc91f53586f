//! `apctl`: the ActionPool command line (thesis §6.2.4 "User Interface").

use std::process::ExitCode;

use clap::Parser;

use apctl::{
    command, connect, diagram, el, hal, monitor, pool, record, recording, service, timeline,
    validate, world,
};
use ipc_types::pool::PoolCommandKind;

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
    /// View and edit the world model.
    #[command(subcommand)]
    World(world::WorldCmd),
    /// Add, list, pause, resume and remove Tasks.
    #[command(subcommand)]
    Task(command::TaskCmd),
    /// Add and remove Actions.
    #[command(subcommand)]
    Action(command::ActionCmd),
    /// Drive and watch the base by hand (goto, stop, arm, disarm, state).
    #[command(subcommand)]
    Base(hal::BaseCmd),
    /// Point the PTU and take pictures by hand (point, snapshot, state).
    #[command(subcommand)]
    Ptu(hal::PtuCmd),
    /// Move an arm by hand (move, stop, state): MARY's.
    #[command(subcommand)]
    Arm(apctl::arm::ArmCmd),
    /// Run one of the thesis's experiments on the simulated robot and write its artefacts
    /// (`apctl experiment --help` lists them and their options).
    #[command(disable_help_flag = true)]
    Experiment {
        /// The experiment and its options, as `apctl-experiment` takes them.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<std::ffi::OsString>,
    },
    /// Record the running robot into an MCAP file Foxglove opens (until Ctrl-C or --seconds).
    Record(record::Args),
    /// Draw a run's timing diagram and pool contents from its recording (run.mcap → SVG).
    Timeline {
        /// A recording (`run.mcap`) or a run directory that holds one.
        run: std::path::PathBuf,
        /// Where to write the SVG; default: timeline.svg beside the recording.
        #[arg(long)]
        out: Option<std::path::PathBuf>,
    },
    /// Watch the robot live: pools with eq. 5.1's terms, Tasks, ELs, the pose; keys to pause,
    /// resume and remove (Figs. 6.10–6.12).
    Monitor {
        /// Print one frame as text and exit.
        #[arg(long)]
        once: bool,
        /// Run a command line first, as typed after `:` in the monitor (repeatable), e.g.
        /// `--command "task add Visit.xml"`.
        #[arg(long = "command")]
        commands: Vec<String>,
        /// Step through a recording (`run.mcap`, or a run directory) instead of the live robot:
        /// ←/→ one change, PgUp/PgDn ten, Home/End the ends.
        #[arg(long, conflicts_with = "commands")]
        replay: Option<std::path::PathBuf>,
        /// With --replay: start at this robot time [s] (default: the end).
        #[arg(long, requires = "replay")]
        at: Option<f64>,
    },
    /// Draw a Task as the swimlane graph of §5.6.2 (Figs. 5.6, 5.7) in SVG.
    Diagram {
        /// The Task file; the Actions and ELs it names resolve beside it and in `--library`.
        task: std::path::PathBuf,
        /// The pool the Task is assigned to (its initial state's lane).
        #[arg(long, default_value = "base")]
        pool: String,
        /// Where to write the SVG; default: the Task file with `.svg`.
        #[arg(long)]
        out: Option<std::path::PathBuf>,
        /// More library directories.
        #[arg(long = "library", short = 'L')]
        library: Vec<std::path::PathBuf>,
    },
    /// The launcher's services: list, restart, stop, start (while the robot runs).
    #[command(subcommand)]
    Service(service::ServiceCmd),
    /// Print a shell completion script: `apctl completions bash > /etc/bash_completion.d/apctl`.
    Completions { shell: clap_complete::Shell },
    /// Pause or resume the whole robot (every pool).
    #[command(subcommand)]
    Robot(RobotCmd),
}

#[derive(Debug, clap::Subcommand)]
enum RobotCmd {
    Pause,
    Resume,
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

/// Becomes the experiment harness, `apctl-experiment` beside this binary, with `args`: the same
/// process, so a signal that stops `apctl experiment` stops the harness (and its robot, which
/// watches this process). Returns only when it cannot.
fn experiment(args: &[std::ffi::OsString]) -> anyhow::Error {
    use std::os::unix::process::CommandExt;
    let harness = match std::env::current_exe() {
        Ok(exe) => exe.with_file_name("apctl-experiment"),
        Err(e) => return anyhow::anyhow!("finding apctl's own binary: {e}"),
    };
    let e = std::process::Command::new(&harness).args(args).exec();
    anyhow::anyhow!(
        "running {}: {e} (build the workspace: cargo build --release --workspace)",
        harness.display()
    )
}

/// Success, or exit 1 for a command that ran but failed (a goal not reached).
fn exit(ok: bool) -> ExitCode {
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

fn run() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    match &cli.cmd {
        Cmd::Validate(args) => validate::run(args, &cli.robot),
        Cmd::Experiment { args } => Err(experiment(args)),
        Cmd::Service(cmd) => service::run(&cli.robot, cmd).map(|()| ExitCode::SUCCESS),
        Cmd::Completions { shell } => {
            let mut cmd = <Cli as clap::CommandFactory>::command();
            let mut script = Vec::new();
            clap_complete::generate(*shell, &mut cmd, "apctl", &mut script);
            // A reader that stops early (`| head`) is no error.
            let _ = std::io::Write::write_all(&mut std::io::stdout(), &script);
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Monitor {
            once,
            replay: Some(file),
            at,
            ..
        } => monitor::replay(file, *at, *once).map(|()| ExitCode::SUCCESS),
        Cmd::Monitor { once, commands, .. } => {
            monitor::run(&cli.robot, *once, commands).map(|()| ExitCode::SUCCESS)
        }
        Cmd::Record(args) => record::run(&cli.robot, args).map(|()| ExitCode::SUCCESS),
        Cmd::Diagram {
            task,
            pool,
            out,
            library,
        } => diagram::run(task, pool, out.as_deref(), library.clone()).map(|()| ExitCode::SUCCESS),
        Cmd::Timeline { run, out } => {
            let recording = recording::Recording::open(run)?;
            let records = recording.timeline()?;
            let out = out
                .clone()
                .unwrap_or_else(|| recording.path.with_file_name("timeline.svg"));
            std::fs::write(&out, timeline::svg(&records, &run.display().to_string()))?;
            println!("{}", out.display());
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Base(cmd) => hal::base(&cli.robot, cmd).map(exit),
        Cmd::Ptu(cmd) => hal::ptu(&cli.robot, cmd).map(exit),
        Cmd::Arm(cmd) => apctl::arm::run(&cli.robot, cmd).map(exit),
        Cmd::Pool(cmd) => pool::run(&cli.robot, cmd).map(|()| ExitCode::SUCCESS),
        Cmd::El(cmd) => el::run(&cli.robot, cmd).map(|()| ExitCode::SUCCESS),
        Cmd::World(cmd) => world::run(&cli.robot, cmd).map(|()| ExitCode::SUCCESS),
        Cmd::Task(cmd) => command::task(&cli.robot, cmd).map(|()| ExitCode::SUCCESS),
        Cmd::Action(cmd) => command::action(&cli.robot, cmd).map(|()| ExitCode::SUCCESS),
        Cmd::Robot(RobotCmd::Pause) => {
            command::pause(&cli.robot, &[], PoolCommandKind::PauseRobot, "paused")
                .map(|()| ExitCode::SUCCESS)
        }
        Cmd::Robot(RobotCmd::Resume) => {
            command::pause(&cli.robot, &[], PoolCommandKind::ResumeRobot, "resumed")
                .map(|()| ExitCode::SUCCESS)
        }
    }
}

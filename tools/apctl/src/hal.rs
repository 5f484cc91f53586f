//! `apctl base …` and `apctl ptu …`: drive and watch the real-time layer by hand (thesis §6.2.3),
//! the way an executor does: goals with ids, heartbeats while the base drives, pictures as PNG.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow, bail};
use ipc_types::Point3;
use ipc_types::base::{BaseCommand, BaseCommandKind, BaseState, GoalStatus};
use ipc_types::ptu::{ImageHeader, PixelFormat, PtuCommand, PtuCommandKind, PtuState, PtuStatus};
use ipc_types::{CorrelationId, Pose2};
use runtime::channel::{Receiver, Sender, SliceReceiver};

use crate::connect::{Robot, RobotArgs};

#[derive(Debug, clap::Subcommand)]
pub enum BaseCmd {
    /// Drive to (X, Y) and wait until there, keeping the deadman fed; exit 1 if the goal fails.
    Goto {
        #[arg(allow_negative_numbers = true)]
        x: f64,
        #[arg(allow_negative_numbers = true)]
        y: f64,
        /// Final heading [degrees]; any heading when left out.
        #[arg(long, allow_negative_numbers = true)]
        theta: Option<f64>,
        /// Position tolerance [m].
        #[arg(long, default_value_t = 0.2)]
        tolerance: f64,
        /// Give up after this many seconds of wall time.
        #[arg(long, default_value_t = 600.0)]
        timeout: f64,
    },
    /// Stop now and drop the goal.
    Stop,
    /// Allow motion (the base starts disarmed unless configured otherwise).
    Arm,
    /// Stop and refuse motion until armed again.
    Disarm,
    /// Print the base's pose, mode and goal.
    State {
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, clap::Subcommand)]
pub enum PtuCmd {
    /// Point at PAN TILT [degrees] (and ZOOM), at a world point (--at X Y Z) or an object
    /// (--object ID); wait until on target.
    Point {
        #[arg(allow_negative_numbers = true)]
        pan: Option<f64>,
        #[arg(allow_negative_numbers = true)]
        tilt: Option<f64>,
        #[arg(long, default_value_t = 1.0)]
        zoom: f64,
        #[arg(long, num_args = 3, allow_negative_numbers = true, value_names = ["X", "Y", "Z"])]
        at: Option<Vec<f64>>,
        #[arg(long)]
        object: Option<u64>,
        /// Keep following the object.
        #[arg(long, requires = "object")]
        track: bool,
    },
    /// Take a picture where the PTU points and write it as a PNG.
    Snapshot { file: PathBuf },
    /// Print the PTU's angles and status.
    State {
        #[arg(long)]
        json: bool,
    },
}

/// The latest sample of a state topic (its history), or an error naming the service.
fn latest<
    T: iceoryx2::prelude::ZeroCopySend + std::fmt::Debug + Copy + ipc_types::wire::Checked + 'static,
>(
    robot: &Robot,
    rx: &Receiver<T>,
    what: &str,
) -> anyhow::Result<T> {
    let mut last = None;
    rx.wait_until(Duration::from_secs(3), |s| {
        last = Some(*s);
        true
    })?;
    rx.drain(|s| last = Some(*s))?;
    last.ok_or_else(|| anyhow!("{}: no state published", robot.not_running(what)))
}

fn base_json(s: &BaseState) -> serde_json::Value {
    let p = s.pose.pose;
    serde_json::json!({
        "stamp_s": s.stamp.as_secs_f64(),
        "pose": {"x": p.x, "y": p.y, "theta": p.theta},
        "velocity": {"vx": s.velocity.vx, "vy": s.velocity.vy, "omega": s.velocity.omega},
        "mode": format!("{:?}", s.mode),
        "armed": s.armed.known(),
        "bumper": s.bumper.known(),
        "stress": s.stress,
        "goal": {"id": s.goal_id, "x": s.goal.x, "y": s.goal.y, "theta": s.goal.theta,
                 "status": format!("{:?}", s.goal_status), "message": s.message.as_str()},
        "jitter_us": s.jitter_us,
    })
}

/// A HAL's command channel and state, as `apctl` talks to it.
pub(crate) struct Hal<
    'r,
    C: iceoryx2::prelude::ZeroCopySend + std::fmt::Debug + 'static,
    S: iceoryx2::prelude::ZeroCopySend + std::fmt::Debug + 'static,
> {
    pub(crate) robot: &'r Robot,
    what: &'static str,
    tx: Sender<C>,
    pub(crate) rx: Receiver<S>,
}

impl<'r, C, S> Hal<'r, C, S>
where
    C: iceoryx2::prelude::ZeroCopySend + std::fmt::Debug + 'static,
    S: iceoryx2::prelude::ZeroCopySend
        + std::fmt::Debug
        + ipc_types::wire::Checked
        + Copy
        + 'static,
{
    pub(crate) fn open(
        robot: &'r Robot,
        what: &'static str,
        command: &str,
        state: &str,
    ) -> anyhow::Result<Self> {
        let not_running = |e| anyhow!("{}: {e}", robot.not_running(what));
        Ok(Hal {
            robot,
            what,
            tx: Sender::open(&robot.node, command).map_err(not_running)?,
            rx: Receiver::open(&robot.node, state).map_err(not_running)?,
        })
    }

    pub(crate) fn send(&self, c: C) -> anyhow::Result<()> {
        if self.tx.send(c)? == 0 {
            bail!(
                "{} (nobody receives its commands)",
                self.robot.not_running(self.what)
            );
        }
        Ok(())
    }

    pub(crate) fn latest(&self) -> anyhow::Result<S> {
        latest(self.robot, &self.rx, self.what)
    }
}

type Base<'r> = Hal<'r, BaseCommand, BaseState>;

impl Base<'_> {
    /// Sends one base command; its id.
    fn command(
        &self,
        kind: ipc_types::wire::Tag<BaseCommandKind>,
        target: Pose2,
        tolerance: Pose2,
    ) -> anyhow::Result<CorrelationId> {
        let id = self.robot.next_id();
        self.send(BaseCommand {
            life: self.robot.life,
            id,
            kind,
            target,
            object: 0,
            tolerance,
        })?;
        Ok(id)
    }
}

pub fn base(args: &RobotArgs, cmd: &BaseCmd) -> anyhow::Result<bool> {
    let robot = Robot::connect(args)?;
    let hal = Base::open(
        &robot,
        "base-control",
        &robot.names.base_command(),
        &robot.names.base_state(),
    )?;
    match cmd {
        BaseCmd::State { json } => {
            print_base_state(&hal.latest()?, *json)?;
            Ok(true)
        }
        BaseCmd::Stop | BaseCmd::Arm | BaseCmd::Disarm => {
            let kind = match cmd {
                BaseCmd::Stop => BaseCommandKind::Stop,
                BaseCmd::Arm => BaseCommandKind::Arm,
                _ => BaseCommandKind::Disarm,
            };
            hal.command(kind.into(), Pose2::default(), Pose2::default())?;
            println!("{}", format!("{kind:?}").to_lowercase());
            Ok(true)
        }
        BaseCmd::Goto {
            x,
            y,
            theta,
            tolerance,
            timeout,
        } => goto(&hal, [*x, *y], *theta, *tolerance, *timeout),
    }
}

fn print_base_state(s: &BaseState, json: bool) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(&base_json(s))?);
    } else {
        let p = s.pose.pose;
        println!(
            "pose ({:.2}, {:.2}, {:.0}°)  {:?}{}  stress {:.1}  jitter {:.0} µs",
            p.x,
            p.y,
            p.theta.to_degrees(),
            s.mode,
            if s.armed.known() { "" } else { " (disarmed)" },
            s.stress,
            s.jitter_us
        );
        println!(
            "goal {} ({:.2}, {:.2}): {:?} {}",
            s.goal_id,
            s.goal.x,
            s.goal.y,
            s.goal_status,
            s.message.as_str()
        );
    }
    Ok(())
}

/// Drives to (x, y[, theta]) keeping the deadman fed; whether the goal was reached. A goal with
/// no end within `timeout` stops the base.
fn goto(
    hal: &Base<'_>,
    [x, y]: [f64; 2],
    theta: Option<f64>,
    tolerance: f64,
    timeout: f64,
) -> anyhow::Result<bool> {
    let rx = &hal.rx;
    let send = |kind, target, tol| hal.command(kind, target, tol);
    let target = Pose2 {
        x,
        y,
        theta: theta.unwrap_or(0.0).to_radians(),
    };
    let tol = Pose2 {
        x: tolerance,
        y: tolerance,
        theta: if theta.is_some() { 0.05 } else { -1.0 },
    };
    let id = send(BaseCommandKind::Goto.into(), target, tol)?;
    let deadline = Instant::now() + Duration::from_secs_f64(timeout);
    let mut last_mode = None;
    let mut seen = false;
    while Instant::now() < deadline {
        let mut end = None;
        rx.wait_until(Duration::from_millis(400), |s| {
            if s.goal_id != id {
                return false;
            }
            seen = true;
            if last_mode != Some(s.mode) {
                last_mode = Some(s.mode);
                let p = s.pose.pose;
                eprintln!("  {:?} at ({:.2}, {:.2})", s.mode, p.x, p.y);
            }
            if matches!(
                s.goal_status.known(),
                GoalStatus::Reached | GoalStatus::Failed
            ) {
                end = Some(*s);
            }
            end.is_some()
        })?;
        if let Some(s) = end {
            let p = s.pose.pose;
            return Ok(if s.goal_status == GoalStatus::Reached {
                println!(
                    "reached ({:.2}, {:.2}, {:.0}°)",
                    p.x,
                    p.y,
                    p.theta.to_degrees()
                );
                true
            } else {
                println!("failed: {}", s.message.as_str());
                false
            });
        }
        // The deadman wants a heartbeat well within 1.5 s.
        send(
            BaseCommandKind::Heartbeat.into(),
            Pose2::default(),
            Pose2::default(),
        )?;
    }
    send(
        BaseCommandKind::Stop.into(),
        Pose2::default(),
        Pose2::default(),
    )?;
    bail!(
        "no end to the goal within {timeout} s{}; stopped the base",
        if seen {
            ""
        } else {
            " (base-control never took it)"
        }
    )
}

type Ptu<'r> = Hal<'r, PtuCommand, PtuState>;

impl Ptu<'_> {
    /// Sends one PTU command; its id.
    fn command(&self, mut c: PtuCommand) -> anyhow::Result<CorrelationId> {
        c.id = self.robot.next_id();
        c.life = self.robot.life;
        self.send(c)?;
        Ok(c.id)
    }
}

pub fn ptu(args: &RobotArgs, cmd: &PtuCmd) -> anyhow::Result<bool> {
    let robot = Robot::connect(args)?;
    let hal = Ptu::open(
        &robot,
        "ptu-control",
        &robot.names.ptu_command(),
        &robot.names.ptu_state(),
    )?;
    match cmd {
        PtuCmd::State { json } => {
            print_ptu_state(&hal.latest()?, *json)?;
            Ok(true)
        }
        PtuCmd::Point {
            pan,
            tilt,
            zoom,
            at,
            object,
            track,
        } => {
            let c = point_command(*pan, *tilt, *zoom, at.as_deref(), *object, *track)?;
            let id = hal.command(c)?;
            let s = wait_ptu(&hal.rx, id)?;
            println!(
                "{:?}: pan {:.1}° tilt {:.1}° zoom {:.1} {}",
                s.status,
                s.pan.to_degrees(),
                s.tilt.to_degrees(),
                s.zoom,
                s.message.as_str()
            );
            Ok(s.status != PtuStatus::Failed)
        }
        PtuCmd::Snapshot { file } => snapshot(&hal, file),
    }
}

fn print_ptu_state(s: &PtuState, json: bool) -> anyhow::Result<()> {
    if json {
        let v = serde_json::json!({
            "pan_deg": s.pan.to_degrees(), "tilt_deg": s.tilt.to_degrees(), "zoom": s.zoom,
            "status": format!("{:?}", s.status), "command": s.command_id,
            "tracking": s.tracking_object, "message": s.message.as_str(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "pan {:.1}°  tilt {:.1}°  zoom {:.1}  {:?} {}",
            s.pan.to_degrees(),
            s.tilt.to_degrees(),
            s.zoom,
            s.status,
            s.message.as_str()
        );
    }
    Ok(())
}

/// The command `apctl ptu point` gives: angles, a world point or an object (tracked or not).
fn point_command(
    pan: Option<f64>,
    tilt: Option<f64>,
    zoom: f64,
    at: Option<&[f64]>,
    object: Option<u64>,
    track: bool,
) -> anyhow::Result<PtuCommand> {
    let mut c = PtuCommand {
        zoom,
        ..Default::default()
    };
    match (pan, tilt, at, object) {
        (Some(p), Some(t), None, None) => {
            c.kind = PtuCommandKind::PointAngles.into();
            c.pan = p.to_radians();
            c.tilt = t.to_radians();
        }
        (None, None, Some(xyz), None) => {
            c.kind = PtuCommandKind::PointAt.into();
            c.point = Point3 {
                x: xyz[0],
                y: xyz[1],
                z: xyz[2],
            };
        }
        (None, None, None, Some(o)) => {
            c.kind = if track {
                PtuCommandKind::Track.into()
            } else {
                PtuCommandKind::PointObject.into()
            };
            c.object = o;
        }
        _ => bail!("give PAN TILT, or --at X Y Z, or --object ID"),
    }
    Ok(c)
}

/// Takes a picture and writes it as a PNG.
fn snapshot(hal: &Ptu<'_>, file: &std::path::Path) -> anyhow::Result<bool> {
    let robot = hal.robot;
    let images: SliceReceiver<ImageHeader> =
        SliceReceiver::open(&robot.node, &robot.names.ptu_image())
            .map_err(|e| anyhow!("{}: {e}", robot.not_running(hal.what)))?;
    let id = hal.command(PtuCommand {
        kind: PtuCommandKind::TakePicture.into(),
        ..Default::default()
    })?;
    let mut picture = None;
    images.wait_until(Duration::from_secs(20), |h, px| {
        if h.command_id == id {
            picture = Some((*h, px.to_vec()));
        }
        picture.is_some()
    })?;
    let Some((h, px)) = picture else {
        let s = hal.latest()?;
        bail!("no picture came: {:?} {}", s.status, s.message.as_str());
    };
    write_png(file, &h, &px)?;
    println!(
        "{}: {}×{} taken at ({:.2}, {:.2}) pan {:.1}° tilt {:.1}° zoom {:.1}",
        file.display(),
        h.width,
        h.height,
        h.robot_pose.x,
        h.robot_pose.y,
        h.pan.to_degrees(),
        h.tilt.to_degrees(),
        h.zoom
    );
    Ok(true)
}

fn wait_ptu(rx: &Receiver<PtuState>, id: CorrelationId) -> anyhow::Result<PtuState> {
    let mut end = None;
    rx.wait_until(Duration::from_secs(30), |s| {
        if s.command_id == id
            && matches!(
                s.status.known(),
                PtuStatus::OnTarget | PtuStatus::Tracking | PtuStatus::Failed
            )
        {
            end = Some(*s);
        }
        end.is_some()
    })?;
    end.ok_or_else(|| anyhow!("the PTU did not report command {id} done within 30 s"))
}

/// Writes a picture sample as a PNG file.
pub fn write_png(path: &std::path::Path, h: &ImageHeader, px: &[u8]) -> anyhow::Result<()> {
    if px.len() != h.payload_len() {
        bail!(
            "picture of {}×{} has {} bytes, not {}",
            h.width,
            h.height,
            px.len(),
            h.payload_len()
        );
    }
    let file = std::fs::File::create(path).with_context(|| format!("{}", path.display()))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), h.width, h.height);
    enc.set_color(match h.format.known() {
        PixelFormat::Rgb8 => png::ColorType::Rgb,
        PixelFormat::Gray8 => png::ColorType::Grayscale,
    });
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header()?;
    w.write_image_data(px)?;
    w.finish()?;
    Ok(())
}

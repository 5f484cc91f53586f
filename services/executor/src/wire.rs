//! The runtime's requests and reports as the payloads of `ipc-types` (the wire protocol of
//! ARCHITECTURE.md): how a base or PTU request is asked of its HAL, how a run's end is told to
//! the pool. Each conversion is written here once; the `executor` process only sends them.

use ipc_types::base::{BaseCommand, BaseCommandKind};
use ipc_types::executor::{Outcome, RunResult};
use ipc_types::pool::ParamArg;
use ipc_types::ptu::{PtuCommand, PtuCommandKind};
use ipc_types::{Message, Name, Point3, Pose2, Stamp};

use crate::interp::Severity;
use crate::runtime::{BaseRequest, PtuRequest, RunEnd};

impl From<Severity> for ipc_types::executor::Severity {
    fn from(s: Severity) -> Self {
        match s {
            Severity::Recoverable => Self::Recoverable,
            Severity::Unrecoverable => Self::Unrecoverable,
        }
    }
}

/// The end of run `run` as the pool reads it: the outcome, the returns (as many as the payload
/// holds), the error and its severity.
pub fn run_result(life: u64, stamp: Stamp, run: u64, end: RunEnd, elapsed_s: f64) -> RunResult {
    let mut r = RunResult {
        life,
        stamp,
        run_id: run,
        elapsed_s,
        ..Default::default()
    };
    match end {
        RunEnd::Succeeded(returns) => {
            r.outcome = Outcome::Succeeded.into();
            for (k, v) in returns {
                let arg = ParamArg {
                    name: Name::new(&k),
                    value: v.as_str().into(),
                };
                if r.returns.push(arg).is_err() {
                    break;
                }
            }
        }
        RunEnd::Failed { message, severity } => {
            r.outcome = Outcome::Failed.into();
            r.message = Message::new(&message);
            r.severity = ipc_types::executor::Severity::from(severity).into();
        }
        RunEnd::Aborted => r.outcome = Outcome::Aborted.into(),
    }
    r
}

/// A base request as base-control's command. A goal with a heading holds it within 0.1 rad; one
/// without leaves the heading free (−1).
pub fn base_command(life: u64, req: BaseRequest) -> BaseCommand {
    match req {
        BaseRequest::Goto {
            id,
            x,
            y,
            theta,
            tolerance,
        } => BaseCommand {
            life,
            id,
            kind: BaseCommandKind::Goto.into(),
            target: Pose2 {
                x,
                y,
                theta: theta.unwrap_or(0.0),
            },
            object: 0,
            tolerance: Pose2 {
                x: tolerance,
                y: tolerance,
                theta: if theta.is_some() { 0.1 } else { -1.0 },
            },
        },
        BaseRequest::GotoObject {
            id,
            object,
            distance,
        } => BaseCommand {
            life,
            id,
            kind: BaseCommandKind::Goto.into(),
            object,
            tolerance: Pose2 {
                x: distance,
                y: distance,
                theta: -1.0,
            },
            ..Default::default()
        },
        BaseRequest::Stop { id } => BaseCommand {
            life,
            id,
            kind: BaseCommandKind::Stop.into(),
            ..Default::default()
        },
    }
}

/// A PTU request as ptu-control's command.
pub fn ptu_command(life: u64, req: PtuRequest) -> PtuCommand {
    let (id, kind) = match req {
        PtuRequest::Point { id, .. } => (id, PtuCommandKind::PointAngles),
        PtuRequest::PointObject { id, .. } => (id, PtuCommandKind::PointObject),
        PtuRequest::Track { id, .. } => (id, PtuCommandKind::Track),
        PtuRequest::PointAt { id, .. } => (id, PtuCommandKind::PointAt),
        PtuRequest::Picture { id } => (id, PtuCommandKind::TakePicture),
        PtuRequest::Stop { id } => (id, PtuCommandKind::Stop),
    };
    let mut cmd = PtuCommand {
        life,
        id,
        kind: kind.into(),
        ..Default::default()
    };
    match req {
        PtuRequest::Point {
            pan, tilt, zoom, ..
        } => (cmd.pan, cmd.tilt, cmd.zoom) = (pan, tilt, zoom),
        PtuRequest::PointObject { object, .. } | PtuRequest::Track { object, .. } => {
            cmd.object = object;
        }
        PtuRequest::PointAt { x, y, z, .. } => cmd.point = Point3 { x, y, z },
        PtuRequest::Picture { .. } | PtuRequest::Stop { .. } => {}
    }
    cmd
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[test]
    fn a_goal_without_a_heading_leaves_the_heading_free() {
        let c = base_command(
            5,
            BaseRequest::Goto {
                id: 9,
                x: 1.0,
                y: 2.0,
                theta: None,
                tolerance: 0.2,
            },
        );
        assert_eq!(
            (c.life, c.id, c.kind.known()),
            (5, 9, BaseCommandKind::Goto)
        );
        assert_eq!((c.tolerance.x, c.tolerance.theta), (0.2, -1.0));
    }

    #[test]
    fn a_track_request_names_its_object() {
        let c = ptu_command(1, PtuRequest::Track { id: 4, object: 77 });
        assert_eq!(
            (c.id, c.kind.known(), c.object),
            (4, PtuCommandKind::Track, 77)
        );
        let c = ptu_command(
            1,
            PtuRequest::PointAt {
                id: 5,
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
        );
        assert_eq!((c.kind.known(), c.point.z), (PtuCommandKind::PointAt, 3.0));
    }

    #[test]
    fn a_runs_returns_and_its_error_reach_the_pool() {
        let mut returns = BTreeMap::new();
        returns.insert("retName1".to_string(), "42".to_string());
        let r = run_result(1, Stamp::default(), 3, RunEnd::Succeeded(returns), 2.5);
        assert_eq!(r.outcome, Outcome::Succeeded);
        assert_eq!(r.returns.len(), 1);
        let r = run_result(
            1,
            Stamp::default(),
            3,
            RunEnd::Failed {
                message: "no object".into(),
                severity: Severity::Unrecoverable,
            },
            1.0,
        );
        assert_eq!(r.outcome, Outcome::Failed);
        assert_eq!(r.severity, ipc_types::executor::Severity::Unrecoverable);
        assert_eq!(r.message.as_str(), "no object");
    }
}

//! The pool's one port to its Resource's HAL (§5.1, §6.2.3): base-control for the base,
//! ptu-control for the PTU. What reserving the Resource at a Target, halting it and feeding the
//! base's deadman mean for each Resource is written here once; the shell only says which.

use action_pool::pool::Target;
use ipc_types::base::{BaseCommand, BaseCommandKind};
use ipc_types::channel::{Ipc, Sender};
use ipc_types::ptu::{PtuCommand, PtuCommandKind};
use ipc_types::services::ServiceNames;
use ipc_types::{Point3, Pose2, Resource};

/// The command port of the Resource this pool holds.
#[derive(Debug)]
pub enum HalPort {
    Base(Sender<BaseCommand>),
    Ptu(Sender<PtuCommand>),
}

impl HalPort {
    pub fn open(
        node: &iceoryx2::node::Node<Ipc>,
        names: &ServiceNames,
        resource: Resource,
    ) -> anyhow::Result<Self> {
        Ok(match resource {
            Resource::Base => Self::Base(Sender::open(node, &names.base_command())?),
            Resource::Ptu => Self::Ptu(Sender::open(node, &names.ptu_command())?),
        })
    }

    /// Moves the Resource to `target` (the reservation of §5.1, answered by the HAL's state).
    pub fn reserve(&self, life: u64, id: u64, target: &Target) -> anyhow::Result<()> {
        match self {
            Self::Base(s) => {
                s.send(base_goto(life, id, target))?;
            }
            Self::Ptu(s) => {
                s.send(ptu_point(life, id, target))?;
            }
        }
        Ok(())
    }

    /// Stops whatever the Resource is doing for this pool.
    pub fn halt(&self, life: u64, id: u64) -> anyhow::Result<()> {
        match self {
            Self::Base(s) => {
                s.send(BaseCommand {
                    life,
                    id,
                    kind: BaseCommandKind::Stop.into(),
                    ..Default::default()
                })?;
            }
            Self::Ptu(s) => {
                s.send(PtuCommand {
                    life,
                    id,
                    kind: PtuCommandKind::Stop.into(),
                    ..Default::default()
                })?;
            }
        }
        Ok(())
    }

    /// Feeds base-control's deadman while the pool holds the base: should the pool die, the base
    /// stops on its own. The PTU has no deadman (it holds still when nobody commands it).
    pub fn heartbeat(&self, life: u64) -> anyhow::Result<()> {
        if let Self::Base(s) = self {
            s.send(BaseCommand {
                life,
                kind: BaseCommandKind::Heartbeat.into(),
                ..Default::default()
            })?;
        }
        Ok(())
    }
}

/// The standard deviations of a Target's `sigma` (variances, Table 6.3) as a tolerance; a
/// negative variance leaves that coordinate free (−1). Without `sigma`, `default`.
fn tolerance(sigma: Option<[f64; 3]>, default: [f64; 3]) -> [f64; 3] {
    sigma
        .unwrap_or(default)
        .map(|v| if v < 0.0 { -1.0 } else { v.sqrt() })
}

/// The base's reservation: go to the Target's pose (or object) within its `sigma`.
pub fn base_goto(life: u64, id: u64, target: &Target) -> BaseCommand {
    let t = tolerance(target.sigma, [0.1, 0.1, -1.0]);
    BaseCommand {
        life,
        id,
        kind: BaseCommandKind::Goto.into(),
        target: pose(target.location),
        object: target.object.unwrap_or(0),
        tolerance: Pose2 {
            x: t[0],
            y: t[1],
            theta: t[2],
        },
    }
}

/// The PTU's reservation: point at the Target's object, or at its (pan, tilt, zoom) within its
/// `sigma` (without one, exactly there).
pub fn ptu_point(life: u64, id: u64, target: &Target) -> PtuCommand {
    let l = target.location.unwrap_or([0.0, 0.0, 1.0]);
    let t = tolerance(target.sigma, [0.0; 3]);
    PtuCommand {
        life,
        id,
        kind: if target.object.is_some() {
            PtuCommandKind::PointObject.into()
        } else {
            PtuCommandKind::PointAngles.into()
        },
        pan: l[0],
        tilt: l[1],
        zoom: l[2],
        object: target.object.unwrap_or(0),
        tolerance: Point3 {
            x: t[0],
            y: t[1],
            z: t[2],
        },
        ..Default::default()
    }
}

/// A Target's location as a pose (missing: the origin).
pub fn pose(l: Option<[f64; 3]>) -> Pose2 {
    let l = l.unwrap_or([0.0; 3]);
    Pose2 {
        x: l[0],
        y: l[1],
        theta: l[2],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_base_reserves_within_the_targets_sigma_as_standard_deviations() {
        let t = Target {
            object: None,
            location: Some([1.0, 2.0, 0.5]),
            sigma: Some([0.04, 0.09, -1.0]),
        };
        let c = base_goto(7, 3, &t);
        assert_eq!(c.kind, BaseCommandKind::Goto);
        assert_eq!((c.target.x, c.target.y, c.target.theta), (1.0, 2.0, 0.5));
        assert!((c.tolerance.x - 0.2).abs() < 1e-12);
        assert!((c.tolerance.y - 0.3).abs() < 1e-12);
        assert_eq!(c.tolerance.theta, -1.0, "a negative variance leaves θ free");
    }

    #[test]
    fn the_ptu_points_at_an_object_when_the_target_names_one_else_at_its_angles() {
        let at_object = Target {
            object: Some(42),
            location: None,
            sigma: None,
        };
        let c = ptu_point(1, 2, &at_object);
        assert_eq!(
            (c.kind.known(), c.object),
            (PtuCommandKind::PointObject, 42)
        );
        let at_angles = Target {
            object: None,
            location: Some([0.3, -0.2, 2.0]),
            sigma: None,
        };
        let c = ptu_point(1, 2, &at_angles);
        assert_eq!(c.kind, PtuCommandKind::PointAngles);
        assert_eq!((c.pan, c.tilt, c.zoom), (0.3, -0.2, 2.0));
        assert_eq!(c.tolerance, Point3::default(), "no sigma: exactly there");
    }

    /// Table 6.3: the PTU pool reserves within the Target's `sigma` too, as the base does.
    #[test]
    fn table_6_3_the_ptu_reserves_within_the_targets_sigma() {
        let t = Target {
            object: None,
            location: Some([0.3, -0.2, 2.0]),
            sigma: Some([0.0025, 0.01, -1.0]),
        };
        let c = ptu_point(1, 2, &t);
        assert!((c.tolerance.x - 0.05).abs() < 1e-12 && (c.tolerance.y - 0.1).abs() < 1e-12);
        assert_eq!(
            c.tolerance.z, -1.0,
            "a negative variance leaves the zoom free"
        );
    }
}

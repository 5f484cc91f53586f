//! The pool's one port to its Resource's HAL (§5.1, §6.2.3): base-control for a base,
//! ptu-control for a PTU, arm-control for an arm. What the commands hold is [`action_pool::wire`]'s; this says which
//! HAL they go to.

use action_pool::pool::Target;
use action_pool::wire;
use ipc_types::arm::ArmCommand;
use ipc_types::base::BaseCommand;
use ipc_types::ptu::PtuCommand;
use ipc_types::resources::HalKind;
use ipc_types::services::ServiceNames;
use runtime::channel::{Ipc, Sender};

/// The command port of the Resource this pool holds.
#[derive(Debug)]
pub enum HalPort {
    Base(Sender<BaseCommand>),
    Ptu(Sender<PtuCommand>),
    Arm(Sender<ArmCommand>),
}

impl HalPort {
    pub fn open(
        node: &iceoryx2::node::Node<Ipc>,
        names: &ServiceNames,
        hal: HalKind,
    ) -> anyhow::Result<Self> {
        Ok(match hal {
            HalKind::Base => Self::Base(Sender::open(node, &names.base_command())?),
            HalKind::Ptu => Self::Ptu(Sender::open(node, &names.ptu_command())?),
            HalKind::Arm => Self::Arm(Sender::open(node, &names.arm_command())?),
        })
    }

    /// Moves the Resource to `target` (the reservation of §5.1, answered by the HAL's state).
    pub fn reserve(&self, life: u64, id: u64, target: &Target) -> anyhow::Result<()> {
        match self {
            Self::Base(s) => s.send(wire::base_goto(life, id, target))?,
            Self::Ptu(s) => s.send(wire::ptu_point(life, id, target))?,
            Self::Arm(s) => s.send(wire::arm_reserve(life, id, target))?,
        };
        Ok(())
    }

    /// Stops whatever the Resource is doing for this pool.
    pub fn halt(&self, life: u64, id: u64) -> anyhow::Result<()> {
        match self {
            Self::Base(s) => s.send(wire::base_stop(life, id))?,
            Self::Ptu(s) => s.send(wire::ptu_stop(life, id))?,
            Self::Arm(s) => s.send(wire::arm_stop(life, id))?,
        };
        Ok(())
    }

    /// Feeds the HAL's deadman while the pool holds its Resource: should the pool die, the base
    /// or the arm stops on its own. The PTU has no deadman (it holds still when nobody commands
    /// it).
    pub fn heartbeat(&self, life: u64) -> anyhow::Result<()> {
        match self {
            Self::Base(s) => s.send(wire::base_heartbeat(life))?,
            Self::Arm(s) => s.send(wire::arm_heartbeat(life))?,
            Self::Ptu(_) => 0,
        };
        Ok(())
    }
}

//! The pool's one port to its Resource's HAL (§5.1, §6.2.3): base-control for the base,
//! ptu-control for the PTU. What the commands hold is [`action_pool::wire`]'s; this says which
//! HAL they go to.

use action_pool::pool::Target;
use action_pool::wire;
use ipc_types::Resource;
use ipc_types::base::BaseCommand;
use ipc_types::ptu::PtuCommand;
use ipc_types::services::ServiceNames;
use runtime::channel::{Ipc, Sender};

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
            Self::Base(s) => s.send(wire::base_goto(life, id, target))?,
            Self::Ptu(s) => s.send(wire::ptu_point(life, id, target))?,
        };
        Ok(())
    }

    /// Stops whatever the Resource is doing for this pool.
    pub fn halt(&self, life: u64, id: u64) -> anyhow::Result<()> {
        match self {
            Self::Base(s) => s.send(wire::base_stop(life, id))?,
            Self::Ptu(s) => s.send(wire::ptu_stop(life, id))?,
        };
        Ok(())
    }

    /// Feeds base-control's deadman while the pool holds the base: should the pool die, the base
    /// stops on its own. The PTU has no deadman (it holds still when nobody commands it).
    pub fn heartbeat(&self, life: u64) -> anyhow::Result<()> {
        if let Self::Base(s) = self {
            s.send(wire::base_heartbeat(life))?;
        }
        Ok(())
    }
}

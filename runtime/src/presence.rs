//! This process's announcements on the robot's presence channel (ARCHITECTURE.md,
//! "Conversations between services"): its life once it is ready, and that it stops.

use iceoryx2::node::Node;
use ipc_types::services::ServiceNames;

use crate::channel::Ipc;

/// This process's announcements on the robot's presence channel (ARCHITECTURE.md,
/// "Conversations"): its life once it is ready, so peers resynchronise with it at once and an
/// onlooker can time a restart; and that it stops.
pub struct Presence {
    tx: crate::channel::Sender<ipc_types::Presence>,
    node: ipc_types::Name,
    life: u64,
}

impl std::fmt::Debug for Presence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Presence({} {:016x})", self.node, self.life)
    }
}

impl Presence {
    /// Opens the channel for node `node` of life `life`; announces nothing yet.
    pub fn open(
        iox: &Node<Ipc>,
        names: &ServiceNames,
        node: &str,
        life: u64,
    ) -> anyhow::Result<Self> {
        Ok(Self {
            tx: crate::channel::Sender::open(iox, &names.presence())?,
            node: ipc_types::Name::new(node),
            life,
        })
    }

    fn announce(&self, state: u32) -> anyhow::Result<()> {
        let unix_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
        self.tx.send(ipc_types::Presence {
            life: self.life,
            node: self.node,
            pid: std::process::id(),
            state,
            unix_ns,
        })?;
        Ok(())
    }

    /// The process is ready: its ports are open and it answers.
    pub fn ready(&self) -> anyhow::Result<()> {
        self.announce(ipc_types::PRESENCE_READY)
    }

    /// The process is stopping.
    pub fn stopping(&self) -> anyhow::Result<()> {
        self.announce(ipc_types::PRESENCE_STOPPING)
    }

    /// Hands the announcement to subscribers that came since (call it now and then).
    pub fn refresh(&self) {
        let _ = self.tx.refresh();
    }
}

//! apctl ↔ ap-launch: restart, stop or start one service of a running robot while the rest keeps
//! running (e.g. to swap in a rebuilt binary), and the services' states as a listing.

use iceoryx2::prelude::ZeroCopySend;

use crate::wire::Tag;
use serde::{Deserialize, Serialize};

use crate::common::{CorrelationId, Message, Name, ReplyStatus};

crate::wire_enum! {
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum LaunchCommandKind {
        /// Publish the listing now (it is also published on every change).
        #[default]
        List,
        /// Stop the service (SIGTERM, then SIGKILL) and start it again at once.
        Restart,
        /// Stop it and keep it stopped, whatever its restart policy.
        Stop,
        /// Start a stopped or failed service.
        Start,
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct LaunchCommand {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    pub kind: Tag<LaunchCommandKind>,
    /// The service's name in the robot configuration.
    pub service: Name,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct LaunchReply {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    pub status: Tag<ReplyStatus>,
    pub message: Message,
}

/// One supervised service, as `apctl service list` shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ServiceRow {
    pub name: String,
    pub program: String,
    /// `running`, `restarting`, `stopped` or `failed`.
    pub state: String,
    pub pid: Option<u32>,
    /// Restarts within the intensity window.
    pub restarts: u32,
}

/// Every service of the robot, encoded by the codec behind a `PoolListingHeader`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ServiceListing {
    pub robot: String,
    pub services: Vec<ServiceRow>,
}

// What each payload must hold to be believed on receipt (`crate::wire::Checked`).
crate::checked!(LaunchCommand; tag kind);
crate::checked!(LaunchReply; tag status);

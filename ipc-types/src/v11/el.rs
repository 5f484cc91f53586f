//! action-pool ↔ event-listener (thesis §5.3): start and stop EL instances (an Action's ELstart and
//! ELfinal), and the events the event-listener publishes. An EL's responses are ordinary
//! [`crate::pool::PoolCommand`]s the event-listener sends to the pool they name.

use iceoryx2::prelude::ZeroCopySend;

use crate::wire::Tag;

use crate::common::{CorrelationId, FileRef, Message, Name, ReplyStatus, Resource, Stamp};

crate::wire_enum! {
    /// What an [`ElCommandHeader`] asks.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum ElCommandKind {
        /// Start the EL whose XML is the payload.
        #[default]
        Start,
        /// Stop EL `el_id` of Task `task_id`.
        Stop,
        /// Stop every EL Task `task_id`'s Actions started (§5.7.3).
        StopTask,
        /// The whole set of ELs pool `pool` wants running, as the payload (a codec-encoded
        /// `listing::WantedEls`): the event-listener makes its instances of that pool equal to it
        /// (ARCHITECTURE.md, "Conversations": sent when either side has a new life).
        Sync,
    }
}

/// Header of an EL command; for `Start` the payload is the EL's XML (an `<ELheader>`).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ElCommandHeader {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    pub kind: Tag<ElCommandKind>,
    /// The pool whose Action starts it: responses without a `pool` go there.
    pub pool: Resource,
    pub task_id: u64,
    /// 0 when the EL is independent of its Action (`actionID="0"`).
    pub action_id: u64,
    /// The EL's id within its Task (`EL_ID`).
    pub el_id: u64,
    /// The object it watches, resolved by the pool (0: none).
    pub object: u64,
    /// Where the XML came from, for listings.
    pub file: FileRef,
}

/// The reply to one EL command.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ElReply {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    /// The pool whose command it answers (every pool hears every reply).
    pub pool: Resource,
    pub id: CorrelationId,
    pub status: Tag<ReplyStatus>,
    pub message: Message,
}

crate::wire_enum! {
    /// What happened to an EL instance.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum ElEventKind {
        #[default]
        Started,
        Stopped,
        /// Its condition crossed the threshold; its responses were sent.
        Fired,
        /// It could not evaluate (e.g. its object vanished); `message` says why.
        Error,
    }
}

/// An event of one EL instance, published for pools, `apctl el list` and the monitor.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ElEvent {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub pool: Resource,
    pub task_id: u64,
    pub action_id: u64,
    pub el_id: u64,
    pub kind_name: Name,
    pub event: Tag<ElEventKind>,
    /// The object whose event fired it (0: none).
    pub object: u64,
    pub message: Message,
}

// What each payload must hold to be believed on receipt (`crate::wire::Checked`).
crate::checked!(ElCommandHeader; tag kind; nested pool);
crate::checked!(ElReply; tag status; nested pool);
crate::checked!(ElEvent; tag event; nested pool);

//! ap-bridge → anyone: what the robot's bridge to other hosts carries and refuses
//! (docs/bridge.md).

use iceoryx2::prelude::ZeroCopySend;

/// The bridge's state, published on each change and on its slow tick (a state topic).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
pub struct BridgeStatus {
    /// The bridge process's life (ARCHITECTURE.md, "Conversations").
    pub life: u64,
    /// Discovery rounds run since it started.
    pub discoveries: u64,
    /// Samples and notifications moved, both ways, since it started (counted at each wake-up).
    pub wakes: u64,
    /// The wire protocol version it speaks ([`crate::PROTOCOL_VERSION`]).
    pub protocol_version: u32,
    /// Services of this robot it exports read-only (status, listings, events).
    pub exported: u32,
    /// Command channels of this robot it accepts from other hosts.
    pub accepted: u32,
    /// Services of other hosts it mirrors here, of this protocol version.
    pub imported: u32,
    /// Services other hosts offer under another protocol version: mirrored by the link, refused
    /// by every process here (iceoryx2 refuses to open a service under other type names).
    pub refused_version: u32,
    /// Failed propagations and discoveries since it started (each logged).
    pub errors: u32,
}

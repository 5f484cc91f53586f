//! The ActionPool wire protocol: every payload that crosses a process boundary (ARCHITECTURE.md;
//! docs/rules.md, "IPC").
//!
//! Payloads are `#[repr(C)]` + [`ZeroCopySend`](iceoryx2::prelude::ZeroCopySend), fixed size, so
//! they are written straight into shared memory with no serialisation. Variable-size data — a
//! Task's or aPlan's XML, an image — travels as a `[u8]` slice sample behind one of the fixed
//! headers here. Modules are named by who talks to whom; [`services`] names every service of one
//! robot; [`PROTOCOL_VERSION`] changes whenever a layout does (the layout tests pin each size and
//! alignment so a change is deliberate).
//!
//! Domain types (the task model, the world model's rows) are not wire types: each side converts at
//! its shell.

pub mod codec;
pub mod listing;
pub mod resources;
pub mod services;

/// The payloads, in a module named after [`PROTOCOL_VERSION`]: iceoryx2 names a payload's type by
/// its Rust path (`ipc_types::v11::pool::PoolStatus`), a service records that name, and a process
/// opening the service with another name is refused. So a process (or, across hosts, a bridge's
/// peer: iceoryx2's link keys each service by a fingerprint of its type names) built from another
/// protocol version never reads these bytes. Bump the version by renaming this module; a test
/// checks that the two agree.
pub mod v11;

pub use v11::common::*;
pub use v11::*;

/// Version of the whole protocol. Bump it when any payload's layout or meaning changes, and rename
/// the module [`v11`] with it.
pub const PROTOCOL_VERSION: u32 = 11;

/// The path segment every payload's type name carries (`::v11::`): how a process recognises a
/// service of its own protocol version from its type name.
pub fn version_segment() -> String {
    format!("::v{PROTOCOL_VERSION}::")
}

#[cfg(test)]
mod layout_tests;

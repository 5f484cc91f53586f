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

pub mod arm;
pub mod base;
pub mod codec;
pub mod common;
pub mod el;
pub mod executor;
pub mod launch;
pub mod listing;
pub mod pool;
pub mod ptu;
pub mod resources;
pub mod services;
pub mod sim;
pub mod wire;
pub mod world;

pub use common::*;

/// Version of the whole protocol; every process checks it on connecting (the launcher passes it in
/// service attributes). Bump it when any payload's layout or meaning changes.
pub const PROTOCOL_VERSION: u32 = 10;

#[cfg(test)]
mod layout_tests;

//! The mission layer's Action pool of one Resource (thesis chapter 5, §5.1–5.7).
//!
//! [`pool::ActionPool`] is the state machine with no IO: selection by eq. 5.1 ([`select`]),
//! execution-time statistics ([`stats`]), Tasks and their tPlan sets, remote Actions, pausing,
//! removal and error handling. [`links::Links`] is the pool's side of its conversations with the
//! other processes (deadlines, resynchronisation after a peer's restart), [`driver::Driver`] the
//! two joined with the group commit's held replies: the whole process with no IO. The
//! `action-pool` binary is its iceoryx2 shell.

// The test harness in tests/common names this crate as its users do, also in unit tests.
#[cfg(test)]
extern crate self as action_pool;

pub mod driver;
pub mod journal;
pub mod links;
pub mod listing;
pub mod moved;
pub mod persist;
pub mod pool;
pub mod select;
pub mod stats;
pub mod wire;

pub use pool::{ActionPool, Command, CommandMeta, Event, Output, PoolConfig};

// The pool harness of the integration tests, for the unit tests too.
#[cfg(test)]
#[path = "../tests/it/common/mod.rs"]
pub(crate) mod common;
pub use select::Policy;

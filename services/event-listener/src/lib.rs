//! The event-listener of one robot: hosts the EL instances the pools start (thesis §5.3, Fig. 5.3).
//!
//! - [`catalogue`]: the built-in EL kinds ([`register_el_kinds`]); validation of the task library
//!   checks every `ELheader exeFilename` against it, so an EL names a kind that runs, never a
//!   program path.
//! - [`host`]: the EL host as a state machine with no IO — instances, evaluation against the world
//!   model with hysteresis, responses to pools, lineages and resynchronisation.
//! - [`orders`]: the responses' pool commands, each sent again until its pool answers it.
//! - [`wire`]: the payloads the event-listener reads and writes.

pub mod catalogue;
pub mod host;
pub mod orders;
pub mod wire;

pub use catalogue::{el_kinds, register_el_kinds};

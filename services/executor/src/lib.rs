//! The aPlan executor of one Resource (thesis §6.2.2, Table 6.4, Fig. 6.6).
//!
//! - [`catalogue`]: the uTask kinds the executor runs — names, the Resource each mainly uses, the
//!   parameters and return values each takes. Validation of the task library checks every
//!   `SingleTask` against it ([`register_utasks`]), so a plan naming a kind the executor does not
//!   know, or passing it a parameter it does not take, is refused before it reaches a pool.
//! - [`interp`]: the aPlan interpreter, a state machine with no IO.
//! - [`peers`]: the lives of the executor's peers, and what a new one asks of the runtime.
//! - [`runtime`]: the executor state machine that drives each uTask by the events that concern it
//!   (no IO); `main.rs` is the `executor` process around it.
//! - [`texture`]: the image-taking poses of a wall segment (Fig. 7.13).
//! - [`stitch`]: a segment's pictures projected back onto it and blended into its texture (§7.2.2).
//! - [`wire`]: the runtime's requests and reports as `ipc-types` payloads, each conversion once.
//! - [`world`]: world-model attributes by their Table A.2 names, and queries (wm_read, wm_write,
//!   wm_query).

pub mod catalogue;
pub mod interp;
pub mod peers;
pub mod runtime;
pub mod stitch;
pub mod texture;
pub mod wire;
pub mod world;

pub use catalogue::{register_utasks, utasks};

//! The aPlan executor of one Resource (thesis §6.2.2, Table 6.4, Fig. 6.6).
//!
//! - [`catalogue`]: the uTask kinds the executor runs — names, the Resource each mainly uses, the
//!   parameters and return values each takes. Validation of the task library checks every
//!   `SingleTask` against it ([`register_utasks`]), so a plan naming a kind the executor does not
//!   know, or passing it a parameter it does not take, is refused before it reaches a pool.
//! - [`interp`]: the aPlan interpreter, a state machine with no IO.
//! - [`texture`]: the image-taking poses of a wall segment (Fig. 7.13).
//!
//! The uTasks' runtime and the `executor` process come next.

pub mod catalogue;
pub mod interp;
pub mod runtime;
pub mod texture;

pub use catalogue::{UTASKS, register_utasks};

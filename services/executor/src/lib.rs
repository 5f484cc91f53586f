//! The aPlan executor of one Resource (thesis §6.2.2, Table 6.4, Fig. 6.6).
//!
//! For now this crate holds the catalogue of uTask kinds the executor runs: their names, the
//! Resource each mainly uses, and the parameters and return values each takes. Validation of the
//! task library checks every `SingleTask` against it ([`register_utasks`]), so a plan that names a
//! kind the executor does not know, or passes it a parameter it does not take, is refused before it
//! reaches a pool. The interpreter and the uTasks themselves live beside it as they are built.

pub mod catalogue;

pub use catalogue::{UTASKS, register_utasks};

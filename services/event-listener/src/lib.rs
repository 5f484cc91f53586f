//! The event-listener of one robot: hosts the EL instances the pools start (thesis §5.3, Fig. 5.3).
//!
//! For now this crate holds the catalogue of built-in EL kinds ([`register_el_kinds`]): validation of
//! the task library checks every `ELheader exeFilename` against it, so an EL names a kind that runs,
//! never a program path. The EL host itself lives beside it as it is built.

pub mod catalogue;

pub use catalogue::{EL_KINDS, register_el_kinds};

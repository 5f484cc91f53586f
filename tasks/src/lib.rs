//! The ActionPool task-knowledge representation (thesis §5.6, §6.2.1–6.2.2, Tables 6.2–6.4,
//! appendix B): Task and tPlan, Action and EL, aPlan and uTask, as Rust types read from and written
//! to the thesis's XML format.
//!
//! Reading has two stages. [`xml`] reads a bounded document into a positioned element tree and
//! [`raw`] maps it onto types that mirror the XML exactly, reporting unknown names; [`build`] turns
//! those into the validated [`model`], reporting every problem as `file:line:col: message`.
//! [`load::Loader`] ties the stages together and follows file references through the
//! [`library::Library`]. [`write`] writes a model back in the same format.
//!
//! This crate knows nothing of IPC or execution: the plan is separate from the process that runs it
//! (thesis §2.6).

pub mod build;
pub mod diag;
pub mod library;
pub mod load;
pub mod model;
pub mod raw;
pub mod registry;
pub mod write;
pub mod xml;

pub use diag::{Diagnostic, Diagnostics, Pos};
pub use library::Library;
pub use load::{Loader, load};
pub use model::{APlan, Action, Document, ElDef, TPlan, Task};
pub use registry::Registry;

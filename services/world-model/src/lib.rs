//! The world model of one robot (thesis §5.4, appendix A): [`model`] the objects and how edits
//! and observations change them (no IO), [`store`] their SQLite table, [`answers`] the replies a
//! repeated command gets again, [`wire`] the payloads it reads and writes. The `world-model` binary
//! publishes the whole model in shared memory on every change, for ELs and others to read.

pub mod answers;
pub mod model;
pub mod store;
pub mod wire;

//! The crate's integration tests, one module per subject, linked into one test binary (a
//! binary per file linked the crate and iceoryx2 once each).

mod common;
mod conversations;
mod journal;
mod model_based;
mod persistence;
mod pool_rules;
mod remote_chain;

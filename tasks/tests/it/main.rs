//! The crate's integration tests, one module per subject, linked into one test binary (a
//! binary per file linked the crate and iceoryx2 once each).

mod hostile_input;
mod load_cache;
mod plan_rules;
mod pools;
mod roundtrip;

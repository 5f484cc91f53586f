//! The crate's integration tests, one module per subject, linked into one test binary (a
//! binary per file linked the crate and iceoryx2 once each).

mod common;
mod completions;
mod library;
mod thesis_listings;

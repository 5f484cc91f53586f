//! The parts every conversation between two ActionPool services is made of, so that it outlives
//! either side (ARCHITECTURE.md, "Conversations between services"):
//!
//! - a [`Life`]: a random 64-bit id each process chooses when it starts and puts in every message
//!   it sends, so a peer can tell a new life (a restart) from the old one and the old one's late
//!   messages from the new one's;
//! - [`RequestIds`]: the one source of request ids, unique across lives, so a restarted sender's
//!   first requests are never taken for duplicates of its previous life's;
//! - a [`Peer`]: what one side knows of the other's life — the same, a new one (resynchronise: the
//!   owner of the desired state sends all of it again), or an ended one (ignore and log);
//! - [`Pending`]: requests waiting for their answers, each with a deadline; past it a request is
//!   sent again with a backoff, or given up, and the owner decides what that means.
//!
//! Nothing here reads a clock or does IO: time is a number of seconds on the caller's own clock,
//! passed in, so every deadline and every resynchronisation is unit-tested without processes
//! (the model is quinn-proto's: the driver hands in what arrived and the time, and asks when to
//! wake it next).

mod life;
mod peer;
mod pending;

pub use life::{Life, RequestIds};
pub use peer::{Peer, Seen};
pub use pending::{Due, Pending, Retry};

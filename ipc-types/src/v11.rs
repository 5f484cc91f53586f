//! The payloads of protocol version 11 (see [`crate::PROTOCOL_VERSION`]).

pub mod arm;
pub mod base;
pub mod bridge;
pub mod common;
pub mod el;
pub mod executor;
pub mod launch;
pub mod pool;
pub mod ptu;
pub mod sim;
pub mod wire;
pub mod world;

//! ActionPool's bridge between hosts (docs/bridge.md): an operator's machine that watches and
//! commands a robot (thesis §6.2, Fig. 6.8: the GUIs on a PC of their own), and robots whose pools
//! send each other remote Actions (§5.6.1). No protocol of our own: iceoryx2's link carries our
//! publish-subscribe and event services as they are, keyed by a fingerprint of their type names
//! (which carry our protocol version), over a Zenoh session whose TLS and authentication decide
//! who may join. [`config`] decides which services cross and makes the Zenoh configuration;
//! [`shell`] is the process.

pub mod config;
pub mod shell;

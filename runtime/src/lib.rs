//! What every ActionPool service process runs on (ARCHITECTURE.md, "Writing a service"): the
//! typed channels over iceoryx2 ([`channel`]), the robot's iceoryx2 domain ([`domain`]), the one
//! log set-up ([`log`]), peers watched by pidfd ([`peers`]), the robot's clock ([`clock`]), the
//! presence announcements ([`presence`]), what a HAL reads before its own inputs
//! ([`hal_view`]: robot time, the simulator's lives, the objects), other robots' pools through
//! the bridge ([`remote_pools`]) and the one WaitSet loop every process waits in ([`wait`]), which every service runs through [`service`]. The payloads these carry are `ipc-types`'; a service's logic is its own crate's,
//! with no IO.

pub mod channel;
pub mod clock;
pub mod domain;
pub mod hal_view;
pub mod log;
pub mod peers;
pub mod presence;
pub mod remote_pools;
pub mod service;
pub mod wait;

pub use clock::RobotClock;
pub use presence::Presence;
pub use service::*;
pub use wait::*;

//! Types shared by several protocols: time stamps, poses with covariance, fixed-capacity text.

pub use crate::wire::{Flag, List, Tag};
use iceoryx2::prelude::ZeroCopySend;

/// A short name: a Resource, a pool, a world-model object, a parameter.
pub type Name = Text<40>;
/// A library file reference (`TakeWallImage.xml`) or a short value.
pub type FileRef = Text<128>;
/// A human-readable message: an error string, a reason.
pub type Message = Text<256>;

/// Correlates a request with its reply: unique per sender, never reused within a run.
pub type CorrelationId = u64;

/// [`Presence::state`]: the process is ready: it has opened its ports and answers.
pub const PRESENCE_READY: u32 = 1;
/// The process is stopping (asked to: SIGTERM, SIGINT).
pub const PRESENCE_STOPPING: u32 = 2;

/// A process's announcement of itself on the robot's presence channel: published once it is ready
/// (and when it stops), so its peers learn its new life at once and resynchronise with it, and an
/// onlooker can time a restart (ARCHITECTURE.md, "Conversations").
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct Presence {
    pub life: u64,
    /// Its node's name (`action-pool-base`, `executor-ptu`, `sim`, …).
    pub node: Name,
    pub pid: u32,
    /// `PRESENCE_READY` or `PRESENCE_STOPPING` (checked on receipt).
    pub state: u32,
    /// Wall-clock time of the announcement [ns since the Unix epoch], so an onlooker on the same
    /// host can time the announcement against its own clock.
    pub unix_ns: u64,
}

impl Presence {
    /// `Some(true)` for ready, `Some(false)` for stopping, `None` for a state no process sends
    /// (any process of the domain can write any bytes: checked, not trusted).
    pub fn ready(&self) -> Option<bool> {
        match self.state {
            PRESENCE_READY => Some(true),
            PRESENCE_STOPPING => Some(false),
            _ => None,
        }
    }
}

/// Fixed-capacity UTF-8 text for payloads (iceoryx2's `StaticString` holds ASCII only, and names of
/// people and places are not always ASCII).
#[derive(Clone, Copy, ZeroCopySend)]
#[repr(C)]
pub struct Text<const N: usize> {
    len: u32,
    bytes: [u8; N],
}

impl<const N: usize> Text<N> {
    pub const CAPACITY: usize = N;

    /// Copies `s`, cut at a character boundary when it is longer than the capacity.
    pub fn new(s: &str) -> Self {
        let mut end = s.len().min(N);
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        let mut bytes = [0; N];
        bytes[..end].copy_from_slice(&s.as_bytes()[..end]);
        Self {
            len: end as u32,
            bytes,
        }
    }

    /// The text. A payload is written only by [`Text::new`], so it is always valid UTF-8; a damaged
    /// one reads as its longest valid prefix.
    pub fn as_str(&self) -> &str {
        let bytes = &self.bytes[..(self.len as usize).min(N)];
        match std::str::from_utf8(bytes) {
            Ok(s) => s,
            Err(e) => std::str::from_utf8(&bytes[..e.valid_up_to()]).unwrap_or_default(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// A text from its length word and bytes as they lie in a sample, any values at all: what a
    /// test or a fuzzer writes to play a hostile process.
    pub const fn from_raw(len: u32, bytes: [u8; N]) -> Self {
        Self { len, bytes }
    }
}

impl<const N: usize> Default for Text<N> {
    fn default() -> Self {
        Self {
            len: 0,
            bytes: [0; N],
        }
    }
}

impl<const N: usize> PartialEq for Text<N> {
    fn eq(&self, other: &Self) -> bool {
        self.as_str() == other.as_str()
    }
}

impl<const N: usize> Eq for Text<N> {}

impl<const N: usize> std::fmt::Debug for Text<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Debug::fmt(self.as_str(), f)
    }
}

impl<const N: usize> std::fmt::Display for Text<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl<const N: usize> From<&str> for Text<N> {
    fn from(s: &str) -> Self {
        Self::new(s)
    }
}

/// A point on the simulator's (or the robot's) clock: nanoseconds since the run started.
/// Every process follows the simulator's clock, which can run faster than real time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, ZeroCopySend)]
#[repr(C)]
pub struct Stamp {
    pub nanos: u64,
}

impl Stamp {
    pub const fn from_secs_f64(s: f64) -> Self {
        Self {
            nanos: (s * 1e9) as u64,
        }
    }

    pub fn as_secs_f64(self) -> f64 {
        self.nanos as f64 * 1e-9
    }
}

/// A planar pose in the world frame: x, y [m], θ [rad].
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

/// A pose with its 3×3 covariance (row-major over x, y, θ).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct PoseWithCovariance {
    pub pose: Pose2,
    pub covariance: [f64; 9],
}

/// A planar velocity in the robot frame: forward, sideways [m/s], turning [rad/s].
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct Twist2 {
    pub vx: f64,
    pub vy: f64,
    pub omega: f64,
}

/// A point in 3-D world coordinates [m].
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct Point3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

crate::wire_enum! {
    /// A Resource of the robot (§5.1). The thesis's robots have two; an arm would be a third.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum Resource {
        /// The mobile base's pose.
        #[default]
        Base,
        /// The pan-tilt-zoom camera unit.
        Ptu,
    }
}

impl Tag<Resource> {
    /// The name of a checked Resource tag (`base`, `ptu`).
    pub fn as_str(self) -> &'static str {
        self.known().as_str()
    }
}

impl Resource {
    pub const ALL: [Resource; 2] = [Resource::Base, Resource::Ptu];

    /// The name used in configurations, service names and `--resource`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Base => "base",
            Self::Ptu => "ptu",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.as_str() == s)
    }
}

crate::wire_enum! {
    /// How an operation ended, as every reply reports it.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum ReplyStatus {
        #[default]
        Ok,
        /// Refused; nothing changed. The reply's message says why.
        Rejected,
        /// A command with this correlation id was already applied; it is not applied again.
        Duplicate,
    }
}

// What each payload must hold to be believed on receipt (`crate::wire::Checked`).
impl crate::wire::Checked for Presence {}
impl<const N: usize> crate::wire::Checked for Text<N> {}
impl crate::wire::Checked for Stamp {}
impl crate::wire::Checked for Pose2 {}
impl crate::wire::Checked for PoseWithCovariance {}
impl crate::wire::Checked for Twist2 {}
impl crate::wire::Checked for Point3 {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_cut_at_a_character_boundary() {
        let t: Text<4> = Text::new("aäöb");
        assert_eq!(t.as_str(), "aä");
        assert_eq!(Text::<8>::new("Jürgen").as_str(), "Jürgen");
        assert_eq!(Text::<8>::default().as_str(), "");
    }

    #[test]
    fn resource_names_round_trip() {
        for r in Resource::ALL {
            assert_eq!(Resource::parse(r.as_str()), Some(r));
        }
        assert_eq!(Resource::parse("arm"), None);
    }
}

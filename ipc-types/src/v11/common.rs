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

/// A Resource's name (§5.1): one of the parts the robot's configuration declares (`base`, `ptu`,
/// `arm`, …; [`crate::resources::Resources`]). The wire carries the name itself, not a number
/// into a list: every process, a recording and another host read it without knowing in which
/// order some configuration declared the Resources. 1 to [`Resource::MAX`] bytes of `a`–`z`,
/// `0`–`9`, `-` and `_`, beginning with a letter; the empty name means none (a remote origin
/// that is not there). Checked on receipt: a longer length, another byte, or bytes after the
/// name are refused.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default, ZeroCopySend)]
#[repr(C)]
pub struct Resource {
    len: u32,
    bytes: [u8; Resource::MAX],
}

/// Why a text is no Resource name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResourceNameError(pub String);

impl std::fmt::Display for ResourceNameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "`{}` is no Resource name: 1 to {} of a-z, 0-9, `-` and `_`, beginning with a letter",
            self.0,
            Resource::MAX
        )
    }
}

impl std::error::Error for ResourceNameError {}

impl Resource {
    /// The longest name [bytes].
    pub const MAX: usize = 16;
    /// No Resource: what an unused field holds.
    pub const NONE: Self = Self {
        len: 0,
        bytes: [0; Self::MAX],
    };

    /// The Resource called `name`, if it is a name.
    pub fn new(name: &str) -> Result<Self, ResourceNameError> {
        let b = name.as_bytes();
        let ok = !b.is_empty()
            && b.len() <= Self::MAX
            && b[0].is_ascii_lowercase()
            && b.iter()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || *c == b'-' || *c == b'_');
        if !ok {
            return Err(ResourceNameError(name.to_string()));
        }
        let mut bytes = [0; Self::MAX];
        bytes[..b.len()].copy_from_slice(b);
        Ok(Self {
            len: b.len() as u32,
            bytes,
        })
    }

    /// The Resource a literal in the code names (`Resource::named("base")`); a literal that is no
    /// name is a bug, and panics.
    pub const fn named(name: &'static str) -> Self {
        let b = name.as_bytes();
        assert!(
            !b.is_empty() && b.len() <= Self::MAX && b[0].is_ascii_lowercase(),
            "no Resource name"
        );
        let mut bytes = [0; Self::MAX];
        let mut i = 0;
        while i < b.len() {
            let c = b[i];
            assert!(
                c.is_ascii_lowercase() || c.is_ascii_digit() || c == b'-' || c == b'_',
                "no Resource name"
            );
            bytes[i] = c;
            i += 1;
        }
        Self {
            len: b.len() as u32,
            bytes,
        }
    }

    /// The Resource called `name`; `None` when it is no name.
    pub fn parse(name: &str) -> Option<Self> {
        Self::new(name).ok()
    }

    /// The name (empty for [`Resource::NONE`]); a damaged one (never in a checked payload)
    /// reads as empty.
    pub fn as_str(&self) -> &str {
        let n = (self.len as usize).min(Self::MAX);
        std::str::from_utf8(&self.bytes[..n]).unwrap_or_default()
    }

    pub fn is_none(&self) -> bool {
        self.len == 0
    }

    /// A name from its length word and bytes as they lie in a sample, any values at all: what a
    /// test or a fuzzer writes to play a hostile process.
    pub const fn from_raw(len: u32, bytes: [u8; Resource::MAX]) -> Self {
        Self { len, bytes }
    }

    /// Whether the bytes are a name or none, as [`Resource::new`] writes them.
    fn well_formed(&self) -> bool {
        let n = self.len as usize;
        n <= Self::MAX
            && self.bytes[n..].iter().all(|b| *b == 0)
            && (n == 0 || Self::new(self.as_str()).is_ok_and(|r| r == *self))
    }
}

/// Names in alphabetical order (the bytes after a name are zero, so a prefix comes first).
impl Ord for Resource {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        (self.bytes, self.len).cmp(&(other.bytes, other.len))
    }
}

impl PartialOrd for Resource {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl std::fmt::Debug for Resource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.well_formed() {
            f.write_str(self.as_str())
        } else {
            write!(f, "Resource#{}", self.len)
        }
    }
}

impl std::fmt::Display for Resource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Resource {
    type Err = ResourceNameError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::new(s)
    }
}

impl crate::wire::Checked for Resource {
    const TRIVIAL: bool = false;

    fn check(&self) -> Result<(), crate::wire::Unknown> {
        if self.well_formed() {
            Ok(())
        } else {
            Err(crate::wire::Unknown {
                what: "Resource name of length",
                value: self.len,
            })
        }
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
    fn resource_names_are_checked_on_receipt() {
        use crate::wire::Checked;
        for name in ["base", "ptu", "arm", "camera-2", "left_gripper"] {
            let r = Resource::new(name).expect("a name");
            assert_eq!((r.as_str(), r.check()), (name, Ok(())));
        }
        for bad in ["", "Arm", "2nd", "a/b", "arm ", "ärm", &"x".repeat(17)] {
            assert!(Resource::new(bad).is_err(), "{bad}");
        }
        assert_eq!(
            Resource::NONE.check(),
            Ok(()),
            "none is a value: an unused origin"
        );
        let mut bytes = *b"arm\0\0\0\0\0\0\0\0\0\0\0\0\0";
        assert!(Resource::from_raw(3, bytes).check().is_ok());
        for (len, at, byte) in [(17, 0, b'a'), (3, 1, b'R'), (3, 5, b'x'), (3, 0, b'/')] {
            bytes = *b"arm\0\0\0\0\0\0\0\0\0\0\0\0\0";
            bytes[at] = byte;
            let hostile = Resource::from_raw(len, bytes);
            assert!(hostile.check().is_err(), "{hostile:?} {len} {at}");
            assert!(hostile.as_str().len() <= Resource::MAX);
        }
    }
}

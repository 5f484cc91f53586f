//! The robot's Resources as its configuration declares them (thesis §5.1): each a name, the kind
//! of HAL that moves it, and the Resource it rides on. They form a tree rooted at the base's pose:
//! a PTU or an arm on the base moves when the base does, so what it costs to reach a target, and
//! whether a pool's costs are stale, depend on its own state and its parents'.
//!
//! Every process of a robot reads the same table: the launcher passes it to the services that
//! need it as `--resources base=base,ptu=ptu@base` ([`Resources::parse`], [`Resources::spec`]).
//! A process started without it has the two Resources of the thesis's robots
//! ([`Resources::default`]).

use crate::common::{Resource, ResourceNameError};

/// Which HAL interface moves a Resource: the payloads its state, commands and costs use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HalKind {
    /// A mobile base: a pose x, y, θ (base-control).
    Base,
    /// A pan-tilt-zoom camera unit: pan, tilt, zoom (ptu-control).
    Ptu,
    /// A manipulator arm: its joints, and the point its tool is at (arm-control).
    Arm,
}

impl HalKind {
    pub const ALL: [HalKind; 3] = [HalKind::Base, HalKind::Ptu, HalKind::Arm];

    /// The name in a configuration and a `--resources` table.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Base => "base",
            Self::Ptu => "ptu",
            Self::Arm => "arm",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.as_str() == s)
    }

    /// The program of this workspace that is such a HAL.
    pub const fn program(self) -> &'static str {
        match self {
            Self::Base => "base-control",
            Self::Ptu => "ptu-control",
            Self::Arm => "arm-control",
        }
    }
}

/// A pool as Tasks and commands name it (§5.6.1, docs/bridge.md): `base` is this robot's,
/// `mary/base` the base pool of robot `mary`, reached through the bridges. This robot's own name
/// before the slash reads as no robot: one pool has one name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PoolAddress<'a> {
    /// Another robot; `None`: this one.
    pub robot: Option<&'a str>,
    pub resource: Resource,
}

impl<'a> PoolAddress<'a> {
    /// `resource` or `robot/resource` as seen on robot `own`; `None` when a part is no name.
    pub fn parse(s: &'a str, own: &str) -> Option<Self> {
        let (robot, resource) = match s.split_once('/') {
            Some((robot, resource)) => {
                crate::services::ServiceNames::new(robot).ok()?;
                (Some(robot).filter(|r| *r != own), resource)
            }
            None => (None, s),
        };
        Some(Self {
            robot,
            resource: Resource::parse(resource)?,
        })
    }

    /// The pool's name as its Tasks on robot `own` would write it.
    pub fn name(&self) -> String {
        match self.robot {
            Some(robot) => format!("{robot}/{}", self.resource.as_str()),
            None => self.resource.as_str().to_string(),
        }
    }
}

/// One declared Resource.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ResourceSpec {
    pub name: Resource,
    pub hal: HalKind,
    /// What it rides on; `None` for the root (the base's pose).
    pub parent: Option<Resource>,
}

/// A robot's Resources, in the order its configuration declares them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Resources(Vec<ResourceSpec>);

/// What is wrong with a Resource table.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ResourcesError {
    #[error("{0}")]
    Name(String),
    #[error("`{0}` is not `name=hal` or `name=hal@parent`")]
    Entry(String),
    #[error("`{hal}` is no kind of HAL (base, ptu, arm) for Resource `{name}`")]
    Hal { name: String, hal: String },
    #[error("Resource `{0}` is declared twice")]
    Twice(String),
    #[error("Resource `{name}` rides on `{parent}`, which is not declared before it")]
    Parent { name: String, parent: String },
    #[error(
        "`{0}` names a part of the robot's services (sim, el, world, launch, robot), not a Resource"
    )]
    Reserved(String),
    #[error(
        "Resources `{0}` and `{1}` are both moved by a {2} HAL: its services are named by its kind, so a robot has one of each"
    )]
    SameKind(String, String, &'static str),
    #[error("a robot needs at least one Resource")]
    Empty,
    #[error("`{name}` is none of the robot's Resources ({listed})")]
    Undeclared { name: String, listed: String },
}

impl From<ResourceNameError> for ResourcesError {
    fn from(e: ResourceNameError) -> Self {
        Self::Name(e.to_string())
    }
}

/// Names service paths already use for the robot's other parts (`ap/<robot>/sim/…`).
const RESERVED: [&str; 5] = ["sim", "el", "world", "launch", "robot"];

impl Default for Resources {
    /// The thesis's robots: the base's pose, and the PTU riding on it.
    fn default() -> Self {
        Self::parse("base=base,ptu=ptu@base").unwrap_or_else(|_| Self(Vec::new()))
    }
}

impl Resources {
    /// A table from its specs: names unique, each parent declared before its children (so the
    /// tree has no cycle), at least one Resource.
    pub fn new(specs: Vec<ResourceSpec>) -> Result<Self, ResourcesError> {
        if specs.is_empty() {
            return Err(ResourcesError::Empty);
        }
        for (i, s) in specs.iter().enumerate() {
            let name = s.name.as_str().to_string();
            if RESERVED.contains(&name.as_str()) {
                return Err(ResourcesError::Reserved(name));
            }
            if specs[..i].iter().any(|o| o.name == s.name) {
                return Err(ResourcesError::Twice(name));
            }
            if let Some(o) = specs[..i].iter().find(|o| o.hal == s.hal) {
                return Err(ResourcesError::SameKind(
                    o.name.as_str().to_string(),
                    name,
                    s.hal.as_str(),
                ));
            }
            if let Some(p) = s.parent
                && !specs[..i].iter().any(|o| o.name == p)
            {
                return Err(ResourcesError::Parent {
                    name,
                    parent: p.as_str().to_string(),
                });
            }
        }
        Ok(Self(specs))
    }

    /// A robot without Resources (a configuration that starts no pool).
    pub fn none() -> Self {
        Self(Vec::new())
    }

    /// Reads `name=hal[@parent],…` (what [`Resources::spec`] writes).
    pub fn parse(s: &str) -> Result<Self, ResourcesError> {
        let mut specs = Vec::new();
        for entry in s.split(',').map(str::trim).filter(|e| !e.is_empty()) {
            let (name, rest) = entry
                .split_once('=')
                .ok_or_else(|| ResourcesError::Entry(entry.to_string()))?;
            let (hal, parent) = match rest.split_once('@') {
                Some((h, p)) => (h, Some(Resource::new(p.trim())?)),
                None => (rest, None),
            };
            let name = Resource::new(name.trim())?;
            let hal = HalKind::parse(hal.trim()).ok_or_else(|| ResourcesError::Hal {
                name: name.as_str().to_string(),
                hal: hal.trim().to_string(),
            })?;
            specs.push(ResourceSpec { name, hal, parent });
        }
        Self::new(specs)
    }

    /// The table as `--resources` takes it.
    pub fn spec(&self) -> String {
        let entry = |s: &ResourceSpec| match s.parent {
            Some(p) => format!("{}={}@{}", s.name, s.hal.as_str(), p),
            None => format!("{}={}", s.name, s.hal.as_str()),
        };
        self.0.iter().map(entry).collect::<Vec<_>>().join(",")
    }

    pub fn iter(&self) -> impl Iterator<Item = &ResourceSpec> {
        self.0.iter()
    }

    /// Every Resource's name, in declaration order.
    pub fn names(&self) -> Vec<Resource> {
        self.0.iter().map(|s| s.name).collect()
    }

    pub fn get(&self, name: Resource) -> Option<&ResourceSpec> {
        self.0.iter().find(|s| s.name == name)
    }

    /// The Resource called `name`, if the robot has one.
    pub fn find(&self, name: &str) -> Option<Resource> {
        self.0.iter().map(|s| s.name).find(|r| r.as_str() == name)
    }

    pub fn contains(&self, name: Resource) -> bool {
        self.get(name).is_some()
    }

    /// `r`, if the robot declares it; else what it declares.
    pub fn require(&self, r: Resource) -> Result<Resource, ResourcesError> {
        match self.contains(r) {
            true => Ok(r),
            false => Err(ResourcesError::Undeclared {
                name: r.as_str().to_string(),
                listed: self.listed(),
            }),
        }
    }

    /// The Resources other than `me`.
    pub fn others(&self, me: Resource) -> Vec<Resource> {
        self.names().into_iter().filter(|r| *r != me).collect()
    }

    /// `r` and what it rides on, up to the root: the Resources whose states its costs and its
    /// "moved" depend on (an arm on the base: the arm, then the base).
    pub fn chain(&self, r: Resource) -> Vec<&ResourceSpec> {
        let mut out = Vec::new();
        let mut at = self.get(r);
        while let Some(s) = at {
            out.push(s);
            at = s.parent.and_then(|p| self.get(p));
        }
        out
    }

    /// The first Resource of a kind (`HalKind::Base`: the mobile base the others ride on).
    pub fn of_kind(&self, hal: HalKind) -> Option<Resource> {
        self.0.iter().find(|s| s.hal == hal).map(|s| s.name)
    }

    /// The names, for messages: `base, ptu`.
    pub fn listed(&self) -> String {
        self.names()
            .iter()
            .map(|r| r.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// A table as `--resources` takes it (what [`Resources::spec`] writes).
impl std::str::FromStr for Resources {
    type Err = ResourcesError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

impl std::fmt::Display for Resources {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.spec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(name: &str) -> Resource {
        Resource::new(name).expect("a name")
    }

    #[test]
    fn a_table_round_trips_through_its_spec() {
        let t = Resources::parse("base=base, ptu=ptu@base, arm=arm@base").expect("valid");
        assert_eq!(t.spec(), "base=base,ptu=ptu@base,arm=arm@base");
        assert_eq!(Resources::parse(&t.spec()), Ok(t.clone()));
        assert_eq!(t.listed(), "base, ptu, arm");
        assert_eq!(Resources::default().spec(), "base=base,ptu=ptu@base");
    }

    #[test]
    fn a_resource_depends_on_itself_and_what_it_rides_on() {
        let t = Resources::parse("base=base,arm=arm@base,ptu=ptu@arm").expect("ok");
        let chain: Vec<&str> = t.chain(r("ptu")).iter().map(|s| s.name.as_str()).collect();
        assert_eq!(chain, ["ptu", "arm", "base"]);
        assert_eq!(t.chain(r("base")).len(), 1);
        assert!(t.chain(r("leg")).is_empty());
        assert_eq!(t.others(r("arm")), [r("base"), r("ptu")]);
        assert_eq!(t.require(r("arm")), Ok(r("arm")));
        let e = t.require(r("leg")).expect_err("not declared").to_string();
        assert_eq!(e, "`leg` is none of the robot's Resources (base, arm, ptu)");
        assert_eq!(t.of_kind(HalKind::Base), Some(r("base")));
    }

    #[test]
    fn bad_tables_are_refused_with_what_is_wrong() {
        for (bad, says) in [
            ("", "at least one"),
            ("base", "is not `name=hal`"),
            ("base=wheel", "no kind of HAL"),
            ("base=base,base=ptu", "declared twice"),
            (
                "base=base,cam=ptu@base,cam2=ptu@base",
                "both moved by a ptu HAL",
            ),
            ("ptu=ptu@base,base=base", "not declared before"),
            ("Arm=arm", "no Resource name"),
            ("sim=base", "names a part"),
        ] {
            let e = Resources::parse(bad).expect_err(bad).to_string();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn a_pool_of_another_robot_is_named_with_its_robot_and_this_robots_own_name_is_dropped() {
        let mary = PoolAddress::parse("mary/base", "rolloottori").expect("valid");
        assert_eq!(
            (mary.robot, mary.resource.as_str(), mary.name().as_str()),
            (Some("mary"), "base", "mary/base")
        );
        let own = PoolAddress::parse("rolloottori/ptu", "rolloottori").expect("valid");
        assert_eq!((own.robot, own.name().as_str()), (None, "ptu"));
        assert_eq!(PoolAddress::parse("ptu", "x").expect("valid").robot, None);
        for bad in [
            "",
            "/base",
            "mary/",
            "mary/Base",
            "a/b/c",
            "ma ry/base",
            "mary/base/",
        ] {
            assert_eq!(PoolAddress::parse(bad, "rolloottori"), None, "{bad}");
        }
    }
}

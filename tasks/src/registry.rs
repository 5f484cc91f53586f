//! The registry of built-in uTask and EL kinds.
//!
//! uTask names (`SingleTask name`) and EL kinds (`ELheader exeFilename`) are keys into this
//! registry, never paths to run (docs/rules.md, "Bad input and security"). This crate owns the
//! flow-control kinds of the aPlan (STARTSTATE, FINALSTATE, IF: Table 6.4, appendix B); the
//! executor registers its uTasks and the event-listener its EL kinds, so validation checks every
//! name against what really runs.

use std::collections::BTreeMap;

use crate::model::ParamType;

/// Names of the flow-control elements of an aPlan (category `FlowControl`).
pub const STARTSTATE: &str = "STARTSTATE";
pub const FINALSTATE: &str = "FINALSTATE";
pub const IF: &str = "IF";
/// Category of a SingleTask that calls a workTask by name.
pub const WORK_TASK_CATEGORY: &str = "WorkTask";
/// Category of the flow-control elements.
pub const FLOW_CONTROL_CATEGORY: &str = "FlowControl";
/// The input parameter an IF tests.
pub const IF_INPUT: &str = "IFINPUT";
/// FromPos of the exit an IF takes when its input is true (non-zero, non-empty).
pub const IF_TRUE_EXIT: u32 = 3;
/// FromPos of the exit an IF takes when its input is false.
pub const IF_FALSE_EXIT: u32 = 2;
/// FromPos of the single exit of every other element.
pub const NEXT_EXIT: u32 = 3;
/// ToPos of the entries of an element (Table 6.4): its top (1) and its side (2, where the editor
/// draws a loop coming back, as appendix B's plan does). Either starts the element the same way;
/// an IF, whose side is its false exit, is entered at its top only, and STARTSTATE not at all.
pub const ENTRIES: [u32; 2] = [1, 2];
/// The one entry of an IF.
pub const IF_ENTRY: u32 = 1;

/// One parameter or return value a kind declares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamSpec {
    pub name: &'static str,
    pub ty: ParamType,
    pub required: bool,
    pub description: &'static str,
}

impl ParamSpec {
    pub const fn required(name: &'static str, ty: ParamType, description: &'static str) -> Self {
        Self {
            name,
            ty,
            required: true,
            description,
        }
    }

    pub const fn optional(name: &'static str, ty: ParamType, description: &'static str) -> Self {
        Self {
            name,
            ty,
            required: false,
            description,
        }
    }
}

/// A uTask kind the executor can run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UTaskSpec {
    pub name: &'static str,
    /// The Resource it mainly uses (`base`, `ptu`), or `any`.
    pub resource: &'static str,
    pub description: &'static str,
    pub params: &'static [ParamSpec],
    pub returns: &'static [ParamSpec],
}

/// An EL kind the event-listener can host.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ElKindSpec {
    pub name: &'static str,
    pub description: &'static str,
    /// Whether the EL needs an `objectID` to watch.
    pub needs_object: bool,
}

/// Every kind that validation accepts.
#[derive(Debug, Clone, Default)]
pub struct Registry {
    utasks: BTreeMap<&'static str, UTaskSpec>,
    el_kinds: BTreeMap<&'static str, ElKindSpec>,
    utask_aliases: BTreeMap<&'static str, &'static str>,
    el_aliases: BTreeMap<&'static str, &'static str>,
    /// The pools of the robot the files run on (its Resources' names); empty: not known, and
    /// any pool name is taken.
    pools: Vec<String>,
}

impl Registry {
    /// An empty registry: only the flow-control elements are known.
    pub fn new() -> Self {
        Self::default()
    }

    /// The robot's pools: a `pool` a file names (`<Remote pool>`, a RESPONSE's `pool`) must be
    /// one of them.
    pub fn set_pools(&mut self, pools: impl IntoIterator<Item = String>) -> &mut Self {
        self.pools = pools.into_iter().collect();
        self
    }

    /// Why `pool` is no pool of the robot, if it is not (nothing when the pools are not known).
    pub fn unknown_pool(&self, pool: &str) -> Option<String> {
        (!self.pools.is_empty() && !self.pools.iter().any(|p| p == pool)).then(|| {
            format!(
                "`{pool}` is no pool of this robot (its pools: {})",
                self.pools.join(", ")
            )
        })
    }

    /// Why `pool` can take no remote Action: a pool of this robot it does not have, or a
    /// `robot/resource` whose robot or Resource is no name (another robot's pools are not
    /// known here: its pool refuses what it cannot take, and the sender's Action fails).
    pub fn unknown_remote_pool(&self, pool: &str) -> Option<String> {
        let Some((robot, resource)) = pool.split_once('/') else {
            return self.unknown_pool(pool);
        };
        let robot_ok = (1..=32).contains(&robot.len())
            && (robot.chars()).all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        let resource_ok = (1..=16).contains(&resource.len())
            && resource.starts_with(|c: char| c.is_ascii_lowercase())
            && (resource.chars())
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_');
        (!robot_ok || !resource_ok).then(|| {
            format!(
                "`{pool}` is no pool: `robot/resource` takes a robot name (letters, digits, `-`, `_`) and a Resource name (lower case)"
            )
        })
    }

    pub fn register_utask(&mut self, spec: UTaskSpec) -> &mut Self {
        self.utasks.insert(spec.name, spec);
        self
    }

    /// Another name for a registered uTask (e.g. the thesis's `PS_uTaskSleep`).
    pub fn register_utask_alias(&mut self, alias: &'static str, name: &'static str) -> &mut Self {
        self.utask_aliases.insert(alias, name);
        self
    }

    pub fn register_el_kind(&mut self, spec: ElKindSpec) -> &mut Self {
        self.el_kinds.insert(spec.name, spec);
        self
    }

    /// Another name for a registered EL kind (e.g. the thesis's `test_EL.py`).
    pub fn register_el_alias(&mut self, alias: &'static str, name: &'static str) -> &mut Self {
        self.el_aliases.insert(alias, name);
        self
    }

    pub fn utask(&self, name: &str) -> Option<&UTaskSpec> {
        let name = self.utask_aliases.get(name).copied().unwrap_or(name);
        self.utasks.get(name)
    }

    pub fn el_kind(&self, name: &str) -> Option<&ElKindSpec> {
        let name = self.el_aliases.get(name).copied().unwrap_or(name);
        self.el_kinds.get(name)
    }

    pub fn utask_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.utasks.keys().copied()
    }

    pub fn el_kind_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.el_kinds.keys().copied()
    }

    pub fn is_flow_control(name: &str) -> bool {
        matches!(name, STARTSTATE | FINALSTATE | IF)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aliases_resolve_to_the_registered_kind() {
        let mut reg = Registry::new();
        reg.register_utask(UTaskSpec {
            name: "sleep",
            resource: "any",
            description: "",
            params: &[],
            returns: &[],
        })
        .register_utask_alias("PS_uTaskSleep", "sleep");
        assert_eq!(reg.utask("PS_uTaskSleep").map(|s| s.name), Some("sleep"));
        assert!(reg.utask("/bin/sh").is_none());
    }
}

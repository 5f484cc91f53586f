//! The uTask kinds of the executor (thesis §6.2.2: "uTasks are functions utilising the HAL"),
//! registered by name in the tasks crate's [`Registry`]. Names are keys, never paths to run.

use crate::runtime::utask::*;
use tasks::registry::{Registry, UTaskSpec};

/// Every uTask kind, in the order `apctl` lists them: one line per kind; its module under
/// `runtime/utask/` declares the rest.
pub(crate) const KINDS: &[UTaskKind] = &[
    sleep::KIND,
    template::KIND,
    goto_pose::KIND,
    goto_object::KIND,
    base_stop::KIND,
    random_goto::KIND,
    ptu_point::KIND,
    ptu_point_at::KIND,
    ptu_point_object::PTU_POINT_OBJECT,
    ptu_point_random::KIND,
    ptu_point_object::PTU_TRACK,
    take_picture::KIND,
    arm_move::ARM_MOVE,
    arm_move::ARM_POINT_OBJECT,
    wm_read_write::WM_READ,
    wm_read_write::WM_WRITE,
    wm_query::KIND,
    send_remote_action::KIND,
    texture_image_poses::KIND,
    texture_stitch::KIND,
    greet::KIND,
];

/// Every uTask kind's catalogue entry: name, Resource, parameters and return values.
pub fn utasks() -> impl Iterator<Item = &'static UTaskSpec> {
    KINDS.iter().map(|k| &k.spec)
}

/// The kind named `name`.
pub fn kind(name: &str) -> Option<&'static UTaskKind> {
    KINDS.iter().find(|k| k.spec.name == name)
}

/// The names the thesis's own listings use for kinds above (appendix B).
const ALIASES: &[(&str, &str)] = &[("PS_uTaskSleep", "sleep"), ("PS_uTaskTemplate", "template")];

/// Adds every uTask kind of the executor to `registry`.
pub fn register_utasks(registry: &mut Registry) {
    for spec in utasks() {
        registry.register_utask(spec.clone());
    }
    for (alias, name) in ALIASES {
        registry.register_utask_alias(alias, name);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_alias_names_a_registered_kind() {
        let mut reg = Registry::new();
        register_utasks(&mut reg);
        for (alias, name) in ALIASES {
            assert_eq!(reg.utask(alias).map(|s| s.name), Some(*name));
        }
    }

    #[test]
    fn kind_names_are_unique_and_parameters_unique_per_kind() {
        let mut names: Vec<&str> = utasks().map(|s| s.name).collect();
        names.sort_unstable();
        let before = names.len();
        names.dedup();
        assert_eq!(names.len(), before);
        for spec in utasks() {
            let mut params: Vec<&str> = spec.params.iter().map(|p| p.name).collect();
            params.sort_unstable();
            let n = params.len();
            params.dedup();
            assert_eq!(params.len(), n, "{}", spec.name);
        }
    }
}

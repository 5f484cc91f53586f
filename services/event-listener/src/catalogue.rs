//! The built-in EL kinds (§5.3, §7.1.2, §7.2.3–7.2.4, appendix B), registered by name in the tasks
//! crate's [`Registry`].

use tasks::registry::{ElKindSpec, Registry};

/// Every EL kind. `threshold` means what each description says.
pub const EL_KINDS: &[ElKindSpec] = &[
    ElKindSpec {
        name: "human_entered",
        description: "a human appears: fires once per human whose existence rises above threshold",
        needs_object: false,
    },
    ElKindSpec {
        name: "human_too_close",
        description: "a human comes nearer to the robot than threshold [m]; fires once per approach",
        needs_object: false,
    },
    ElKindSpec {
        name: "human_too_far",
        description: "the human farther from the robot than threshold [m]; fires once per departure",
        needs_object: false,
    },
    ElKindSpec {
        name: "human_stopped",
        description: "a human near the robot stands still for threshold [s]",
        needs_object: false,
    },
    ElKindSpec {
        name: "object_moved",
        description: "the object moved more than threshold [m] from where the EL first saw it",
        needs_object: true,
    },
    ElKindSpec {
        name: "state_violated",
        description: "causal-link protection (§5.6): the object's existence fell below threshold",
        needs_object: true,
    },
    ElKindSpec {
        name: "timer",
        description: "fires every threshold [s]",
        needs_object: false,
    },
    ElKindSpec {
        name: "random_test",
        description: "the test EL of appendix B: fires at random, with probability 1 - threshold per loop",
        needs_object: false,
    },
];

/// Names the thesis's listings use (appendix B: `exeFilename="test_EL.py"`). They are names, not files.
const ALIASES: &[(&str, &str)] = &[("test_EL.py", "random_test")];

/// Adds every built-in EL kind to `registry`.
pub fn register_el_kinds(registry: &mut Registry) {
    for spec in EL_KINDS {
        registry.register_el_kind(spec.clone());
    }
    for (alias, name) in ALIASES {
        registry.register_el_alias(alias, name);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_appendix_b_test_el_resolves() {
        let mut reg = Registry::new();
        register_el_kinds(&mut reg);
        assert_eq!(
            reg.el_kind("test_EL.py").map(|k| k.name),
            Some("random_test")
        );
    }
}

//! The built-in EL kinds (§5.3, §7.1.2, §7.2.3–7.2.4, appendix B), registered by name in the tasks
//! crate's [`Registry`].

use crate::host::kind::*;
use tasks::registry::Registry;

/// Every EL kind, one line each; its module under `host/kind/` declares the rest. `threshold`
/// means what each description says.
pub(crate) const KINDS: &[ElKind] = &[
    human_entered::KIND,
    human_too_close::KIND,
    human_too_far::KIND,
    human_stopped::KIND,
    object_moved::KIND,
    object_found::KIND,
    state_violated::KIND,
    timer::KIND,
    random_test::KIND,
];

/// Every EL kind's catalogue entry.
pub fn el_kinds() -> impl Iterator<Item = &'static ElKindSpec> {
    KINDS.iter().map(|k| &k.spec)
}

/// The kind named `name` (aliases resolved by the caller).
pub fn kind(name: &str) -> Option<&'static ElKind> {
    KINDS.iter().find(|k| k.spec.name == name)
}

/// Names the thesis's listings use (appendix B: `exeFilename="test_EL.py"`). They are names, not files.
const ALIASES: &[(&str, &str)] = &[("test_EL.py", "random_test")];

/// Adds every built-in EL kind to `registry`.
pub fn register_el_kinds(registry: &mut Registry) {
    for spec in el_kinds() {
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

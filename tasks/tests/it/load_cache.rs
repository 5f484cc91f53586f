//! Files loaded again are reused until one of them changes, the referenced ones included.

use std::rc::Rc;

use tasks::load::LoadCache;
use tasks::model::Document;
use tasks::{Library, Loader, Registry};

const ACTION: &str = r#"<Action name="Wait" time="1, 0.5">
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="FINALSTATE" category="FlowControl" id="1"/>
    <Connections><Connect From="0" FromPos="3" To="1" ToPos="1"/></Connections>
  </Plan>
</Action>"#;

const TASK: &str = r#"<Task name="Errand" priority="0.5" permanent="0" replay="1">
  <Action filename="Wait.xml" order="0" wall="0" last="1"/>
</Task>"#;

#[test]
fn a_document_is_reused_until_it_or_a_file_it_refers_to_changes() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("Wait.xml"), ACTION).expect("write");
    std::fs::write(dir.path().join("Errand.xml"), TASK).expect("write");
    let registry = Registry::new();
    let library = Library::new([dir.path().to_path_buf()]);
    let path = dir.path().join("Errand.xml");
    let mut cache = LoadCache::new();
    let mut load = || cache.load(&path, || Loader::new(library.clone(), &registry));

    let first = load().expect("loads");
    assert!(matches!(*first, Document::Task(_)));
    let again = load().expect("loads");
    assert!(
        Rc::ptr_eq(&first, &again),
        "nothing changed: the same document"
    );

    // The referenced Action breaks (longer, so even a coarse file clock cannot hide it).
    let broken = ACTION.replace(r#"time="1, 0.5""#, r#"time="1, 0.5" bogus="1""#);
    std::fs::write(dir.path().join("Wait.xml"), broken).expect("write");
    let e = load().expect_err("the Action it refers to is broken now");
    assert!(e.contains("Wait.xml"), "{e}");

    std::fs::write(dir.path().join("Wait.xml"), ACTION).expect("write");
    let fixed = load().expect("loads again");
    assert!(!Rc::ptr_eq(&first, &fixed), "read again after the change");
}

/// A user's library directory searched before the shipped one, both empty.
fn user_and_shipped() -> (tempfile::TempDir, tempfile::TempDir, Library) {
    let user = tempfile::tempdir().expect("tempdir");
    let shipped = tempfile::tempdir().expect("tempdir");
    let library = Library::new([user.path().to_path_buf(), shipped.path().to_path_buf()]);
    (user, shipped, library)
}

fn action_name(d: &Document) -> String {
    match d {
        Document::Action(a) => a.name.clone(),
        _ => panic!("not an Action"),
    }
}

/// `reference` in `library`, through `cache`.
fn load_ref(
    cache: &mut LoadCache,
    library: &Library,
    registry: &Registry,
    reference: &str,
) -> Result<Rc<Document>, String> {
    cache.load_reference(library, reference, || {
        Loader::new(library.clone(), registry)
    })
}

/// The first load finds the shipped Wait, and the next one keeps that same document.
fn kept_wait(load: &mut impl FnMut() -> Result<Rc<Document>, String>) {
    let first = load().expect("loads");
    assert_eq!(action_name(&first), "Wait");
    assert!(
        Rc::ptr_eq(&first, &load().expect("loads")),
        "nothing changed"
    );
}

/// A reference resolved before is found again without resolving it, until a directory searched
/// first gets a file of that name, or the file it found is another file now.
#[test]
fn a_reference_loads_the_file_the_library_would_resolve_it_to_now() {
    let (user, shipped, library) = user_and_shipped();
    std::fs::write(shipped.path().join("Wait.xml"), ACTION).expect("write");
    let registry = Registry::new();
    let mut cache = LoadCache::new();
    let mut load = || load_ref(&mut cache, &library, &registry, "Wait.xml");

    kept_wait(&mut load);

    // The user's library, searched first, gets its own Wait.xml: that one is loaded now.
    let own = ACTION.replace(r#"name="Wait""#, r#"name="Own wait""#);
    std::fs::write(user.path().join("Wait.xml"), &own).expect("write");
    assert_eq!(action_name(&load().expect("loads")), "Own wait");

    // Replaced by a link to a file outside the library: refused, as resolving refuses it.
    let outside = tempfile::tempdir().expect("tempdir");
    std::fs::write(outside.path().join("Wait.xml"), ACTION).expect("write");
    std::fs::remove_file(user.path().join("Wait.xml")).expect("remove");
    std::os::unix::fs::symlink(
        outside.path().join("Wait.xml"),
        user.path().join("Wait.xml"),
    )
    .expect("link");
    let e = load().expect_err("a link out of the library");
    assert!(e.contains("Wait.xml"), "{e}");

    // Gone from the user's library: the shipped one again.
    std::fs::remove_file(user.path().join("Wait.xml")).expect("remove");
    assert_eq!(action_name(&load().expect("loads")), "Wait");
}

/// A reference into a subdirectory is shadowed by a file in a directory of an earlier library
/// directory that did not exist when the reference was first resolved: its creation is seen.
#[test]
fn a_shadowing_file_in_a_new_subdirectory_is_seen() {
    let (user, shipped, library) = user_and_shipped();
    std::fs::create_dir(shipped.path().join("sub")).expect("mkdir");
    std::fs::write(shipped.path().join("sub/Wait.xml"), ACTION).expect("write");
    let registry = Registry::new();
    let mut cache = LoadCache::new();
    let mut load = || load_ref(&mut cache, &library, &registry, "sub/Wait.xml");
    kept_wait(&mut load);

    std::fs::create_dir(user.path().join("sub")).expect("mkdir");
    let own = ACTION.replace(r#"name="Wait""#, r#"name="Own wait""#);
    std::fs::write(user.path().join("sub/Wait.xml"), &own).expect("write");
    assert_eq!(action_name(&load().expect("loads")), "Own wait");

    // And edited in place afterwards (longer, so even a coarse file clock cannot hide it).
    let other = ACTION.replace(r#"name="Wait""#, r#"name="Own wait, edited""#);
    std::fs::write(user.path().join("sub/Wait.xml"), &other).expect("write");
    assert_eq!(action_name(&load().expect("loads")), "Own wait, edited");
}

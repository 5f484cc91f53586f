//! Helpers shared by apctl's tests: the shipped library, the thesis fixtures, the real binary.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::rc::Rc;

use tasks::{Document, Library, Loader};

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn library_dir() -> PathBuf {
    repo().join("tasks/library")
}

pub fn fixture(name: &str) -> PathBuf {
    repo().join("tasks/tests/fixtures/thesis").join(name)
}

pub fn library() -> Library {
    Library::new([library_dir()])
}

/// Loads a file against the shipped library and the services' registry; panics with every problem.
pub fn load(path: &Path) -> Rc<Document> {
    let registry = apctl::validate::registry();
    let mut loader = Loader::new(library(), &registry);
    let doc = loader.load_file(path);
    assert!(loader.diagnostics().is_empty(), "{}", loader.diagnostics());
    doc.expect("loaded")
}

/// Writes a document and reads it back through the same validation.
pub fn round_trip(doc: &Document) -> Document {
    let xml = tasks::write::to_xml(doc).expect("serialises");
    let registry = apctl::validate::registry();
    let mut loader = Loader::new(library(), &registry);
    let again = loader.load_bytes(Path::new("written.xml"), xml.as_bytes());
    assert!(
        loader.diagnostics().is_empty(),
        "{}\n{xml}",
        loader.diagnostics()
    );
    again.expect("read back")
}

pub fn apctl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_apctl"))
        .args(args)
        .output()
        .expect("run apctl")
}

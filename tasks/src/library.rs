//! The task library: the directories file references in Tasks, Actions and ELs resolve in.
//!
//! A reference (`filename="Sleep.xml"`) is a relative path with no `..` and no root; it resolves in the
//! first configured directory that holds it, and the resolved file must stay inside that directory
//! even through symbolic links (docs/rules.md, "Bad input and security").

use std::path::{Component, Path, PathBuf};

/// Why a file reference does not resolve.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LibraryRefError {
    #[error("file reference is empty")]
    Empty,
    #[error("file reference `{0}` is absolute; references are relative to the library directories")]
    Absolute(String),
    #[error("file reference `{0}` leaves the library directories (`..` is not allowed)")]
    Escapes(String),
    #[error("file reference `{0}` resolves outside the library directories")]
    LinkEscapes(String),
    #[error("referenced file `{reference}` is not in the library ({searched})")]
    Missing { reference: String, searched: String },
}

/// The directories references resolve in, searched in order.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Library {
    dirs: Vec<PathBuf>,
}

impl Library {
    pub fn new(dirs: impl IntoIterator<Item = PathBuf>) -> Self {
        let mut out = Self::default();
        for d in dirs {
            out.add_dir(d);
        }
        out
    }

    pub fn add_dir(&mut self, dir: PathBuf) {
        if !self.dirs.contains(&dir) {
            self.dirs.push(dir);
        }
    }

    pub fn dirs(&self) -> &[PathBuf] {
        &self.dirs
    }

    /// Checks a reference's form without touching the file system.
    pub fn check_form(reference: &str) -> Result<(), LibraryRefError> {
        if reference.is_empty() {
            return Err(LibraryRefError::Empty);
        }
        let path = Path::new(reference);
        for c in path.components() {
            match c {
                Component::Normal(_) | Component::CurDir => {}
                Component::ParentDir => return Err(LibraryRefError::Escapes(reference.into())),
                Component::RootDir | Component::Prefix(_) => {
                    return Err(LibraryRefError::Absolute(reference.into()));
                }
            }
        }
        Ok(())
    }

    /// The file a reference names.
    pub fn resolve(&self, reference: &str) -> Result<PathBuf, LibraryRefError> {
        Self::check_form(reference)?;
        for dir in &self.dirs {
            let candidate = dir.join(reference);
            if !candidate.is_file() {
                continue;
            }
            let (Ok(real), Ok(root)) = (candidate.canonicalize(), dir.canonicalize()) else {
                continue;
            };
            if !real.starts_with(&root) {
                return Err(LibraryRefError::LinkEscapes(reference.into()));
            }
            return Ok(candidate);
        }
        Err(LibraryRefError::Missing {
            reference: reference.into(),
            searched: if self.dirs.is_empty() {
                "no library directory is configured".into()
            } else {
                format!(
                    "searched {}",
                    self.dirs
                        .iter()
                        .map(|d| d.display().to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_that_leave_the_library_are_refused() {
        assert_eq!(
            Library::check_form("../secret.xml"),
            Err(LibraryRefError::Escapes("../secret.xml".into()))
        );
        assert_eq!(
            Library::check_form("/etc/passwd"),
            Err(LibraryRefError::Absolute("/etc/passwd".into()))
        );
        assert_eq!(
            Library::check_form("a/../../b.xml"),
            Err(LibraryRefError::Escapes("a/../../b.xml".into()))
        );
        assert!(Library::check_form("sub/Sleep.xml").is_ok());
    }

    #[test]
    fn a_symbolic_link_out_of_the_library_is_refused() {
        let outside = tempfile::tempdir().expect("tmp");
        let lib = tempfile::tempdir().expect("tmp");
        std::fs::write(outside.path().join("x.xml"), "<Task/>").expect("write");
        std::os::unix::fs::symlink(outside.path().join("x.xml"), lib.path().join("x.xml"))
            .expect("link");
        let library = Library::new([lib.path().to_path_buf()]);
        assert_eq!(
            library.resolve("x.xml"),
            Err(LibraryRefError::LinkEscapes("x.xml".into()))
        );
    }

    #[test]
    fn first_directory_holding_the_file_wins() {
        let a = tempfile::tempdir().expect("tmp");
        let b = tempfile::tempdir().expect("tmp");
        std::fs::write(b.path().join("s.xml"), "<Task/>").expect("write");
        let library = Library::new([a.path().to_path_buf(), b.path().to_path_buf()]);
        assert_eq!(library.resolve("s.xml"), Ok(b.path().join("s.xml")));
        assert!(matches!(
            library.resolve("t.xml"),
            Err(LibraryRefError::Missing { .. })
        ));
    }
}

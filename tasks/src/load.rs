//! Loading library files: read (bounded), raw stage, validated model, with every referenced file
//! loaded once and checked against what refers to it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use crate::build::{Checker, Resolve, build_document};
use crate::diag::Diagnostics;
use crate::library::{Library, LibraryRefError};
use crate::model::Document;
use crate::raw::{RawCx, RawDocument};
use crate::registry::Registry;
use crate::xml::{self, Element, Limits};

/// References are followed this many files deep; beyond, a file is only checked to exist.
pub const MAX_REFERENCE_DEPTH: usize = 16;

#[derive(Debug)]
enum Entry {
    /// Being loaded further up the stack: a reference cycle, which is allowed (ELs re-add Actions).
    Loading,
    Done(Option<Rc<Document>>),
}

/// Loads and validates library files, remembering each file's outcome.
#[derive(Debug)]
pub struct Loader<'r> {
    library: Library,
    registry: &'r Registry,
    limits: Limits,
    cache: HashMap<PathBuf, Entry>,
    diags: Diagnostics,
    depth: usize,
    follow_references: bool,
}

impl<'r> Loader<'r> {
    pub fn new(library: Library, registry: &'r Registry) -> Self {
        Self {
            library,
            registry,
            limits: Limits::DEFAULT,
            cache: HashMap::new(),
            diags: Diagnostics::new(),
            depth: 0,
            follow_references: true,
        }
    }

    /// Checks only the form of file references, not that they exist: for documents that were
    /// validated when they were first loaded, such as a pool's saved state.
    pub fn without_following_references(mut self) -> Self {
        self.follow_references = false;
        self
    }

    pub fn with_limits(mut self, limits: Limits) -> Self {
        self.limits = limits;
        self
    }

    pub fn library(&self) -> &Library {
        &self.library
    }

    /// Every problem found so far, in every file loaded.
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diags
    }

    /// Every file read so far (the ones loaded and the ones they refer to), canonical paths.
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        self.cache.keys().map(PathBuf::as_path)
    }

    pub fn into_diagnostics(self) -> Diagnostics {
        self.diags
    }

    /// Loads one file; `None` when it has problems (they are in [`Self::diagnostics`]).
    pub fn load_file(&mut self, path: &Path) -> Option<Rc<Document>> {
        let key = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        match self.cache.get(&key) {
            Some(Entry::Done(doc)) => return doc.clone(),
            Some(Entry::Loading) => return None,
            None => {}
        }
        self.cache.insert(key.clone(), Entry::Loading);
        let doc = match xml::read_file(path, &self.limits) {
            Ok(root) => self.load_element(path, &root).map(Rc::new),
            Err(e) => {
                self.diags.push(path, e.pos(), e.to_string());
                None
            }
        };
        self.cache.insert(key, Entry::Done(doc.clone()));
        doc
    }

    /// Loads a document held in memory, reporting against `file`.
    pub fn load_bytes(&mut self, file: &Path, bytes: &[u8]) -> Option<Document> {
        match xml::parse(bytes, &self.limits) {
            Ok(root) => self.load_element(file, &root),
            Err(e) => {
                self.diags.push(file, e.pos(), e.to_string());
                None
            }
        }
    }

    /// Builds a document from an element already read (e.g. one inside a larger file).
    pub fn load_element(&mut self, file: &Path, root: &Element) -> Option<Document> {
        let mut local = Diagnostics::new();
        let raw = RawDocument::from_root(
            root,
            &mut RawCx {
                file,
                diags: &mut local,
            },
        );
        let registry = self.registry;
        let doc = raw.and_then(|raw| {
            build_document(
                &raw,
                &mut Checker {
                    file,
                    diags: &mut local,
                    registry,
                    resolver: self,
                },
            )
        });
        let ok = local.is_empty();
        self.diags.extend(local);
        doc.filter(|_| ok)
    }
}

impl Resolve for Loader<'_> {
    fn resolve(&mut self, reference: &str) -> Result<Option<Rc<Document>>, LibraryRefError> {
        if !self.follow_references {
            Library::check_form(reference)?;
            return Ok(None);
        }
        let path = self.library.resolve(reference)?;
        if self.depth >= MAX_REFERENCE_DEPTH {
            return Ok(None);
        }
        self.depth += 1;
        let doc = self.load_file(&path);
        self.depth -= 1;
        Ok(doc)
    }
}

/// Loads one file and everything it references; the document, or every problem found.
pub fn load(
    path: &Path,
    library: Library,
    registry: &Registry,
) -> Result<Rc<Document>, Diagnostics> {
    let mut loader = Loader::new(library, registry);
    match loader.load_file(path) {
        Some(doc) if loader.diagnostics().is_empty() => Ok(doc),
        _ => Err(loader.into_diagnostics()),
    }
}

/// What identifies one version of a file: a rewrite changes its modification time or length, a
/// replacement (a new file renamed over it) its inode.
#[derive(Debug, Clone, PartialEq, Eq)]
struct FileVersion {
    modified: Option<std::time::SystemTime>,
    len: u64,
    inode: u64,
    device: u64,
}

fn version(path: &Path) -> Option<FileVersion> {
    use std::os::unix::fs::MetadataExt;
    let m = std::fs::metadata(path).ok()?;
    Some(FileVersion {
        modified: m.modified().ok(),
        len: m.len(),
        inode: m.ino(),
        device: m.dev(),
    })
}

/// Documents loaded and validated before, kept for a process that loads the same files again and
/// again (a pool handed the same Action by an EL at every event): one reused while no file it was
/// read from changed, else loaded again. Only documents without problems are kept.
///
/// Whether a file changed is asked of the disk (its version: time, length, inode) only when the
/// kernel reported a change in one of the directories involved since the last look (inotify), so
/// an EL's `addAction` does not stat files that have not changed. Without inotify (no watch could be added), every load looks.
#[derive(Debug, Default)]
pub struct LoadCache {
    entries: HashMap<PathBuf, Kept>,
    /// Library references resolved before: the library's directories, the index of the one the
    /// reference was found in, the path it resolved to, and the epoch it was last checked in.
    resolved: HashMap<String, (Vec<PathBuf>, usize, PathBuf, Option<u64>)>,
    watch: Watch,
}

/// One kept document, the version of every file it was read from, and the epoch it was last
/// checked in.
#[derive(Debug)]
struct Kept {
    files: Vec<(PathBuf, Option<FileVersion>)>,
    doc: Rc<Document>,
    checked: Option<u64>,
}

/// The directories a kept document or a resolved reference depends on, watched for changes. Any
/// event in any of them starts a new epoch: whatever was checked in an earlier one is checked
/// again (a change to an unrelated file in the same directory costs one look, nothing more).
#[derive(Debug, Default)]
struct Watch {
    /// `None` before the first use; `Some(None)` when inotify is not to be had.
    fd: Option<Option<nix::sys::inotify::Inotify>>,
    dirs: HashMap<PathBuf, nix::sys::inotify::WatchDescriptor>,
    epoch: u64,
}

impl Watch {
    /// Takes the events that came; the current epoch, or `None` when nothing can be trusted
    /// without a look (no inotify).
    fn epoch(&mut self) -> Option<u64> {
        use nix::sys::inotify::{InitFlags, Inotify};
        let fd = self.fd.get_or_insert_with(|| {
            Inotify::init(InitFlags::IN_NONBLOCK | InitFlags::IN_CLOEXEC).ok()
        });
        let fd = fd.as_ref()?;
        let mut changed = false;
        loop {
            match fd.read_events() {
                Ok(events) if !events.is_empty() => {
                    changed = true;
                    // A watch the kernel dropped (its directory removed or renamed) is added
                    // again when next needed.
                    for e in events {
                        if e.mask
                            .contains(nix::sys::inotify::AddWatchFlags::IN_IGNORED)
                        {
                            self.dirs.retain(|_, wd| *wd != e.wd);
                        }
                    }
                }
                Ok(_) | Err(nix::errno::Errno::EAGAIN) => break,
                Err(_) => {
                    // The events cannot be read: trust nothing from now on.
                    self.fd = Some(None);
                    self.dirs.clear();
                    return None;
                }
            }
        }
        if changed {
            self.epoch += 1;
        }
        Some(self.epoch)
    }

    /// Watches `dir` (or, while it does not exist, the nearest directory above it that does:
    /// its creation is an event there). False when it cannot be watched.
    fn add(&mut self, dir: &Path) -> bool {
        use nix::sys::inotify::AddWatchFlags as F;
        let Some(Some(fd)) = &self.fd else {
            return false;
        };
        let mut at = dir;
        while !at.is_dir() {
            match at.parent() {
                Some(p) => at = p,
                None => return false,
            }
        }
        if self.dirs.contains_key(at) {
            return true;
        }
        let mask = F::IN_MODIFY
            | F::IN_ATTRIB
            | F::IN_CLOSE_WRITE
            | F::IN_MOVED_FROM
            | F::IN_MOVED_TO
            | F::IN_CREATE
            | F::IN_DELETE
            | F::IN_DELETE_SELF
            | F::IN_MOVE_SELF;
        match fd.add_watch(at, mask) {
            Ok(wd) => {
                self.dirs.insert(at.to_path_buf(), wd);
                true
            }
            Err(_) => false,
        }
    }

    /// Watches the directories of `paths`; the epoch a check made after this counts in, or
    /// `None` when one of them cannot be watched.
    fn cover<'p>(&mut self, paths: impl IntoIterator<Item = &'p Path>) -> Option<u64> {
        self.epoch()?;
        for p in paths {
            if !self.add(p.parent().unwrap_or(p)) {
                return None;
            }
        }
        // Events from before the watches were in place say nothing the look after this misses.
        self.epoch()
    }
}

impl LoadCache {
    pub fn new() -> Self {
        Self::default()
    }

    /// The document `reference` names in `library` ([`Library::resolve`], then [`Self::load`]).
    /// A reference resolved before is not resolved again (the link checks walk every component
    /// of both paths) while no directory before the one it was found in has such a file and the
    /// file is the one it was (its version: a link swapped for another file, or a file put
    /// there instead, is another inode, and the reference is resolved and checked again).
    pub fn load_reference<'r>(
        &mut self,
        library: &Library,
        reference: &str,
        make: impl FnOnce() -> Loader<'r>,
    ) -> Result<Rc<Document>, String> {
        let epoch = self.watch.epoch();
        if let Some((dirs, found, path, checked)) = self.resolved.get_mut(reference)
            && dirs.as_slice() == library.dirs()
            && let Some(kept) = self.entries.get_mut(path.as_path())
        {
            // Nothing changed in the directories involved since both were last checked.
            if epoch.is_some() && *checked == epoch && kept.checked == epoch {
                return Ok(kept.doc.clone());
            }
            let shadows: Vec<PathBuf> = dirs[..*found].iter().map(|d| d.join(reference)).collect();
            let cover = self.watch.cover(
                shadows
                    .iter()
                    .map(PathBuf::as_path)
                    .chain(std::iter::once(path.as_path()))
                    .chain(kept.files.iter().map(|(f, _)| f.as_path())),
            );
            if !shadows.iter().any(|f| f.is_file())
                && kept.files.iter().all(|(f, v)| version(f) == *v)
            {
                *checked = cover;
                kept.checked = cover;
                return Ok(kept.doc.clone());
            }
        }
        let path = library.resolve(reference).map_err(|e| e.to_string())?;
        let found = library
            .dirs()
            .iter()
            .position(|d| path.starts_with(d))
            .unwrap_or(0);
        let shadows: Vec<PathBuf> = library.dirs()[..found]
            .iter()
            .map(|d| d.join(reference))
            .collect();
        let cover = self.watch.cover(
            shadows
                .iter()
                .map(PathBuf::as_path)
                .chain(std::iter::once(path.as_path())),
        );
        // Resolving looked at the shadows before they were watched: looked at again.
        let cover = cover.filter(|_| !shadows.iter().any(|f| f.is_file()));
        let doc = self.load(&path, make);
        if doc.is_ok() {
            // Trusted only when both checks, this one's and the document's files' in `load`,
            // count in the same epoch.
            let checked = match (cover, self.entries.get(&path).and_then(|k| k.checked)) {
                (Some(a), Some(b)) if a == b => Some(a),
                _ => None,
            };
            self.resolved.insert(
                reference.to_string(),
                (library.dirs().to_vec(), found, path, checked),
            );
        } else {
            self.resolved.remove(reference);
        }
        doc
    }

    /// The document at `path`, loaded by a loader `make` builds when it is not kept or one of
    /// its files changed; the loader's problems, in one message, when it has any.
    pub fn load<'r>(
        &mut self,
        path: &Path,
        make: impl FnOnce() -> Loader<'r>,
    ) -> Result<Rc<Document>, String> {
        let epoch = self.watch.epoch();
        if let Some(kept) = self.entries.get_mut(path) {
            if epoch.is_some() && kept.checked == epoch {
                return Ok(kept.doc.clone());
            }
            let cover = self
                .watch
                .cover(kept.files.iter().map(|(f, _)| f.as_path()));
            if kept.files.iter().all(|(f, v)| version(f) == *v) {
                kept.checked = cover;
                return Ok(kept.doc.clone());
            }
        }
        let key = path.to_path_buf();
        // Versions taken before reading: a change while it loads is seen next time.
        let mut loader = make();
        let before = version(&key);
        let canonical = key.canonicalize().unwrap_or_else(|_| key.clone());
        match loader.load_file(&key) {
            Some(doc) if loader.diagnostics().is_empty() => {
                let files = loader
                    .files()
                    .map(|f| {
                        let v = if f == canonical {
                            before.clone()
                        } else {
                            version(f)
                        };
                        (f.to_path_buf(), v)
                    })
                    .collect::<Vec<_>>();
                // Trusted from the next load on only if nothing changed between the reading and
                // the watches being in place.
                let cover = self.watch.cover(files.iter().map(|(f, _)| f.as_path()));
                let checked = cover.filter(|_| files.iter().all(|(f, v)| version(f) == *v));
                self.entries.insert(
                    key,
                    Kept {
                        files,
                        doc: doc.clone(),
                        checked,
                    },
                );
                Ok(doc)
            }
            _ => {
                self.entries.remove(&key);
                Err(loader.diagnostics().to_string().trim().to_string())
            }
        }
    }
}

/// The files a service's commands name (a pool's Tasks and Actions, the event-listener's ELs),
/// loaded from its library as validation loads them, each kept while neither it nor a file it
/// refers to changed ([`LoadCache`]); and documents sent inline, read as a file would be.
#[derive(Debug)]
pub struct LibraryFiles {
    library: Library,
    registry: Registry,
    follow: bool,
    cache: std::cell::RefCell<LoadCache>,
}

impl LibraryFiles {
    /// The files of the library `dirs`, checked against `registry`.
    pub fn new(dirs: impl IntoIterator<Item = PathBuf>, registry: Registry) -> Self {
        Self {
            library: Library::new(dirs),
            registry,
            follow: true,
            cache: Default::default(),
        }
    }

    /// The same, reading each file alone, without loading the files it refers to (an EL file,
    /// whose references the pools that use it check).
    pub fn without_following_references(mut self) -> Self {
        self.follow = false;
        self
    }

    pub fn registry(&self) -> &Registry {
        &self.registry
    }

    fn loader(&self, library: Library) -> Loader<'_> {
        let loader = Loader::new(library, &self.registry);
        match self.follow {
            true => loader,
            false => loader.without_following_references(),
        }
    }

    /// The document `reference` names in the library; every problem in one message.
    pub fn load(&self, reference: &str) -> Result<Rc<Document>, String> {
        let library = &self.library;
        (self.cache.borrow_mut())
            .load_reference(library, reference, || self.loader(library.clone()))
    }

    /// A document sent as `bytes` (named `name` in messages), read and checked as a file is, its
    /// references not followed; every problem in one message.
    pub fn parse(&self, name: &str, bytes: &[u8]) -> Result<Document, String> {
        let mut loader = self
            .loader(self.library.clone())
            .without_following_references();
        match loader.load_bytes(Path::new(name), bytes) {
            Some(doc) if loader.diagnostics().is_empty() => Ok(doc),
            _ => Err(loader.diagnostics().to_string().trim().to_string()),
        }
    }
}

//! iceoryx2 domains: every launched robot and every test gets its own (docs/rules.md, "IPC"), so
//! their shared memory never mixes. A domain is a prefix for every shared-memory object and a root
//! directory for iceoryx2's bookkeeping files.

use std::path::Path;

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, SemanticString};
use iceoryx2_bb_system_types::path::Path as IoxPath;

/// Why a domain cannot be set up.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DomainError {
    /// The prefix is not a valid file name (letters, digits, `-`, `_`, `.`).
    Prefix(String),
    /// The root directory is not an existing absolute directory with a UTF-8 path.
    Root(String),
}

impl std::fmt::Display for DomainError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Prefix(p) => write!(f, "iceoryx2 domain prefix `{p}` is not a valid file name"),
            Self::Root(r) => write!(
                f,
                "iceoryx2 domain root `{r}` is not an existing absolute directory"
            ),
        }
    }
}

impl std::error::Error for DomainError {}

/// The iceoryx2 configuration of the domain `prefix` rooted at `root`.
pub fn config(prefix: &str, root: &Path) -> Result<Config, DomainError> {
    let valid_prefix = !prefix.is_empty()
        && prefix
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if !valid_prefix {
        return Err(DomainError::Prefix(prefix.into()));
    }
    let root_str = root
        .to_str()
        .filter(|_| root.is_absolute() && root.is_dir())
        .ok_or_else(|| DomainError::Root(root.display().to_string()))?;
    let mut config = Config::default();
    config.global.prefix = FileName::new(segment_prefix(prefix).as_bytes())
        .map_err(|_| DomainError::Prefix(prefix.into()))?;
    // iceoryx2 joins file names to the root itself, so it must end with a separator.
    let root_dir = format!("{}/", root_str.trim_end_matches('/'));
    let path = IoxPath::new(root_dir.as_bytes()).map_err(|_| DomainError::Root(root_str.into()))?;
    config.global.set_root_path(&path);
    Ok(config)
}

/// iceoryx2 appends its own names straight to the prefix; a separator keeps domain `a` from
/// matching domain `ab`'s segments.
fn segment_prefix(prefix: &str) -> String {
    format!("{prefix}_")
}

/// Where iceoryx2 keeps its shared-memory segments on Linux.
const SHM_DIR: &str = "/dev/shm";

/// Removes the shared-memory segments a domain leaves behind once every process of it has ended
/// (iceoryx2 keeps a management segment per domain). Returns how many were removed.
///
/// Call it only when nothing of the domain runs any more: the launcher at shutdown, a test at its end.
pub fn remove_leftovers(prefix: &str) -> std::io::Result<usize> {
    let prefix = segment_prefix(prefix);
    let mut removed = 0;
    let Ok(entries) = std::fs::read_dir(SHM_DIR) else {
        return Ok(0);
    };
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        if name.starts_with(&prefix) {
            std::fs::remove_file(entry.path())?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// A domain owned by whoever made it (a test, a launcher): its leftover shared memory is removed
/// when it goes out of scope, after every node of it has gone.
#[derive(Debug)]
pub struct OwnedDomain {
    pub prefix: String,
    pub root: std::path::PathBuf,
    pub config: Config,
}

impl OwnedDomain {
    pub fn new(prefix: &str, root: &Path) -> Result<Self, DomainError> {
        Ok(Self {
            prefix: prefix.to_string(),
            root: root.to_path_buf(),
            config: config(prefix, root)?,
        })
    }

    /// A domain unique to this process and `tag`, rooted at `root` (for tests).
    pub fn unique(tag: &str, root: &Path) -> Result<Self, DomainError> {
        use std::sync::atomic::{AtomicU32, Ordering};
        static N: AtomicU32 = AtomicU32::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        Self::new(&format!("ap_{tag}_{}_{n}", std::process::id()), root)
    }
}

/// Removes what dead processes of the domain left behind (iceoryx2 notices a death only when some
/// process looks): the launcher does it before it starts a service again, so that the new process
/// finds nothing to clean up while it makes its node. Returns how many dead nodes were found.
pub fn remove_dead_nodes(config: &Config) -> usize {
    use iceoryx2::prelude::{CallbackProgression, Node, NodeState, ipc};
    let mut dead = 0;
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            dead += 1;
            let _ = view.try_remove_stale_resources();
        }
        CallbackProgression::Continue
    });
    dead
}

impl Drop for OwnedDomain {
    fn drop(&mut self) {
        let _ = remove_leftovers(&self.prefix);
    }
}

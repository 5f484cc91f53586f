//! Every parser and wire decoder as a fuzz target: a plain `fn(&[u8])` that feeds the bytes to it
//! and panics when a property fails (docs/rules.md, "Bad input and security"). `fuzz/` runs them
//! under cargo-fuzz (nightly) or AFL (stable); `fuzzing/tests/corpus.rs` replays every committed
//! input of `fuzz/corpus/` and `fuzz/regressions/` with an ordinary `cargo test`.
//!
//! The properties, besides "no panic, no hang":
//! - a Task, Action or EL file that is accepted writes out and reads back as the same document;
//! - a refused one's first problem names a position inside the input;
//! - a payload made of any bytes is either believed or refused by its check, and reading it
//!   through its accessors never reaches outside it.

use std::path::Path;

use ipc_types::wire::{Checked, Flag, Tag};

/// The registry the running system validates with: the executor's uTasks and the EL kinds.
pub fn registry() -> tasks::Registry {
    let mut r = tasks::Registry::new();
    executor::register_utasks(&mut r);
    event_listener::register_el_kinds(&mut r);
    r
}

/// Lines in `data` (a position's line may be one past the last when the input ends there).
fn lines(data: &[u8]) -> u32 {
    data.iter().filter(|b| **b == b'\n').count() as u32 + 1
}

/// A Task, Action or EL document (`tasks`' reader and validator, references not followed).
pub fn task_file(data: &[u8]) {
    let registry = registry();
    let file = Path::new("fuzz.xml");
    let mut loader =
        tasks::Loader::new(tasks::Library::default(), &registry).without_following_references();
    let doc = loader.load_bytes(file, data);
    let problems = loader.into_diagnostics().into_sorted();
    match (doc, problems.first()) {
        (Some(doc), None) => {
            let xml = tasks::write::to_xml(&doc).expect("an accepted document writes");
            let mut again = tasks::Loader::new(tasks::Library::default(), &registry)
                .without_following_references();
            let back = again.load_bytes(file, xml.as_bytes());
            assert!(
                again.diagnostics().is_empty(),
                "what was accepted and written is refused: {}\n{xml}",
                again.diagnostics()
            );
            assert_eq!(back.as_ref(), Some(&doc), "write → read changed it:\n{xml}");
        }
        (_, Some(p)) => assert!(
            p.pos.line >= 1 && p.pos.line <= lines(data),
            "a problem outside the input: {p}"
        ),
        (None, None) => panic!("refused without a reason"),
    }
}

/// A pool's persisted state, sealed with its checksum so the reader gets past it.
pub fn pool_state(data: &[u8]) {
    let registry = registry();
    let text = String::from_utf8_lossy(data).into_owned();
    let config = action_pool::PoolConfig::default();
    let path = Path::new("base.state.xml");
    // As found (almost never with a good checksum) and sealed.
    let _ = action_pool::persist::from_xml(&text, path, config.clone(), &registry);
    if let Ok(pool) = action_pool::persist::from_xml(
        &action_pool::persist::seal(text),
        path,
        config.clone(),
        &registry,
    ) {
        // What was read writes out and reads back.
        let again = action_pool::persist::to_xml(&pool);
        action_pool::persist::from_xml(&again, path, config, &registry)
            .expect("a state written from one read reads back");
    }
}

/// A world file (TOML).
pub fn world_file(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = robot::world::World::parse(text, Path::new("fuzz.toml"));
    }
}

/// A robot configuration (TOML).
pub fn robot_config(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = launch::config::Robot::parse(text, Path::new("fuzz.toml"));
    }
}

/// The codec's variable-structure messages: a pool's listing, the EL listing, the launcher's.
pub fn listing(data: &[u8]) {
    let _ = ipc_types::codec::decode::<ipc_types::listing::PoolListing>(data);
    let _ = ipc_types::codec::decode::<ipc_types::listing::ElListing>(data);
    let _ = ipc_types::codec::decode::<ipc_types::launch::ServiceListing>(data);
}

/// Takes the next `N` bytes, zero past the end.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0; N];
        let n = N.min(self.0.len());
        out[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        out
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }
    fn text<const N: usize>(&mut self) -> ipc_types::Text<N> {
        ipc_types::Text::from_raw(self.u32(), self.take())
    }
}

/// Payloads a service reads from shared memory, their tags, flags, lengths, texts and numbers
/// all taken from the bytes: the check believes or refuses each, and reading a believed one
/// through its accessors holds.
pub fn payloads(data: &[u8]) {
    let mut b = Bytes(data);
    let mut c = ipc_types::pool::PoolCommand {
        life: b.u64(),
        id: b.u64(),
        attempt: b.u32(),
        notice: b.u32(),
        sender: b.text(),
        kind: Tag::from_raw(b.u32()),
        file: b.text(),
        task_id: b.u64(),
        action_id: b.u64(),
        priority: b.f64(),
        has_priority: Flag::from_raw(b.take::<1>()[0]),
        instances: b.u32(),
        event_object: b.u64(),
        has_location: Flag::from_raw(b.take::<1>()[0]),
        join_set: Flag::from_raw(b.take::<1>()[0]),
        message: b.text(),
        el_id: b.u64(),
        ..Default::default()
    };
    c.origin.pool = Tag::from_raw(b.u32());
    c.origin.mode = b.u32();
    c.params.set_raw_len(b.u32());
    c.targets.set_raw_len(b.u32());
    if c.check().is_ok() {
        let _ = (c.kind.known(), c.join_set.known(), c.origin.pool.as_str());
        let _ = (c.params.len(), c.targets.iter().count(), c.file.as_str());
    } else {
        // Refused: still nothing reads outside it.
        let _ = (
            c.params.as_slice().len(),
            c.sender.as_str(),
            c.message.as_str(),
        );
    }

    let mut r = ipc_types::executor::RunResult {
        outcome: Tag::from_raw(b.u32()),
        severity: Tag::from_raw(b.u32()),
        message: b.text(),
        elapsed_s: b.f64(),
        ..Default::default()
    };
    r.returns.set_raw_len(b.u32());
    let _ = r.check();
    let _ = (r.returns.iter().count(), r.message.as_str());

    let o = ipc_types::world::WmObject {
        id: b.u64(),
        name: b.text(),
        kind: b.text(),
        shape: Tag::from_raw(b.u32()),
        place_uniform: b.f64(),
        place_region: [b.f64(), b.f64(), b.f64(), b.f64()],
        ..Default::default()
    };
    if o.check().is_ok() {
        let (mean, var) = o.place_xy();
        let w = o.uniform_weight();
        assert!((0.0..=1.0).contains(&w), "a uniform weight of {w}");
        let _ = (mean, var, o.name.as_str());
    }
}

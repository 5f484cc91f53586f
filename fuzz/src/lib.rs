//! Every parser and wire decoder as a fuzz target: a plain `fn(&[u8])` that feeds the bytes to it
//! and panics when a property fails (docs/rules.md, "Bad input and security"). `fuzz/libfuzzer`
//! runs them under cargo-fuzz (nightly), `fuzz/afl` under AFL (stable); `fuzz/tests/corpus.rs`
//! replays every committed input of `fuzz/corpus/` and `fuzz/regressions/` with an ordinary
//! `cargo test`.
//!
//! The properties, besides "no panic, no hang":
//! - a Task, Action or EL file that is accepted writes out and reads back as the same document;
//! - a refused one's first problem names a position inside the input;
//! - a payload made of any bytes is either believed or refused by its check, and reading it
//!   through its accessors never reaches outside it.

use std::path::Path;

use ipc_types::Resource;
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

/// Where `task_library` writes its files: one directory per process, for its caller to remove.
pub fn scratch_dir() -> &'static Path {
    static DIR: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| std::env::temp_dir().join(format!("ap-fuzz-library-{}", std::process::id())))
}

/// A library of Task, Action and EL files with references followed: `data` split at NUL bytes is
/// up to four files `A.xml` … `D.xml` of a library searched before the shipped one
/// (`tasks/library/`), so references among them, cycles and references into the shipped files are
/// all reachable. `A.xml` is loaded with everything it refers to.
pub fn task_library(data: &[u8]) {
    let dir = scratch_dir();
    std::fs::create_dir_all(dir).expect("a scratch library directory");
    const NAMES: [&str; 4] = ["A.xml", "B.xml", "C.xml", "D.xml"];
    let parts: Vec<&[u8]> = data.splitn(NAMES.len(), |b| *b == 0).collect();
    for (i, name) in NAMES.iter().enumerate() {
        let path = dir.join(name);
        match parts.get(i) {
            Some(part) => std::fs::write(&path, part).expect("a scratch file"),
            None => {
                let _ = std::fs::remove_file(&path);
            }
        }
    }
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks/library");
    let registry = registry();
    let mut loader =
        tasks::Loader::new(tasks::Library::new([dir.to_path_buf(), shipped]), &registry);
    let doc = loader.load_file(&dir.join(NAMES[0]));
    let problems = loader.into_diagnostics().into_sorted();
    for p in &problems {
        // A problem in one of the fuzzed files names a position inside that file.
        if let Some(i) = NAMES.iter().position(|n| p.file.ends_with(n)) {
            let part = parts.get(i).copied().unwrap_or_default();
            assert!(
                p.pos.line >= 1 && p.pos.line <= lines(part),
                "a problem outside {}: {p}",
                NAMES[i]
            );
        }
    }
    assert!(
        doc.is_some() || !problems.is_empty(),
        "refused without a reason"
    );
}

/// A pool's persisted state, sealed with its checksum so the reader gets past it.
pub fn pool_state(data: &[u8]) {
    let registry = registry();
    let text = String::from_utf8_lossy(data).into_owned();
    let config = action_pool::PoolConfig::default();
    let path = Path::new("base.state.xml");
    // As found (almost never with a good checksum) and sealed.
    let _ = action_pool::persist::from_xml(&text, path, config.clone(), &registry);
    let sealed = action_pool::persist::seal(text);
    // Read element by element as recovery reads a snapshot: refused or read, never a panic.
    if let Ok((header, elements)) = action_pool::persist::split(&sealed, path) {
        let _ = action_pool::persist::from_elements(
            &header,
            &elements,
            path,
            config.clone(),
            &registry,
        );
    }
    if let Ok(pool) = action_pool::persist::from_xml(&sealed, path, config.clone(), &registry) {
        // What was read writes out and reads back.
        let again = action_pool::persist::to_xml(&pool);
        let back = action_pool::persist::from_xml(&again, path, config.clone(), &registry)
            .expect("a state written from one read reads back");
        // Read element by element, as recovery reads it, it is the same pool.
        let (header, elements) =
            action_pool::persist::split(&again, path).expect("a state we wrote splits");
        let by_elements =
            action_pool::persist::from_elements(&header, &elements, path, config, &registry)
                .expect("a state we wrote reads element by element");
        assert_eq!(
            action_pool::persist::to_xml(&by_elements),
            action_pool::persist::to_xml(&back),
            "element by element, the same pool"
        );
    }
}

/// A journal segment: the whole records at its start are found, each exactly as it was
/// written (encoded again, the same bytes), and a damaged rest is said, never read.
pub fn journal(data: &[u8]) {
    let scan = action_pool::journal::scan(data);
    let valid = usize::try_from(scan.valid_len).expect("a length");
    assert!(valid <= data.len());
    let again: Vec<u8> = scan
        .records
        .iter()
        .flat_map(|(seq, changes)| action_pool::journal::encode(*seq, changes))
        .collect();
    assert_eq!(
        again,
        data[..valid],
        "the records read are the bytes written"
    );
    assert_eq!(
        scan.problem.is_some(),
        valid < data.len(),
        "a rest that is not whole records is reported"
    );
}

/// A recording (`run.mcap`), as `apctl timeline` and `apctl monitor --replay` read it: it reads, or
/// is refused with an error naming the file; what reads gives its timeline and replay (or an error).
pub fn recording(data: &[u8]) {
    let path = Path::new("fuzz.mcap");
    match apctl::recording::Recording::parse(path, data) {
        Ok(r) => {
            let _ = r.timeline();
            let _ = apctl::monitor::replay_views(&r);
        }
        Err(e) => assert!(e.to_string().starts_with("fuzz.mcap: "), "{e}"),
    }
}

/// A world file (TOML).
pub fn world_file(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = world_and_bodies::world::World::parse(text, Path::new("fuzz.toml"));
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

/// The catalogue of known objects (TOML) the object search reads, and a search with it in a
/// picture whose header and pixels are the rest of the bytes (a picture is read from shared
/// memory): a refusal names a position inside the input, and the search never reads outside the
/// pixels it was given.
pub fn catalogue(data: &[u8]) {
    let (text, picture) = match data.iter().position(|b| *b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let Ok(text) = std::str::from_utf8(text) else {
        return;
    };
    let known = match perception::search::parse(text, Path::new("fuzz.toml")) {
        Ok(known) => known,
        Err(e) => {
            for line in &e.0 {
                let at: Vec<&str> = line.splitn(4, ':').collect();
                let n: u32 = at.get(1).and_then(|l| l.parse().ok()).unwrap_or(0);
                assert!(
                    n >= 1 && n <= lines(text.as_bytes()),
                    "a refusal outside the input: {line}"
                );
            }
            return;
        }
    };
    let header_len = std::mem::size_of::<ipc_types::ptu::ImageHeader>();
    let (head, px) = picture.split_at(header_len.min(picture.len()));
    let header: ipc_types::ptu::ImageHeader = raw(head);
    if header.check().is_ok() {
        let _ = perception::search::search(&header, px, &known);
    }
}

/// A payload exactly as `data` would lie in shared memory (zero past its end).
///
/// Only for the payloads listed in [`every_payload`]: each is `#[repr(C)]` of integers, floats
/// and arrays of them (ipc-types/src/wire.rs), so any bytes are one of its values.
#[allow(unsafe_code)]
fn raw<T>(data: &[u8]) -> T {
    let mut t = std::mem::MaybeUninit::<T>::zeroed();
    let n = std::mem::size_of::<T>().min(data.len());
    // SAFETY: `n` bytes fit in `t`; `T` is a payload of plain numbers (above), for which all
    // zero bytes and any bytes written over them are a valid value.
    unsafe {
        std::ptr::copy_nonoverlapping(data.as_ptr(), t.as_mut_ptr().cast::<u8>(), n);
        t.assume_init()
    }
}

/// Every payload type a service reads from shared memory, made from the bytes as they lie (the
/// first byte picks the type): the check believes or refuses it, and printing it (which reads
/// every field through its accessors: tags, flags, list lengths, texts) holds either way.
fn every_payload(data: &[u8]) {
    let Some((&which, bytes)) = data.split_first() else {
        return;
    };
    macro_rules! each {
        ($($t:path),* $(,)?) => {{
            let all: &[fn(&[u8]) -> bool] = &[$(|b| {
                let p: $t = raw(b);
                let believed = p.check().is_ok();
                let _ = format!("{p:?}");
                believed
            }),*];
            let _believed = all[usize::from(which) % all.len()](bytes);
        }};
    }
    use ipc_types::*;
    each!(
        base::BaseCommand,
        base::BaseState,
        base::CostEstimate,
        base::CostReplyHeader,
        base::CostRequestHeader,
        base::CostTarget,
        sim::BodyState,
        sim::DriveCommand,
        sim::LaserScan,
        sim::PersonTruth,
        sim::PtuJointCommand,
        sim::PtuJointState,
        sim::SimClock,
        sim::SimTruth,
        executor::Control,
        executor::ExecStatus,
        executor::Progress,
        executor::RunHeader,
        executor::RunResult,
        executor::Utterance,
        el::ElCommandHeader,
        el::ElEvent,
        el::ElReply,
        ptu::ImageHeader,
        ptu::PtuCommand,
        ptu::PtuState,
        launch::LaunchCommand,
        launch::LaunchReply,
        pool::PoolCommand,
        pool::PoolListingHeader,
        pool::PoolReply,
        pool::PoolStatus,
        common::Presence,
        world::TextureHeader,
        world::WmChange,
        world::WmCommand,
        world::WmObject,
        world::WmObservation,
        world::WmReply,
        world::WmSnapshotHeader,
    );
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
    every_payload(data);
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
    c.origin.pool = Resource::from_raw(b.u32() % 32, b.take::<16>());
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

/// A fuzz target: feeds the bytes to what it tests and panics when a property fails.
pub type Target = fn(&[u8]);

/// Every target by the name its corpus directory and its cargo-fuzz binary have.
pub const TARGETS: &[(&str, Target)] = &[
    ("task_file", task_file),
    ("task_library", task_library),
    ("pool_state", pool_state),
    ("journal", journal),
    ("recording", recording),
    ("world_file", world_file),
    ("robot_config", robot_config),
    ("catalogue", catalogue),
    ("listing", listing),
    ("payloads", payloads),
];

//! The pool's whole state on disk, in the thesis's XML format (§6.2.1: "the same file format is
//! used to save and resume the state of the AP"): every Task and Action definition with the ids the
//! pool gave them, wrapped in elements that carry the pool's own state (sets, pauses, statistics).
//!
//! Written durably before a command is acknowledged (docs/rules.md, "Reliability"): a temporary
//! file, fsync, the previous generation kept as `.prev`, rename, fsync of the directory. The last
//! line holds a checksum that is checked on load; a damaged file falls back to the previous
//! generation. A definition's XML is made once and kept beside it ([`crate::pool::TextCache`]), so
//! a change costs the pool's own attributes, not every definition written out again. An Action
//! found running is undone on load (§5.1.1) and selected again from its reservation.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs::{File, OpenOptions};
use std::io::Write as _;
use std::path::{Path, PathBuf};

use tasks::model::{Action, Document, ElSource, RemoteMode, Task};
use tasks::xml::{Element, Limits};
use tasks::{Library, Loader, Registry};

use crate::pool::{
    ActionId, ActionPool, ActionState, CommandMeta, Origin, Outgoing, PoolConfig, RemoteNotice,
    TaskId, TaskNotice, TaskOutcome, TaskState, TextCache, Tracked, WantedEl,
};
use crate::stats::{Estimate, KindStats};

/// Version of this file format: 2 leaves out an Action's definition when it is its Task's file's
/// (`definition="task"`) and the ids the pool gave out of the definitions; 1 is still read.
pub const FORMAT_VERSION: u32 = 2;

/// The checksum written: [`wordmix64`].
const CHECKSUM_PREFIX: &str = "<!-- checksum wordmix64 ";
/// The checksum of files written before: [`fnv1a64`], still read.
const OLD_CHECKSUM_PREFIX: &str = "<!-- checksum fnv1a64 ";
const CHECKSUM_SUFFIX: &str = " -->";

/// Limits for reading a saved state: it is ours, but may hold ten thousand Actions.
const STATE_LIMITS: Limits = Limits {
    max_bytes: 512 * 1024 * 1024,
    max_depth: 48,
    max_elements: 20_000_000,
    max_attr_len: 1024 * 1024,
    max_attrs: 64,
};

/// Why a saved state cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PersistError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("{path}: checksum does not match: the file is damaged or was cut short")]
    Checksum { path: String },
    #[error("{path}: not an ActionPool state of format {FORMAT_VERSION}: {message}")]
    Format { path: String, message: String },
    #[error("{path}:{line}:{col}: {message}")]
    Invalid {
        path: String,
        line: u32,
        col: u32,
        message: String,
    },
}

/// A checksum that reads eight bytes at a step (FNV-1a's one byte per multiply took 1.5 ms of
/// the 3.7 ms a state of a thousand Actions took to write): each word is mixed in by a rotate,
/// an xor and a multiply by an odd constant, and the length last, so a cut-short file differs.
pub fn wordmix64(bytes: &[u8]) -> u64 {
    const K: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        let w = u64::from_le_bytes([w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]]);
        h = (h.rotate_left(5) ^ w).wrapping_mul(K);
    }
    let mut tail = [0u8; 8];
    tail[..words.remainder().len()].copy_from_slice(words.remainder());
    h = (h.rotate_left(5) ^ u64::from_le_bytes(tail)).wrapping_mul(K);
    h = (h.rotate_left(5) ^ bytes.len() as u64).wrapping_mul(K);
    h ^ (h >> 32)
}

fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Escapes an attribute value so it reads back exactly (line breaks and tabs included).
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c => out.push(c),
        }
    }
    out
}

fn num(x: f64) -> String {
    format!("{x}")
}

fn indent(xml: &str, by: &str) -> String {
    xml.lines().map(|l| format!("{by}{l}\n")).collect()
}

fn definition(doc: &Document) -> String {
    // Serialising our own validated model cannot fail; an empty element would fail the load loudly.
    tasks::write::to_xml(doc).unwrap_or_default()
}

fn params(out: &mut String, params: &[(String, String)], by: &str) {
    for (k, v) in params {
        let _ = writeln!(out, "{by}<Param name=\"{}\" value=\"{}\"/>", esc(k), esc(v));
    }
}

fn mode(m: RemoteMode) -> &'static str {
    m.as_str()
}

/// The pool's whole state as XML, with its checksum line.
/// The state as one file in the thesis's format (what a snapshot holds).
pub fn to_xml(pool: &ActionPool) -> String {
    let entries: BTreeMap<Key, String> = entries(pool).collect();
    materialize(&header(pool), &entries)
}

/// Where an element of the state file sits, and which one it is: the journal's key. Sections in
/// the file's order; within one, ids zero-padded so that they sort as numbers.
pub type Key = (u8, String);

/// A state as its root's start line and its elements by key.
pub type Elements = (String, BTreeMap<Key, String>);

pub mod section {
    pub const TASK: u8 = 1;
    pub const ACTION: u8 = 2;
    pub const STAT: u8 = 3;
    pub const SEEN: u8 = 4;
    pub const RUNNING: u8 = 5;
    pub const WANTED: u8 = 6;
    pub const OUTGOING: u8 = 7;
    pub const PAUSED_ORIGINS: u8 = 8;
    pub const ENDED: u8 = 9;
    /// The highest section number.
    pub const LAST: u8 = ENDED;
}

fn id_key(section: u8, id: u64) -> Key {
    // (Twenty digits, zero-padded: `format!("{id:020}")` without the formatting machinery, which
    // was a tenth of splitting a large state.)
    let mut digits = [b'0'; 20];
    let mut n = id;
    for d in digits.iter_mut().rev() {
        *d = b'0' + (n % 10) as u8;
        n /= 10;
    }
    (section, String::from_utf8_lossy(&digits).into_owned())
}

fn wanted_key(k: &(TaskId, ActionId, u64)) -> Key {
    (
        section::WANTED,
        format!("{:020}/{:020}/{:020}", k.0, k.1, k.2),
    )
}

/// The root element's start line: the pool's own attributes.
pub fn header(pool: &ActionPool) -> String {
    format!(
        "<ActionPool format=\"{FORMAT_VERSION}\" resource=\"{}\" nextTask=\"{}\" nextAction=\"{}\" nextRun=\"{}\" paused=\"{}\" robotPaused=\"{}\" tAve=\"{}\" tAveRuns=\"{}\" rng=\"{}\" selections=\"{}\" seenPushed=\"{}\" endedPushed=\"{}\">\n",
        esc(&pool.config.resource),
        pool.next_task,
        pool.next_action,
        pool.next_run,
        u8::from(pool.user_paused),
        u8::from(pool.robot_paused),
        num(pool.t_ave.mean),
        pool.t_ave.runs,
        pool.rng.state(),
        pool.selections,
        pool.seen_pushed,
        pool.ended_pushed,
    )
}

/// `header`, the elements in key order and the end, sealed with the checksum.
pub fn materialize(header: &str, entries: &BTreeMap<Key, String>) -> String {
    let mut out =
        String::with_capacity(header.len() + entries.values().map(String::len).sum::<usize>() + 64);
    out.push_str(header);
    for e in entries.values() {
        out.push_str(e);
    }
    out.push_str("</ActionPool>\n");
    seal(out)
}

/// Every element of the state, with its key.
pub fn entries(pool: &ActionPool) -> impl Iterator<Item = (Key, String)> + '_ {
    let tasks = pool
        .tasks
        .values()
        .map(|t| (id_key(section::TASK, t.id), task_xml(t)));
    let actions = pool.actions.values().map(|a| {
        (
            id_key(section::ACTION, a.id),
            action_xml(a, pool.tasks.get(&a.task)),
        )
    });
    let stats = (0..pool.stats.len()).filter_map(|k| stat_entry(pool, k));
    let seen = seen_entries(pool, 0);
    let running = running_entry(pool);
    let wanted = pool
        .wanted_els
        .iter()
        .map(|(k, w)| (wanted_key(k), wanted_xml(w)));
    let outbox = pool
        .outbox
        .iter()
        .map(|(id, m)| (id_key(section::OUTGOING, *id), outgoing_xml(*id, m)));
    let paused = paused_origins_entry(pool);
    let ended = ended_entries(pool, 0);
    tasks
        .chain(actions)
        .chain(stats)
        .chain(seen)
        .chain(running)
        .chain(wanted)
        .chain(outbox)
        .chain(paused)
        .chain(ended)
}

fn task_xml(t: &TaskState) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "  <PoolTask id=\"{}\" priority=\"{}\" focusRaised=\"{}\" set=\"{}\" paused=\"{}\" finishedSets=\"{}\" placeholder=\"{}\" failed=\"{}\">",
        t.id,
        num(t.priority),
        u8::from(t.focus_raised),
        t.set,
        u8::from(t.paused),
        u8::from(t.finished_sets),
        u8::from(t.placeholder),
        t.failed
    );
    if let Some((from_pool, from_task)) = &t.origin {
        // §5.7.2: the Task of another pool whose EL added it, whose pauses it follows.
        let _ = writeln!(
            out,
            "    <FollowsTask pool=\"{}\" task=\"{from_task}\"/>",
            esc(from_pool)
        );
    }
    params(&mut out, &t.params, "    ");
    for (name, id) in &t.targets {
        let _ = writeln!(out, "    <TargetId name=\"{}\" id=\"{id}\"/>", esc(name));
    }
    out.push_str(t.definitions_xml.get_or_init(|| {
        // Without its id, which is the element's: every Task of a file then reads the same.
        let def = Task {
            id: None,
            ..t.def.clone()
        };
        let mut d = indent(&definition(&Document::Task(def)), "    ");
        for (file, def) in t.actions.iter() {
            let _ = writeln!(d, "    <ActionFile filename=\"{}\">", esc(file));
            d.push_str(&indent(
                &definition(&Document::Action(def.clone())),
                "      ",
            ));
            d.push_str("    </ActionFile>\n");
        }
        d
    }));
    out.push_str("  </PoolTask>\n");
    out
}

/// Whether an Action's definition is its Task's file's, but for the ids the pool gave it.
fn as_in_task(a: &ActionState, task: Option<&TaskState>) -> bool {
    let Some(file_def) = task.and_then(|t| t.actions.get(&a.info.file)) else {
        return false;
    };
    let def = Action {
        id: file_def.id,
        task_id: file_def.task_id,
        ..(*a.def).clone()
    };
    def == *file_def
}

/// A `<PoolAction>`; its definition is left out (`definition="task"`) when it is its Task's
/// file's, which the `<PoolTask>` holds.
fn action_xml(a: &ActionState, task: Option<&TaskState>) -> String {
    let in_task = as_in_task(a, task);
    let mut out = String::new();
    let _ = write!(
        out,
        "  <PoolAction id=\"{}\" task=\"{}\" file=\"{}\" added=\"{}\" undone=\"{}\" remoteSent=\"{}\"",
        a.id,
        a.task,
        esc(&a.info.file),
        num(a.added_at),
        a.undone,
        u8::from(a.remote_sent)
    );
    if let Some(g) = a.group {
        let _ = write!(out, " group=\"{g}\"");
    }
    if let Some(p) = &a.paused {
        let _ = write!(out, " pausedBy=\"{}\"", esc(p));
    }
    if let Some(o) = a.info.event_object {
        let _ = write!(out, " eventObject=\"{o}\"");
    }
    if let Some(o) = a.target.object {
        let _ = write!(out, " targetObject=\"{o}\"");
    }
    if let Some(o) = &a.info.origin {
        let _ = write!(
            out,
            " originPool=\"{}\" originTask=\"{}\" originAction=\"{}\" originMode=\"{}\"",
            esc(&o.pool),
            o.task,
            o.action,
            mode(o.mode)
        );
    }
    if in_task {
        out.push_str(" definition=\"task\"");
    }
    out.push_str(">\n");
    params(&mut out, &a.info.params, "    ");
    if !in_task {
        out.push_str(a.info.definition_xml.get_or_init(|| {
            // Without the ids the element holds: every Action of a file then reads the same.
            let def = Action {
                id: None,
                task_id: None,
                ..(*a.def).clone()
            };
            indent(&definition(&Document::Action(def)), "    ")
        }));
    }
    out.push_str("  </PoolAction>\n");
    out
}

/// The statistics of kind `k`, keyed by its file (the same in every life of the pool).
fn stat_entry(pool: &ActionPool, k: usize) -> Option<(Key, String)> {
    let (file, s) = (pool.kind_names.get(k)?, pool.stats.get(k)?);
    Some((
        (section::STAT, file.clone()),
        format!(
            "  <Stat file=\"{}\" mean=\"{}\" variance=\"{}\" runs=\"{}\" chosen=\"{}\"/>\n",
            esc(file),
            num(s.time.mean),
            num(s.time.variance),
            s.time.runs,
            s.chosen
        ),
    ))
}

/// The remembered commands numbered `from` and later (each numbered when remembered).
fn seen_entries(pool: &ActionPool, from: u64) -> impl Iterator<Item = (Key, String)> + '_ {
    let first = pool.seen_pushed - pool.seen.len() as u64;
    pool.seen
        .iter()
        .zip(first..)
        .skip(usize::try_from(from.saturating_sub(first)).unwrap_or(usize::MAX))
        .map(|(m, n)| {
            (
                id_key(section::SEEN, n),
                format!(
                    "  <Seen n=\"{n}\" sender=\"{}\" id=\"{}\"/>\n",
                    esc(&m.sender),
                    m.id
                ),
            )
        })
}

fn running_entry(pool: &ActionPool) -> Option<(Key, String)> {
    let r = pool.running.as_ref()?;
    Some((
        (section::RUNNING, String::new()),
        format!(
            "  <Running action=\"{}\" stage=\"{}\"/>\n",
            r.action,
            r.stage.as_str()
        ),
    ))
}

fn wanted_xml(w: &WantedEl) -> String {
    let mut out = String::new();
    let _ = write!(
        out,
        "  <WantedEL task=\"{}\" action=\"{}\" el=\"{}\"",
        w.task, w.action, w.el_id
    );
    if let Some(o) = w.object {
        let _ = write!(out, " object=\"{o}\"");
    }
    match &w.source {
        ElSource::File(f) => {
            let _ = writeln!(out, " file=\"{}\"/>", esc(f));
        }
        ElSource::Inline(def) => {
            out.push_str(">\n");
            out.push_str(&indent(&definition(&Document::El(def.clone())), "    "));
            out.push_str("  </WantedEL>\n");
        }
    }
    out
}

fn outgoing_xml(id: u64, m: &Outgoing) -> String {
    let mut out = String::new();
    let (kind, origin) = match m {
        Outgoing::AddRemote { origin, .. } => ("addRemote", origin),
        Outgoing::RemoveRemote { origin, .. } => ("removeRemote", origin),
        Outgoing::Notice { origin, .. } => ("notice", origin),
        Outgoing::TaskNotice { pool, task, notice } => {
            let _ = writeln!(
                out,
                "  <Outgoing id=\"{id}\" kind=\"taskNotice\" to=\"{}\" task=\"{task}\" notice=\"{}\"/>",
                esc(pool),
                notice.as_str()
            );
            return out;
        }
    };
    let _ = write!(
        out,
        "  <Outgoing id=\"{id}\" kind=\"{kind}\" to=\"{}\" originPool=\"{}\" originTask=\"{}\" originAction=\"{}\" originMode=\"{}\"",
        esc(m.pool()),
        esc(&origin.pool),
        origin.task,
        origin.action,
        mode(origin.mode)
    );
    match m {
        Outgoing::AddRemote {
            file,
            params: p,
            event_object,
            ..
        } => {
            let _ = write!(out, " file=\"{}\"", esc(file));
            if let Some(o) = event_object {
                let _ = write!(out, " eventObject=\"{o}\"");
            }
            out.push_str(">\n");
            params(&mut out, p, "    ");
            out.push_str("  </Outgoing>\n");
        }
        Outgoing::RemoveRemote { .. } => out.push_str("/>\n"),
        Outgoing::Notice { notice, .. } => {
            let _ = writeln!(out, " notice=\"{}\"/>", notice.as_str());
        }
        Outgoing::TaskNotice { .. } => {}
    }
    out
}

/// The paused Tasks of other pools, all in one element of the journal (they are few).
fn paused_origins_entry(pool: &ActionPool) -> Option<(Key, String)> {
    if pool.paused_origins.is_empty() {
        return None;
    }
    let mut out = String::new();
    for (pool_name, task) in &pool.paused_origins {
        let _ = writeln!(
            out,
            "  <PausedOrigin pool=\"{}\" task=\"{task}\"/>",
            esc(pool_name)
        );
    }
    Some(((section::PAUSED_ORIGINS, String::new()), out))
}

/// The ended Tasks numbered `from` and later.
fn ended_entries(pool: &ActionPool, from: u64) -> impl Iterator<Item = (Key, String)> + '_ {
    let first = pool.ended_pushed - pool.ended.len() as u64;
    pool.ended
        .iter()
        .zip(first..)
        .skip(usize::try_from(from.saturating_sub(first)).unwrap_or(usize::MAX))
        .map(|((task, outcome), n)| {
            let (o, failed) = match outcome {
                TaskOutcome::Completed { failed } => ("completed", *failed),
                TaskOutcome::Removed => ("removed", 0),
            };
            (
                id_key(section::ENDED, n),
                format!(
                    "  <Ended n=\"{n}\" task=\"{task}\" outcome=\"{o}\" failed=\"{failed}\"/>\n"
                ),
            )
        })
}

/// What changed in the state since the journal last looked: one record of the journal.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Changes {
    /// The root's start line (written every time: it is short, and most changes touch it).
    pub header: String,
    /// Elements added or changed, with their text.
    pub upserts: Vec<(Key, String)>,
    /// Elements gone.
    pub removals: Vec<Key>,
}

impl Changes {
    /// Applies the changes to a state held as its elements.
    pub fn apply(&self, header: &mut String, entries: &mut BTreeMap<Key, String>) {
        header.clone_from(&self.header);
        for k in &self.removals {
            entries.remove(k);
        }
        for (k, v) in &self.upserts {
            entries.insert(k.clone(), v.clone());
        }
    }

    /// The changes from the state `entries` to `pool`'s, by comparing every element: what a
    /// new life of the process starts its journal with (a load may undo the running Action).
    pub fn between(entries: &BTreeMap<Key, String>, pool: &ActionPool) -> Self {
        let mut now: BTreeMap<Key, String> = entries_of(pool);
        let removals = entries
            .keys()
            .filter(|k| !now.contains_key(*k))
            .cloned()
            .collect();
        now.retain(|k, v| entries.get(k) != Some(v));
        Self {
            header: header(pool),
            upserts: now.into_iter().collect(),
            removals,
        }
    }
}

fn entries_of(pool: &ActionPool) -> BTreeMap<Key, String> {
    entries(pool).collect()
}

/// What the journal wrote last of the parts kept by number (remembered commands, ended Tasks).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Journaled {
    /// The first and one past the last number of the remembered commands written.
    seen: (u64, u64),
    ended: (u64, u64),
}

impl Journaled {
    /// What `pool` holds now (a state just loaded, whose elements the journal has).
    pub fn of(pool: &ActionPool) -> Self {
        Self {
            seen: (pool.seen_pushed - pool.seen.len() as u64, pool.seen_pushed),
            ended: (
                pool.ended_pushed - pool.ended.len() as u64,
                pool.ended_pushed,
            ),
        }
    }
}

/// The changes since the last call, forgetting them in the pool: what the pool touched, as whole
/// elements, plus the root's attributes, the running Action, and the numbered lists' new ends.
pub fn changes(pool: &mut ActionPool, journaled: &mut Journaled) -> Changes {
    let mut c = Changes {
        header: header(pool),
        ..Default::default()
    };
    for id in pool.tasks.take_touched() {
        match pool.tasks.get(&id) {
            Some(t) => c.upserts.push((id_key(section::TASK, id), task_xml(t))),
            None => c.removals.push(id_key(section::TASK, id)),
        }
    }
    for id in pool.actions.take_touched() {
        match pool.actions.get(&id) {
            Some(a) => c.upserts.push((
                id_key(section::ACTION, id),
                action_xml(a, pool.tasks.get(&a.task)),
            )),
            None => c.removals.push(id_key(section::ACTION, id)),
        }
    }
    for k in std::mem::take(&mut pool.stats_changed) {
        c.upserts.extend(stat_entry(pool, k));
    }
    let now = Journaled::of(pool);
    let (old, new) = (journaled.seen, now.seen);
    c.removals
        .extend((old.0..old.1.min(new.0)).map(|n| id_key(section::SEEN, n)));
    c.upserts.extend(seen_entries(pool, old.1.max(new.0)));
    match running_entry(pool) {
        Some(e) => c.upserts.push(e),
        None => c.removals.push((section::RUNNING, String::new())),
    }
    for k in pool.wanted_els.take_touched() {
        match pool.wanted_els.get(&k) {
            Some(w) => c.upserts.push((wanted_key(&k), wanted_xml(w))),
            None => c.removals.push(wanted_key(&k)),
        }
    }
    for id in pool.outbox.take_touched() {
        match pool.outbox.get(&id) {
            Some(m) => c
                .upserts
                .push((id_key(section::OUTGOING, id), outgoing_xml(id, m))),
            None => c.removals.push(id_key(section::OUTGOING, id)),
        }
    }
    if std::mem::take(&mut pool.paused_origins_changed) {
        match paused_origins_entry(pool) {
            Some(e) => c.upserts.push(e),
            None => c.removals.push((section::PAUSED_ORIGINS, String::new())),
        }
    }
    let (old, new) = (journaled.ended, now.ended);
    c.removals
        .extend((old.0..old.1.min(new.0)).map(|n| id_key(section::ENDED, n)));
    c.upserts.extend(ended_entries(pool, old.1.max(new.0)));
    *journaled = now;
    c
}

/// Forgets what the pool touched: its state is what the journal already has.
pub fn forget_changes(pool: &mut ActionPool) {
    pool.tasks.clear_touched();
    pool.actions.clear_touched();
    pool.wanted_els.clear_touched();
    pool.outbox.clear_touched();
    pool.stats_changed.clear();
    pool.paused_origins_changed = false;
}

/// The elements of a state file we wrote, by key, with its root's start line: each element
/// starts on a line indented by exactly two spaces (what they hold is indented further, and
/// attribute values hold no line breaks).
pub fn split(text: &str, path: &Path) -> Result<Elements, PersistError> {
    let p = path.display().to_string();
    let body = verify_checksum(text).ok_or_else(|| PersistError::Checksum { path: p.clone() })?;
    let format = |message: String| PersistError::Format {
        path: p.clone(),
        message,
    };
    let header = body
        .split_inclusive('\n')
        .next()
        .filter(|l| l.starts_with("<ActionPool "))
        .ok_or_else(|| format("does not start with <ActionPool".into()))?
        .to_string();
    let entries = match split_elements(body, header.len()) {
        Some(entries) => entries,
        None => split_lines(body, header.len()).map_err(format)?,
    };
    Ok((header, entries))
}

/// The elements after the root's start line (`header_len` bytes), line by line: what
/// [`split_elements`] finds faster, and where it finds nothing, what is wrong.
fn split_lines(body: &str, header_len: usize) -> Result<BTreeMap<Key, String>, String> {
    let mut entries = BTreeMap::new();
    // The element being read: its key and where its text starts.
    let mut current: Option<(Key, usize)> = None;
    let mut ordinal = [0u64; section::LAST as usize + 1];
    let mut at = header_len;
    for (i, line) in body[header_len..].split_inclusive('\n').enumerate() {
        let starts = line.starts_with("  <") && !line.starts_with("  </");
        let ends_root = line.starts_with("</ActionPool>");
        if (starts || ends_root)
            && let Some((k, from)) = current.take()
        {
            entries.insert(k, body[from..at].to_string());
        }
        if ends_root {
            return Ok(entries);
        }
        if starts {
            let key = line_key(line, &mut ordinal)
                .ok_or_else(|| format!("line {}: not an element of the state", i + 2))?;
            current = Some((key, at));
        } else if current.is_none() {
            return Err(format!("line {}: outside any element", i + 2));
        }
        at += line.len();
    }
    Err("no </ActionPool>".into())
}

/// The elements of a state as [`split`] finds them line by line, found by searching for the lines
/// that start one (a tenth of the time on a large state); `None` for anything but a state as we
/// write it, which [`split`] then reads line by line to say what is wrong.
fn split_elements(body: &str, header_len: usize) -> Option<BTreeMap<Key, String>> {
    const END: &str = "</ActionPool>\n";
    if !body.ends_with(END) || body.len() < header_len + END.len() {
        return None;
    }
    let limit = body.len() - END.len();
    let bytes = &body.as_bytes()[header_len..limit];
    if bytes.is_empty() {
        return Some(BTreeMap::new());
    }
    // Every line until the root's end belongs to an element, the first one starting at once.
    if memchr::memmem::find(bytes, b"\n</ActionPool>").is_some()
        || !bytes.starts_with(b"  <")
        || bytes.starts_with(b"  </")
    {
        return None;
    }
    let mut starts = vec![0];
    starts.extend(
        memchr::memmem::find_iter(bytes, b"\n  <")
            .map(|p| p + 1)
            .filter(|&q| bytes.get(q + 3) != Some(&b'/')),
    );
    let mut ordinal = [0u64; section::LAST as usize + 1];
    let mut entries = Vec::with_capacity(starts.len());
    for (i, &from) in starts.iter().enumerate() {
        let to = starts.get(i + 1).copied().unwrap_or(bytes.len());
        let text = &body[header_len + from..header_len + to];
        let line = &text[..text.find('\n').map_or(text.len(), |n| n + 1)];
        entries.push((line_key(line, &mut ordinal)?, text.to_string()));
    }
    // In the file's order, which is the keys' order as we write them: the map is built from the
    // sorted list at once (a key twice keeps its last element, as an insertion would).
    Some(entries.into_iter().collect())
}

/// An attribute's value on an element's start line, unescaped only as far as a key needs.
fn line_attr<'l>(line: &'l str, name: &str) -> Option<&'l str> {
    // At each `="`: whether the word before it is `name` (a value holds no `"`, so every `="`
    // outside one ends an attribute's name).
    let mut from = 0;
    while let Some(i) = line[from..].find('=') {
        let eq = from + i;
        let rest = line[eq + 1..].strip_prefix('"')?;
        let len = rest.find('"')?;
        if line[..eq].ends_with(name) && line[..eq - name.len()].ends_with(' ') {
            return Some(&rest[..len]);
        }
        from = eq + 2 + len + 1;
    }
    None
}

fn line_key(line: &str, ordinal: &mut [u64]) -> Option<Key> {
    let name_end = line[3..].find([' ', '>', '/']).map(|i| i + 3)?;
    let name = &line[3..name_end];
    let num = |attr: &str| line_attr(line, attr)?.parse::<u64>().ok();
    let mut numbered = |section: u8| -> Option<Key> {
        // Written before elements were numbered: by their place in the file.
        let n = match num("n") {
            Some(n) => n,
            None => ordinal[section as usize],
        };
        ordinal[section as usize] = n + 1;
        Some(id_key(section, n))
    };
    Some(match name {
        "PoolTask" => id_key(section::TASK, num("id")?),
        "PoolAction" => id_key(section::ACTION, num("id")?),
        "Stat" => (section::STAT, unescape(line_attr(line, "file")?)),
        "Seen" => numbered(section::SEEN)?,
        "Running" => (section::RUNNING, String::new()),
        "WantedEL" => wanted_key(&(num("task")?, num("action")?, num("el")?)),
        "Outgoing" => id_key(section::OUTGOING, num("id")?),
        "PausedOrigin" => (section::PAUSED_ORIGINS, String::new()),
        "Ended" => numbered(section::ENDED)?,
        _ => return None,
    })
}

/// Undoes [`esc`].
fn unescape(s: &str) -> String {
    if !s.contains('&') {
        return s.to_string();
    }
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&#10;", "\n")
        .replace("&#13;", "\r")
        .replace("&#9;", "\t")
        .replace("&amp;", "&")
}

/// `body` with the checksum line [`from_xml`] verifies (what [`to_xml`] ends with).
pub fn seal(mut body: String) -> String {
    let sum = wordmix64(body.as_bytes());
    let _ = writeln!(body, "{CHECKSUM_PREFIX}{sum:016x}{CHECKSUM_SUFFIX}");
    body
}

/// A pool being read, element by element.
struct Loading {
    pool: ActionPool,
    seen: Vec<CommandMeta>,
    running: Option<u64>,
}

/// What a `<PoolTask>`'s children hold, with their text when read from one element's text.
struct TaskBody {
    def: Task,
    actions: std::sync::Arc<BTreeMap<String, Action>>,
    params: Vec<(String, String)>,
    targets: BTreeMap<String, u64>,
    origin: Option<(String, TaskId)>,
    xml: Option<std::sync::Arc<str>>,
}

/// What a `<PoolAction>`'s children hold.
/// The definitions of Task files read so far, one for every Action made from the same file of the
/// same (shared) set of files: by that set's address, then the file's name.
type TaskFiles =
    std::collections::HashMap<usize, std::collections::HashMap<String, std::sync::Arc<Action>>>;

struct ActionBody {
    /// `None`: its Task's file's.
    def: Option<std::sync::Arc<Action>>,
    params: Vec<(String, String)>,
    xml: Option<std::sync::Arc<str>>,
}

/// A state held as elements ([`split`], the journal's records applied) as a pool. The children of
/// Tasks and Actions are read once per distinct text: a thousand Tasks of one file are one
/// definition read, and their Actions share its text. Any element it cannot read sends the whole
/// state through [`from_xml`] instead, whose error names the line and column.
pub fn from_elements(
    header: &str,
    entries: &BTreeMap<Key, String>,
    path: &Path,
    config: PoolConfig,
    registry: &Registry,
) -> Result<ActionPool, PersistError> {
    let reader = Reader { path, registry };
    match reader.pool_of_elements(header, entries, config.clone()) {
        Some(pool) => Ok(pool),
        None => from_xml(&materialize(header, entries), path, config, registry),
    }
}

/// What the readers below read of an element: its name, its attributes and where it is.
trait Attrs {
    fn tag(&self) -> &str;
    fn value(&self, name: &str) -> Option<&str>;
    fn pos(&self) -> tasks::diag::Pos;
}

impl Attrs for Element {
    fn tag(&self) -> &str {
        &self.name
    }
    fn value(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|a| a.name == name)
            .map(|a| a.value.as_str())
    }
    fn pos(&self) -> tasks::diag::Pos {
        self.pos
    }
}

/// An element's start line as we write it, its attributes borrowed from the line (a value copied
/// only where it holds an escape): the ten thousand Actions' lines of a large state are read
/// without an allocation per attribute.
struct StartLine<'l> {
    name: &'l str,
    attrs: Vec<(&'l str, std::borrow::Cow<'l, str>)>,
}

impl<'l> StartLine<'l> {
    /// `<Name a="v" …>` or `<Name a="v" …/>` (values escaped by [`esc`]); `None` for anything else.
    fn parse(line: &'l str) -> Option<Self> {
        let line = line.trim();
        let inner = line.strip_prefix('<')?.strip_suffix('>')?;
        let inner = inner.strip_suffix('/').unwrap_or(inner);
        let (name, mut rest) = inner.split_once(' ').unwrap_or((inner, ""));
        if name.is_empty() || !name.bytes().all(|b| b.is_ascii_alphanumeric()) {
            return None;
        }
        let mut attrs = Vec::with_capacity(12);
        loop {
            rest = rest.trim_start();
            if rest.is_empty() {
                break;
            }
            let eq = rest.find('=')?;
            let (attr, after) = (&rest[..eq], rest[eq + 1..].strip_prefix('"')?);
            let end = after.find('"')?;
            if attr.is_empty() || !attr.bytes().all(|b| b.is_ascii_alphanumeric()) {
                return None;
            }
            let value = &after[..end];
            attrs.push((
                attr,
                match value.contains('&') {
                    true => std::borrow::Cow::Owned(unescape(value)),
                    false => std::borrow::Cow::Borrowed(value),
                },
            ));
            rest = &after[end + 1..];
        }
        Some(Self { name, attrs })
    }
}

impl Attrs for StartLine<'_> {
    fn tag(&self) -> &str {
        self.name
    }
    fn value(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| v.as_ref())
    }
    /// (Not known: a problem found here sends the whole state to the full reader, which says
    /// where.)
    fn pos(&self) -> tasks::diag::Pos {
        tasks::diag::Pos::default()
    }
}

/// An element's start line as we write it (`<Name a="v" …>`, values escaped by [`esc`]) as an
/// element without children; `None` for anything else.
fn start_element(line: &str) -> Option<Element> {
    let line = StartLine::parse(line)?;
    Some(Element {
        name: line.name.to_string(),
        attrs: line
            .attrs
            .into_iter()
            .map(|(name, value)| tasks::xml::Attr {
                name: name.to_string(),
                value: value.into_owned(),
                pos: Default::default(),
            })
            .collect(),
        ..Default::default()
    })
}

/// What `make` reads of the children text `body`, read once for every element with the same
/// children (by their checksum, then the text itself).
fn once<'t, B>(
    seen: &mut std::collections::HashMap<u64, Vec<(&'t str, std::rc::Rc<B>)>>,
    body: &'t str,
    make: impl FnOnce() -> Option<B>,
) -> Option<std::rc::Rc<B>> {
    let bucket = seen.entry(wordmix64(body.as_bytes())).or_default();
    if let Some((_, b)) = bucket.iter().find(|(b, _)| *b == body) {
        return Some(b.clone());
    }
    let b = std::rc::Rc::new(make()?);
    bucket.push((body, b.clone()));
    Some(b)
}

/// The part of an element's text from its child that starts with `marker` to before its end line.
fn definition_text(text: &str, marker: &str) -> Option<std::sync::Arc<str>> {
    let start = text.find(marker)? + 1;
    let end = text[..text.len().saturating_sub(1)].rfind('\n')? + 1;
    (start <= end).then(|| text[start..end].into())
}

impl Reader<'_> {
    fn pool_of_elements(
        &self,
        header: &str,
        entries: &BTreeMap<Key, String>,
        config: PoolConfig,
    ) -> Option<ActionPool> {
        use std::collections::HashMap;
        use std::rc::Rc;
        let root = start_element(header)?;
        let mut l = self.begin(&root, config).ok()?;
        let mut tasks: HashMap<u64, Vec<(&str, Rc<TaskBody>)>> = HashMap::new();
        let mut actions: HashMap<u64, Vec<(&str, Rc<ActionBody>)>> = HashMap::new();
        let mut actions_read = Vec::new();
        let mut task_files = TaskFiles::new();
        for ((section, _), text) in entries {
            let (first, body) = text.split_once('\n')?;
            match *section {
                section::TASK => {
                    let start = StartLine::parse(first)?;
                    let b = once(&mut tasks, body, || {
                        let el = tasks::xml::parse(text.as_bytes(), &STATE_LIMITS).ok()?;
                        let mut b = self.task_body(&el).ok()?;
                        b.xml = definition_text(text, "\n    <Task ");
                        Some(b)
                    })?;
                    let t = self.task_with(&start, &b).ok()?;
                    l.pool.tasks.insert(t.id, t);
                }
                section::ACTION => {
                    let start = StartLine::parse(first)?;
                    let b = once(&mut actions, body, || {
                        let el = tasks::xml::parse(text.as_bytes(), &STATE_LIMITS).ok()?;
                        let mut b = self.action_body(&el).ok()?;
                        b.xml = definition_text(text, "\n    <Action ");
                        Some(b)
                    })?;
                    let a = self
                        .action_with(&start, &b, &l.pool.tasks, &mut task_files)
                        .ok()?;
                    actions_read.push((a.id, a));
                }
                _ => {
                    // One line (a remembered command, an ended Task …): its start line is all.
                    let el = match body.is_empty() {
                        true => start_element(first)?,
                        false => tasks::xml::parse(text.as_bytes(), &STATE_LIMITS).ok()?,
                    };
                    self.take(&mut l, &el).ok()?;
                }
            }
        }
        l.pool.actions.load(actions_read);
        self.end(l, &root).ok()
    }
}

/// Reads a state written by [`to_xml`]. `registry` validates the embedded definitions.
pub fn from_xml(
    text: &str,
    path: &Path,
    config: PoolConfig,
    registry: &Registry,
) -> Result<ActionPool, PersistError> {
    let p = path.display().to_string();
    let body = verify_checksum(text).ok_or_else(|| PersistError::Checksum { path: p.clone() })?;
    let root = tasks::xml::parse(body.as_bytes(), &STATE_LIMITS).map_err(|e| {
        let pos = e.pos();
        PersistError::Invalid {
            path: p.clone(),
            line: pos.line,
            col: pos.col,
            message: e.to_string(),
        }
    })?;
    Reader { path, registry }.pool(&root, config)
}

/// The body before the checksum line, when the checksum matches.
fn verify_checksum(text: &str) -> Option<&str> {
    let trimmed = text.strip_suffix('\n')?;
    let start = trimmed.rfind('\n').map_or(0, |i| i + 1);
    let line = &trimmed[start..];
    let (hex, sum): (&str, fn(&[u8]) -> u64) = match line.strip_prefix(CHECKSUM_PREFIX) {
        Some(rest) => (rest, wordmix64),
        None => (line.strip_prefix(OLD_CHECKSUM_PREFIX)?, fnv1a64),
    };
    let want = u64::from_str_radix(hex.strip_suffix(CHECKSUM_SUFFIX)?, 16).ok()?;
    let body = &text[..start];
    (sum(body.as_bytes()) == want).then_some(body)
}

struct Reader<'a> {
    path: &'a Path,
    registry: &'a Registry,
}

impl Reader<'_> {
    fn invalid(&self, el: &(impl Attrs + ?Sized), message: impl Into<String>) -> PersistError {
        let pos = el.pos();
        PersistError::Invalid {
            path: self.path.display().to_string(),
            line: pos.line,
            col: pos.col,
            message: message.into(),
        }
    }

    fn attr<'e>(&self, el: &'e (impl Attrs + ?Sized), name: &str) -> Result<&'e str, PersistError> {
        el.value(name)
            .ok_or_else(|| self.invalid(el, format!("<{}> lacks `{name}`", el.tag())))
    }

    fn opt<'e>(&self, el: &'e (impl Attrs + ?Sized), name: &str) -> Option<&'e str> {
        el.value(name)
    }

    fn parse<T: std::str::FromStr>(
        &self,
        el: &(impl Attrs + ?Sized),
        name: &str,
    ) -> Result<T, PersistError> {
        let v = self.attr(el, name)?;
        v.parse()
            .map_err(|_| self.invalid(el, format!("`{name}` = `{v}` is not a valid value")))
    }

    fn flag(&self, el: &(impl Attrs + ?Sized), name: &str) -> Result<bool, PersistError> {
        Ok(self.parse::<u8>(el, name)? != 0)
    }

    fn definition(&self, el: &Element) -> Result<Document, PersistError> {
        let mut loader =
            Loader::new(Library::default(), self.registry).without_following_references();
        let doc = loader.load_element(self.path, el);
        match doc {
            Some(doc) if loader.diagnostics().is_empty() => Ok(doc),
            _ => Err(self.invalid(
                el,
                format!(
                    "invalid saved definition: {}",
                    loader.diagnostics().to_string().trim()
                ),
            )),
        }
    }

    fn action_def(&self, el: &Element) -> Result<Action, PersistError> {
        let child = el
            .children
            .iter()
            .find(|c| c.name == "Action")
            .ok_or_else(|| self.invalid(el, format!("<{}> holds no <Action>", el.name)))?;
        match self.definition(child)? {
            Document::Action(a) => Ok(a),
            _ => Err(self.invalid(child, "not an Action")),
        }
    }

    fn params(&self, el: &Element) -> Result<Vec<(String, String)>, PersistError> {
        el.children
            .iter()
            .filter(|c| c.name == "Param")
            .map(|c| {
                Ok((
                    self.attr(c, "name")?.to_string(),
                    self.attr(c, "value")?.to_string(),
                ))
            })
            .collect()
    }

    fn pool(&self, root: &Element, config: PoolConfig) -> Result<ActionPool, PersistError> {
        let mut l = self.begin(root, config)?;
        for el in &root.children {
            self.take(&mut l, el)?;
        }
        self.end(l, root)
    }

    /// The pool of a state's root element, before its children.
    fn begin(&self, root: &Element, config: PoolConfig) -> Result<Loading, PersistError> {
        if root.name != "ActionPool" {
            return Err(PersistError::Format {
                path: self.path.display().to_string(),
                message: format!("root is <{}>", root.name),
            });
        }
        let format: u32 = self.parse(root, "format")?;
        if !(1..=FORMAT_VERSION).contains(&format) {
            return Err(PersistError::Format {
                path: self.path.display().to_string(),
                message: format!("format {format}"),
            });
        }
        let resource = self.attr(root, "resource")?;
        if resource != config.resource {
            return Err(self.invalid(
                root,
                format!("saved by the `{resource}` pool, not `{}`", config.resource),
            ));
        }
        let mut pool = ActionPool::new(config);
        pool.next_task = self.parse(root, "nextTask")?;
        pool.next_action = self.parse(root, "nextAction")?;
        pool.next_run = self.parse(root, "nextRun")?;
        pool.user_paused = self.flag(root, "paused")?;
        pool.robot_paused = self.flag(root, "robotPaused")?;
        pool.t_ave = Estimate {
            mean: self.parse(root, "tAve")?,
            variance: 0.0,
            runs: self.parse(root, "tAveRuns")?,
        };
        pool.rng = crate::select::Rng::new(self.parse(root, "rng")?);
        pool.selections = self.parse(root, "selections")?;
        Ok(Loading {
            pool,
            seen: Vec::new(),
            running: None,
        })
    }

    /// One element of the state.
    fn take(&self, l: &mut Loading, el: &Element) -> Result<(), PersistError> {
        let pool = &mut l.pool;
        match el.name.as_str() {
            "PoolTask" => {
                let t = self.task(el)?;
                pool.tasks.insert(t.id, t);
            }
            "PoolAction" => {
                let a = self.action(el, &pool.tasks)?;
                pool.actions.insert(a.id, a);
            }
            "Stat" => {
                pool.push_kind(
                    self.attr(el, "file")?.to_string(),
                    KindStats {
                        time: Estimate {
                            mean: self.parse(el, "mean")?,
                            variance: self.parse(el, "variance")?,
                            runs: self.parse(el, "runs")?,
                        },
                        chosen: self.parse(el, "chosen")?,
                    },
                );
            }
            "Seen" => l.seen.push(CommandMeta {
                sender: self.attr(el, "sender")?.to_string(),
                id: self.parse(el, "id")?,
            }),
            "Running" => l.running = Some(self.parse::<u64>(el, "action")?),
            "WantedEL" => {
                let w = self.wanted(el)?;
                pool.wanted_els.insert((w.task, w.action, w.el_id), w);
            }
            "Outgoing" => {
                let id = self.parse(el, "id")?;
                let m = self.outgoing(el)?;
                pool.outbox.insert(id, m);
            }
            "PausedOrigin" => {
                pool.paused_origins
                    .insert((self.attr(el, "pool")?.to_string(), self.parse(el, "task")?));
            }
            "Ended" => {
                let task = self.parse(el, "task")?;
                let outcome = match self.attr(el, "outcome")? {
                    "completed" => TaskOutcome::Completed {
                        failed: self.parse(el, "failed")?,
                    },
                    "removed" => TaskOutcome::Removed,
                    other => {
                        return Err(self.invalid(el, format!("unknown outcome `{other}`")));
                    }
                };
                pool.restore_ended(task, outcome);
            }
            other => return Err(self.invalid(el, format!("unknown element <{other}>"))),
        }
        Ok(())
    }

    /// The pool once every element is in: checked, its caches made, the running Action undone.
    fn end(&self, l: Loading, root: &Element) -> Result<ActionPool, PersistError> {
        let Loading {
            mut pool,
            seen,
            running,
        } = l;
        for a in pool.actions.values() {
            if !pool.tasks.contains_key(&a.task) {
                return Err(PersistError::Format {
                    path: self.path.display().to_string(),
                    message: format!("Action {} belongs to no saved Task {}", a.id, a.task),
                });
            }
        }
        pool.rebuild_caches();
        pool.restore_seen(seen);
        // The numbering of remembered commands and ended Tasks goes on (files before it: from
        // what they hold).
        if let Some(n) = self.opt(root, "seenPushed") {
            let n: u64 = n
                .parse()
                .map_err(|_| self.invalid(root, "seenPushed is not a number"))?;
            pool.seen_pushed = n.max(pool.seen.len() as u64);
        }
        if let Some(n) = self.opt(root, "endedPushed") {
            let n: u64 = n
                .parse()
                .map_err(|_| self.invalid(root, "endedPushed is not a number"))?;
            pool.ended_pushed = n.max(pool.ended.len() as u64);
        }
        forget_changes(&mut pool);
        pool.sync_rows();
        if let Some(id) = running
            && let Some(a) = pool.actions.get_mut(&id)
        {
            // §5.1.1: found running after a restart, its outcome is unknown: undone.
            a.undone += 1;
        }
        pool.resume_after_restart();
        Ok(pool)
    }

    fn origin(&self, el: &Element) -> Result<Origin, PersistError> {
        Ok(Origin {
            pool: self.attr(el, "originPool")?.to_string(),
            task: self.parse(el, "originTask")?,
            action: self.parse(el, "originAction")?,
            mode: RemoteMode::parse(self.attr(el, "originMode")?)
                .ok_or_else(|| self.invalid(el, "unknown originMode"))?,
        })
    }

    fn wanted(&self, el: &Element) -> Result<WantedEl, PersistError> {
        let source = match self.opt(el, "file") {
            Some(f) => ElSource::File(f.to_string()),
            None => {
                let child = el
                    .children
                    .first()
                    .ok_or_else(|| self.invalid(el, "<WantedEL> has neither `file` nor an EL"))?;
                match self.definition(child)? {
                    Document::El(def) => ElSource::Inline(def),
                    _ => return Err(self.invalid(child, "not an EL")),
                }
            }
        };
        Ok(WantedEl {
            task: self.parse(el, "task")?,
            action: self.parse(el, "action")?,
            el_id: self.parse(el, "el")?,
            source,
            object: match self.opt(el, "object") {
                None => None,
                Some(_) => Some(self.parse(el, "object")?),
            },
        })
    }

    fn outgoing(&self, el: &Element) -> Result<Outgoing, PersistError> {
        let to = self.attr(el, "to")?.to_string();
        if self.attr(el, "kind")? == "taskNotice" {
            return Ok(Outgoing::TaskNotice {
                pool: to,
                task: self.parse(el, "task")?,
                notice: TaskNotice::parse(self.attr(el, "notice")?)
                    .ok_or_else(|| self.invalid(el, "unknown notice"))?,
            });
        }
        let origin = self.origin(el)?;
        Ok(match self.attr(el, "kind")? {
            "addRemote" => Outgoing::AddRemote {
                pool: to,
                file: self.attr(el, "file")?.to_string(),
                origin,
                params: self.params(el)?,
                event_object: match self.opt(el, "eventObject") {
                    None => None,
                    Some(_) => Some(self.parse(el, "eventObject")?),
                },
            },
            "removeRemote" => Outgoing::RemoveRemote { pool: to, origin },
            "notice" => Outgoing::Notice {
                origin,
                notice: RemoteNotice::parse(self.attr(el, "notice")?)
                    .ok_or_else(|| self.invalid(el, "unknown notice"))?,
            },
            other => return Err(self.invalid(el, format!("unknown kind `{other}`"))),
        })
    }

    /// What a `<PoolTask>`'s children hold (the same for every Task whose children are the same
    /// text, which is read once).
    fn task_body(&self, el: &Element) -> Result<TaskBody, PersistError> {
        let def_el = el
            .children
            .iter()
            .find(|c| c.name == "Task")
            .ok_or_else(|| self.invalid(el, "<PoolTask> holds no <Task>"))?;
        let Document::Task(def) = self.definition(def_el)? else {
            return Err(self.invalid(def_el, "not a Task"));
        };
        let mut actions = BTreeMap::new();
        for f in el.children.iter().filter(|c| c.name == "ActionFile") {
            actions.insert(self.attr(f, "filename")?.to_string(), self.action_def(f)?);
        }
        let mut targets = BTreeMap::new();
        for t in el.children.iter().filter(|c| c.name == "TargetId") {
            targets.insert(self.attr(t, "name")?.to_string(), self.parse(t, "id")?);
        }
        Ok(TaskBody {
            def,
            actions: actions.into(),
            params: self.params(el)?,
            targets,
            origin: match el.children.iter().find(|c| c.name == "FollowsTask") {
                None => None,
                Some(f) => Some((self.attr(f, "pool")?.to_string(), self.parse(f, "task")?)),
            },
            xml: None,
        })
    }

    fn task(&self, el: &Element) -> Result<TaskState, PersistError> {
        self.task_with(el, &self.task_body(el)?)
    }

    /// The Task of a `<PoolTask>` whose children `body` holds.
    fn task_with(
        &self,
        el: &(impl Attrs + ?Sized),
        body: &TaskBody,
    ) -> Result<TaskState, PersistError> {
        let id = self.parse(el, "id")?;
        let mut def = body.def.clone();
        // Written without its id since it is the element's (before: with it).
        def.id.get_or_insert(id);
        Ok(TaskState {
            id,
            def,
            actions: body.actions.clone(),
            priority: self.parse(el, "priority")?,
            focus_raised: self.flag(el, "focusRaised")?,
            set: self.parse(el, "set")?,
            paused: self.flag(el, "paused")?,
            finished_sets: self.flag(el, "finishedSets")?,
            params: body.params.clone(),
            targets: body.targets.clone(),
            placeholder: self.flag(el, "placeholder")?,
            origin: body.origin.clone(),
            failed: self.parse(el, "failed")?,
            definitions_xml: body.xml.clone().map(TextCache::made).unwrap_or_default(),
        })
    }

    /// What a `<PoolAction>`'s children hold.
    fn action_body(&self, el: &Element) -> Result<ActionBody, PersistError> {
        Ok(ActionBody {
            def: match self.opt(el, "definition") {
                None => Some(std::sync::Arc::new(self.action_def(el)?)),
                Some("task") => None,
                Some(other) => {
                    return Err(self.invalid(el, format!("unknown definition `{other}`")));
                }
            },
            params: self.params(el)?,
            xml: None,
        })
    }

    fn action(
        &self,
        el: &Element,
        tasks: &Tracked<TaskId, TaskState>,
    ) -> Result<ActionState, PersistError> {
        self.action_with(el, &self.action_body(el)?, tasks, &mut TaskFiles::new())
    }

    /// The Action of a `<PoolAction>` whose children `body` holds (its definition its Task's
    /// file's when the body has none).
    fn action_with(
        &self,
        el: &(impl Attrs + ?Sized),
        body: &ActionBody,
        tasks: &Tracked<TaskId, TaskState>,
        task_files: &mut TaskFiles,
    ) -> Result<ActionState, PersistError> {
        let (id, task): (ActionId, TaskId) = (self.parse(el, "id")?, self.parse(el, "task")?);
        let def = match &body.def {
            Some(def) => def.clone(),
            None => {
                let file = self.attr(el, "file")?;
                let missing = || {
                    self.invalid(
                        el,
                        format!("its definition is Task {task}'s `{file}`, which it does not hold"),
                    )
                };
                let files = &tasks.get(&task).ok_or_else(missing)?.actions;
                let shared = task_files
                    .entry(std::sync::Arc::as_ptr(files) as usize)
                    .or_default();
                match shared.get(file) {
                    Some(def) => def.clone(),
                    None => {
                        let def = std::sync::Arc::new(files.get(file).ok_or_else(missing)?.clone());
                        shared.insert(file.to_string(), def.clone());
                        def
                    }
                }
            }
        };
        let origin = match self.opt(el, "originPool") {
            None => None,
            Some(pool) => Some(Origin {
                pool: pool.to_string(),
                task: self.parse(el, "originTask")?,
                action: self.parse(el, "originAction")?,
                mode: RemoteMode::parse(self.attr(el, "originMode")?)
                    .ok_or_else(|| self.invalid(el, "unknown originMode"))?,
            }),
        };
        let event_object = match self.opt(el, "eventObject") {
            None => None,
            Some(_) => Some(self.parse(el, "eventObject")?),
        };
        let group = match self.opt(el, "group") {
            None => None,
            Some(_) => Some(self.parse(el, "group")?),
        };
        let target_object = match self.opt(el, "targetObject") {
            None => None,
            Some(_) => Some(self.parse(el, "targetObject")?),
        };
        let target = crate::pool::Target {
            object: target_object,
            location: def.location.as_deref().map(crate::pool::first3),
            sigma: def.sigma.as_deref().map(crate::pool::first3),
        };
        Ok(ActionState {
            id,
            task,
            info: Box::new(crate::pool::ActionInfo {
                file: self.attr(el, "file")?.to_string(),
                params: body.params.clone(),
                event_object,
                origin,
                definition_xml: body.xml.clone().map(TextCache::made).unwrap_or_default(),
            }),
            group,
            added_at: self.parse(el, "added")?,
            paused: self.opt(el, "pausedBy").map(str::to_string),
            remote_sent: self.flag(el, "remoteSent")?,
            undone: self.parse(el, "undone")?,
            target,
            kind: 0,
            inherited_p: 0.0,
            task_paused: false,
            placeholder_def: ActionState::flags_of(&def).0,
            monitored_remote: ActionState::flags_of(&def).1,
            def,
        })
    }
}

/// Where one pool keeps its state: `<dir>/<resource>.state.xml` (the snapshot) and its previous
/// generation, beside the journal's segments ([`crate::journal`]).
#[derive(Debug, Clone)]
pub struct Store {
    current: PathBuf,
    previous: PathBuf,
    temporary: PathBuf,
    dir: PathBuf,
    resource: String,
}

impl Store {
    pub fn new(dir: &Path, resource: &str) -> Self {
        Self {
            current: dir.join(format!("{resource}.state.xml")),
            previous: dir.join(format!("{resource}.state.xml.prev")),
            temporary: dir.join(format!("{resource}.state.xml.tmp")),
            dir: dir.to_path_buf(),
            resource: resource.to_string(),
        }
    }

    pub fn path(&self) -> &Path {
        &self.current
    }

    pub fn previous_path(&self) -> &Path {
        &self.previous
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn resource(&self) -> &str {
        &self.resource
    }

    fn io(&self, path: &Path, e: std::io::Error) -> PersistError {
        PersistError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        }
    }

    /// Writes the whole state as the snapshot, durably: when this returns, it survives a crash or
    /// power loss. (The running pool writes snapshots through [`crate::journal::Journal`].)
    pub fn save(&self, pool: &ActionPool) -> Result<(), PersistError> {
        self.write(&to_xml(pool))
    }

    /// Writes a state already turned into text ([`to_xml`]) as the snapshot, durably.
    pub fn write(&self, text: &str) -> Result<(), PersistError> {
        let mut f = OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .open(&self.temporary)
            .map_err(|e| self.io(&self.temporary, e))?;
        f.write_all(text.as_bytes())
            .and_then(|()| f.sync_all())
            .map_err(|e| self.io(&self.temporary, e))?;
        drop(f);
        if self.current.exists() {
            std::fs::rename(&self.current, &self.previous)
                .map_err(|e| self.io(&self.current, e))?;
        }
        std::fs::rename(&self.temporary, &self.current).map_err(|e| self.io(&self.current, e))?;
        File::open(&self.dir)
            .and_then(|d| d.sync_all())
            .map_err(|e| self.io(&self.dir, e))?;
        Ok(())
    }

    /// The snapshot alone, without the journal's records after it (what a pool resumes from is
    /// [`Store::recover`]): the current generation, or the previous one when the current is
    /// missing or damaged; `Ok(None)` when there is none at all. The error of the current
    /// generation is returned beside a usable previous one, so the caller can report it.
    #[allow(clippy::type_complexity)]
    pub fn load(
        &self,
        config: &PoolConfig,
        registry: &Registry,
    ) -> Result<Option<(ActionPool, Option<PersistError>)>, PersistError> {
        let read = |path: &Path| -> Option<Result<ActionPool, PersistError>> {
            match std::fs::read_to_string(path) {
                Ok(text) => Some(from_xml(&text, path, config.clone(), registry)),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
                Err(e) => Some(Err(self.io(path, e))),
            }
        };
        let current = match read(&self.current) {
            Some(Ok(pool)) => return Ok(Some((pool, None))),
            Some(Err(e)) => Some(e),
            None => None,
        };
        match (read(&self.previous), current) {
            (Some(Ok(pool)), current_err) => Ok(Some((pool, current_err))),
            (_, Some(e)) => Err(e),
            (Some(Err(e)), None) => Err(e),
            (None, None) => Ok(None),
        }
    }
}

#[cfg(test)]
mod tests {
    //! The search for elements against the line-by-line reading it stands in for.

    use super::*;
    use proptest::prelude::*;

    /// The text of a pool with Tasks, Actions, statistics, remembered commands and ended Tasks
    /// (its checksum line off).
    fn state_body() -> String {
        let mut h = crate::common::H::new();
        for k in 0..6 {
            h.add_action(crate::common::action_at(&format!("A{k}"), k as f64));
        }
        h.complete();
        let text = to_xml(&h.pool);
        verify_checksum(&text).expect("sealed").to_string()
    }

    type Found = BTreeMap<Key, String>;

    fn both(body: &str) -> (Option<Found>, Result<Found, String>) {
        let header = body.split_inclusive('\n').next().map_or(0, str::len);
        (split_elements(body, header), split_lines(body, header))
    }

    #[test]
    fn a_state_as_we_write_it_is_found_by_the_search_as_line_by_line() {
        let body = state_body();
        let (fast, slow) = both(&body);
        let slow = slow.expect("a state we wrote");
        assert!(
            slow.len() > 6,
            "Tasks, Actions and the rest: {}",
            slow.len()
        );
        assert_eq!(fast, Some(slow));
        // A new pool's state, and one with no element at all.
        let new = to_xml(&ActionPool::new(PoolConfig::default()));
        let new = verify_checksum(&new).expect("sealed");
        let bare = format!(
            "{}</ActionPool>\n",
            new.split_inclusive('\n').next().unwrap_or("")
        );
        for body in [new, bare.as_str()] {
            let (fast, slow) = both(body);
            assert_eq!(fast, Some(slow.expect("a state we wrote")));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// A line dropped, doubled, or one of the lines that change how a state reads put in
        /// anywhere: the search either finds what the lines say or leaves it to them.
        #[test]
        fn a_changed_state_is_found_as_line_by_line_or_left_to_it(
            at in 1usize..400,
            what in 0usize..7,
        ) {
            let body = state_body();
            let mut lines: Vec<&str> = body.split_inclusive('\n').collect();
            let at = at % lines.len().max(2);
            let at = at.max(1);
            match what {
                0 => { lines.remove(at.min(lines.len() - 1)); }
                1 => { let l = lines[at.min(lines.len() - 1)]; lines.insert(at, l); }
                2 => lines.insert(at, "</ActionPool>\n"),
                3 => lines.insert(at, "  <Nonsense a=\"1\"/>\n"),
                4 => lines.insert(at, "stray text\n"),
                5 => lines.insert(at, "  </PoolAction>\n"),
                _ => lines.insert(at, "  <Seen sender=\"x\" id=\"9\"/>\n"),
            }
            let changed: String = lines.concat();
            let (fast, slow) = both(&changed);
            if let Some(fast) = fast {
                prop_assert_eq!(Ok(fast), slow);
            }
        }
    }
}

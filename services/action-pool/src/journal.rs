//! The pool's durability in proportion to what changed (docs/rules.md, "Reliability"; the file
//! format of §6.2.1 for the snapshot).
//!
//! The state on disk is a **snapshot** (`<resource>.state.xml`, the thesis's XML format, with the
//! number of the last journal record it holds as `journalSeq`) and the **journal**: segments
//! `<resource>.journal.<first record>`, each a run of records. A record is one group commit: the
//! elements of the state file that changed (added or rewritten whole) and those gone, with the
//! root's attributes ([`crate::persist::Changes`]). Framed as
//!
//! ```text
//! "APJ1" | payload length: u32 LE | record number: u64 LE | checksum: u64 LE | payload
//! ```
//!
//! the checksum covering the number and the payload. Records are numbered 1, 2, … across segments
//! and lives; recovery is the snapshot, then every later record in order. A record cut short, with
//! a wrong checksum or out of sequence ends the replay: it and what follows are dropped and
//! reported (never half applied), and the segment is cut back to its last whole record.
//!
//! The writer thread ([`Journal`]) keeps the state as its elements. When the current segment has
//! grown past the snapshot's size (at least [`SNAPSHOT_MIN_BYTES`]) it starts a new segment and
//! writes a snapshot on a thread of its own; once that is on disk, segments only an older
//! snapshot needed are deleted (the previous snapshot generation stays usable: its records are
//! kept until the next snapshot).

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::thread::JoinHandle;

use tasks::Registry;

use crate::persist::{
    Changes, Elements, Key, PersistError, Store, from_elements, materialize, split,
};
use crate::pool::{ActionPool, PoolConfig};

pub const MAGIC: [u8; 4] = *b"APJ1";
/// Bytes before a record's payload.
pub const FRAME: usize = 4 + 4 + 8 + 8;
/// A record larger than this is taken as damage (a whole state of 10,000 Actions is 15 MB).
pub const MAX_RECORD: usize = 256 * 1024 * 1024;
/// A snapshot is written when the current segment passes the last snapshot's size, or this.
pub const SNAPSHOT_MIN_BYTES: u64 = 4 * 1024 * 1024;

const UPSERT: u8 = b'+';
const REMOVE: u8 = b'-';

/// The checksum of a record: its number, then its payload.
fn checksum(seq: u64, payload: &[u8]) -> u64 {
    let mut v = Vec::with_capacity(8 + payload.len());
    v.extend_from_slice(&seq.to_le_bytes());
    v.extend_from_slice(payload);
    crate::persist::wordmix64(&v)
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

/// Record `seq` holding `changes`, framed.
pub fn encode(seq: u64, changes: &Changes) -> Vec<u8> {
    let mut payload = Vec::new();
    put_str(&mut payload, &changes.header);
    for (section, sub) in &changes.removals {
        payload.push(REMOVE);
        payload.push(*section);
        put_str(&mut payload, sub);
    }
    for ((section, sub), text) in &changes.upserts {
        payload.push(UPSERT);
        payload.push(*section);
        put_str(&mut payload, sub);
        put_str(&mut payload, text);
    }
    let mut out = Vec::with_capacity(FRAME + payload.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(&seq.to_le_bytes());
    out.extend_from_slice(&checksum(seq, &payload).to_le_bytes());
    out.extend_from_slice(&payload);
    out
}

struct Cursor<'b> {
    bytes: &'b [u8],
    at: usize,
}

impl<'b> Cursor<'b> {
    fn take(&mut self, n: usize) -> Result<&'b [u8], String> {
        let end = self
            .at
            .checked_add(n)
            .filter(|e| *e <= self.bytes.len())
            .ok_or_else(|| format!("cut short at byte {}", self.at))?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    fn str(&mut self) -> Result<String, String> {
        let n = self.take(4)?;
        let n = u32::from_le_bytes([n[0], n[1], n[2], n[3]]) as usize;
        let at = self.at;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| format!("not UTF-8 at byte {at}"))
    }
}

/// The changes a record's payload holds.
pub fn decode_payload(payload: &[u8]) -> Result<Changes, String> {
    let mut c = Cursor {
        bytes: payload,
        at: 0,
    };
    let mut changes = Changes {
        header: c.str()?,
        ..Default::default()
    };
    while c.at < payload.len() {
        let op = c.u8()?;
        let section = c.u8()?;
        if section == 0 || section > crate::persist::section::LAST {
            return Err(format!("unknown section {section}"));
        }
        let key: Key = (section, c.str()?);
        match op {
            UPSERT => changes.upserts.push((key, c.str()?)),
            REMOVE => changes.removals.push(key),
            other => return Err(format!("unknown operation {other}")),
        }
    }
    Ok(changes)
}

/// The whole records at the start of a segment's bytes.
#[derive(Debug, Default)]
pub struct Scan {
    pub records: Vec<(u64, Changes)>,
    /// Bytes the whole records take: where a damaged segment is cut back to.
    pub valid_len: u64,
    /// Why the scan stopped before the end.
    pub problem: Option<String>,
}

pub fn scan(bytes: &[u8]) -> Scan {
    let mut s = Scan::default();
    let mut at = 0usize;
    while at < bytes.len() {
        let rest = &bytes[at..];
        let fail = |why: String| Some(format!("record at byte {at}: {why}"));
        if rest.len() < FRAME {
            s.problem = fail(format!("cut short ({} of {FRAME} frame bytes)", rest.len()));
            break;
        }
        if rest[..4] != MAGIC {
            s.problem = fail("no record starts here".into());
            break;
        }
        let len = u32::from_le_bytes([rest[4], rest[5], rest[6], rest[7]]) as usize;
        let seq = u64::from_le_bytes(rest[8..16].try_into().unwrap_or([0; 8]));
        let sum = u64::from_le_bytes(rest[16..24].try_into().unwrap_or([0; 8]));
        if len > MAX_RECORD || rest.len() - FRAME < len {
            s.problem = fail(format!(
                "cut short ({} of {len} payload bytes)",
                rest.len() - FRAME
            ));
            break;
        }
        let payload = &rest[FRAME..FRAME + len];
        if checksum(seq, payload) != sum {
            s.problem = fail("checksum does not match".into());
            break;
        }
        match decode_payload(payload) {
            Ok(c) => s.records.push((seq, c)),
            Err(e) => {
                s.problem = fail(e);
                break;
            }
        }
        at += FRAME + len;
        s.valid_len = at as u64;
    }
    s
}

/// A segment file and the number of its first record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Segment {
    pub first: u64,
    pub path: PathBuf,
}

/// The journal segments of `resource` in `dir`, in order.
pub fn segments(dir: &Path, resource: &str) -> Result<Vec<Segment>, PersistError> {
    let prefix = format!("{resource}.journal.");
    let io = |e: std::io::Error| PersistError::Io {
        path: dir.display().to_string(),
        message: e.to_string(),
    };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let entry = entry.map_err(io)?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        if let Some(first) = name
            .strip_prefix(&prefix)
            .and_then(|n| n.parse::<u64>().ok())
        {
            out.push(Segment {
                first,
                path: entry.path(),
            });
        }
    }
    out.sort_by_key(|s| s.first);
    Ok(out)
}

/// The path of the segment whose first record is `first`.
pub fn segment_path(dir: &Path, resource: &str, first: u64) -> PathBuf {
    dir.join(format!("{resource}.journal.{first:020}"))
}

/// The number of the last record a snapshot holds (`journalSeq` of its root; 0 before journals).
pub fn snapshot_seq(header: &str) -> u64 {
    let pat = " journalSeq=\"";
    header
        .find(pat)
        .and_then(|i| {
            let rest = &header[i + pat.len()..];
            rest[..rest.find('"')?].parse().ok()
        })
        .unwrap_or(0)
}

/// `header` naming `seq` as the last record it holds.
pub fn with_seq(header: &str, seq: u64) -> String {
    let mut h = match header.find(" journalSeq=\"") {
        Some(i) => {
            let end = header[i + 13..]
                .find('"')
                .map_or(header.len(), |j| i + 13 + j + 1);
            format!("{}{}", &header[..i], &header[end..])
        }
        None => header.to_string(),
    };
    if let Some(i) = h.rfind('>') {
        h.insert_str(i, &format!(" journalSeq=\"{seq}\""));
    }
    h
}

/// What recovery found: the state as elements (the writer's start), the pool made from it, and
/// what it had to drop.
#[derive(Debug)]
pub struct Recovered {
    pub header: String,
    pub entries: BTreeMap<Key, String>,
    /// The last record applied (or the snapshot's, when none was).
    pub seq: u64,
    /// The records replayed over the snapshot.
    pub replayed: usize,
    pub snapshot_seq: u64,
    /// `None`: nothing was ever saved (a first start).
    pub pool: Option<ActionPool>,
    /// What was dropped or fallen back from, one sentence each.
    pub problems: Vec<String>,
}

impl Store {
    /// The saved state: the snapshot (or its previous generation when it is damaged) and the
    /// journal's records after it. A damaged tail is cut off the segment it is in and later
    /// segments (which no replay can reach) are deleted, each reported in `problems`.
    pub fn recover(
        &self,
        config: &PoolConfig,
        registry: &Registry,
    ) -> Result<Recovered, PersistError> {
        let mut problems = Vec::new();
        let snapshot = self.read_snapshot(&mut problems)?;
        let (mut header, mut entries) = snapshot.unwrap_or_default();
        let snapshot_seq = snapshot_seq(&header);
        let mut seq = snapshot_seq;
        let mut replayed = 0;
        let mut stopped = false;
        let segments = segments(self.dir(), self.resource())?;
        for (i, segment) in segments.iter().enumerate() {
            if !stopped
                && segments
                    .get(i + 1)
                    .is_some_and(|next| next.first <= seq + 1)
            {
                // Every record of it is in the snapshot already (the segment kept beside the
                // previous generation): not read.
                continue;
            }
            if stopped || (segment.first > seq + 1) {
                if !stopped {
                    problems.push(format!(
                        "{}: starts at record {} but record {} is missing: not replayed",
                        segment.path.display(),
                        segment.first,
                        seq + 1
                    ));
                    stopped = true;
                }
                let _ = std::fs::remove_file(&segment.path);
                continue;
            }
            let mut state = Replay {
                header: &mut header,
                entries: &mut entries,
                seq: &mut seq,
                replayed: &mut replayed,
                problems: &mut problems,
            };
            stopped = replay_segment(segment, &mut state)?;
        }
        let pool = if header.is_empty() {
            None
        } else {
            Some(from_elements(
                &header,
                &entries,
                self.path(),
                config.clone(),
                registry,
            )?)
        };
        Ok(Recovered {
            header,
            entries,
            seq,
            replayed,
            snapshot_seq,
            pool,
            problems,
        })
    }

    /// The snapshot's elements, or its previous generation's when it is damaged (said in
    /// `problems`); `None` when neither was ever written.
    fn read_snapshot(&self, problems: &mut Vec<String>) -> Result<Option<Elements>, PersistError> {
        let read = |path: &Path| -> Option<Result<Elements, PersistError>> {
            match std::fs::read_to_string(path) {
                Ok(text) => Some(split(&text, path)),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
                Err(e) => Some(Err(PersistError::Io {
                    path: path.display().to_string(),
                    message: e.to_string(),
                })),
            }
        };
        Ok(match read(self.path()) {
            Some(Ok(s)) => Some(s),
            current @ (None | Some(Err(_))) => {
                let previous = read(self.previous_path());
                match (previous, current) {
                    (Some(Ok(s)), current) => {
                        if let Some(Err(e)) = current {
                            problems.push(format!("{e}; resumed from the previous generation"));
                        }
                        Some(s)
                    }
                    (_, Some(Err(e))) | (Some(Err(e)), None) => return Err(e),
                    (None, None) => None,
                    (_, Some(Ok(s))) => Some(s),
                }
            }
        })
    }
}

/// What replaying the journal changes as it goes.
struct Replay<'a> {
    header: &'a mut String,
    entries: &'a mut BTreeMap<Key, String>,
    seq: &'a mut u64,
    replayed: &'a mut usize,
    problems: &'a mut Vec<String>,
}

/// Replays one segment's records after `seq`, cutting off a damaged tail; whether the replay
/// stopped in it (what follows can no longer be reached).
fn replay_segment(segment: &Segment, r: &mut Replay<'_>) -> Result<bool, PersistError> {
    let mut stopped = false;
    let data = std::fs::read(&segment.path).map_err(|e| PersistError::Io {
        path: segment.path.display().to_string(),
        message: e.to_string(),
    })?;
    let s = scan(&data);
    let mut kept = s.valid_len;
    for (n, (rseq, changes)) in s.records.iter().enumerate() {
        if *rseq <= *r.seq {
            continue; // already in the snapshot
        }
        if *rseq != *r.seq + 1 {
            r.problems.push(format!(
                "{}: record {rseq} follows record {}: it and what follows dropped",
                segment.path.display(),
                r.seq
            ));
            kept = record_offset(&data, n);
            stopped = true;
            break;
        }
        changes.apply(r.header, r.entries);
        *r.seq = *rseq;
        *r.replayed += 1;
    }
    if let Some(p) = &s.problem
        && !stopped
    {
        r.problems.push(format!(
            "{}: {p}: dropped ({} bytes)",
            segment.path.display(),
            data.len() as u64 - s.valid_len
        ));
        stopped = true;
    }
    if kept < data.len() as u64 {
        cut(&segment.path, kept)?;
    }
    Ok(stopped)
}

/// Where the `n`th whole record of a segment starts.
fn record_offset(data: &[u8], n: usize) -> u64 {
    let mut at = 0usize;
    for _ in 0..n {
        let len = u32::from_le_bytes([data[at + 4], data[at + 5], data[at + 6], data[at + 7]]);
        at += FRAME + len as usize;
    }
    at as u64
}

fn cut(path: &Path, len: u64) -> Result<(), PersistError> {
    OpenOptions::new()
        .write(true)
        .open(path)
        .and_then(|f| {
            f.set_len(len)?;
            f.sync_all()
        })
        .map_err(|e| PersistError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })
}

fn sync_dir(dir: &Path) -> Result<(), PersistError> {
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| PersistError::Io {
            path: dir.display().to_string(),
            message: e.to_string(),
        })
}

/// A snapshot on its way to disk.
#[derive(Debug)]
struct Writing {
    seq: u64,
    thread: JoinHandle<Result<(), PersistError>>,
}

/// The journal's writing end, on the writer thread: the state as elements, the current segment,
/// the snapshots.
#[derive(Debug)]
pub struct Journal {
    store: Store,
    header: String,
    entries: BTreeMap<Key, String>,
    seq: u64,
    segment: File,
    segment_path: PathBuf,
    segment_bytes: u64,
    /// The number of the current and the previous snapshot.
    snapshot: (u64, u64),
    snapshot_bytes: u64,
    writing: Option<Writing>,
}

impl Journal {
    /// Starts a new segment after record `seq` of the state `entries` that recovery returned.
    pub fn open(
        store: Store,
        header: String,
        entries: BTreeMap<Key, String>,
        seq: u64,
        snapshot_seq: u64,
    ) -> Result<Self, PersistError> {
        let (segment, segment_path) = Self::create_segment(&store, seq + 1)?;
        let snapshot_bytes = entries.values().map(|e| e.len() as u64).sum();
        Ok(Self {
            store,
            header,
            entries,
            seq,
            segment,
            segment_path,
            segment_bytes: 0,
            snapshot: (snapshot_seq, 0),
            snapshot_bytes,
            writing: None,
        })
    }

    fn create_segment(store: &Store, first: u64) -> Result<(File, PathBuf), PersistError> {
        let path = segment_path(store.dir(), store.resource(), first);
        let f = OpenOptions::new()
            .create(true)
            .truncate(true)
            .write(true)
            .open(&path)
            .map_err(|e| PersistError::Io {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
        sync_dir(store.dir())?;
        Ok((f, path))
    }

    /// The last record written.
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// The current segment.
    pub fn segment_path(&self) -> &Path {
        &self.segment_path
    }

    /// Appends the records (numbered on from the last) in one write and one sync: when this
    /// returns, they survive a crash. Returns the last number.
    pub fn append(&mut self, batch: Vec<Changes>) -> Result<u64, PersistError> {
        if batch.is_empty() {
            return Ok(self.seq);
        }
        let mut bytes = Vec::new();
        for c in batch {
            self.seq += 1;
            bytes.extend_from_slice(&encode(self.seq, &c));
            self.header = c.header;
            for k in c.removals {
                self.entries.remove(&k);
            }
            for (k, v) in c.upserts {
                self.entries.insert(k, v);
            }
        }
        let io = |e: std::io::Error| PersistError::Io {
            path: self.segment_path.display().to_string(),
            message: e.to_string(),
        };
        self.segment.write_all(&bytes).map_err(io)?;
        self.segment.sync_data().map_err(io)?;
        self.segment_bytes += bytes.len() as u64;
        self.maybe_snapshot(false)?;
        Ok(self.seq)
    }

    /// Whether a snapshot is being written.
    pub fn snapshot_pending(&self) -> bool {
        self.writing.is_some()
    }

    /// Takes in a finished snapshot; with `force` starts one even if the journal is short (and
    /// waits for one under way first). Returns the number of a snapshot that became durable.
    pub fn maybe_snapshot(&mut self, force: bool) -> Result<Option<u64>, PersistError> {
        let mut done = None;
        if self
            .writing
            .as_ref()
            .is_some_and(|w| force || w.thread.is_finished())
        {
            done = self.finish_snapshot()?;
        }
        let due = self.segment_bytes >= self.snapshot_bytes.max(SNAPSHOT_MIN_BYTES);
        if self.writing.is_none() && (force || due) {
            self.start_snapshot()?;
        }
        Ok(done)
    }

    fn start_snapshot(&mut self) -> Result<(), PersistError> {
        let seq = self.seq;
        let text = materialize(&with_seq(&self.header, seq), &self.entries);
        // The records after it go to a new segment, which this snapshot's successors need.
        let (segment, path) = Self::create_segment(&self.store, seq + 1)?;
        self.segment = segment;
        self.segment_path = path;
        self.segment_bytes = 0;
        self.snapshot_bytes = text.len() as u64;
        let store = self.store.clone();
        let thread = std::thread::Builder::new()
            .name("snapshot".into())
            .spawn(move || store.write(&text))
            .map_err(|e| PersistError::Io {
                path: self.store.path().display().to_string(),
                message: format!("starting the snapshot thread: {e}"),
            })?;
        self.writing = Some(Writing { seq, thread });
        Ok(())
    }

    /// Waits for the snapshot under way; then deletes the segments only older snapshots need.
    pub fn finish_snapshot(&mut self) -> Result<Option<u64>, PersistError> {
        let Some(w) = self.writing.take() else {
            return Ok(None);
        };
        w.thread.join().map_err(|_| PersistError::Io {
            path: self.store.path().display().to_string(),
            message: "the snapshot thread panicked".into(),
        })??;
        let previous = self.snapshot.0;
        self.snapshot = (w.seq, previous);
        // The previous snapshot (now `.prev`) needs the records after it; older ones go.
        for s in segments(self.store.dir(), self.store.resource())? {
            if s.first <= previous && s.path != self.segment_path {
                let _ = std::fs::remove_file(&s.path);
            }
        }
        Ok(Some(w.seq))
    }
}

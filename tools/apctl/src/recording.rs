//! Reading a recording back (what [`crate::record`] wrote): every message in file order with its
//! topic, schema and robot time, and the views `apctl timeline` and `apctl monitor --replay` draw
//! from it. A file that is not MCAP, or is damaged or cut short, is one clear error that names the
//! file and says how far it could be read; it never panics.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::de::DeserializeOwned;

use crate::record::messages::{ElEventMsg, PoolStatusMsg};
use crate::timeline::{EL_LANE, Record};

/// One recorded message.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    pub topic: String,
    pub schema: String,
    /// Robot time [ns].
    pub log_time: u64,
    pub data: Vec<u8>,
}

impl Message {
    /// Robot time [s].
    pub fn t(&self) -> f64 {
        self.log_time as f64 * 1e-9
    }
}

/// A whole recording, its messages in the order they were written.
#[derive(Debug, Clone)]
pub struct Recording {
    pub path: PathBuf,
    pub messages: Vec<Message>,
}

/// The longest record a recording may hold (a damaged length beyond it is an error, not an
/// allocation).
const RECORD_LIMIT: usize = 256 << 20;

/// The first bytes of every MCAP file.
const MAGIC: &[u8] = b"\x89MCAP0\r\n";

impl Recording {
    /// Reads the file at `path`, a run directory's `run.mcap` when it is a directory.
    pub fn open(path: &Path) -> anyhow::Result<Self> {
        let path = if path.is_dir() {
            crate::record::run_file(path)
        } else {
            path.to_path_buf()
        };
        let bytes = std::fs::read(&path).with_context(|| path.display().to_string())?;
        Self::parse(&path, &bytes)
    }

    /// Reads a recording from its bytes; `path` names it in errors.
    pub fn parse(path: &Path, bytes: &[u8]) -> anyhow::Result<Self> {
        let shown = path.display();
        if !bytes.starts_with(MAGIC) {
            bail!("{shown}: not an MCAP recording (it does not begin with the MCAP magic bytes)");
        }
        if let Some(at) = overlong_chunk_record(bytes) {
            bail!(
                "{shown}: the recording is damaged: a record inside the chunk at byte {at} runs past \
                 the chunk's end"
            );
        }
        // A damaged length must not make the reader ask for more memory than a record of ours
        // can take (a message is at most a picture or a large listing).
        let options =
            mcap::sans_io::LinearReaderOptions::default().with_record_length_limit(RECORD_LIMIT);
        let mut reader = mcap::sans_io::MessageReader::new_with_options(options);
        let mut rest = bytes;
        let mut messages = Vec::new();
        while let Some(event) = reader.next_event() {
            match event {
                Ok(mcap::sans_io::MessageReadEvent::ReadRequest(n)) => {
                    let n = n.min(rest.len());
                    reader.insert(n).copy_from_slice(&rest[..n]);
                    reader.notify_read(n);
                    rest = &rest[n..];
                }
                Ok(mcap::sans_io::MessageReadEvent::Message(m)) => messages.push(Message {
                    topic: m.channel.topic.clone(),
                    schema: m
                        .channel
                        .schema
                        .as_ref()
                        .map(|s| s.name.clone())
                        .unwrap_or_default(),
                    log_time: m.log_time,
                    data: m.data.into_owned(),
                }),
                Err(e) => bail!(
                    "{shown}: the recording is damaged or cut short after {} readable messages ({e}); \
                     a recorder that was killed leaves such a file",
                    messages.len()
                ),
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            messages,
        })
    }

    /// The messages of one topic, decoded; a message that does not decode is an error naming it.
    pub fn decoded<T: DeserializeOwned>(
        &self,
        topic: impl Fn(&str) -> bool,
    ) -> anyhow::Result<Vec<(&Message, T)>> {
        self.messages
            .iter()
            .enumerate()
            .filter(|(_, m)| topic(&m.topic))
            .map(|(i, m)| {
                let v = serde_json::from_slice(&m.data).map_err(|e| {
                    anyhow::anyhow!(
                        "{}: message {} on {} at {:.3} s does not decode: {e}",
                        self.path.display(),
                        i + 1,
                        m.topic,
                        m.t()
                    )
                })?;
                Ok((m, v))
            })
            .collect()
    }

    /// The timeline's records (`apctl timeline`): both pools' statuses and the EL events, in
    /// robot-time order.
    pub fn timeline(&self) -> anyhow::Result<Vec<Record>> {
        let mut out: Vec<Record> = self
            .decoded::<PoolStatusMsg>(|t| t.starts_with("/pool/") && t.ends_with("/status"))?
            .into_iter()
            .map(|(m, s)| Record {
                t: m.t(),
                pool: s.pool,
                action: s.running_action,
                name: s.running_name,
                stage: s.stage,
                actions: s.actions,
            })
            .collect();
        out.extend(
            self.decoded::<ElEventMsg>(|t| t == "/el/events")?
                .into_iter()
                .map(|(m, e)| Record {
                    t: m.t(),
                    pool: EL_LANE.into(),
                    action: e.object,
                    name: e.kind,
                    stage: e.event,
                    actions: e.el_id as u32,
                }),
        );
        out.sort_by(|a, b| a.t.total_cmp(&b.t));
        Ok(out)
    }

    /// How many messages each topic has, in topic order.
    pub fn counts(&self) -> Vec<(String, String, u64)> {
        let mut counts: std::collections::BTreeMap<(String, String), u64> = Default::default();
        for m in &self.messages {
            *counts
                .entry((m.topic.clone(), m.schema.clone()))
                .or_default() += 1;
        }
        counts.into_iter().map(|((t, s), n)| (t, s, n)).collect()
    }
}

/// The offset of the first uncompressed chunk whose records do not fit inside it, if any. The
/// mcap crate (0.26) subtracts such a record's length from what is left of the chunk without a
/// check (a panic in a debug build, nonsense after it in a release one: found by fuzzing), so
/// this looks first. It walks the file's top-level records by their lengths and stops at the
/// first it cannot follow, which the reader then reports.
fn overlong_chunk_record(bytes: &[u8]) -> Option<usize> {
    const CHUNK: u8 = 0x06;
    let u64_at = |at: usize| -> Option<u64> {
        Some(u64::from_le_bytes(bytes.get(at..at + 8)?.try_into().ok()?))
    };
    let u32_at = |at: usize| -> Option<usize> {
        let v = u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?);
        usize::try_from(v).ok()
    };
    let mut at = MAGIC.len();
    while let (Some(&op), Some(len)) = (bytes.get(at), u64_at(at + 1)) {
        let body = at + 9;
        let end = body.checked_add(usize::try_from(len).ok()?)?;
        if end > bytes.len() {
            return None;
        }
        if op == CHUNK {
            // start, end, uncompressed size (8 each), crc (4), compression (4 + n), size (8).
            let name_len = u32_at(body + 28)?;
            let name_end = (body + 32).checked_add(name_len)?;
            let compression = bytes.get(body + 32..name_end)?;
            let size = usize::try_from(u64_at(name_end)?).ok()?;
            let records = name_end + 8;
            let records_end = records.checked_add(size)?.min(end);
            if compression.is_empty() {
                let mut r = records;
                while r < records_end {
                    let inner = match u64_at(r + 1) {
                        Some(l) if r + 9 <= records_end => l,
                        _ => return Some(at),
                    };
                    let fits = usize::try_from(inner)
                        .ok()
                        .and_then(|l| (r + 9).checked_add(l))
                        .filter(|e| *e <= records_end);
                    match fits {
                        Some(e) => r = e,
                        None => return Some(at),
                    }
                }
            }
        }
        at = end;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small recording made by the recorder's own writer.
    fn sample() -> Vec<u8> {
        let mut buf = std::io::Cursor::new(Vec::new());
        {
            let mut w = mcap::WriteOptions::new()
                .compression(Some(mcap::Compression::Zstd))
                .chunk_size(Some(256))
                .create(&mut buf)
                .expect("writer");
            let (name, schema) = crate::record::messages::schema::<PoolStatusMsg>();
            let s = w.add_schema(&name, "jsonschema", &schema).expect("schema");
            let c = w
                .add_channel(s, "/pool/base/status", "json", &Default::default())
                .expect("channel");
            for k in 0..40u32 {
                let status = PoolStatusMsg {
                    pool: "base".into(),
                    running_action: u64::from(k % 3),
                    running_name: format!("A{}", k % 3),
                    stage: "Plan".into(),
                    ..Default::default()
                };
                let data = serde_json::to_vec(&status).expect("JSON");
                w.write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id: c,
                        sequence: k,
                        log_time: u64::from(k) * 100_000_000,
                        publish_time: u64::from(k) * 100_000_000,
                    },
                    &data,
                )
                .expect("message");
            }
            w.finish().expect("finish");
        }
        buf.into_inner()
    }

    #[test]
    fn a_recording_reads_back_into_the_timeline() {
        let r = Recording::parse(Path::new("run.mcap"), &sample()).expect("readable");
        assert_eq!(r.messages.len(), 40);
        let t = r.timeline().expect("timeline");
        assert_eq!(t.len(), 40);
        assert_eq!(t[4].name, "A1");
        assert!((t[4].t - 0.4).abs() < 1e-9);
        assert_eq!(r.counts()[0].1, "actionpool.PoolStatus");
    }

    #[test]
    fn a_cut_or_damaged_recording_is_a_clear_error_never_a_panic() {
        let good = sample();
        let e = Recording::parse(Path::new("x.mcap"), b"{\"t\": 1}").expect_err("not MCAP");
        assert!(
            e.to_string().contains("x.mcap: not an MCAP recording"),
            "{e}"
        );
        let mut errors = 0;
        for cut in (0..good.len()).step_by(7) {
            if let Err(e) = Recording::parse(Path::new("cut.mcap"), &good[..cut]) {
                assert!(e.to_string().starts_with("cut.mcap: "), "{e}");
                errors += 1;
            }
        }
        assert!(errors > good.len() / 8, "cut files are refused");
        for at in (8..good.len()).step_by(5) {
            for bit in [0u8, 4, 7] {
                let mut bad = good.clone();
                bad[at] ^= 1 << bit;
                // Either it reads (a flip in a message's JSON or an index) or it is refused.
                if let Ok(r) = Recording::parse(Path::new("bad.mcap"), &bad) {
                    let _ = r.timeline();
                }
            }
        }
    }
}

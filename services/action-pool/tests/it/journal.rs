//! The journal (docs/rules.md, "Reliability"): the pool's state on disk is a snapshot in the
//! thesis's format plus a journal of what changed. A crash can cut the journal anywhere, or a disk
//! flip bits in it: recovery must always give the state some prefix of the records produced, with
//! every record that was whole on disk (acknowledged) in it, and say what it dropped.

use std::collections::BTreeMap;
use std::path::Path;

use crate::common::*;
use action_pool::journal::{Journal, segments};
use action_pool::persist::{Changes, Journaled, Store, changes, forget_changes, from_xml, to_xml};
use action_pool::pool::*;
use tasks::Registry;

/// The state a pool loaded from `xml` has (what any recovery of that state must give).
fn canonical(xml: &str) -> String {
    let pool = from_xml(
        xml,
        Path::new("base.state.xml"),
        PoolConfig::default(),
        &Registry::new(),
    )
    .expect("a state we wrote loads");
    to_xml(&pool)
}

type Step = Box<dyn Fn(&mut H)>;

/// What a robot's day does to a pool, one step at a time.
fn steps() -> Vec<Step> {
    vec![
        Box::new(|h| {
            h.add_task(
                task(
                    "patrol",
                    0.3,
                    vec![
                        entry("A.xml", 0, false, false),
                        entry("B.xml", 1, true, true),
                    ],
                ),
                &[
                    ("A.xml", action_at("A", 2.0)),
                    ("B.xml", action_at("B", 5.0)),
                ],
            );
        }),
        Box::new(|h| {
            h.add_action(action_at("Look", 1.0));
        }),
        Box::new(|h| {
            h.complete();
        }),
        Box::new(|h| {
            let t = h.pool.tasks().next().expect("a Task").id;
            h.cmd(Command::PauseTask(t)).expect("paused");
        }),
        Box::new(|h| {
            h.add_task_n(
                task("greet", 0.7, vec![entry("G.xml", 0, false, true)]),
                &[("G.xml", action_at("G", 3.0))],
                2,
            );
        }),
        Box::new(|h| {
            let t = h.pool.tasks().next().expect("a Task").id;
            h.cmd(Command::ResumeTask(t)).expect("resumed");
        }),
        Box::new(|h| {
            h.complete();
        }),
        Box::new(|h| {
            let t = h.pool.tasks().last().expect("a Task").id;
            h.cmd(Command::RemoveTask(t)).expect("removed");
        }),
        Box::new(|h| {
            h.cmd(Command::PausePool).expect("paused");
        }),
    ]
}

/// A journal in `dir` holding `steps` applied to a fresh pool, one record each, with a snapshot
/// after record `snapshot_after` (0: none). Returns the canonical state after each record (index
/// 0: before any) and each record's end in its segment.
fn write_journal(
    dir: &Path,
    snapshot_after: usize,
) -> (Vec<String>, Vec<(std::path::PathBuf, u64)>) {
    let store = Store::new(dir, "base");
    let rec = store
        .recover(&PoolConfig::default(), &Registry::new())
        .expect("nothing yet");
    assert!(rec.pool.is_none());
    let mut journal =
        Journal::open(store, rec.header, rec.entries, rec.seq, rec.snapshot_seq).expect("opens");
    let mut h = H::new();
    h.check_journal = false;
    forget_changes(&mut h.pool);
    let mut journaled = Journaled::of(&h.pool);
    let mut states = vec![String::new()];
    let mut ends = Vec::new();
    for (i, step) in steps().iter().enumerate() {
        step(&mut h);
        let c = changes(&mut h.pool, &mut journaled);
        journal.append(vec![c]).expect("appended");
        states.push(canonical(&to_xml(&h.pool)));
        let path = journal.segment_path().to_path_buf();
        ends.push((
            path.clone(),
            std::fs::metadata(&path).expect("segment").len(),
        ));
        if i + 1 == snapshot_after {
            journal.maybe_snapshot(true).expect("snapshot started");
            journal.finish_snapshot().expect("snapshot written");
        }
    }
    (states, ends)
}

fn recover(dir: &Path) -> (String, Vec<String>, u64) {
    let r = Store::new(dir, "base")
        .recover(&PoolConfig::default(), &Registry::new())
        .expect("recovers");
    let state = r.pool.as_ref().map(to_xml).unwrap_or_default();
    (state, r.problems, r.seq)
}

fn copy_dir(from: &Path, to: &Path) {
    for e in std::fs::read_dir(to).expect("dir") {
        std::fs::remove_file(e.expect("entry").path()).expect("cleared");
    }
    for e in std::fs::read_dir(from).expect("dir") {
        let e = e.expect("entry");
        std::fs::copy(e.path(), to.join(e.file_name())).expect("copied");
    }
}

#[test]
fn replaying_the_journal_gives_the_state_the_pool_had() {
    let dir = tempfile::tempdir().expect("tmp");
    let (states, _) = write_journal(dir.path(), 0);
    let (state, problems, seq) = recover(dir.path());
    assert!(problems.is_empty(), "{problems:?}");
    assert_eq!(seq, steps().len() as u64);
    assert_eq!(&state, states.last().expect("a state"));
}

/// Cut at every byte of the last three records: the state of the whole records before the cut,
/// nothing half applied, and a cut inside a record reported. Then the same with one bit flipped
/// at every byte of them: the state before the damaged record.
#[test]
fn a_journal_cut_or_damaged_anywhere_recovers_a_prefix_with_every_whole_record() {
    let written = tempfile::tempdir().expect("tmp");
    // A snapshot after record 3: the cut records are replayed over it.
    let (states, ends) = write_journal(written.path(), 3);
    let n = ends.len();
    let (segment, end) = ends[n - 1].clone();
    assert_eq!(
        segment,
        ends[n - 3].0,
        "the last three records share a segment"
    );
    let name = segment.file_name().expect("name").to_owned();
    let full = std::fs::read(&segment).expect("segment");
    assert_eq!(full.len() as u64, end);
    let starts: Vec<u64> = (n - 3..n)
        .map(|i| {
            if ends[i - 1].0 == segment {
                ends[i - 1].1
            } else {
                0
            }
        })
        .collect();
    let scratch = tempfile::tempdir().expect("tmp");
    let mut cuts = 0;
    for cut in starts[0]..=end {
        copy_dir(written.path(), scratch.path());
        std::fs::write(scratch.path().join(&name), &full[..cut as usize]).expect("cut");
        let whole = (0..n)
            .filter(|&i| ends[i].0 != segment || ends[i].1 <= cut)
            .count();
        let (state, problems, seq) = recover(scratch.path());
        assert_eq!(seq, whole as u64, "cut at byte {cut}");
        assert_eq!(
            state, states[whole],
            "cut at byte {cut}: the state of records 1..={whole}"
        );
        let at_boundary = cut == starts[0] || ends.iter().any(|(p, e)| *p == segment && *e == cut);
        assert_eq!(
            problems.is_empty(),
            at_boundary,
            "cut at byte {cut}: {problems:?}"
        );
        // The damaged tail is cut off: a second recovery finds nothing more to drop.
        let (again, problems, _) = recover(scratch.path());
        assert_eq!(again, state);
        assert!(problems.is_empty(), "{problems:?}");
        cuts += 1;
    }
    assert!(cuts > 100, "{cuts} cuts");
    for at in starts[0]..end {
        for bit in [0u8, 3, 7] {
            copy_dir(written.path(), scratch.path());
            let mut damaged = full.clone();
            damaged[at as usize] ^= 1 << bit;
            std::fs::write(scratch.path().join(&name), &damaged).expect("damaged");
            // The record the byte is in, and the ones before it.
            let hit = (n - 3..n).find(|&i| at < ends[i].1).expect("in a record");
            let (state, problems, seq) = recover(scratch.path());
            assert_eq!(seq, hit as u64, "bit {bit} of byte {at}");
            assert_eq!(state, states[hit], "bit {bit} of byte {at}");
            assert!(!problems.is_empty(), "bit {bit} of byte {at}: reported");
        }
    }
}

/// The journal restarts after a snapshot; the previous snapshot and the records after it stay
/// until the next one, so a damaged snapshot falls back to them.
#[test]
fn a_damaged_snapshot_falls_back_to_the_previous_one_and_its_records() {
    let dir = tempfile::tempdir().expect("tmp");
    let store = Store::new(dir.path(), "base");
    let mut journal =
        Journal::open(store.clone(), String::new(), BTreeMap::new(), 0, 0).expect("opens");
    let mut h = H::new();
    h.check_journal = false;
    forget_changes(&mut h.pool);
    let mut journaled = Journaled::of(&h.pool);
    let mut record = |h: &mut H, journal: &mut Journal| {
        let c: Changes = changes(&mut h.pool, &mut journaled);
        journal.append(vec![c]).expect("appended");
    };
    h.add_action(action_at("One", 1.0));
    record(&mut h, &mut journal);
    journal.maybe_snapshot(true).expect("started");
    journal.finish_snapshot().expect("first snapshot");
    h.add_action(action_at("Two", 2.0));
    record(&mut h, &mut journal);
    journal.maybe_snapshot(true).expect("started");
    journal.finish_snapshot().expect("second snapshot");
    h.add_action(action_at("Three", 3.0));
    record(&mut h, &mut journal);
    let expected = canonical(&to_xml(&h.pool));
    let firsts: Vec<u64> = segments(dir.path(), "base")
        .expect("listed")
        .iter()
        .map(|s| s.first)
        .collect();
    assert_eq!(
        firsts,
        vec![2, 3],
        "the segment only the first life's start needed is gone"
    );
    assert_eq!(recover(dir.path()).0, expected);

    std::fs::write(store.path(), "<ActionPool").expect("damaged");
    let (state, problems, seq) = recover(dir.path());
    assert_eq!(seq, 3);
    assert_eq!(state, expected, "the previous snapshot and its records");
    assert!(
        problems.iter().any(|p| p.contains("previous generation")),
        "{problems:?}"
    );
}

/// A new life goes on from what it recovered: its records follow the old ones, and the load's own
/// changes (the running Action undone) are its first record.
#[test]
fn a_second_life_continues_the_journal() {
    let dir = tempfile::tempdir().expect("tmp");
    write_journal(dir.path(), 0);
    let store = Store::new(dir.path(), "base");
    let rec = store
        .recover(&PoolConfig::default(), &Registry::new())
        .expect("recovers");
    let mut pool = rec.pool.expect("a state");
    pool.resume_after_restart();
    let first = Changes::between(&rec.entries, &pool);
    let mut journal =
        Journal::open(store, rec.header, rec.entries, rec.seq, rec.snapshot_seq).expect("opens");
    journal.append(vec![first]).expect("appended");
    forget_changes(&mut pool);
    let mut journaled = Journaled::of(&pool);
    let meta = CommandMeta {
        sender: "test".into(),
        id: 99,
    };
    pool.step(Event::Command(meta, Command::ResumePool), 50.0);
    journal
        .append(vec![changes(&mut pool, &mut journaled)])
        .expect("appended");
    let expected = canonical(&to_xml(&pool));
    let (state, problems, seq) = recover(dir.path());
    assert!(problems.is_empty(), "{problems:?}");
    assert_eq!(seq, steps().len() as u64 + 2);
    assert_eq!(state, expected);
    assert!(
        !state.contains("paused=\"1\" robotPaused"),
        "the new life's resume is there"
    );
}

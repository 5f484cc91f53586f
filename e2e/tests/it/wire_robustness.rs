//! Bytes in shared memory are input (docs/rules.md, "Bad input and security"): a process of the
//! domain publishes commands and executor results whose tags, flags and list lengths mean
//! nothing on a running pool's channels. The pool logs and drops each, keeps running, its state
//! does not change, and it answers the next good command as before.

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use e2e::standin::*;
use ipc_types::executor::RunResult;
use ipc_types::pool::{ParamArg, PoolCommand, PoolCommandKind};
use ipc_types::wire::{Flag, Tag, WireEnum};
use ipc_types::{Name, Pose2, Resource};
use runtime::channel::Sender;
use runtime::domain::OwnedDomain;

/// A command wrong in one checked place (chosen by `k`), random everywhere else.
fn hostile_command(rng: &mut seeded_rng::SplitMix64, k: u64) -> PoolCommand {
    let mut c = PoolCommand {
        life: rng.next_u64(),
        id: rng.next_u64(),
        attempt: rng.next_u64() as u32,
        notice: rng.next_u64() as u32,
        sender: Name::new("hostile"),
        kind: Tag::from_raw(rng.below(PoolCommandKind::ALL.len()) as u32),
        task_id: rng.next_u64(),
        action_id: rng.next_u64(),
        priority: f64::from_bits(rng.next_u64()),
        has_priority: Flag::from_raw(rng.below(2) as u8),
        instances: rng.next_u64() as u32,
        event_object: rng.next_u64(),
        location: Pose2 {
            x: f64::NAN,
            y: f64::INFINITY,
            theta: f64::from_bits(rng.next_u64()),
        },
        el_id: rng.next_u64(),
        ..Default::default()
    };
    let _ = c.params.push(ParamArg::default());
    match k % 4 {
        0 => c.kind = Tag::from_raw(PoolCommandKind::ALL.len() as u32 + rng.below(1000) as u32),
        1 => c.join_set = Flag::from_raw(2 + rng.below(250) as u8),
        2 => c.params.set_raw_len(u32::MAX - rng.below(1000) as u32),
        _ => {
            // A name with a byte no name has, or past its length, or a length past its room.
            let mut bytes = *b"ptu\0\0\0\0\0\0\0\0\0\0\0\0\0";
            bytes[rng.below(Resource::MAX)] = b'/';
            let len = if rng.below(2) == 0 {
                3
            } else {
                17 + rng.below(1000) as u32
            };
            c.origin.pool = Resource::from_raw(len, bytes);
        }
    }
    c
}

#[test]
fn a_pool_drops_what_means_nothing_on_its_channels_and_goes_on_unchanged() {
    let root = tempfile::tempdir().expect("tmp");
    let lib = root.path().join("lib");
    std::fs::create_dir_all(&lib).expect("lib");
    write_visit_library(&lib);
    let d = OwnedDomain::unique("wire", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let state = root.path().join("state");
    let mut child = Command::new(e2e::binary("action-pool"))
        .args(["--robot", "test", "--domain", &d.prefix])
        .arg("--domain-root")
        .arg(&d.root)
        .args(["--resource", "base", "--state-dir"])
        .arg(&state)
        .arg("--library")
        .arg(&lib)
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn action-pool");
    let mut stderr = child.stderr.take().expect("stderr");
    let log = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let pool = Pool(child);
    let robot = Robot::open(&node, &names);
    assert_eq!(robot.add_task(1).status, ipc_types::ReplyStatus::Ok);
    let before = robot.status_where(|s| s.tasks == 1);

    let results: Sender<RunResult> =
        Sender::open(&node, &names.exec_result(Resource::named("base"))).expect("results");
    let mut rng = seeded_rng::SplitMix64::seeded(18);
    for k in 0..400 {
        robot
            .commands
            .send(hostile_command(&mut rng, k))
            .expect("send");
        let mut r = RunResult {
            life: rng.next_u64(),
            run_id: rng.next_u64(),
            outcome: Tag::from_raw(3 + rng.below(100) as u32),
            severity: Tag::from_raw(rng.next_u64() as u32),
            elapsed_s: f64::NAN,
            ..Default::default()
        };
        r.returns.set_raw_len(rng.next_u64() as u32 | 64);
        results.send(r).expect("send");
        if k % 50 == 0 {
            // Let the pool's queues drain (each holds a bounded number of samples).
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    // Still there, and it did nothing the hostile samples asked for.
    let deadline = Instant::now() + Duration::from_secs(10);
    assert_eq!(robot.add_task(2).status, ipc_types::ReplyStatus::Ok);
    let after = robot.status_where(|s| s.tasks == 2);
    assert!(Instant::now() < deadline);
    assert_eq!(after.life, before.life, "the same life: it never restarted");
    let running = apctl_in(&d, &["pool", "status", "--pool", "base"]);
    assert!(
        running.status.success(),
        "{}",
        String::from_utf8_lossy(&running.stderr)
    );
    drop(pool);
    let log = log.join().expect("log");
    assert!(log.contains("a sample dropped"), "{log}");
    assert!(
        !log.contains("panicked"),
        "the pool never panics on what it reads: {log}"
    );
}

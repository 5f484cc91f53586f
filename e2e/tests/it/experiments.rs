//! The thesis's experiments (Table 7.1) on the simulated robot, as a user runs them with
//! `apctl experiment`: the whole process graph launched by `ap-launch` in a domain of its own.

use e2e::run;

/// One launched robot at a time: an experiment runs its simulator ten times faster than real
/// time and expects the machine to keep up, as it does for a user who runs one. Two robots on the
/// two cores here starve each other's services (the harness runs tests on a thread per core):
/// pictures taken from where the robot no longer is, listings overwritten before the recorder
/// read them.
static ONE_ROBOT: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_robot() -> std::sync::MutexGuard<'static, ()> {
    // A test that failed while it held the robot poisons the lock; the next one may still run.
    ONE_ROBOT
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn ok_run(args: &[&str]) -> (bool, String, String) {
    let _robot = one_robot();
    let out = run("apctl", args);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Fails with the run's output, keeping its artefacts (the recording, launch.log) where the
/// message says and quoting the robot's warnings and errors, so a failure can be read afterwards.
fn keep_if(passed: bool, out: tempfile::TempDir, stdout: &str, stderr: &str) -> tempfile::TempDir {
    if passed {
        return out;
    }
    let kept = out.keep();
    let log = walk_for(&kept, "launch.log")
        .and_then(|f| std::fs::read_to_string(f).ok())
        .unwrap_or_default();
    let notable: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("warning:") || l.contains("error:"))
        .take(120)
        .collect();
    panic!(
        "{stdout}{stderr}\nartefacts kept in {}; the robot's warnings and errors:\n{}",
        kept.display(),
        notable.join("\n")
    );
}

/// Runs experiment `name` (seed 1), failing with its output and artefacts kept unless it passed;
/// its artefacts' directory (kept while the first value lives) and its `summary.json`.
fn passing(name: &str) -> (tempfile::TempDir, std::path::PathBuf, serde_json::Value) {
    let out = tempfile::tempdir().expect("tmp");
    let dir = out.path().to_str().expect("utf-8").to_string();
    let (passed, stdout, stderr) = ok_run(&["experiment", name, "--out", &dir]);
    let out = keep_if(passed, out, &stdout, &stderr);
    let run = out.path().join(format!("{name}-seed1"));
    let summary = serde_json::from_str(
        &std::fs::read_to_string(run.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    (out, run, summary)
}

/// The first file named `name` under `dir`.
fn walk_for(dir: &std::path::Path, name: &str) -> Option<std::path::PathBuf> {
    for e in std::fs::read_dir(dir).ok()?.flatten() {
        let p = e.path();
        if p.is_dir() {
            if let Some(f) = walk_for(&p, name) {
                return Some(f);
            }
        } else if p.file_name().is_some_and(|n| n == name) {
            return Some(p);
        }
    }
    None
}

#[test]
fn experiment_3_pose_reservation_on_rolloottori_ends_every_action_at_its_place_without_touching_a_wall()
 {
    let out = tempfile::tempdir().expect("tmp");
    let dir = out.path().to_str().expect("utf-8").to_string();
    let (passed, stdout, stderr) = ok_run(&[
        "experiment",
        "pose-reservation",
        "--seed",
        "2",
        "--actions",
        "6",
        "--out",
        &dir,
    ]);
    assert!(passed, "{stdout}{stderr}");
    let run_dir = out.path().join("pose-reservation-seed2");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(run_dir.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    assert_eq!(summary["passed"], true);
    assert_eq!(summary["wall_contacts"], 0);
    let visits = summary["visits"].as_array().expect("visits");
    assert_eq!(visits.len(), 6);
    for v in visits {
        let off = v["off_m"].as_f64().expect("ended");
        assert!(off <= 0.25, "{v}");
    }
    let svg = std::fs::read_to_string(run_dir.join("timeline.svg")).expect("timeline.svg");
    assert!(svg.starts_with("<svg") && svg.contains("base pool"));
    // The timeline can be drawn again from the run's recording.
    let (ok, printed, err) = ok_run(&["timeline", run_dir.to_str().expect("utf-8")]);
    assert!(ok, "{err}");
    assert!(printed.trim().ends_with("timeline.svg"));
    // The monitor steps through the recording: at its end every Action has gone from the pool.
    let (ok, frame, err) = ok_run(&[
        "monitor",
        "--replay",
        run_dir.to_str().expect("utf-8"),
        "--once",
    ]);
    assert!(ok, "{err}");
    assert!(
        frame.contains("replay at") && frame.contains("base"),
        "{frame}"
    );
    // A recording cut short, or a file that is none, is one clear error, not a panic.
    let whole = std::fs::read(run_dir.join("run.mcap")).expect("run.mcap");
    let cut = out.path().join("cut.mcap");
    std::fs::write(&cut, &whole[..whole.len() / 2]).expect("write");
    let notes = out.path().join("notes.txt");
    std::fs::write(&notes, "not a recording\n").expect("write");
    for (file, says) in [
        (&cut, "damaged or cut short"),
        (&notes, "not an MCAP recording"),
    ] {
        let (ok, _, err) = ok_run(&["timeline", file.to_str().expect("utf-8")]);
        assert!(
            !ok && err.contains(says) && !err.contains("panicked"),
            "{err}"
        );
        assert!(
            err.contains(file.to_str().expect("utf-8")),
            "names the file: {err}"
        );
    }
}

/// §5.6.1 through the processes, with the shipped `LookThreeWays.xml` and Action-level
/// `<Remote>`s: the PTU pool runs each remote Action once; during the mutual one the base pool
/// holds its Resource, during the monitored one the base is free but the Task waits, and the
/// unmonitored one does not hold the Task back.
#[test]
fn remote_modes_mutual_holds_the_base_monitored_holds_the_task_unmonitored_holds_nothing() {
    let out = tempfile::tempdir().expect("tmp");
    let dir = out.path().to_str().expect("utf-8").to_string();
    let (passed, stdout, stderr) = ok_run(&["experiment", "remote-modes", "--out", &dir]);
    assert!(passed, "{stdout}{stderr}");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.path().join("remote-modes-seed1").join("summary.json"))
            .expect("summary.json"),
    )
    .expect("JSON");
    modes_held(&summary, "Look together");
}

/// The remote modes' runs in `summary`, in order: the mutual one's origin (`mutual_origin`) held
/// the base, the monitored one left it free while its Task waited, the unmonitored one's Task
/// ended before that run did.
fn modes_held(summary: &serde_json::Value, mutual_origin: &str) {
    let runs = summary["remote"]["runs"].as_array().expect("runs");
    let modes: Vec<&str> = runs.iter().filter_map(|r| r["mode"].as_str()).collect();
    assert_eq!(modes, ["mutual", "monitored", "unmonitored"], "{summary}");
    assert!(
        runs[0]["base_at_start"]
            .as_str()
            .is_some_and(|b| b.starts_with(mutual_origin)),
        "{summary}"
    );
    assert_eq!(runs[1]["base_at_end"], "", "{summary}");
    assert_eq!(runs[1]["base_tasks_at_end"], 1, "{summary}");
    assert!(
        summary["remote"]["task_ended_s"].as_f64().expect("ended")
            <= runs[2]["ended_s"].as_f64().expect("ended"),
        "{summary}"
    );
}

/// The three kinds of remote Action across two robots (docs/bridge.md): Rolloottori's base pool
/// sends them to MARY's PTU pool, the two robots in domains of their own joined by their bridges
/// over Zenoh; each mode holds what it holds within one robot, and MARY's launch log is kept
/// beside Rolloottori's.
#[test]
fn two_robots_the_remote_modes_hold_across_the_bridges_as_within_one_robot() {
    let (_out, run, summary) = passing("two-robots");
    modes_held(&summary, "Look together with MARY");
    let mary_log = std::fs::read_to_string(run.join("mary-launch.log")).expect("MARY's log");
    assert!(mary_log.contains("robot `mary`"), "{mary_log}");
    assert!(
        mary_log.contains("`rolloottori/base`"),
        "MARY's pool told Rolloottori's base pool:\n{mary_log}"
    );
}

/// MARY's three Resources at once (§5.1): the base visits places, the PTU searches, and the arm
/// points at what the search finds — each pool ran Actions, all three at the same time, none
/// sat with work waiting on another, and the timeline has a lane for each.
#[test]
fn three_pools_the_arm_points_at_what_the_ptu_finds_while_the_base_drives() {
    let (_out, run, summary) = passing("three-pools");
    let pools = summary["three_pools"]["pools"].as_array().expect("pools");
    let names: Vec<&str> = pools.iter().filter_map(|p| p["pool"].as_str()).collect();
    assert_eq!(names, ["base", "ptu", "arm"], "{summary}");
    for p in pools {
        assert!(p["actions_run"].as_u64() > Some(0), "{summary}");
    }
    assert!(
        summary["three_pools"]["all_three_s"].as_f64() > Some(0.0),
        "{summary}"
    );
    let found = summary["three_pools"]["found"].as_array().expect("found");
    assert!(found.iter().any(|f| f[0] == "blue-ball"), "{summary}");
    let svg = std::fs::read_to_string(run.join("timeline.svg")).expect("timeline.svg");
    for lane in ["base pool", "ptu pool", "arm pool"] {
        assert!(svg.contains(lane), "{lane} missing from the timeline");
    }
}

#[test]
fn experiment_1_pose_reservation_on_mary_the_omni_directional_base() {
    let out = tempfile::tempdir().expect("tmp");
    let dir = out.path().to_str().expect("utf-8").to_string();
    let (passed, stdout, stderr) = ok_run(&[
        "experiment",
        "pose-reservation",
        "--config",
        "launch/robots/mary.toml",
        "--seed",
        "3",
        "--actions",
        "5",
        "--out",
        &dir,
    ]);
    assert!(passed, "{stdout}{stderr}");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.path().join("pose-reservation-seed3/summary.json"))
            .expect("summary.json"),
    )
    .expect("JSON");
    assert_eq!(summary["passed"], true);
    assert_eq!(summary["visits"].as_array().map(Vec::len), Some(5));
}

/// Experiment 4 (§7.2.2): the "texture wall segment" Task computes the image poses (Fig. 7.13),
/// the base pool drives to each, the PTU pool takes each picture, the stitch Action makes the
/// texture, and it matches what the simulator painted on the wall.
#[test]
fn experiment_4_texture_mapping_a_wall_segment_matches_the_simulators_ground_truth() {
    let out = tempfile::tempdir().expect("tmp");
    let dir = out.path().to_str().expect("utf-8").to_string();
    let (passed, stdout, stderr) = ok_run(&[
        "experiment",
        "texture-segment",
        "--segment",
        "E-north",
        "--out",
        &dir,
    ]);
    assert!(passed, "{stdout}{stderr}");
    let run_dir = out.path().join("texture-segment-seed1");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(run_dir.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    let t = &summary["textures"][0];
    // 3 m × 1.2 m from 1.5 m: three locations, two pictures at each.
    assert_eq!(t["pictures"], 6, "{summary}");
    assert_eq!(
        (t["width"].as_u64(), t["height"].as_u64()),
        (Some(300), Some(120))
    );
    assert!(
        t["within_24"].as_f64().expect("a share") >= 0.8,
        "{summary}"
    );
    assert!(t["unseen"].as_f64().expect("a share") < 0.02, "{summary}");
    assert_eq!(summary["wall_contacts"], 0);
    // The texture is in the X3D snapshot, on the segment.
    let x3d = std::fs::read_to_string(run_dir.join("world.x3d")).expect("world.x3d");
    let segment = x3d
        .split("<Transform DEF=")
        .find(|part| part.contains("\"E-north\""))
        .expect("the segment in the scene");
    assert!(segment.contains("<ImageTexture"), "{segment}");
    for f in [
        "texture-E-north.png",
        "truth-E-north.png",
        "picture-E-north-00.png",
        "pictures-E-north.json",
        "timeline.svg",
    ] {
        assert!(run_dir.join(f).is_file(), "{f}");
    }
    let svg = std::fs::read_to_string(run_dir.join("timeline.svg")).expect("timeline.svg");
    assert!(svg.contains("ptu pool"), "both pools on the timeline");
}

/// Runs `apctl experiment texture-exception` (with `extra` arguments) and returns its summary.
fn texture_exception(extra: &[&str]) -> (serde_json::Value, std::path::PathBuf, tempfile::TempDir) {
    let out = tempfile::tempdir().expect("tmp");
    let dir = out.path().to_str().expect("utf-8").to_string();
    let mut args = vec!["experiment", "texture-exception", "--out", &dir];
    args.extend_from_slice(extra);
    let (passed, stdout, stderr) = ok_run(&args);
    assert!(passed, "{stdout}{stderr}");
    let name = if extra.contains(&"--no-exception") {
        "texture-exception-without-seed1"
    } else {
        "texture-exception-seed1"
    };
    let run_dir = out.path().join(name);
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(run_dir.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    (summary, run_dir, out)
}

/// Experiment 5 (§7.2.3, §7.2.5 steps 1–6): a visitor stands between the robot and E-north while
/// it takes its pictures. With the "human too close" EL the picture Action is pre-empted by
/// "Track human", "human too far" removes that when the visitor goes, the picture is retaken —
/// and nobody is in the texture.
#[test]
fn experiment_5_with_the_human_too_close_exception_no_person_is_in_the_texture() {
    let (summary, run_dir, _keep) = texture_exception(&[]);
    let t = &summary["textures"][0];
    assert!(
        summary["ptu"]["tracks"].as_u64().expect("tracks") >= 1,
        "{summary}"
    );
    assert!(
        t["person_share"].as_f64().expect("share") <= 0.002,
        "{summary}"
    );
    assert!(t["within_24"].as_f64().expect("share") >= 0.8, "{summary}");
    // The timeline has the EL firings and both pools.
    let svg = std::fs::read_to_string(run_dir.join("timeline.svg")).expect("timeline.svg");
    assert!(svg.contains("ptu pool") && svg.contains("base pool"));
    // The recording has both ELs' firings ...
    let file = run_dir.join("run.mcap");
    let recording = apctl::recording::Recording::open(&file).expect("run.mcap reads back");
    let fired: Vec<String> = recording
        .decoded::<apctl::record::messages::ElEventMsg>(|t| t == "/el/events")
        .expect("EL events")
        .into_iter()
        .filter(|(_, e)| e.event == "Fired")
        .map(|(_, e)| e.kind)
        .collect();
    assert!(fired.iter().any(|k| k == "human_too_close"), "{fired:?}");
    assert!(fired.iter().any(|k| k == "human_too_far"), "{fired:?}");
    // ... and a reader that is not ours reads it whole, every message of a Foxglove schema valid
    // against the schema Foxglove publishes.
    if let Some((ok, report)) = e2e::independent::read(&file) {
        eprintln!("independent reader: {report:#}");
        assert!(ok, "{report:#}");
        let channels = report["channels"].as_array().expect("channels");
        for (topic, schema) in [
            ("/tf", "foxglove.FrameTransform"),
            ("/base/pose", "foxglove.PoseInFrame"),
            ("/laser", "foxglove.LaserScan"),
            ("/ptu/image", "foxglove.CompressedImage"),
            ("/world/scene", "foxglove.SceneUpdate"),
            ("/el/events", "actionpool.ElEvent"),
            ("/pool/ptu/selection", "actionpool.Selection"),
        ] {
            let c = channels
                .iter()
                .find(|c| c["topic"] == topic)
                .unwrap_or_else(|| panic!("no {topic}: {report:#}"));
            assert_eq!(c["schema"], schema, "{c}");
            assert!(c["messages"].as_u64().expect("count") > 0, "{c}");
            if schema.starts_with("foxglove.") {
                assert_eq!(c["validated"], c["messages"], "{c}");
            }
        }
    }
}

/// ... and without it, on the same seed, the visitor is in the texture.
#[test]
fn experiment_5_without_the_exception_the_visitor_is_in_the_texture() {
    let (summary, _run_dir, _keep) = texture_exception(&["--no-exception"]);
    let t = &summary["textures"][0];
    assert_eq!(summary["ptu"]["tracks"], 0, "{summary}");
    assert!(
        t["person_share"].as_f64().expect("share") > 0.01,
        "{summary}"
    );
}

/// Experiment 6 (§7.2.4, Fig. 7.22): every wall segment with the exception, and "greet humans"
/// sharing the PTU. A greeter stands by the way into room D: they are greeted while the base pool
/// works (driving to an image location), and every segment ends textured, nobody in its texture.
#[test]
fn experiment_6_segments_and_greeting_a_greeting_while_the_base_works_and_every_segment_textured() {
    let out = tempfile::tempdir().expect("tmp");
    let dir = out.path().to_str().expect("utf-8").to_string();
    let (passed, stdout, stderr) = ok_run(&["experiment", "texture-segments", "--out", &dir]);
    let run_dir = out.path().join("texture-segments-seed1");
    let _out = keep_if(passed, out, &stdout, &stderr);
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(run_dir.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    let greetings = summary["greetings"].as_array().expect("greetings");
    assert!(
        greetings.iter().any(|g| g["base_running"] != ""),
        "a greeting while the base pool ran an Action: {summary}"
    );
    let textures = summary["textures"].as_array().expect("textures");
    let names: Vec<&str> = textures
        .iter()
        .filter_map(|t| t["segment"].as_str())
        .collect();
    assert_eq!(names, ["E-north", "B-south", "D-west"]);
    for t in textures {
        assert!(t["textured_s"].as_f64().is_some(), "{t}");
        assert!(t["person_share"].as_f64().expect("share") <= 0.002, "{t}");
    }
    assert_eq!(summary["wall_contacts"], 0);
    // The greeting is on the timeline: the PTU pool ran "Greet human".
    assert!(
        summary["ptu"]["greets"].as_u64().expect("greets") >= 1,
        "{summary}"
    );
    // The recording saw every picture Action the PTU pool ran (the summary counts them from
    // the pool's statuses) start and end, though each lives a fraction of a second, and the
    // EL instances come and go in the EL listing.
    let recording =
        apctl::recording::Recording::open(&run_dir.join("run.mcap")).expect("run.mcap reads back");
    let events = recording
        .decoded::<apctl::record::messages::PoolEventMsg>(|t| t == "/pool/ptu/events")
        .expect("pool events");
    let pictures = |event: &str| {
        let mut ids: Vec<u64> = events
            .iter()
            .filter(|(_, e)| e.event == event && e.name == "Take image")
            .map(|(_, e)| e.action)
            .collect();
        ids.sort_unstable();
        ids.dedup();
        ids.len() as u64
    };
    let ran = summary["ptu"]["pictures"].as_u64().expect("pictures");
    assert_eq!(pictures("action started"), ran, "{events:?}");
    assert_eq!(pictures("action ended"), ran, "{events:?}");
    let counts = recording.counts();
    let el_listings = counts.iter().find(|(topic, _, _)| topic == "/el/listing");
    assert!(el_listings.is_some_and(|(_, _, n)| *n > 1), "{counts:?}");
}

/// Experiment 2 (§7.1.2): on MARY, "photograph a human" and the permanent, lower-priority "search
/// for an object" share the PTU: the person who walks through the lab is photographed (their
/// texture shows them) and the ball is found and placed in the world model where it is.
#[test]
fn experiment_2_photograph_a_human_and_search_for_an_object_share_the_ptu() {
    let out = tempfile::tempdir().expect("tmp");
    let dir = out.path().to_str().expect("utf-8").to_string();
    let (passed, stdout, stderr) = ok_run(&[
        "experiment",
        "photograph-search",
        "--duration",
        "80",
        "--out",
        &dir,
    ]);
    assert!(passed, "{stdout}{stderr}");
    let run_dir = out.path().join("photograph-search-seed1");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(run_dir.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    let p = &summary["photo"];
    assert!(p["searches"].as_u64().expect("searches") > 0, "{summary}");
    assert!(
        p["photographs"].as_u64().expect("photographs") > 0,
        "{summary}"
    );
    let shown = p["photographed"]
        .as_array()
        .expect("photographed")
        .iter()
        .filter(|x| x["person_share"].as_f64().unwrap_or(0.0) >= 0.05)
        .count();
    assert!(shown >= 1, "someone's texture shows them: {summary}");
    let found = p["found"].as_array().expect("found");
    assert_eq!(found.len(), 1, "{summary}");
    assert_eq!(found[0][0], "blue-ball");
    assert!(found[0][2].as_f64().expect("off") <= 0.5, "{summary}");
    let x3d = std::fs::read_to_string(run_dir.join("world.x3d")).expect("world.x3d");
    assert!(x3d.contains("blue-ball"), "the ball is in the snapshot");
}

/// The processes whose command line names `needle` (the services of one launched robot name its
/// domain), zombies left out.
fn processes_naming(needle: &str) -> Vec<u32> {
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    dir.filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .is_ok_and(|c| String::from_utf8_lossy(&c).contains(needle))
        })
        .collect()
}

/// Looks every 100 ms, for at most `limit`, until `done` holds (a watchdog, not a measure).
fn eventually(limit: std::time::Duration, mut done: impl FnMut() -> bool) -> bool {
    let until = std::time::Instant::now() + limit;
    while std::time::Instant::now() < until {
        if done() {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    done()
}

/// However `apctl experiment` ends — asked to stop, or killed outright — the robot it launched
/// stops with it: no launcher, no service is left running.
#[test]
fn an_experiment_stopped_by_a_signal_takes_its_robot_with_it() {
    use nix::sys::signal::{Signal, kill};
    let _robot = one_robot();
    for signal in [Signal::SIGTERM, Signal::SIGKILL] {
        let out = tempfile::tempdir().expect("tmp");
        let mut apctl = std::process::Command::new(e2e::binary("apctl"))
            .args(["experiment", "pose-reservation", "--actions", "3", "--out"])
            .arg(out.path())
            .current_dir(e2e::repo())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("apctl");
        let domain = format!("apx{}_1", apctl.id());
        assert!(
            eventually(std::time::Duration::from_secs(60), || {
                processes_naming(&domain).len() >= 10
            }),
            "the robot comes up: {:?}",
            processes_naming(&domain)
        );
        // Well into the run: apctl is waiting on the robot when the signal comes.
        std::thread::sleep(std::time::Duration::from_secs(3));
        let pid = nix::unistd::Pid::from_raw(i32::try_from(apctl.id()).expect("pid"));
        kill(pid, signal).expect("signal");
        apctl.wait().expect("apctl ends");
        assert!(
            eventually(std::time::Duration::from_secs(30), || {
                processes_naming(&domain).is_empty()
            }),
            "after {signal:?} to apctl these still run: {:?}",
            processes_naming(&domain)
        );
    }
}

/// Experiment 6 while every kind of service is killed with SIGKILL, one each second, the launcher
/// restarting each (ARCHITECTURE.md, "Conversations"): it still passes — every segment textured
/// with nobody in it, a greeting while the base works — no acknowledged Task vanished, and no
/// fresh command was taken for a duplicate.
#[test]
fn experiment_6_passes_while_every_service_is_killed_in_turn() {
    let out = tempfile::tempdir().expect("tmp");
    let dir = out.path().to_str().expect("utf-8").to_string();
    let (passed, stdout, stderr) = ok_run(&[
        "experiment",
        "texture-segments",
        "--chaos",
        "1",
        "--chaos-order",
        "each",
        "--out",
        &dir,
    ]);
    let run_dir = out.path().join("texture-segments-seed1");
    let _out = keep_if(passed, out, &stdout, &stderr);
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(run_dir.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    let chaos = &summary["chaos"];
    let killed: Vec<&str> = chaos["per_service"]
        .as_array()
        .expect("per service")
        .iter()
        .filter_map(|s| s["service"].as_str())
        .collect();
    for service in [
        "world-model",
        "event-listener",
        "sim",
        "base-control",
        "ptu-control",
        "pose-forwarder",
        "leg-detector",
        "object-search",
        "executor-base",
        "executor-ptu",
        "pool-base",
        "pool-ptu",
    ] {
        assert!(killed.contains(&service), "{service} was killed: {chaos}");
    }
    assert_eq!(chaos["vanished"], 0, "{chaos}");
    assert_eq!(chaos["fresh_duplicates"], 0, "{chaos}");
    assert!(
        chaos["tasks"].as_array().is_some_and(|t| t.len() >= 4),
        "the Tasks added are followed: {chaos}"
    );
    for t in summary["textures"].as_array().expect("textures") {
        assert!(t["textured_s"].as_f64().is_some(), "{t}");
        assert!(t["person_share"].as_f64().expect("share") <= 0.002, "{t}");
    }
    assert!(
        summary["greetings"]
            .as_array()
            .expect("greetings")
            .iter()
            .any(|g| g["base_running"] != ""),
        "{summary}"
    );
}

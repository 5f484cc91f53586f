//! Two robots, one network (thesis §5.6.1 across robots, docs/bridge.md): Rolloottori and MARY
//! are launched side by side, each in an iceoryx2 domain of its own, joined only by their
//! bridges over Zenoh (Rolloottori's listens on loopback, MARY's connects; each accepts the
//! other's pool commands with a user and password, and imports the other robot). The shipped
//! Task `LookThreeWaysAtMary.xml`, added to Rolloottori's base pool, sends MARY's PTU pool a
//! "Look and dwell" three times, one set each: mutual (Rolloottori's base held while MARY looks),
//! monitored (the Task waits, the base is free) and unmonitored (the Task goes on).
//!
//! It is judged as remote-modes is, with Rolloottori's base pool against MARY's PTU pool: the
//! statuses of both, read on this host from each robot's own domain. Each robot's simulator keeps
//! its own robot time, MARY's started later; her pool's stamps are put on Rolloottori's clock by
//! the difference of the two simulators' latest ground-truth stamps, taken at each look (both
//! publish hundreds a second, so the difference is good to a few milliseconds).

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, bail};
use ipc_types::pool::PoolStatus;
use ipc_types::sim::SimTruth;
use ipc_types::{Resource, Stamp};
use runtime::channel::Receiver;

use super::remote::{Judged, add_task, follow_pools};
use super::{Args, Config, Follow, Part, Summary, launch_part};

const TASK: &str = "LookThreeWaysAtMary.xml";
const MARY: &str = "launch/robots/mary.toml";

/// A TCP port on loopback that nothing listens on now (Rolloottori's bridge listens there).
fn free_port() -> anyhow::Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").context("finding a free port")?;
    Ok(l.local_addr()?.port())
}

/// Each robot's Zenoh login (a user and password, and the dictionary of both users) in `dir`:
/// the paths of Rolloottori's and MARY's configuration files.
fn logins(dir: &Path) -> anyhow::Result<(PathBuf, PathBuf)> {
    let dir = std::path::absolute(dir)?;
    let users = dir.join("users.txt");
    std::fs::write(&users, "rolloottori:r0lloottori\nmary:m4ry\n")?;
    let login = |user: &str, password: &str| -> anyhow::Result<PathBuf> {
        let path = dir.join(format!("{user}-zenoh.json5"));
        std::fs::write(
            &path,
            format!(
                "{{ transport: {{ auth: {{ usrpwd: {{ user: \"{user}\", password: \"{password}\", dictionary_file: \"{}\" }} }} }} }}\n",
                users.display()
            ),
        )?;
        Ok(path)
    };
    Ok((login("rolloottori", "r0lloottori")?, login("mary", "m4ry")?))
}

/// The `--set`s of a robot's `[bridge]`: `endpoints` (its `listen` and `connect`), accepting pool
/// commands, importing `other`, logging in with `login`.
fn bridge(endpoints: &[(&str, String)], other: &str, login: &Path) -> Vec<String> {
    let mut sets: Vec<String> = (endpoints.iter())
        .map(|(key, endpoint)| format!("bridge.{key}=[\"{endpoint}\"]"))
        .collect();
    sets.extend([
        "bridge.accept=[\"*/pool/command\"]".to_string(),
        format!("bridge.import=[\"{other}\"]"),
        format!("bridge.zenoh_config=\"{}\"", login.display()),
    ]);
    sets
}

pub fn run(
    a: &Args,
    config: &Config,
    world: &sim::world::World,
    dir: &Path,
    world_file: Option<&Path>,
) -> anyhow::Result<Summary> {
    if config.robot != "rolloottori" {
        bail!("two-robots runs Rolloottori with MARY (launch/robots/rolloottori.toml)");
    }
    let (rolloottori_login, mary_login) = logins(dir)?;
    let at = format!("tcp/127.0.0.1:{}", free_port()?);
    let text = std::fs::read_to_string(MARY).with_context(|| format!("reading {MARY}"))?;
    let mary_config: Config = toml::from_str(&text).map_err(|e| anyhow::anyhow!("{MARY}: {e}"))?;
    let main = Part {
        sets: bridge(&[("listen", at.clone())], "mary", &rolloottori_login),
        ..Part::main(a)
    };
    let graph = super::launch_part(a, &main, config, dir, &world.name, world_file)?;
    let mary_part = Part {
        config_path: PathBuf::from(MARY),
        suffix: "_mary",
        log: "mary-launch.log",
        sets: bridge(
            &[("listen", "none".into()), ("connect", at.clone())],
            "rolloottori",
            &mary_login,
        ),
        recording: (!a.no_record).then_some("mary.mcap"),
    };
    let mary = launch_part(a, &mary_part, &mary_config, dir, "mary-lab", None)?;
    eprintln!("  the robots' bridges meet at {at} (Zenoh, user and password)");
    let robot = &graph.robot;
    let mut follow = Follow::open(robot)?;
    follow.start_chaos(a, robot)?;
    let mary_ptu: Receiver<PoolStatus> = Receiver::open(
        &mary.robot.node,
        &mary.robot.names.pool_status(Resource::named("ptu")),
    )?;
    let mary_truth: Receiver<SimTruth> =
        Receiver::open(&mary.robot.node, &mary.robot.names.truth())?;
    let (mut mary_now, mut behind) = (None, Vec::new());
    add_task(robot, TASK, "Rolloottori's base pool")?;
    let deadline = graph.started + Duration::from_secs_f64(a.timeout);
    // Rolloottori's base pool and MARY's PTU pool (Rolloottori's own PTU is not in this), MARY's
    // on Rolloottori's clock.
    let log = follow_pools(
        |t| {
            let mut seen: Vec<(Resource, PoolStatus)> = (follow.step(t)?.into_iter())
                .filter(|(pool, _)| pool.as_str() == "base")
                .collect();
            mary_truth.drain(|x| mary_now = Some(x.stamp.as_secs_f64()))?;
            let Some(mary_now) = mary_now else {
                return Ok(seen);
            };
            let offset = follow.now() - mary_now;
            behind.push(offset);
            mary_ptu.drain(|s| {
                let stamp = Stamp::from_secs_f64(s.stamp.as_secs_f64() + offset);
                seen.push((Resource::named("ptu"), PoolStatus { stamp, ..*s }));
            })?;
            Ok(seen)
        },
        deadline,
    )?;
    if let (Some(first), Some(last)) = (behind.first(), behind.last()) {
        eprintln!(
            "  MARY's robot time ran {first:.2} s behind Rolloottori's at the start, {last:.2} s at the end; her times above are on Rolloottori's clock"
        );
    }
    let mut run = Judged::end(follow, robot, graph.started, log)?;
    drop((mary_ptu, mary_truth));
    run.recorded = graph.stop();
    // Her recording, mary.mcap, stays beside run.mcap (its summary is not in summary.json).
    let _ = mary.stop();
    run.report(
        a,
        dir,
        TASK,
        "across two robots' bridges: mutual held Rolloottori's base, monitored held only the Task, unmonitored did not wait",
    )
}

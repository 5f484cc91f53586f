//! One hop between two hosts (docs/bridge.md): a ping-pong between two network namespaces joined
//! by a veth pair, each with its own iceoryx2 domain, through two `ap-bridge`s (our services over
//! iceoryx2's link and Zenoh) against raw Zenoh publish-subscribe between the same namespaces in
//! the same run. One way is half the round trip. Without root (no namespaces) both run on
//! loopback in one namespace, and the output says so.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use iceoryx2::prelude::*;
use ipc_types::Resource;
use ipc_types::el::ElEvent;
use ipc_types::services::ServiceNames;
use runtime::channel::{Ipc, Receiver, Sender};
use runtime::domain::OwnedDomain;

/// The two hosts: namespaces and the address the ping side listens on.
pub(crate) struct Hosts {
    pub(crate) namespaces: Option<(String, String)>,
    pub(crate) ping_ip: String,
}

fn ip(args: &[&str]) -> bool {
    Command::new("ip")
        .args(args)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

impl Hosts {
    /// Two namespaces if this process may make them, else loopback.
    pub(crate) fn new() -> Self {
        let n = std::process::id() % 250;
        let (a, b) = (format!("apb{n}a"), format!("apb{n}b"));
        let (va, vb) = (format!("vb{n}a"), format!("vb{n}b"));
        let made = ip(&["netns", "add", &a])
            && ip(&["netns", "add", &b])
            && ip(&["-n", &a, "link", "set", "lo", "up"])
            && ip(&["-n", &b, "link", "set", "lo", "up"])
            && ip(&[
                "link", "add", &va, "netns", &a, "type", "veth", "peer", "name", &vb, "netns", &b,
            ])
            && ip(&[
                "-n",
                &a,
                "addr",
                "add",
                &format!("10.78.{n}.1/24"),
                "dev",
                &va,
            ])
            && ip(&[
                "-n",
                &b,
                "addr",
                "add",
                &format!("10.78.{n}.2/24"),
                "dev",
                &vb,
            ])
            && ip(&["-n", &a, "link", "set", &va, "up"])
            && ip(&["-n", &b, "link", "set", &vb, "up"]);
        if made {
            Self {
                namespaces: Some((a, b)),
                ping_ip: format!("10.78.{n}.1"),
            }
        } else {
            let _ = ip(&["netns", "del", &a]);
            let _ = ip(&["netns", "del", &b]);
            Self {
                namespaces: None,
                ping_ip: "127.0.0.1".into(),
            }
        }
    }

    /// A command run on the ping host (`true`) or the echo host.
    pub(crate) fn command(&self, ping_host: bool, program: &std::path::Path) -> Command {
        match &self.namespaces {
            Some((a, b)) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", if ping_host { a } else { b }])
                    .arg(program);
                c
            }
            None => Command::new(program),
        }
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        if let Some((a, b)) = &self.namespaces {
            let _ = ip(&["netns", "del", a]);
            let _ = ip(&["netns", "del", b]);
        }
    }
}

/// A child stopped with SIGTERM when dropped.
pub(crate) struct Stopped(pub(crate) Child);

impl Drop for Stopped {
    fn drop(&mut self) {
        let _ = nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(self.0.id() as i32),
            nix::sys::signal::Signal::SIGTERM,
        );
        let _ = self.0.wait();
    }
}

pub(crate) fn beside(name: &str) -> anyhow::Result<std::path::PathBuf> {
    let p = std::env::current_exe()?.with_file_name(name);
    if !p.is_file() {
        bail!(
            "{} is not built (cargo build --release --workspace)",
            p.display()
        );
    }
    Ok(p)
}

/// The robot names of the two sides.
const PING: &str = "benchping";
const ECHO: &str = "benchecho";
const PORT: u16 = 7461;
const ZENOH_PORT: u16 = 7462;

/// `ap-bench bridge`: both cases, `rounds` round trips each, alternating `repeats` times.
pub fn run(rounds: usize, repeats: usize) -> anyhow::Result<()> {
    let hosts = Hosts::new();
    let me = std::env::current_exe()?;
    let bridge = beside("ap-bridge")?;
    const CASES: [(&str, &str); 3] = [
        ("zenoh", "raw Zenoh publish-subscribe"),
        ("bridged", "ap-bridge, the default exports"),
        ("bridged-one", "ap-bridge, only the measured channel"),
    ];
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); CASES.len()];
    for _ in 0..repeats.max(1) {
        for (i, (case, _)) in CASES.iter().enumerate() {
            let port = if *case == "zenoh" { ZENOH_PORT } else { PORT };
            let endpoint = format!("tcp/{}:{port}", hosts.ping_ip);
            let root = tempfile::tempdir()?;
            let side = |ping: bool| {
                let mut c = hosts.command(ping, &me);
                c.args([
                    "bridge-side",
                    "--case",
                    case,
                    "--rounds",
                    &rounds.to_string(),
                ])
                .args(["--endpoint", &endpoint])
                .arg("--bridge")
                .arg(&bridge)
                .arg("--root")
                .arg(root.path());
                if ping {
                    c.arg("--ping");
                }
                c
            };
            let echo = Stopped(
                side(false)
                    .stdout(Stdio::null())
                    .spawn()
                    .context("echo side")?,
            );
            let out = side(true).output().context("ping side")?;
            drop(echo);
            if !out.status.success() {
                bail!(
                    "the ping side of `{case}` failed: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            times[i].extend(
                String::from_utf8_lossy(&out.stdout)
                    .lines()
                    .filter_map(|l| l.parse::<f64>().ok()),
            );
        }
    }
    let where_ = match &hosts.namespaces {
        Some(_) => "two network namespaces joined by a veth pair",
        None => "loopback in one namespace (no root: no network namespaces)",
    };
    println!(
        "one-way latency, half a round trip, {where_}, {} round trips per case",
        times[0].len()
    );
    println!(
        "{:<44} {:>10} {:>10} {:>14}",
        "case", "p50", "p99", "p50 / Zenoh"
    );
    let raw = summary(&times[0]).0;
    for ((_, what), t) in CASES.iter().zip(&times) {
        let (p50, p99) = summary(t);
        println!(
            "{what:<44} {:>10} {:>10} {:>14.2}",
            us(p50),
            us(p99),
            p50 / raw
        );
    }
    Ok(())
}

fn summary(v: &[f64]) -> (f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let at = |p| percentile::percentile(&s, p).unwrap_or(f64::NAN);
    (at(0.5), at(0.99))
}

fn us(ns: f64) -> String {
    format!("{:.1} µs", ns / 1000.0)
}

/// One side of a case, run in its namespace: prints each round's one-way time [ns] (ping).
pub fn side(
    case: &str,
    ping: bool,
    rounds: usize,
    endpoint: &str,
    bridge: &std::path::Path,
    root: &std::path::Path,
) -> anyhow::Result<()> {
    match case {
        "bridged" => bridged_side(ping, rounds, endpoint, bridge, root, false),
        "bridged-one" => bridged_side(ping, rounds, endpoint, bridge, root, true),
        "zenoh" => zenoh_side(ping, rounds, endpoint),
        other => bail!("unknown case `{other}`"),
    }
}

/// A sample that says "round `n`": an EL event with the round as its task id.
fn event(n: u64) -> ElEvent {
    ElEvent {
        task_id: n,
        pool: Resource::named("base"),
        ..Default::default()
    }
}

/// Our side of a bridged hop: this robot's services in a domain of its own, its bridge, and the
/// other side's `el/event` mirrored here.
fn bridged_side(
    ping: bool,
    rounds: usize,
    endpoint: &str,
    bridge: &std::path::Path,
    root: &std::path::Path,
    only_events: bool,
) -> anyhow::Result<()> {
    let (me, peer) = if ping { (PING, ECHO) } else { (ECHO, PING) };
    let domain_root = root.join(me);
    std::fs::create_dir_all(&domain_root)?;
    let domain = OwnedDomain::unique(me, &domain_root)?;
    let node = NodeBuilder::new()
        .config(&domain.config)
        .create::<Ipc>()
        .context("node")?;
    let (names, peer_names) = (ServiceNames::new(me)?, ServiceNames::new(peer)?);
    let resources = ipc_types::resources::Resources::default();
    let _created = runtime::channel::create_robot(&node, &names, &resources.names())?;
    let mut cmd = Command::new(bridge);
    cmd.args(["--robot", me, "--domain", &domain.prefix, "--import", peer])
        .arg("--domain-root")
        .arg(&domain_root)
        .args(["--resources", &resources.to_string()])
        .args(["--parent", &std::process::id().to_string()])
        .args(match only_events {
            // Only the channel measured crosses (the link walks every bridge at each wake-up).
            true => vec!["--export", "el/event"],
            false => Vec::new(),
        })
        .env("RUST_LOG", "warn");
    match ping {
        true => cmd.args(["--listen", endpoint]),
        false => cmd.args(["--listen", "none", "--connect", endpoint]),
    };
    let _bridge = Stopped(cmd.spawn().context("ap-bridge")?);
    let out: Sender<ElEvent> = Sender::open(&node, &names.el_event())?;
    // The peer's events, once its bridge has mirrored them here (setting up, not measuring).
    let deadline = Instant::now() + Duration::from_secs(30);
    let inbox: Receiver<ElEvent> = loop {
        match Receiver::open(&node, &peer_names.el_event()) {
            Ok(r) => break r,
            Err(_) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(50)),
            Err(e) => bail!("{peer}'s events never came over the bridge: {e}"),
        }
    };
    hop(
        ping,
        rounds,
        |n| out.send(event(n)).map(|_| ()).map_err(Into::into),
        |t| {
            let mut seen = Vec::new();
            inbox.wait_until(t, |e| {
                seen.push(e.task_id);
                true
            })?;
            Ok(seen)
        },
    )
}

/// The same hop over raw Zenoh: a publisher and a subscriber on two keys, the same bytes.
fn zenoh_side(ping: bool, rounds: usize, endpoint: &str) -> anyhow::Result<()> {
    use zenoh::Wait;
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, k: &str, v: String| {
        c.insert_json5(k, &v)
            .map_err(|e| anyhow::anyhow!("{k}: {e}"))
    };
    set(&mut c, "mode", "\"peer\"".into())?;
    set(&mut c, "scouting/multicast/enabled", "false".into())?;
    match ping {
        true => set(&mut c, "listen/endpoints", format!("[\"{endpoint}\"]"))?,
        false => set(&mut c, "connect/endpoints", format!("[\"{endpoint}\"]"))?,
    }
    let session = zenoh::open(c)
        .wait()
        .map_err(|e| anyhow::anyhow!("zenoh: {e}"))?;
    let (send_key, receive_key) = if ping {
        ("bench/ping", "bench/pong")
    } else {
        ("bench/pong", "bench/ping")
    };
    let publisher = session
        .declare_publisher(send_key)
        .wait()
        .map_err(|e| anyhow::anyhow!("publisher: {e}"))?;
    let subscriber = session
        .declare_subscriber(receive_key)
        .wait()
        .map_err(|e| anyhow::anyhow!("subscriber: {e}"))?;
    let size = std::mem::size_of::<ElEvent>();
    let send = |n: u64| {
        let mut bytes = vec![0u8; size];
        bytes[..8].copy_from_slice(&n.to_le_bytes());
        publisher
            .put(bytes)
            .wait()
            .map_err(|e| anyhow::anyhow!("put: {e}"))
    };
    let round = |s: zenoh::sample::Sample| {
        let b = s.payload().to_bytes();
        b.get(..8)
            .and_then(|h| h.try_into().ok())
            .map(u64::from_le_bytes)
    };
    hop(ping, rounds, send, |t| {
        let mut seen = Vec::new();
        if let Ok(Some(s)) = subscriber.recv_timeout(t) {
            seen.extend(round(s));
            while let Ok(Some(s)) = subscriber.try_recv() {
                seen.extend(round(s));
            }
        }
        Ok(seen)
    })
}

/// The ping-pong: the ping side sends round 0 until its echo comes (the other side and both
/// bridges are up), then times `rounds` round trips; the echo side answers every round it sees.
/// `wait` waits up to its timeout for samples and gives the rounds they carry.
fn hop(
    ping: bool,
    rounds: usize,
    send: impl Fn(u64) -> anyhow::Result<()>,
    wait: impl Fn(Duration) -> anyhow::Result<Vec<u64>>,
) -> anyhow::Result<()> {
    if !ping {
        loop {
            for n in wait(Duration::from_secs(3600))? {
                send(n)?;
            }
        }
    }
    let until = |n: u64, t: Duration| -> anyhow::Result<bool> {
        let deadline = Instant::now() + t;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if wait(left)?.contains(&n) {
                return Ok(true);
            }
            if left.is_zero() {
                return Ok(false);
            }
        }
    };
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        send(0)?;
        if until(0, Duration::from_millis(200))? {
            break;
        }
        if Instant::now() > deadline {
            bail!("no echo within 30 s");
        }
    }
    for n in 1..=rounds as u64 {
        let t = Instant::now();
        send(n)?;
        if !until(n, Duration::from_secs(5))? {
            bail!("round {n}: no echo within 5 s");
        }
        println!("{}", t.elapsed().as_nanos() as f64 / 2.0);
    }
    Ok(())
}

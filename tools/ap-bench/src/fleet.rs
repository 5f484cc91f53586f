//! Pool status of a fleet through one bridge (docs/bridge.md): N robots on one host (a network
//! namespace, one iceoryx2 domain), each with its own `ap-bridge` exporting its default set, each
//! base pool's status published at 10 Hz; an operator's station on another host (the other
//! namespace) with one `ap-bridge` importing all N. The station times every status from its
//! publication (the wall clock both namespaces share, carried in the status's `seq`) to the
//! moment it is read there, and counts what came against what was sent while it listened, and
//! what CPU its one bridge took.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

use anyhow::{Context, bail};
use iceoryx2::prelude::*;
use ipc_types::Resource;
use ipc_types::pool::PoolStatus;
use ipc_types::resources::Resources;
use ipc_types::services::ServiceNames;
use runtime::channel::{Ipc, Receiver, Sender};
use runtime::domain::OwnedDomain;

use crate::bridge::{Hosts, Stopped, beside};

/// The first fleet bridge's port; robot `k` listens on `PORT + k`.
const PORT: u16 = 7471;
/// Statuses per robot and second.
const RATE_HZ: f64 = 10.0;

fn robot(k: usize) -> String {
    format!("fleet{k}")
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// `ap-bench fleet`: `robots` robots for `seconds` of listening.
pub fn run(robots: usize, seconds: f64) -> anyhow::Result<()> {
    let hosts = Hosts::new();
    let me = std::env::current_exe()?;
    let bridge = beside("ap-bridge")?;
    let root = tempfile::tempdir()?;
    let side = |station: bool| {
        let mut c = hosts.command(!station, &me);
        c.args(["fleet-side", "--robots", &robots.to_string()])
            .args(["--seconds", &seconds.to_string()])
            .args(["--address", &hosts.ping_ip])
            .arg("--bridge")
            .arg(&bridge)
            .arg("--root")
            .arg(root.path());
        if station {
            c.arg("--station");
        }
        c
    };
    // The fleet on the host the station connects to.
    let fleet = Stopped(
        side(false)
            .stdout(Stdio::null())
            .spawn()
            .context("the fleet side")?,
    );
    let out = side(true).output().context("the station side")?;
    drop(fleet);
    if !out.status.success() {
        bail!(
            "the station failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    // `robot status latency` per status read.
    let rows: Vec<(u64, u64, f64)> = (text.lines())
        .filter_map(|l| {
            let mut w = l.split_whitespace().map(|x| x.parse::<f64>().ok());
            Some((w.next()?? as u64, w.next()?? as u64, w.next()??))
        })
        .collect();
    let mut lat: Vec<f64> = rows.iter().map(|r| r.2).collect();
    lat.sort_by(f64::total_cmp);
    // What each robot sent while the station listened: its first to its last status read.
    let mut seen = std::collections::BTreeMap::<u64, std::collections::BTreeSet<u64>>::new();
    for (k, n, _) in &rows {
        seen.entry(*k).or_default().insert(*n);
    }
    let sent: u64 = (seen.values())
        .map(|s| s.last().unwrap_or(&0) - s.first().unwrap_or(&0) + 1)
        .sum();
    let distinct: u64 = seen.values().map(|s| s.len() as u64).sum();
    let summary = (text.lines())
        .find_map(|l| l.strip_prefix("summary "))
        .context("no summary from the station")?;
    let field = |k: &str| -> f64 {
        (summary.split_whitespace())
            .find_map(|w| w.strip_prefix(k)?.strip_prefix('=')?.parse().ok())
            .unwrap_or(f64::NAN)
    };
    let at = |p| percentile::percentile(&lat, p).unwrap_or(f64::NAN) / 1e6;
    let where_ = match &hosts.namespaces {
        Some(_) => "two network namespaces joined by a veth pair",
        None => "loopback in one namespace (no root: no network namespaces)",
    };
    println!(
        "{robots} robots' base pool status at {RATE_HZ} Hz each, {robots} bridges to one, {where_}, {seconds} s"
    );
    println!(
        "publication to read at the station: p50 {:.2} ms, p99 {:.2} ms, max {:.1} ms",
        at(0.5),
        at(0.99),
        lat.last().copied().unwrap_or(f64::NAN) / 1e6
    );
    println!(
        "statuses: {distinct} of the {sent} sent while the station listened came ({:.1} %), {} read twice",
        100.0 * distinct as f64 / sent as f64,
        rows.len() as u64 - distinct
    );
    println!(
        "the station's bridge: {:.1} % of a core",
        100.0 * field("cpu_s") / field("wall_s")
    );
    Ok(())
}

/// One side, in its namespace: the fleet (its domain, a bridge per robot, the statuses) or the
/// station (its domain, one bridge importing every robot, the reader; prints each status read
/// and a summary line).
pub fn side(
    station: bool,
    robots: usize,
    seconds: f64,
    address: &str,
    bridge: &std::path::Path,
    root: &std::path::Path,
) -> anyhow::Result<()> {
    let who = if station { "station" } else { "fleet" };
    let domain_root = root.join(who);
    std::fs::create_dir_all(&domain_root)?;
    let domain = OwnedDomain::unique(who, &domain_root)?;
    let node = NodeBuilder::new()
        .config(&domain.config)
        .create::<Ipc>()
        .context("node")?;
    let host = Host {
        node,
        domain,
        domain_root,
        bridge: bridge.to_path_buf(),
    };
    match station {
        true => station_side(&host, robots, seconds, address),
        false => fleet_side(&host, robots, address),
    }
}

/// One side's iceoryx2 domain and the bridge program.
struct Host {
    node: Node<Ipc>,
    domain: OwnedDomain,
    domain_root: std::path::PathBuf,
    bridge: std::path::PathBuf,
}

impl Host {
    /// `ap-bridge` for robot `name` in this domain, ending with this process.
    fn bridge(&self, name: &str) -> Command {
        let mut c = Command::new(&self.bridge);
        c.args(["--robot", name, "--domain", &self.domain.prefix])
            .arg("--domain-root")
            .arg(&self.domain_root)
            .args(["--resources", &Resources::default().to_string()])
            .args(["--parent", &std::process::id().to_string()])
            .env("RUST_LOG", "warn");
        c
    }

    /// Every service of robot `name`, as its launcher would make them.
    fn robot(&self, name: &str) -> anyhow::Result<(ServiceNames, runtime::channel::Created)> {
        let names = ServiceNames::new(name)?;
        let created =
            runtime::channel::create_robot(&self.node, &names, &Resources::default().names())?;
        Ok((names, created))
    }
}

/// The fleet: `robots` robots, each with its bridge on its own port, each base pool's status sent
/// at [`RATE_HZ`], until this process is stopped.
fn fleet_side(host: &Host, robots: usize, address: &str) -> anyhow::Result<()> {
    let base = Resource::named("base");
    let (mut statuses, mut bridges, mut created) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..robots {
        let (names, services) = host.robot(&robot(k))?;
        created.push(services);
        statuses.push(Sender::<PoolStatus>::open(
            &host.node,
            &names.pool_status(base),
        )?);
        let mut c = host.bridge(&robot(k));
        c.args(["--listen", &format!("tcp/{address}:{}", PORT + k as u16)]);
        bridges.push(Stopped(c.spawn().context("a fleet bridge")?));
    }
    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let _tick = waitset
        .attach_interval(Duration::from_secs_f64(1.0 / RATE_HZ))
        .map_err(|e| anyhow::anyhow!("attaching the interval: {e:?}"))?;
    let mut seq = 0;
    runtime::serve_until(&waitset, |_| {
        seq += 1;
        for s in &statuses {
            s.send(PoolStatus {
                seq: now_ns(),
                resource: base,
                selections: seq,
                ..Default::default()
            })?;
        }
        Ok(std::ops::ControlFlow::Continue(Duration::MAX))
    })
}

/// The station: one bridge importing every robot of the fleet; reads every status for `seconds`.
fn station_side(host: &Host, robots: usize, seconds: f64, address: &str) -> anyhow::Result<()> {
    let base = Resource::named("base");
    let _created = host.robot("station")?;
    let mut c = host.bridge("station");
    c.args(["--listen", "none"]);
    for k in 0..robots {
        c.args(["--import", &robot(k)])
            .args(["--connect", &format!("tcp/{address}:{}", PORT + k as u16)]);
    }
    let station = Stopped(c.spawn().context("the station's bridge")?);
    // Every robot's status, once the bridge has mirrored it here (setting up, not measuring).
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut inboxes: Vec<Receiver<PoolStatus>> = Vec::new();
    for k in 0..robots {
        let name = ServiceNames::new(&robot(k))?.pool_status(base);
        inboxes.push(loop {
            match Receiver::open(&host.node, &name) {
                Ok(r) => break r,
                Err(_) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(100))
                }
                Err(e) => bail!("{name} never came over the bridge: {e}"),
            }
        });
    }
    for rx in &inboxes {
        rx.drain(|_| {})?;
    }
    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let _guards = (inboxes.iter())
        .map(|rx| waitset.attach_notification(rx.listener()))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| anyhow::anyhow!("attaching: {e:?}"))?;
    let cpu_before = cpu_s(station.0.id())?;
    let (started, until) = (Instant::now(), Duration::from_secs_f64(seconds));
    let mut read = 0u64;
    // Every receiver is drained at every wake-up: across hosts a sample may come after its
    // notification, and would otherwise wait for the next one.
    runtime::serve_until(&waitset, |_| {
        for (k, rx) in inboxes.iter().enumerate() {
            rx.drain(|s| {
                read += 1;
                println!("{k} {} {}", s.selections, now_ns().saturating_sub(s.seq));
            })?;
        }
        let left = until.saturating_sub(started.elapsed());
        Ok(match left.is_zero() {
            true => std::ops::ControlFlow::Break(()),
            false => std::ops::ControlFlow::Continue(left),
        })
    })?;
    let wall_s = started.elapsed().as_secs_f64();
    let cpu = cpu_s(station.0.id())? - cpu_before;
    println!("summary read={read} cpu_s={cpu:.3} wall_s={wall_s:.3}");
    Ok(())
}

/// The CPU time [s] process `pid` has used (user and system, from `/proc/PID/stat`).
fn cpu_s(pid: u32) -> anyhow::Result<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))?;
    // The fields after the command's closing parenthesis; utime and stime are the 12th and 13th.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<f64> = rest
        .split_whitespace()
        .map(|w| w.parse().unwrap_or(0.0))
        .collect();
    let ticks = f.get(11).copied().unwrap_or(0.0) + f.get(12).copied().unwrap_or(0.0);
    // In USER_HZ, 100 a second on Linux.
    Ok(ticks / 100.0)
}

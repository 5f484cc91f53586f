//! `ap-bench`: one-way latency between two processes pinned to the two cores, side by side, for
//! payloads of 64 B, 4 KiB and a 640×480 RGB picture: the cache-line floor, raw iceoryx2 (busy-poll
//! and WaitSet), our typed channels (the code the services use) in both modes, a Unix socket and
//! TCP loopback (what the thesis used). Measured by ping-pong, half the round trip, in chunks so the
//! clock's cost stays small; every case repeated, interleaved, with the spread reported, and the
//! clock's cost and the machine's steal time during the run (docs/rules.md, "Performance").

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::Parser;
use iceoryx2::prelude::*;
use runtime::channel::Ipc;
use runtime::domain::OwnedDomain;

mod bridge;
mod fleet;
mod idle;
mod pool;
mod reaction;
mod relay;
mod transport;

use transport::{Case, Hop, Ours, PAYLOADS, Raw, Stream, Waiter};

/// Initiator core and echo core.
const PING_CORE: usize = 0;
const PONG_CORE: usize = 1;
const WARMUP: u64 = 300;

#[derive(Debug, Parser)]
#[command(name = "ap-bench", version, about)]
struct Args {
    #[command(subcommand)]
    echo: Option<Sub>,
    /// Rounds over every case (interleaved); the spread of p50 across them is reported.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Samples per case and round (each sample is one chunk of round trips).
    #[arg(long, default_value_t = 2000)]
    samples: u64,
    /// Only these cases (floor, raw-poll, raw-event, ours-poll, ours-event, unix, tcp).
    #[arg(long, value_delimiter = ',')]
    cases: Vec<String>,
}

/// The echo side, run by the benchmark itself in a second process; and the idle-CPU measurement.
#[derive(Debug, clap::Subcommand)]
enum Sub {
    /// CPU used by an idle, fully launched robot: `ap-bench idle launch/robots/rolloottori.toml`.
    Idle {
        config: PathBuf,
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// Seconds to let the graph start before measuring.
        #[arg(long, default_value_t = 3.0)]
        settle: f64,
    },
    /// The reaction chain through a launched robot (person → perception → world model → EL →
    /// pool pre-empts → executor aborts → PTU command), against raw iceoryx2 event hops:
    /// `ap-bench reaction launch/robots/rolloottori.toml`.
    Reaction {
        config: PathBuf,
        /// How many times the person steps up.
        #[arg(long, default_value_t = 12)]
        chains: usize,
        /// Listen only at the chain's two ends (and the snapshot that starts it): end to end
        /// without this process waking at every hop in between, on two cores that matters.
        #[arg(long)]
        ends_only: bool,
    },
    /// Durable commands through a launched `action-pool` holding 0, 1,000 and 10,000 Actions:
    /// ack latency, acks per second, bytes written per command, RSS, recovery after SIGKILL.
    Pool {
        /// Pool sizes to measure at, in Actions.
        #[arg(long, value_delimiter = ',', default_value = "0,1000,10000")]
        sizes: Vec<usize>,
        /// Commands per size (for latency, and again for throughput).
        #[arg(long, default_value_t = 2000)]
        commands: usize,
        /// Commands outstanding in the throughput run.
        #[arg(long, default_value_t = 32)]
        window: usize,
    },
    /// One hop between two hosts: two network namespaces, two `ap-bridge`s, against raw Zenoh
    /// between the same namespaces in the same run (needs root for the namespaces; loopback
    /// otherwise): `ap-bench bridge`.
    Bridge {
        /// Round trips per case and repeat.
        #[arg(long, default_value_t = 500)]
        rounds: usize,
        /// Times each case runs, alternating.
        #[arg(long, default_value_t = 3)]
        repeats: usize,
    },
    /// A fleet's pool status through one bridge: N robots on one host, each with its own
    /// `ap-bridge`, each base pool's status at 10 Hz; a station on another host with one bridge
    /// importing them all; latency, statuses lost, the station bridge's CPU: `ap-bench fleet`.
    Fleet {
        #[arg(long, default_value_t = 10)]
        robots: usize,
        /// How long the station listens [s].
        #[arg(long, default_value_t = 20.0)]
        seconds: f64,
    },
    #[command(hide = true)]
    FleetSide {
        #[arg(long)]
        station: bool,
        #[arg(long)]
        robots: usize,
        #[arg(long)]
        seconds: f64,
        #[arg(long)]
        address: String,
        #[arg(long)]
        bridge: PathBuf,
        #[arg(long)]
        root: PathBuf,
    },
    #[command(hide = true)]
    BridgeSide {
        #[arg(long)]
        case: String,
        #[arg(long)]
        ping: bool,
        #[arg(long)]
        rounds: usize,
        #[arg(long)]
        endpoint: String,
        #[arg(long)]
        bridge: PathBuf,
        #[arg(long)]
        root: PathBuf,
    },
    #[command(hide = true)]
    Relay {
        #[arg(long)]
        domain: String,
        #[arg(long)]
        root: PathBuf,
        #[arg(long)]
        run: String,
        #[arg(long)]
        index: usize,
        /// The CPUs it runs on (those of the chain's services it stands for); any if none.
        #[arg(long, value_delimiter = ',')]
        cpus: Vec<usize>,
    },
    #[command(hide = true)]
    Echo {
        #[arg(long)]
        case: String,
        #[arg(long)]
        payload: usize,
        #[arg(long)]
        count: u64,
        #[arg(long, default_value = "")]
        domain: String,
        #[arg(long, default_value = "/tmp")]
        root: PathBuf,
        #[arg(long, default_value = "")]
        run: String,
        #[arg(long)]
        unix: Option<PathBuf>,
        #[arg(long)]
        tcp: Option<u16>,
    },
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ap-bench: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    if let Some(Sub::Idle {
        config,
        seconds,
        settle,
    }) = &args.echo
    {
        return idle::run(config, *seconds, *settle);
    }
    if let Some(Sub::Reaction {
        config,
        chains,
        ends_only,
    }) = &args.echo
    {
        // The raw event hop in the same run, before the graph starts (two cores are all there is).
        let raw = summarize(&run_case(Case::RawEvent, 64, args.samples, 0)?).p50;
        return reaction::run(config, *chains, *ends_only, raw);
    }
    if let Some(Sub::Pool {
        sizes,
        commands,
        window,
    }) = &args.echo
    {
        return pool::run(sizes, *commands, (*window).max(2));
    }
    if let Some(Sub::Bridge { rounds, repeats }) = &args.echo {
        return bridge::run(*rounds, *repeats);
    }
    if let Some(Sub::Fleet { robots, seconds }) = &args.echo {
        return fleet::run(*robots, *seconds);
    }
    if let Some(Sub::FleetSide {
        station,
        robots,
        seconds,
        address,
        bridge,
        root,
    }) = &args.echo
    {
        return fleet::side(*station, *robots, *seconds, address, bridge, root);
    }
    if let Some(Sub::BridgeSide {
        case,
        ping,
        rounds,
        endpoint,
        bridge,
        root,
    }) = &args.echo
    {
        return bridge::side(case, *ping, *rounds, endpoint, bridge, root);
    }
    if let Some(Sub::Relay {
        domain,
        root,
        run,
        index,
        cpus,
    }) = &args.echo
    {
        return relay::relay(domain, root, run, *index, cpus);
    }
    if let Some(Sub::Echo {
        case,
        payload,
        count,
        domain,
        root,
        run,
        unix,
        tcp,
    }) = args.echo
    {
        return echo(&case, payload, count, &domain, &root, &run, unix, tcp);
    }
    bench(&args)
}

/// The `ap-launch` built beside this benchmark.
fn launcher() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let launch = exe
        .parent()
        .context("benchmark's directory")?
        .join("ap-launch");
    if !launch.is_file() {
        bail!(
            "{} is not built (cargo build --release --workspace)",
            launch.display()
        );
    }
    Ok(launch)
}

/// The echo process: answers `count` payloads, then exits.
#[allow(clippy::too_many_arguments)]
fn echo(
    case: &str,
    payload: usize,
    count: u64,
    domain: &str,
    root: &std::path::Path,
    run: &str,
    unix: Option<PathBuf>,
    tcp: Option<u16>,
) -> anyhow::Result<()> {
    if !transport::pin(PONG_CORE) {
        eprintln!("ap-bench echo: could not pin to core {PONG_CORE}");
    }
    let case = Case::parse(case).context("unknown case")?;
    let hop: Box<dyn Hop> = match case {
        Case::Unix => Box::new(Stream::new(
            transport::unix_connect(&unix.context("--unix")?)?,
            payload,
        )),
        Case::Tcp => Box::new(Stream::new(
            transport::tcp_connect(tcp.context("--tcp")?)?,
            payload,
        )),
        Case::Floor => bail!("the floor runs in one process"),
        _ => {
            let config = runtime::domain::config(domain, root)?;
            let node = NodeBuilder::new().config(&config).create::<Ipc>()?;
            let (ping, pong) = transport::names(run);
            let event = matches!(case, Case::RawEvent | Case::OursEvent);
            let hop: Box<dyn Hop> = match case {
                Case::RawPoll | Case::RawEvent => {
                    Box::new(Raw::open(&node, &pong, &ping, payload, event)?)
                }
                _ => Box::new(Ours::open(&node, &pong, &ping, payload, event)?),
            };
            // The node must live as long as the ports.
            let r = echo_loop(&*hop, count);
            drop(hop);
            drop(node);
            return r;
        }
    };
    echo_loop(&*hop, count)
}

fn echo_loop(hop: &dyn Hop, count: u64) -> anyhow::Result<()> {
    let waiter = Waiter::new(hop)?;
    waiter.run(|recv| {
        for _ in 0..count {
            let seq = recv()?;
            hop.send(seq)?;
            if seq == u64::MAX {
                break;
            }
        }
        Ok(())
    })
}

/// One-way latencies [ns] of one run of one case.
fn measure(hop: &dyn Hop, samples: u64, chunk: u32) -> anyhow::Result<Vec<f64>> {
    let waiter = Waiter::new(hop)?;
    waiter.run(|recv| {
        let mut seq = 0;
        let mut round_trip = || -> anyhow::Result<()> {
            seq += 1;
            hop.send(seq)?;
            let got = recv()?;
            if got != seq {
                bail!("echo answered {got}, expected {seq}");
            }
            Ok(())
        };
        for _ in 0..WARMUP {
            round_trip()?;
        }
        let mut out = Vec::with_capacity(samples as usize);
        for _ in 0..samples {
            let t0 = Instant::now();
            for _ in 0..chunk {
                round_trip()?;
            }
            out.push(t0.elapsed().as_nanos() as f64 / (2.0 * f64::from(chunk)));
        }
        Ok(out)
    })
}

/// Kills the echo process if the initiator fails.
struct EchoChild(Child);

impl Drop for EchoChild {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn_echo(
    case: Case,
    payload: usize,
    count: u64,
    extra: &[String],
) -> anyhow::Result<EchoChild> {
    let exe = std::env::current_exe()?;
    let child = Command::new(exe)
        .args([
            "echo",
            "--case",
            case.arg(),
            "--payload",
            &payload.to_string(),
            "--count",
            &count.to_string(),
        ])
        .args(extra)
        .stdin(Stdio::null())
        .spawn()
        .context("starting the echo process")?;
    Ok(EchoChild(child))
}

fn run_case(case: Case, payload: usize, samples: u64, round: usize) -> anyhow::Result<Vec<f64>> {
    let chunk = case.chunk();
    let count = WARMUP + samples * u64::from(chunk) + 1_000_000;
    match case {
        Case::Floor => Ok(floor(samples, chunk)),
        Case::Unix => {
            let dir = tempfile::tempdir()?;
            let path = dir.path().join("bench.sock");
            let listener = transport::unix_listener(&path)?;
            let _child = spawn_echo(
                case,
                payload,
                count,
                &["--unix".into(), path.display().to_string()],
            )?;
            let (s, _) = listener.accept()?;
            let hop = Stream::new(s, payload);
            let r = measure(&hop, samples, chunk);
            hop.send(u64::MAX).ok();
            r
        }
        Case::Tcp => {
            let listener = transport::tcp_listener()?;
            let port = listener.local_addr()?.port();
            let _child = spawn_echo(case, payload, count, &["--tcp".into(), port.to_string()])?;
            let (s, _) = listener.accept()?;
            s.set_nodelay(true)?;
            let hop = Stream::new(s, payload);
            let r = measure(&hop, samples, chunk);
            hop.send(u64::MAX).ok();
            r
        }
        _ => iceoryx2_case(case, payload, samples, round, chunk, count),
    }
}

/// Two threads bouncing one cache line: what a cache-coherent hop costs.
fn floor(samples: u64, chunk: u32) -> Vec<f64> {
    let line = transport::floor_round_trips(PONG_CORE);
    let mut out = Vec::with_capacity(samples as usize);
    let mut v = 0u64;
    let mut bounce = |n: u32| {
        for _ in 0..n {
            v += 1;
            line.store(v, Ordering::Release);
            v += 1;
            while line.load(Ordering::Acquire) != v {
                std::hint::spin_loop();
            }
        }
    };
    bounce(WARMUP as u32);
    for _ in 0..samples {
        let t0 = Instant::now();
        bounce(chunk);
        out.push(t0.elapsed().as_nanos() as f64 / (2.0 * f64::from(chunk)));
    }
    line.store(u64::MAX, Ordering::Release);
    out
}

/// A case over iceoryx2, raw or through our channels, busy-polling or waking in a WaitSet.
fn iceoryx2_case(
    case: Case,
    payload: usize,
    samples: u64,
    round: usize,
    chunk: u32,
    count: u64,
) -> anyhow::Result<Vec<f64>> {
    let root = tempfile::tempdir()?;
    let domain = OwnedDomain::unique("bench", root.path())?;
    let node = NodeBuilder::new().config(&domain.config).create::<Ipc>()?;
    let run = format!("r{round}_{}_{payload}", case.arg());
    let _services = transport::create(&node, &run, payload)?;
    let (ping, pong) = transport::names(&run);
    let event = matches!(case, Case::RawEvent | Case::OursEvent);
    let hop: Box<dyn Hop> = match case {
        Case::RawPoll | Case::RawEvent => Box::new(Raw::open(&node, &ping, &pong, payload, event)?),
        _ => Box::new(Ours::open(&node, &ping, &pong, payload, event)?),
    };
    let _child = spawn_echo(
        case,
        payload,
        count,
        &[
            "--domain".into(),
            domain.prefix.clone(),
            "--root".into(),
            domain.root.display().to_string(),
            "--run".into(),
            run.clone(),
        ],
    )?;
    // Until the echo has connected, pings are lost: knock until it answers.
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        hop.send(0)?;
        let t = Instant::now();
        let mut answered = false;
        while t.elapsed() < Duration::from_millis(20) {
            if hop.try_recv()? == Some(0) {
                answered = true;
                break;
            }
            std::thread::yield_now();
        }
        if answered {
            break;
        }
        if Instant::now() > deadline {
            bail!("the echo process never answered ({})", case.name());
        }
    }
    // Late answers to knocks may still arrive: drain them.
    std::thread::sleep(Duration::from_millis(30));
    while hop.try_recv()?.is_some() {}
    let r = measure(&*hop, samples, chunk);
    hop.send(u64::MAX).ok();
    r
}

#[derive(Debug, Clone, Copy)]
struct Summary {
    p50: f64,
    p99: f64,
    p999: f64,
    max: f64,
}

fn summarize(v: &[f64]) -> Summary {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let at = |p: f64| percentile::percentile(&s, p).unwrap_or(0.0);
    Summary {
        p50: at(0.5),
        p99: at(0.99),
        p999: at(0.999),
        max: *s.last().unwrap_or(&0.0),
    }
}

fn fmt_ns(ns: f64) -> String {
    if ns < 1000.0 {
        format!("{ns:.0} ns")
    } else if ns < 1_000_000.0 {
        format!("{:.2} µs", ns / 1000.0)
    } else {
        format!("{:.2} ms", ns / 1_000_000.0)
    }
}

/// (steal, total) jiffies of all CPUs.
fn cpu_steal() -> (u64, u64) {
    let stat = std::fs::read_to_string("/proc/stat").unwrap_or_default();
    let Some(line) = stat.lines().find(|l| l.starts_with("cpu ")) else {
        return (0, 0);
    };
    let v: Vec<u64> = line
        .split_whitespace()
        .skip(1)
        .filter_map(|x| x.parse().ok())
        .collect();
    let total: u64 = v.iter().take(8).sum();
    (v.get(7).copied().unwrap_or(0), total)
}

fn clock_cost() -> f64 {
    let mut v = Vec::with_capacity(10_000);
    for _ in 0..10_000 {
        let a = Instant::now();
        let b = Instant::now();
        v.push((b - a).as_nanos() as f64);
    }
    summarize(&v).p50
}

fn bench(args: &Args) -> anyhow::Result<()> {
    let cores = core_affinity::get_core_ids().map_or(0, |c| c.len());
    if !transport::pin(PING_CORE) {
        eprintln!("ap-bench: could not pin to core {PING_CORE}; figures will be noisier");
    }
    let cases: Vec<Case> = if args.cases.is_empty() {
        Case::ALL.to_vec()
    } else {
        args.cases
            .iter()
            .map(|c| Case::parse(c).with_context(|| format!("unknown case `{c}`")))
            .collect::<anyhow::Result<_>>()?
    };
    println!(
        "ap-bench: one-way latency, ping-pong between two processes pinned to cores {PING_CORE} and {PONG_CORE} ({cores} cores seen)"
    );
    let clock = clock_cost();
    let (steal0, total0) = cpu_steal();
    let started = Instant::now();
    // (case, payload) → per-round samples.
    let mut results: BTreeMap<(usize, Case), Vec<Vec<f64>>> = BTreeMap::new();
    for round in 0..args.repeats.max(1) {
        for &payload in &PAYLOADS {
            for &case in &cases {
                if case == Case::Floor && payload != 64 {
                    continue;
                }
                let samples = if payload > 4096 {
                    args.samples / 4
                } else {
                    args.samples
                }
                .max(10);
                let v = run_case(case, payload, samples, round)
                    .with_context(|| format!("{} with {payload} B", case.name()))?;
                results.entry((payload, case)).or_default().push(v);
            }
        }
    }
    let (steal1, total1) = cpu_steal();
    let steal = if total1 > total0 {
        100.0 * (steal1 - steal0) as f64 / (total1 - total0) as f64
    } else {
        0.0
    };

    println!(
        "{:<26} {:>8} {:>10} {:>10} {:>10} {:>10} {:>21} {:>6}",
        "case", "payload", "p50", "p99", "p99.9", "max", "p50 spread (rounds)", "chunk"
    );
    let mut p50 = BTreeMap::new();
    for (&(payload, case), rounds) in &results {
        let all: Vec<f64> = rounds.iter().flatten().copied().collect();
        let s = summarize(&all);
        let per_round: Vec<f64> = rounds.iter().map(|r| summarize(r).p50).collect();
        let lo = per_round.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = per_round.iter().copied().fold(0.0, f64::max);
        p50.insert((payload, case), s.p50);
        println!(
            "{:<26} {:>8} {:>10} {:>10} {:>10} {:>10} {:>21} {:>6}",
            case.name(),
            payload_name(payload),
            fmt_ns(s.p50),
            fmt_ns(s.p99),
            fmt_ns(s.p999),
            fmt_ns(s.max),
            format!("{} – {}", fmt_ns(lo), fmt_ns(hi)),
            case.chunk()
        );
    }
    println!("ratios at p50:");
    let ratio = |a: (usize, Case), b: (usize, Case)| match (p50.get(&a), p50.get(&b)) {
        (Some(x), Some(y)) if *y > 0.0 => format!("{:.2}", x / y),
        _ => "-".into(),
    };
    for &payload in &PAYLOADS {
        println!(
            "  {:>8}: ours/raw poll {}, ours/raw WaitSet {}, Unix socket/raw WaitSet {}, TCP/raw WaitSet {}, Unix socket/raw poll {}, TCP/raw poll {}",
            payload_name(payload),
            ratio((payload, Case::OursPoll), (payload, Case::RawPoll)),
            ratio((payload, Case::OursEvent), (payload, Case::RawEvent)),
            ratio((payload, Case::Unix), (payload, Case::RawEvent)),
            ratio((payload, Case::Tcp), (payload, Case::RawEvent)),
            ratio((payload, Case::Unix), (payload, Case::RawPoll)),
            ratio((payload, Case::Tcp), (payload, Case::RawPoll)),
        );
    }
    println!(
        "  iceoryx2/floor (64 B): busy-poll {}, WaitSet {}",
        ratio((64, Case::RawPoll), (64, Case::Floor)),
        ratio((64, Case::RawEvent), (64, Case::Floor))
    );
    println!(
        "clock: Instant::now() costs {} (p50 of back-to-back pairs); steal time during the run: {steal:.2}% of all CPU time; run took {:.1} s",
        fmt_ns(clock),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn payload_name(p: usize) -> String {
    match p {
        64 => "64 B".into(),
        4096 => "4 KiB".into(),
        n if n == 640 * 480 * 3 => "640x480".into(),
        n => format!("{n} B"),
    }
}

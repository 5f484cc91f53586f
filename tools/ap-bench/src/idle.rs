//! CPU used by an idle, fully launched robot (issue 8 part 3): starts `ap-launch` on a robot
//! configuration, lets the graph settle, then reads every process's CPU time over a window.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;

/// Clock ticks per second of /proc/<pid>/stat times (Linux's USER_HZ).
const TICKS_PER_S: f64 = 100.0;

/// (utime + stime) in ticks, the parent pid and the command name of a process.
fn stat(pid: u32) -> Option<(u64, u32, String)> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let (name, rest) = s.split_once(" (")?.1.rsplit_once(") ")?;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ppid = f.get(1)?.parse().ok()?;
    let ticks = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    Some((ticks, ppid, name.to_string()))
}

fn rss_kib(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

/// The launcher and every process it started.
fn graph(launcher: u32) -> Vec<u32> {
    let mut pids = vec![launcher];
    if let Ok(dir) = std::fs::read_dir("/proc") {
        for e in dir.flatten() {
            if let Some(pid) = e.file_name().to_str().and_then(|n| n.parse::<u32>().ok())
                && stat(pid).is_some_and(|(_, ppid, _)| ppid == launcher)
            {
                pids.push(pid);
            }
        }
    }
    pids
}

pub fn run(config: &Path, seconds: f64, settle: f64) -> anyhow::Result<()> {
    let launch = crate::launcher()?;
    let mut child = Command::new(&launch)
        .arg(config)
        .stderr(Stdio::null())
        .stdin(Stdio::null())
        .spawn()
        .with_context(|| format!("starting {}", launch.display()))?;
    let launcher = child.id();
    // A one-off measurement tool, not a service: it waits by the clock.
    std::thread::sleep(Duration::from_secs_f64(settle));
    let pids = graph(launcher);
    let before: Vec<(u32, u64, String)> = pids
        .iter()
        .filter_map(|p| stat(*p).map(|(t, _, n)| (*p, t, n)))
        .collect();
    let t0 = Instant::now();
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let window = t0.elapsed().as_secs_f64();
    println!(
        "idle CPU of `{}` over {window:.1} s ({} processes):",
        config.display(),
        before.len()
    );
    let mut total = 0.0;
    for (pid, t, name) in &before {
        let Some((t1, _, _)) = stat(*pid) else {
            println!("  {name:<16} pid {pid:>7}  exited during the window");
            continue;
        };
        let cpu = (t1 - t) as f64 / TICKS_PER_S;
        total += cpu;
        println!(
            "  {name:<16} pid {pid:>7}  {:>6.3} s CPU = {:>6.3} % of a core, RSS {:>6} KiB",
            cpu,
            100.0 * cpu / window,
            rss_kib(*pid)
        );
    }
    println!(
        "  all together: {total:.3} s CPU = {:.3} % of one core (target < 1 %; resolution 10 ms)",
        100.0 * total / window
    );
    let _ = nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(i32::try_from(launcher).unwrap_or(i32::MAX)),
        nix::sys::signal::Signal::SIGTERM,
    );
    let _ = child.wait();
    Ok(())
}

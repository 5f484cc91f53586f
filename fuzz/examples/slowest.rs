//! Runs one target over every input in the given directories and prints how many there were, the
//! slowest input's time and the process's peak memory: the numbers behind "nothing takes more than
//! 100 ms or 64 MB" (run it built with `--release`).
//!
//!     cargo run --release -p fuzz --example slowest -- task_file fuzz/corpus/task_file

use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let target = args.next().unwrap_or_default();
    let Some(&(_, f)) = fuzz::TARGETS.iter().find(|(n, _)| *n == target) else {
        let names: Vec<&str> = fuzz::TARGETS.iter().map(|(n, _)| *n).collect();
        eprintln!("no target `{target}` ({})", names.join(", "));
        std::process::exit(2);
    };
    let mut n = 0;
    let mut slowest = (0.0f64, String::new());
    for dir in args {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            eprintln!("cannot read {dir}");
            continue;
        };
        for e in entries.flatten() {
            let Ok(data) = std::fs::read(e.path()) else {
                continue;
            };
            let t = Instant::now();
            f(&data);
            let s = t.elapsed().as_secs_f64();
            n += 1;
            if s > slowest.0 {
                slowest = (s, e.path().display().to_string());
            }
        }
    }
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let peak = status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .unwrap_or("VmHWM: ?")
        .trim_start_matches("VmHWM:")
        .trim()
        .to_string();
    println!(
        "{target}: {n} inputs, slowest {:.2} ms ({}), peak resident memory {peak}",
        slowest.0 * 1e3,
        slowest.1
    );
}

//! The benchmark runs end to end and prints what its README section says it prints (times are
//! not checked: the benchmark is the place for them).

use std::process::Command;

#[test]
fn ap_bench_prints_percentiles_ratios_clock_cost_and_steal() {
    let out = Command::new(env!("CARGO_BIN_EXE_ap-bench"))
        .args([
            "--repeats",
            "2",
            "--samples",
            "20",
            "--cases",
            "floor,raw-event,ours-event,unix",
        ])
        .output()
        .expect("run ap-bench");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for (case, payload) in [
        ("cache-line ping-pong", "64 B"),
        ("iceoryx2 raw, WaitSet", "64 B"),
        ("our channels, WaitSet", "640x480"),
        ("Unix socket, blocking", "4 KiB"),
    ] {
        assert!(
            stdout.lines().any(|l| l.starts_with(case)
                && l.contains(payload)
                && l.contains(" µs") | l.contains(" ns")),
            "no row for {case} with {payload} in\n{stdout}"
        );
    }
    assert!(stdout.contains("ours/raw WaitSet"), "{stdout}");
    assert!(stdout.contains("iceoryx2/floor (64 B)"), "{stdout}");
    assert!(stdout.contains("steal time during the run"), "{stdout}");
}

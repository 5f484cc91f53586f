//! `arm-control` as a user meets it before any robot runs: a robot without an arm and a
//! deadman that means nothing are refused, with what is wrong said. (The arm moving with the
//! simulator runs in the e2e tests.)

use std::process::{Command, Output};

fn arm_control(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_arm-control"))
        .args(args)
        .output()
        .expect("arm-control runs")
}

#[test]
fn a_robot_without_an_arm_or_a_deadman_of_no_time_is_refused() {
    for (args, says) in [
        (
            &["--model", "rolloottori"][..],
            "robot model `rolloottori` has no arm",
        ),
        (
            &["--deadman", "0"][..],
            "--deadman must be a positive number",
        ),
        (&["--time-scale=-2"][..], "--time-scale must be positive"),
    ] {
        let o = arm_control(args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?}");
        assert!(e.contains(says), "{args:?}: {e}");
    }
}

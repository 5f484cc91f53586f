//! The `ptu-control` binary refuses what it cannot serve before it touches any service.

use std::process::Command;

#[test]
fn an_unknown_robot_model_or_time_scale_is_refused() {
    for args in [&["--model", "r2d2"][..], &["--time-scale", "0"][..]] {
        let out = Command::new(env!("CARGO_BIN_EXE_ptu-control"))
            .args(args)
            .output()
            .expect("run ptu-control");
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.starts_with("ptu-control: "), "{err}");
    }
}

//! Algorithm 1 (thesis §6.2.4) as the base's user sees it: the four bands, the stress level and
//! the three panic reactions, and that nothing ever drives forward into something very, very close.

use base_control::avoid::{AvoidConfig, Avoider, Mode, Scan, Velocity};
use proptest::prelude::*;

/// A Hokuyo-like scan (240°, 682 beams) with `range(angle)`.
fn scan(range: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<f64>) {
    let n = 682;
    let angles: Vec<f64> = (0..n)
        .map(|i| (-120.0 + 240.0 * i as f64 / (n - 1) as f64).to_radians())
        .collect();
    let ranges = angles.iter().map(|a| range(*a)).collect();
    (angles, ranges)
}

/// Something at `d` straight ahead (within ±20°), free elsewhere.
fn ahead_at(d: f64) -> (Vec<f64>, Vec<f64>) {
    scan(|a| if a.abs() < 20f64.to_radians() { d } else { 5.6 })
}

fn step(av: &mut Avoider, t: f64, s: &(Vec<f64>, Vec<f64>), goal: (f64, f64)) -> Velocity {
    av.step(
        t,
        Scan {
            angles: &s.0,
            ranges: &s.1,
        },
        goal,
    )
}

#[test]
fn free_space_drives_straight_at_full_speed() {
    let mut av = Avoider::new(AvoidConfig::default());
    let v = step(&mut av, 0.0, &scan(|_| 5.6), (5.0, 0.0));
    assert_eq!(v, Velocity { v: 0.5, w: 0.0 });
    assert_eq!(av.mode(), Mode::Goal { band: 0 });
}

#[test]
fn something_near_slows_the_robot_down() {
    let mut av = Avoider::new(AvoidConfig::default());
    let v = step(&mut av, 0.0, &ahead_at(1.0), (5.0, 0.0));
    assert_eq!(av.mode(), Mode::Goal { band: 1 });
    assert!(v.v > 0.0 && v.v < 0.5, "{v:?}");
}

#[test]
fn something_close_steers_away_to_the_roomier_side() {
    let mut av = Avoider::new(AvoidConfig::default());
    // Close ahead and a wall near on the right: steer left.
    let s = scan(|a| {
        if a.abs() < 20f64.to_radians() {
            0.7
        } else if a < 0.0 {
            0.9
        } else {
            5.6
        }
    });
    let v = step(&mut av, 0.0, &s, (5.0, 0.0));
    assert_eq!(av.mode(), Mode::Goal { band: 2 });
    assert!(
        v.w > 0.0 && v.v < 0.5 * 0.5,
        "slowed and steering left: {v:?}"
    );
}

#[test]
fn very_close_stops_turns_until_clear_then_goes_ahead_a_little() {
    let mut av = Avoider::new(AvoidConfig::default());
    let v = step(&mut av, 0.0, &ahead_at(0.4), (5.0, 0.0));
    assert_eq!(v.v, 0.0);
    assert!(v.w != 0.0);
    assert!(matches!(av.mode(), Mode::TurnClear { .. }));
    // Still blocked: keeps turning on the spot.
    let v = step(&mut av, 0.1, &ahead_at(0.6), (5.0, 0.0));
    assert!(v.v == 0.0 && v.w != 0.0);
    // Clear: goes ahead a little, then back to the goal.
    let v = step(&mut av, 0.2, &scan(|_| 5.6), (5.0, 0.0));
    assert!(v.v > 0.0 && v.w == 0.0);
    assert!(matches!(av.mode(), Mode::Ahead { .. }));
    step(&mut av, 5.0, &scan(|_| 5.6), (5.0, 0.0));
    assert_eq!(av.mode(), Mode::Goal { band: 0 });
}

#[test]
fn very_very_close_backs_a_little_then_turns_more_than_45_degrees() {
    let mut av = Avoider::new(AvoidConfig::default());
    let free = scan(|_| 5.6);
    let (mut t, dt) = (0.0, 0.05);
    let first = step(&mut av, t, &ahead_at(0.25), (5.0, 0.0));
    assert!(first.v < 0.0);
    let (mut backed, mut turned) = (-first.v * dt, 0.0);
    loop {
        t += dt;
        let v = step(&mut av, t, &free, (5.0, 0.0));
        match av.mode() {
            Mode::Back { .. } => backed += -v.v * dt,
            Mode::Turn { .. } => {
                assert_eq!(v.v, 0.0);
                turned += v.w * dt;
            }
            _ => break,
        }
        assert!(t < 30.0, "never done");
    }
    assert!(backed > 0.1 && backed < 0.5, "backed {backed} m");
    assert!(turned.abs() > 45f64.to_radians(), "turned {turned} rad");
}

#[test]
fn lasting_avoidance_raises_stress_until_the_three_panic_reactions_come_in_turn() {
    let mut av = Avoider::new(AvoidConfig::default());
    let close = ahead_at(0.7);
    let mut seen = Vec::new();
    let mut t = 0.0;
    while seen.len() < 3 && t < 600.0 {
        let before = av.panics();
        let v = step(&mut av, t, &close, (5.0, 0.0));
        if av.panics() > before {
            seen.push((t, av.mode()));
            assert_eq!(v, Velocity { v: 0.0, w: 0.0 });
        }
        t += 0.1;
    }
    assert_eq!(seen.len(), 3, "{seen:?}");
    let (t1, m1) = seen[0];
    assert!(
        (14.0..17.0).contains(&t1),
        "first panic after {t1} s of avoiding"
    );
    assert!(matches!(m1, Mode::Ahead { until } if (until - t1 - 5.0).abs() < 1e-9));
    assert!(
        matches!(seen[1].1, Mode::Turn { left, then_ahead } if left > 90f64.to_radians() && then_ahead == 3.0)
    );
    assert!(matches!(seen[2].1, Mode::Wait { until } if (until - seen[2].0 - 10.0).abs() < 1e-9));
}

proptest! {
    /// Whatever the scans, goals and timing, the robot never moves forward while something is
    /// within the very, very close band ahead.
    #[test]
    fn never_forward_into_something_very_very_close(
        steps in prop::collection::vec(
            (0.0f64..0.5, 0.1f64..3.0, -90f64..90.0, (-5.0f64..5.0, -5.0f64..5.0)),
            1..300,
        ),
    ) {
        let config = AvoidConfig::default();
        let mut av = Avoider::new(config.clone());
        let mut t = 0.0;
        for (dt, d, at, goal) in steps {
            t += dt;
            let s = scan(|a| if (a.to_degrees() - at).abs() < 5.0 { d } else { 5.6 });
            let v = step(&mut av, t, &s, goal);
            let ahead = s.0.iter().zip(&s.1)
                .filter(|(a, _)| a.abs() <= config.ahead_half_angle)
                .map(|(_, r)| *r)
                .fold(f64::INFINITY, f64::min);
            prop_assert!(!(v.v > 0.0 && ahead < config.very_very_close), "{v:?} with {ahead} m ahead");
            prop_assert!(v.v.abs() <= config.max_v && v.w.abs() <= config.max_w);
        }
    }
}

//! Algorithm 2 (thesis §6.2.4) as the base's user sees it: paths that avoid walls, go over the
//! roadmap only when the straight line is blocked, and batched lengths that agree with the paths.

use base_control::{PlanError, Planner, Roadmap, WallMap};
use nalgebra::Point2;
use proptest::prelude::*;

fn p(x: f64, y: f64) -> Point2<f64> {
    Point2::new(x, y)
}

const ROBOT: f64 = 0.21; // half of Rolloottori's 0.42 m

/// Two rooms, 0..4 and 4..8 along x, 0..4 along y, joined by a door at y 3..4 in the wall x = 4;
/// roadmap nodes in each room's middle and either side of the door.
fn two_rooms() -> Planner {
    let walls = WallMap::new(&[
        (p(0.0, 0.0), p(8.0, 0.0)),
        (p(8.0, 0.0), p(8.0, 4.0)),
        (p(8.0, 4.0), p(0.0, 4.0)),
        (p(0.0, 4.0), p(0.0, 0.0)),
        (p(4.0, 0.0), p(4.0, 3.0)),
    ]);
    let roadmap = Roadmap {
        nodes: vec![p(2.0, 2.0), p(3.5, 3.5), p(4.5, 3.5), p(6.0, 2.0)],
        edges: vec![(0, 1), (1, 2), (2, 3)],
    };
    Planner::new(walls, roadmap, ROBOT).expect("planner")
}

#[test]
fn a_free_straight_line_is_the_path() {
    let mut planner = two_rooms();
    let path = planner.plan(p(1.0, 1.0), p(3.0, 2.5)).expect("path");
    assert_eq!(path.points, vec![p(1.0, 1.0), p(3.0, 2.5)]);
    assert!((path.length - 2.5).abs() < 1e-12);
}

#[test]
fn a_blocked_line_goes_over_the_roadmap_through_the_door() {
    let mut planner = two_rooms();
    let path = planner.plan(p(1.0, 1.0), p(7.0, 1.0)).expect("path");
    assert_eq!(
        path.points,
        vec![
            p(1.0, 1.0),
            p(2.0, 2.0),
            p(3.5, 3.5),
            p(4.5, 3.5),
            p(6.0, 2.0),
            p(7.0, 1.0)
        ]
    );
    let walls = planner.walls().clone();
    for leg in path.points.windows(2) {
        assert!(
            walls.free(&leg[0], &leg[1], ROBOT),
            "{leg:?} touches a wall"
        );
    }
    let sum: f64 = path
        .points
        .windows(2)
        .map(|w| nalgebra::distance(&w[0], &w[1]))
        .sum();
    assert!((path.length - sum).abs() < 1e-12);
}

#[test]
fn clearance_is_the_robots_radius() {
    let walls = WallMap::new(&[(p(0.0, 0.0), p(0.0, 2.0))]);
    // Passing 0.1 m beside the wall's end.
    let (a, b) = (p(-1.0, 2.1), p(1.0, 2.1));
    assert!(!walls.free(&a, &b, ROBOT));
    assert!(walls.free(&a, &b, 0.05));
    assert!(WallMap::new(&[]).free(&a, &b, 10.0));
}

#[test]
fn unreachable_targets_say_why() {
    let mut planner = two_rooms();
    // Inside the wall's clearance: no node sees it.
    assert_eq!(
        planner.plan(p(1.0, 1.0), p(4.1, 1.0)),
        Err(PlanError::NoNodeTo { x: 4.1, y: 1.0 })
    );
    let walls = WallMap::new(&[(p(4.0, -10.0), p(4.0, 10.0))]);
    let split = Roadmap {
        nodes: vec![p(2.0, 0.0), p(6.0, 0.0)],
        edges: vec![],
    };
    let mut planner = Planner::new(walls, split, ROBOT).expect("planner");
    assert!(matches!(
        planner.plan(p(1.0, 0.0), p(7.0, 0.0)),
        Err(PlanError::Disconnected(..))
    ));
    assert_eq!(
        planner.lengths(p(1.0, 0.0), &[p(7.0, 0.0), p(3.0, 1.0)]),
        vec![None, Some(nalgebra::distance(&p(1.0, 0.0), &p(3.0, 1.0)))]
    );
}

#[test]
fn an_edge_to_a_missing_node_is_refused() {
    let roadmap = Roadmap {
        nodes: vec![p(0.0, 0.0)],
        edges: vec![(0, 3)],
    };
    let err = Planner::new(WallMap::new(&[]), roadmap, ROBOT).expect_err("bad edge");
    assert_eq!(
        err.to_string(),
        "roadmap edge 0 joins node 3, but there are only 1 nodes"
    );
}

proptest! {
    /// One batched request gives what planning each target alone gives, and every planned leg is
    /// free of walls.
    #[test]
    fn batched_lengths_agree_with_single_plans(
        from in (0.3f64..7.7, 0.3f64..3.7),
        targets in prop::collection::vec((0.3f64..7.7, 0.3f64..3.7), 1..40),
    ) {
        let mut planner = two_rooms();
        let from = p(from.0, from.1);
        let targets: Vec<_> = targets.into_iter().map(|(x, y)| p(x, y)).collect();
        let batched = planner.lengths(from, &targets);
        // Twice: the second answer comes from the visibility cache and must not differ.
        prop_assert_eq!(&planner.lengths(from, &targets), &batched);
        let walls = planner.walls().clone();
        for (t, got) in targets.iter().zip(&batched) {
            let single = planner.plan(from, *t);
            match (&single, got) {
                (Ok(s), Some(l)) => prop_assert!((s.length - l).abs() < 1e-9, "{} vs {l}", s.length),
                (Err(_), None) => {}
                _ => prop_assert!(false, "plan {single:?}, batched {got:?}"),
            }
            if let Ok(path) = single {
                for leg in path.points.windows(2) {
                    prop_assert!(walls.free(&leg[0], &leg[1], ROBOT));
                }
            }
        }
    }
}

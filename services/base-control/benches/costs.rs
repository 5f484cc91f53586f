//! Times one batched path-length request (Algorithm 2 for every target, one Dijkstra) for 10 to
//! 10,000 targets in an office of 6 × 4 rooms, 4 m each, joined by 1 m doors. `cold` is a new
//! planner (every target's visible node found afresh); `warm` asks for the same targets again, as
//! the pool does from one selection to the next. Prints p50 and p99. `cargo bench -p base-control`.

use std::hint::black_box;
use std::time::Instant;

use base_control::{Planner, Roadmap, WallMap};
use nalgebra::Point2;

const ROOM: f64 = 4.0;
const NX: usize = 6;
const NY: usize = 4;

fn p(x: f64, y: f64) -> Point2<f64> {
    Point2::new(x, y)
}

/// Walls with a door in the middle of every inner wall; roadmap nodes at room centres and either
/// side of each door.
fn office() -> (WallMap, Roadmap) {
    let (w, h) = (NX as f64 * ROOM, NY as f64 * ROOM);
    let mut walls = vec![
        (p(0.0, 0.0), p(w, 0.0)),
        (p(w, 0.0), p(w, h)),
        (p(w, h), p(0.0, h)),
        (p(0.0, h), p(0.0, 0.0)),
    ];
    let mut nodes = Vec::new();
    let mut edges = Vec::new();
    let centre = |i: usize, j: usize| j * NX + i;
    for j in 0..NY {
        for i in 0..NX {
            nodes.push(p((i as f64 + 0.5) * ROOM, (j as f64 + 0.5) * ROOM));
        }
    }
    let mut door = |walls: &mut Vec<_>, a: Point2<f64>, b: Point2<f64>, from: usize, to: usize| {
        let mid = nalgebra::center(&a, &b);
        let along = (b - a).normalize();
        walls.push((a, mid - along * 0.5));
        walls.push((mid + along * 0.5, b));
        let across = nalgebra::Vector2::new(-along.y, along.x) * 0.5;
        let (n1, n2) = (nodes.len(), nodes.len() + 1);
        nodes.push(mid + across);
        nodes.push(mid - across);
        edges.extend([(n1, n2), (from, n2), (n1, to)]);
    };
    for j in 0..NY {
        for i in 0..NX {
            let (x, y) = (i as f64 * ROOM, j as f64 * ROOM);
            if i + 1 < NX {
                let x = x + ROOM;
                door(
                    &mut walls,
                    p(x, y),
                    p(x, y + ROOM),
                    centre(i + 1, j),
                    centre(i, j),
                );
            }
            if j + 1 < NY {
                let y = y + ROOM;
                door(
                    &mut walls,
                    p(x, y),
                    p(x + ROOM, y),
                    centre(i, j),
                    centre(i, j + 1),
                );
            }
        }
    }
    (WallMap::new(&walls), Roadmap { nodes, edges })
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    percentile::percentile(sorted, q).unwrap_or(f64::NAN)
}

fn main() {
    let (walls, roadmap) = office();
    println!(
        "base-control: batched Algorithm 2 path lengths, office {NX}x{NY} rooms, {} roadmap nodes, clearance 0.21 m",
        roadmap.nodes.len()
    );
    println!(
        "{:>8} {:>6} {:>8} {:>12} {:>12} {:>12}",
        "targets", "case", "samples", "p50 [ms]", "p99 [ms]", "µs/target"
    );
    // A fixed pseudo-random set of targets anywhere in the office (xorshift, seed 42).
    let mut s: u64 = 42;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let all: Vec<_> = (0..10_000)
        .map(|_| {
            p(
                0.3 + next() * (NX as f64 * ROOM - 0.6),
                0.3 + next() * (NY as f64 * ROOM - 0.6),
            )
        })
        .collect();
    let from = p(0.5 * ROOM, 0.5 * ROOM);
    for n in [10usize, 100, 1_000, 10_000] {
        let targets = &all[..n];
        let samples = (200_000 / n).clamp(10, 1_000);
        for case in ["cold", "warm"] {
            let mut times = Vec::with_capacity(samples);
            let mut warm = Planner::new(walls.clone(), roadmap.clone(), 0.21).expect("planner");
            black_box(warm.lengths(from, targets));
            for _ in 0..samples {
                let mut planner = (case == "cold")
                    .then(|| Planner::new(walls.clone(), roadmap.clone(), 0.21).expect("planner"));
                let planner = planner.as_mut().unwrap_or(&mut warm);
                let t0 = Instant::now();
                black_box(planner.lengths(black_box(from), black_box(targets)));
                times.push(t0.elapsed().as_secs_f64() * 1e3);
            }
            times.sort_by(f64::total_cmp);
            let p50 = percentile(&times, 0.5);
            println!(
                "{n:>8} {case:>6} {samples:>8} {p50:>12.3} {:>12.3} {:>12.2}",
                percentile(&times, 0.99),
                p50 * 1e3 / n as f64
            );
        }
    }
}

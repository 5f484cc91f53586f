//! Times one Action selection (eq. 5.1, §5.2) with 10, 100, 1,000 and 10,000 Actions in the pool:
//! the pool's whole side of it — building the one cost request for every candidate, then, with the
//! Resource's answer, evaluating every candidate, choosing and recording the explanation.
//! Prints p50 and p99 per pool size. Then what durability costs the pool's thread for one change
//! (an Action added): the record the journal appends (`persist::changes`, `journal::encode`) and
//! its size, against the whole state as XML (`persist::to_xml`: what a snapshot holds, and what
//! every change wrote before the journal). Run with `cargo bench -p action-pool`; name sizes to
//! time only those (`cargo bench -p action-pool -- 10000`), `--samples N` for more selections at
//! each (a longer run to profile with `perf record`).

use std::hint::black_box;
use std::time::Instant;

use action_pool::pool::*;
use tasks::model::*;

#[path = "../tests/it/common/mod.rs"]
mod common;

fn action(name: String, x: f64, y: f64, priority: f64) -> Action {
    Action {
        priority: Some(priority),
        location: Some(vec![x, y, 0.0]),
        sigma: Some(vec![0.1, 0.1, 0.1]),
        place: None,
        lambda: Some(0.1),
        time: Some(TimeEstimate {
            mean: 5.0,
            variance: 1.0,
        }),
        ..common::action(&name)
    }
}

/// A pool with `n` waiting Actions and one running, most important one (so the selection keeps it
/// and the pool is the same before and after every timed selection).
fn pool(n: usize) -> (ActionPool, Vec<u64>) {
    let mut pool = ActionPool::new(PoolConfig::default());
    let mut rng = action_pool::select::Rng::new(42);
    let t = 0.0;
    let add = |pool: &mut ActionPool, a: Action, id: u64| {
        pool.step(
            Event::Command(
                CommandMeta {
                    sender: "bench".into(),
                    id,
                },
                common::add_alone(a),
            ),
            t,
        )
    };
    // The running one first: answer its cost and reservation so its aPlan runs.
    let out = add(&mut pool, action("Keep".into(), 0.0, 0.0, 100.0), 0);
    let (request, targets) = out
        .iter()
        .find_map(|o| match o {
            Output::RequestCosts { request, targets } => Some((*request, targets.clone())),
            _ => None,
        })
        .expect("costs asked");
    let out = pool.step(
        Event::Costs {
            request,
            costs: targets
                .iter()
                .map(|(id, _)| Cost {
                    action: *id,
                    mean: 0.0,
                    variance: 0.0,
                    reachable: true,
                })
                .collect(),
        },
        t,
    );
    let keep = match out.iter().find(|o| matches!(o, Output::Reserve { .. })) {
        Some(Output::Reserve { action, .. }) => *action,
        _ => panic!("the first Action reserves"),
    };
    pool.step(
        Event::Reserved {
            action: keep,
            ok: true,
            message: String::new(),
        },
        t,
    );
    for i in 0..n {
        let a = action(
            format!("A{i}"),
            rng.uniform() * 50.0,
            rng.uniform() * 30.0,
            rng.uniform(),
        );
        let out = add(&mut pool, a, i as u64 + 1);
        // Each addition asks costs; answer so the pool is settled before the next.
        if let Some(Output::RequestCosts { request, targets }) = out
            .iter()
            .find(|o| matches!(o, Output::RequestCosts { .. }))
        {
            let costs = targets
                .iter()
                .map(|(id, _)| Cost {
                    action: *id,
                    mean: 1.0,
                    variance: 0.1,
                    reachable: true,
                })
                .collect();
            pool.step(
                Event::Costs {
                    request: *request,
                    costs,
                },
                t,
            );
        }
    }
    let ids = pool.actions().map(|a| a.id).collect();
    (pool, ids)
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    percentile::percentile(sorted, q).unwrap_or(f64::NAN)
}

/// The pool sizes named on the command line (`cargo bench -p action-pool -- 10000`), else all;
/// `--samples N` times N selections at each size instead of the defaults.
fn args() -> (Vec<usize>, Option<usize>) {
    let mut sizes = Vec::new();
    let mut samples = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--samples" {
            samples = args.next().and_then(|n| n.parse().ok());
        } else if let Ok(n) = a.parse() {
            sizes.push(n);
        }
    }
    if sizes.is_empty() {
        sizes = vec![10, 100, 1_000, 10_000];
    }
    (sizes, samples)
}

fn main() {
    let (sizes, samples_wanted) = args();
    println!(
        "one selection (cost request + eq. 5.1 over every candidate + explanation), release build"
    );
    println!(
        "{:>8} {:>8} {:>12} {:>12} {:>12}",
        "actions", "samples", "p50 [µs]", "p99 [µs]", "µs/action"
    );
    for &n in &sizes {
        selection(n, samples_wanted);
    }
    println!();
    println!(
        "one change made durable: the journal's record (persist::changes + journal::encode) against the whole state as XML (persist::to_xml), release build"
    );
    println!(
        "{:>8} {:>8} {:>14} {:>14} {:>14} {:>14} {:>14}",
        "actions",
        "samples",
        "record p50 µs",
        "record p99 µs",
        "record bytes",
        "to_xml p50 µs",
        "to_xml bytes"
    );
    for n in std::iter::once(0).chain(sizes.iter().copied()) {
        durability(n);
    }
}

/// One selection in a pool of `n` Actions (and the placeholder's): the cost request, eq. 5.1
/// over every candidate and the explanation; prints p50 and p99.
fn selection(n: usize, samples_wanted: Option<usize>) {
    let (mut pool, ids) = pool(n);
    let samples = samples_wanted.unwrap_or(match n {
        10_000.. => 300,
        1_000.. => 2_000,
        _ => 5_000,
    });
    let mut rng = action_pool::select::Rng::new(7);
    let mut times = Vec::with_capacity(samples);
    let mut now = 1.0;
    for _ in 0..samples + 20 {
        // The Resource's answer, prepared outside the timed part (it is the HAL's work).
        let costs: Vec<Cost> = ids
            .iter()
            .map(|id| Cost {
                action: *id,
                mean: rng.uniform() * 60.0,
                variance: rng.uniform(),
                reachable: true,
            })
            .collect();
        now += 0.001;
        let start = Instant::now();
        let out = pool.step(Event::ResourceMoved, now);
        let request = out
            .iter()
            .find_map(|o| match o {
                Output::RequestCosts { request, .. } => Some(*request),
                _ => None,
            })
            .expect("one cost request per selection");
        let out = pool.step(Event::Costs { request, costs }, now);
        let elapsed = start.elapsed().as_secs_f64() * 1e6;
        black_box(out);
        times.push(elapsed);
    }
    let mut times = times.split_off(20); // warm-up
    times.sort_by(f64::total_cmp);
    let p50 = percentile(&times, 0.5);
    let p99 = percentile(&times, 0.99);
    println!(
        "{n:>8} {:>8} {p50:>12.1} {p99:>12.1} {:>12.3}",
        times.len(),
        p50 / (n + 1) as f64
    );
    let last = pool.explanations().last().expect("explained");
    assert_eq!(last.considered, n + 1, "every candidate evaluated");
}

/// One change (an Action added) made durable in a pool of `n` Actions: the journal's record
/// against the whole state as XML.
fn durability(n: usize) {
    let (mut pool, _) = pool(n);
    action_pool::persist::forget_changes(&mut pool);
    let mut journaled = action_pool::persist::Journaled::of(&pool);
    let samples = if n >= 1_000 { 200 } else { 2_000 };
    let mut times = Vec::with_capacity(samples);
    let mut bytes = 0;
    let mut now = 1.0;
    for i in 0..samples + 20 {
        now += 0.001;
        let meta = CommandMeta {
            sender: "bench-change".into(),
            id: i as u64,
        };
        let cmd = common::add_alone(action("Change".into(), 1.0, 1.0, 0.0));
        let out = pool.step(Event::Command(meta, cmd), now);
        black_box(out);
        let start = Instant::now();
        let c = action_pool::persist::changes(&mut pool, &mut journaled);
        let record = action_pool::journal::encode(i as u64 + 1, &c);
        times.push(start.elapsed().as_secs_f64() * 1e6);
        bytes = record.len();
        // Removed again (outside the timing), so the pool keeps its size.
        let task = pool.tasks().last().map(|t| t.id).expect("the Change Task");
        let meta = CommandMeta {
            sender: "bench-change-rm".into(),
            id: i as u64,
        };
        black_box(pool.step(Event::Command(meta, Command::RemoveTask(task)), now));
        action_pool::persist::changes(&mut pool, &mut journaled);
    }
    let mut times = times.split_off(20);
    times.sort_by(f64::total_cmp);
    let start = Instant::now();
    let text = action_pool::persist::to_xml(black_box(&pool));
    let whole = start.elapsed().as_secs_f64() * 1e6;
    println!(
        "{:>8} {:>8} {:>14.1} {:>14.1} {bytes:>14} {whole:>14.0} {:>14}",
        n + 1,
        times.len(),
        percentile(&times, 0.5),
        percentile(&times, 0.99),
        text.len()
    );
}

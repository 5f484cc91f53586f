//! Runs base-control's controller against the simulator in one process, no IPC: prints the
//! trajectory and modes of one drive. `cargo run -p base-control --example closed_loop -- WORLD X Y`
use base_control::control::{Command, ControlConfig, Controller, GoalStatus};
use sim::body::{BodyModel, Twist};
use sim::sim::Sim;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let world = sim::world::World::load(std::path::Path::new(&args[1])).expect("world");
    let (x, y): (f64, f64) = (args[2].parse().expect("x"), args[3].parse().expect("y"));
    let mut config = ControlConfig::rolloottori();
    config.auto_arm = true;
    let planner = base_control::planner(&world, config.avoid.very_very_close).expect("planner");
    let mut c = Controller::new(config, planner, 682, 0.0);
    let mut sim = Sim::new(world, BodyModel::rolloottori(), 1, 0.02);
    let mut ranges = vec![0f32; 682];
    c.set_pose(sim.body.pose);
    c.command(
        Command::Goto {
            id: 1,
            target: [x, y, 0.0],
            tolerance: 0.2,
            heading: None,
        },
        0.0,
    );
    let mut last_mode = None;
    for step in 0..30000u64 {
        let due = sim.step();
        if due.laser {
            sim.scan(&mut ranges);
            c.set_scan(
                sim.laser.angle_min(),
                sim.laser.increment(),
                sim.laser.range_max,
                &ranges,
            );
        }
        c.set_pose(sim.body.odometry().0);
        if step.is_multiple_of(2) {
            let v = c.tick(sim.now, sim.now);
            c.command(Command::Heartbeat, sim.now);
            sim.drive(Twist {
                vx: v.vx,
                vy: v.vy,
                w: v.w,
            });
        }
        let p = sim.body.pose;
        let every = std::env::var("EVERY")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(100);
        if last_mode != Some(c.mode()) || step % every == 0 {
            println!(
                "{:7.2} s ({:.2}, {:.2}, {:4.0}°) {:?} stress {:.1}",
                sim.now,
                p[0],
                p[1],
                p[2].to_degrees(),
                c.mode(),
                c.stress()
            );
            last_mode = Some(c.mode());
        }
        if *c.goal().2 != GoalStatus::Active {
            println!("{:?} at {:.1} s", c.goal().2, sim.now);
            break;
        }
    }
}

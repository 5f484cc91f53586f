//! The robot's clock as a process follows it: the simulator's published time, interpolated
//! between its samples, or the wall clock times the time scale when no simulator runs.

use std::time::Duration;

use iceoryx2::node::Node;
use ipc_types::services::ServiceNames;

use crate::channel::Ipc;

/// The robot's clock as a process follows it: the simulator's published time when it runs
/// (interpolated between its samples at the configured time scale), else the wall clock times the
/// scale. Read when the process wakes; never waited on (it ticks hundreds of times a second).
pub struct RobotClock {
    rx: crate::channel::Polled<ipc_types::sim::SimClock>,
    scale: f64,
    started: std::time::Instant,
    last: std::cell::Cell<Option<(f64, std::time::Instant)>>,
    latest: std::cell::Cell<f64>,
    /// When the channel was last looked at.
    looked: std::cell::Cell<Option<std::time::Instant>>,
}

/// How long a look at the clock's channel holds: a wake-up asks the time several times, and
/// each look touches shared memory a wake-up finds cold; in between, the time is
/// interpolated as it is between the simulator's samples (a step is 1 ms at ten times real time).
const CLOCK_LOOK: Duration = Duration::from_micros(500);

impl std::fmt::Debug for RobotClock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RobotClock(×{}, {:.3} s)", self.scale, self.latest.get())
    }
}

impl RobotClock {
    pub fn open(node: &Node<Ipc>, names: &ServiceNames, scale: f64) -> anyhow::Result<Self> {
        if scale.is_nan() || scale <= 0.0 {
            anyhow::bail!("--time-scale must be positive, not {scale}");
        }
        Ok(Self {
            rx: crate::channel::Polled::latest(node, &names.clock())?,
            scale,
            started: std::time::Instant::now(),
            last: std::cell::Cell::new(None),
            latest: std::cell::Cell::new(0.0),
            looked: std::cell::Cell::new(None),
        })
    }

    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Robot time now [s]; never goes backwards. (Should the clock's channel fail, the time goes
    /// on from its last sample at the time scale.)
    pub fn now(&self) -> f64 {
        let at = std::time::Instant::now();
        if self
            .looked
            .get()
            .is_none_or(|l| at.duration_since(l) >= CLOCK_LOOK)
        {
            self.looked.set(Some(at));
            let mut sample = None;
            let _ = self.rx.drain(|c| sample = Some(c.now.as_secs_f64()));
            if let Some(t) = sample {
                self.last.set(Some((t, at)));
            }
        }
        let t = match self.last.get() {
            Some((t, then)) => t + at.duration_since(then).as_secs_f64() * self.scale,
            None => at.duration_since(self.started).as_secs_f64() * self.scale,
        };
        let t = self.latest.get().max(t);
        self.latest.set(t);
        t
    }

    /// Wall time until robot time `t`.
    pub fn until(&self, t: f64) -> std::time::Duration {
        std::time::Duration::from_secs_f64(((t - self.now()) / self.scale).max(0.0))
    }
}

//! What a HAL reads at each wake-up before its own inputs (ptu-control, arm-control): the robot's
//! time — the simulator's clock, or the wall clock times the scale before it has spoken — whether
//! the joints' driver (the simulator) has a new life, and where the world model's objects are.

use std::time::Instant;

use ipc_types::Stamp;
use ipc_types::sim::SimClock;
use ipc_types::world::{WmObject, WmSnapshotHeader};
use peer_protocol::{Life, Peer, Seen};

use crate::channel::{ChannelError, Polled, SlicePolled};

#[derive(Debug)]
pub struct HalView {
    time_scale: f64,
    started: Instant,
    now: Option<Stamp>,
    driver: Peer,
    /// Each object's id and the mean of its whole place belief (its uniform part too, §5.4).
    pub objects: Vec<(u64, [f64; 3])>,
    /// Whether a snapshot of the world model has come since the start.
    pub world_known: bool,
}

impl HalView {
    pub fn new(time_scale: f64) -> Self {
        Self {
            time_scale,
            started: Instant::now(),
            now: None,
            driver: Peer::new(),
            objects: Vec::new(),
            world_known: false,
        }
    }

    /// The latest clock; whether the simulator has a new life (its joints' targets are to be
    /// sent again).
    pub fn read_clock(&mut self, clock: &Polled<SimClock>) -> Result<bool, ChannelError> {
        let mut restarted = false;
        clock.drain(|c| {
            self.now = Some(c.now);
            let seen = self.driver.observe(Life::from_raw(c.life));
            restarted |= seen == (Seen::New { restarted: true });
        })?;
        Ok(restarted)
    }

    /// The latest snapshot's objects; whether one came.
    pub fn read_objects(
        &mut self,
        snapshot: &SlicePolled<WmSnapshotHeader, WmObject>,
    ) -> Result<bool, ChannelError> {
        let mut came = false;
        snapshot.drain(|_, o| {
            came = true;
            self.objects.clear();
            self.objects.extend(o.iter().map(|o| {
                let (xy, _) = o.place_xy();
                (o.id, [xy[0], xy[1], o.place[2]])
            }));
        })?;
        self.world_known |= came;
        Ok(came)
    }

    /// Robot time now [s].
    pub fn time(&self) -> f64 {
        self.now.map_or_else(
            || self.started.elapsed().as_secs_f64() * self.time_scale,
            |s| s.as_secs_f64(),
        )
    }

    /// Wall seconds since the start.
    pub fn wall_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    pub fn time_scale(&self) -> f64 {
        self.time_scale
    }

    /// Where object `o` is.
    pub fn find(&self, o: u64) -> Option<[f64; 3]> {
        (self.objects.iter())
            .find(|(i, _)| *i == o)
            .map(|(_, p)| *p)
    }
}

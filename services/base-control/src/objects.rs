//! The world-model objects base-control drives to and estimates costs for, by id: the mean of
//! each place's whole belief, and the variance a uniform part adds to it [m², x and y together]
//! (§5.4: a Gaussian and a uniform part; "somewhere in this room" is the room's middle, give or
//! take).

use ipc_types::world::WmObject;

#[derive(Debug, Clone, Default)]
pub struct Objects {
    at: Vec<(u64, [f64; 2], f64)>,
    /// A snapshot came: until then an object's absence proves nothing (a restarted base-control
    /// has not heard from the world model yet), so what names an object waits.
    known: bool,
}

impl Objects {
    /// The objects of the world model's latest snapshot.
    pub fn update(&mut self, objects: &[WmObject]) {
        self.known = true;
        self.at.clear();
        self.at.extend(objects.iter().map(|o| {
            let (mean, var) = o.place_xy();
            let spread = if o.uniform_weight() > 0.0 {
                var[0] + var[1]
            } else {
                0.0
            };
            (o.id, mean, spread)
        }));
    }

    /// Whether a snapshot came.
    pub fn known(&self) -> bool {
        self.known
    }

    pub fn get(&self, id: u64) -> Option<[f64; 2]> {
        self.at.iter().find(|(i, ..)| *i == id).map(|(_, p, _)| *p)
    }

    /// The variance of the object's place that a uniform part adds [m²] (0 for a Gaussian
    /// belief: its own small variance is the HAL's to absorb).
    pub fn spread(&self, id: u64) -> f64 {
        (self.at.iter())
            .find(|(i, ..)| *i == id)
            .map_or(0.0, |(_, _, v)| *v)
    }
}

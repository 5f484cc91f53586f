//! The control loop's period jitter as the base's state reports it: the worst deviation of the
//! period in the last second, from a ring of per-second maxima.

#[derive(Debug, Default)]
pub struct Jitter {
    second: f64,
    current: f64,
    previous: f64,
}

impl Jitter {
    /// A period that deviated `deviation` [s] from its set length, at wall time `wall` [s].
    pub fn add(&mut self, wall: f64, deviation: f64) {
        let s = wall.floor();
        if s != self.second {
            self.second = s;
            self.previous = self.current;
            self.current = 0.0;
        }
        self.current = self.current.max(deviation);
    }

    /// The worst deviation of the second before `wall` and this one so far [s].
    pub fn worst(&self, wall: f64) -> f64 {
        if wall.floor() == self.second {
            self.current.max(self.previous)
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_worst_of_this_second_and_the_last_is_reported_and_older_ones_forgotten() {
        let mut j = Jitter::default();
        j.add(10.2, 0.004);
        j.add(10.7, 0.001);
        assert_eq!(j.worst(10.8), 0.004);
        j.add(11.1, 0.002);
        assert_eq!(j.worst(11.2), 0.004, "last second's worst still counts");
        j.add(12.5, 0.001);
        assert_eq!(j.worst(12.6), 0.002);
        assert_eq!(j.worst(14.0), 0.0, "nothing heard for a second");
    }
}

//! The replies to the most recent commands, by correlation id: a command sent again because its
//! reply was lost (apctl resends the same id) is answered as before and not carried out twice.
//! apctl's ids are nanosecond clock readings, so the id alone tells commands apart.

use std::collections::VecDeque;

use ipc_types::world::WmReply;

#[derive(Debug)]
pub struct Answers {
    recent: VecDeque<WmReply>,
    capacity: usize,
}

impl Answers {
    pub fn new(capacity: usize) -> Self {
        Self {
            recent: VecDeque::with_capacity(capacity),
            capacity,
        }
    }

    /// The reply already given to command `id`.
    pub fn get(&self, id: u64) -> Option<WmReply> {
        self.recent.iter().find(|r| r.id == id).copied()
    }

    /// Remembers a reply, forgetting the oldest beyond capacity.
    pub fn record(&mut self, reply: WmReply) {
        if self.recent.len() == self.capacity {
            self.recent.pop_front();
        }
        self.recent.push_back(reply);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_repeat_gets_the_first_answer_until_it_is_forgotten() {
        let mut a = Answers::new(2);
        let reply = |id, object| WmReply {
            id,
            object,
            ..Default::default()
        };
        a.record(reply(10, 2));
        a.record(reply(11, 3));
        assert_eq!(a.get(10).map(|r| r.object), Some(2));
        a.record(reply(12, 4));
        assert_eq!(a.get(10), None);
        assert_eq!(a.get(12).map(|r| r.object), Some(4));
    }
}

//! Pairing the left and right networks of one frame (issue 3, item 6), with bounded waiting:
//! a network waits for its partner while at most `capacity` frames wait on its side; a frame
//! older than the last one paired is late; frames left behind by a later pair are orphans.
//! Every drop carries its reason, for the process to log.

use protocol::{RegionNetwork, Side};
use std::collections::BTreeMap;

#[derive(Debug, Clone, PartialEq)]
pub enum Pairing {
    Paired {
        frame: u64,
        left: Box<RegionNetwork>,
        right: Box<RegionNetwork>,
    },
    Dropped {
        frame: u64,
        side: Side,
        reason: &'static str,
    },
}

pub struct Pairer {
    capacity: usize,
    waiting: [BTreeMap<u64, RegionNetwork>; 2],
    last_paired: Option<u64>,
}

impl Pairer {
    pub fn new(capacity: usize) -> Self {
        Pairer {
            capacity: capacity.max(1),
            waiting: [BTreeMap::new(), BTreeMap::new()],
            last_paired: None,
        }
    }

    /// Offers one network; returns what became of it and of the networks waiting.
    pub fn offer(&mut self, network: RegionNetwork) -> Vec<Pairing> {
        let (side, frame) = (network.side, network.frame);
        let (mine, theirs) = match side {
            Side::Left => (0, 1),
            Side::Right => (1, 0),
        };
        let mut events = Vec::new();
        if self.last_paired.is_some_and(|last| frame <= last) {
            events.push(Pairing::Dropped {
                frame,
                side,
                reason: "late: a later frame was already fused",
            });
            return events;
        }
        if let Some(partner) = self.waiting[theirs].remove(&frame) {
            let (left, right) = if side == Side::Left {
                (network, partner)
            } else {
                (partner, network)
            };
            // Everything older than this frame has lost its chance.
            for (k, other) in [(0, Side::Left), (1, Side::Right)] {
                let newer = self.waiting[k].split_off(&frame);
                for (old, _) in std::mem::replace(&mut self.waiting[k], newer) {
                    events.push(Pairing::Dropped {
                        frame: old,
                        side: other,
                        reason: "orphan: its partner never came before a later frame",
                    });
                }
            }
            self.last_paired = Some(frame);
            events.push(Pairing::Paired {
                frame,
                left: Box::new(left),
                right: Box::new(right),
            });
            return events;
        }
        if self.waiting[mine].insert(frame, network).is_some() {
            events.push(Pairing::Dropped {
                frame,
                side,
                reason: "duplicate: replaced by a newer network of the same frame",
            });
        }
        while self.waiting[mine].len() > self.capacity {
            let (old, _) = self.waiting[mine].pop_first().expect("over capacity");
            events.push(Pairing::Dropped {
                frame: old,
                side,
                reason: "waited too long for its partner",
            });
        }
        events
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn net(side: Side, frame: u64) -> RegionNetwork {
        let params = protocol::ExtractionParams {
            contrast: 8,
            block: 1,
            window: None,
            consume_gradient: 16,
            nearest_reach: 16,
        };
        RegionNetwork::empty(side, frame, 2, 2, params)
    }

    #[test]
    fn frames_pair_by_number_and_late_or_orphan_ones_are_dropped_with_a_reason() {
        let mut p = Pairer::new(2);
        assert!(p.offer(net(Side::Left, 1)).is_empty());
        assert!(p.offer(net(Side::Left, 2)).is_empty());
        let events = p.offer(net(Side::Right, 2));
        assert!(matches!(
            events[0],
            Pairing::Dropped {
                frame: 1,
                side: Side::Left,
                ..
            }
        ));
        assert!(matches!(events[1], Pairing::Paired { frame: 2, .. }));
        assert!(
            matches!(p.offer(net(Side::Right, 1))[0], Pairing::Dropped { reason, .. } if reason.starts_with("late"))
        );
        p.offer(net(Side::Right, 3));
        p.offer(net(Side::Right, 4));
        let events = p.offer(net(Side::Right, 5));
        assert!(
            matches!(events[0], Pairing::Dropped { frame: 3, reason, .. } if reason.starts_with("waited"))
        );
        assert!(matches!(
            p.offer(net(Side::Left, 4))[0],
            Pairing::Paired { frame: 4, .. }
        ));
    }
}

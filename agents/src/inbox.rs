//! What a node keeps of the V2V states it receives: the two newest per hunter, so that "the
//! newest state before tick k" is available whether or not some states of k have arrived yet.
//! That is what makes a node's inputs independent of message timing (SPEC §3). One hunter's
//! states arrive in tick order (one publisher, one queue), so anything not newer is rejected.

use swarmhunt_shared::domain::PeerState;
use swarmhunt_shared::messages::{HunterState, Window};

#[derive(Debug, Clone)]
pub struct StateInbox {
    slots: Vec<[Option<PeerState>; 2]>,
}

impl StateInbox {
    pub fn new(hunters: usize) -> Self {
        Self {
            slots: vec![[None, None]; hunters],
        }
    }

    /// Parses `s` against `window` and keeps it as its hunter's newest. Returns false if it
    /// was rejected (invalid, or not newer than what is kept).
    pub fn offer(&mut self, s: HunterState, window: &Window) -> bool {
        let Ok(s) = s.parse(window) else {
            return false;
        };
        let Some(slot) = self.slots.get_mut(s.id as usize) else {
            return false;
        };
        // Each hunter's ticks only move forward: a repeated or older one is stale (or forged).
        if slot.iter().flatten().any(|x| x.tick >= s.tick) {
            return false;
        }
        let age = |x: &Option<PeerState>| x.map_or(0, |x| x.tick + 1);
        let oldest = if age(&slot[0]) <= age(&slot[1]) { 0 } else { 1 };
        if slot[oldest].is_none_or(|o| o.tick < s.tick) {
            slot[oldest] = Some(s);
        }
        true
    }

    /// Per hunter, its newest state from before tick `k`.
    pub fn newest_before(&self, k: u64) -> Vec<Option<PeerState>> {
        self.slots
            .iter()
            .map(|pair| {
                pair.iter()
                    .flatten()
                    .filter(|s| s.tick < k)
                    .max_by_key(|s| s.tick)
                    .copied()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(id: u32, tick: u64) -> HunterState {
        HunterState {
            id,
            tick,
            ..HunterState::default()
        }
    }

    #[test]
    fn newest_before_ignores_arrival_order() {
        let window = Window {
            hunters: 2,
            min_tick: 0,
            max_tick: 100,
        };
        let mut a = StateInbox::new(2);
        let mut b = StateInbox::new(2);
        for t in [3, 4, 5] {
            a.offer(state(1, t), &window);
        }
        // States of one hunter arrive in order; a later arrival of an older tick is stale.
        for t in [3, 4] {
            b.offer(state(1, t), &window);
        }
        assert!(!b.offer(state(1, 3), &window), "old tick");
        b.offer(state(1, 5), &window);
        assert_eq!(a.newest_before(5)[1].map(|s| s.tick), Some(4));
        assert_eq!(b.newest_before(5)[1].map(|s| s.tick), Some(4));
        assert_eq!(a.newest_before(6)[1].map(|s| s.tick), Some(5));
        assert!(a.newest_before(5)[0].is_none());
        assert!(!a.offer(state(7, 4), &window), "unknown id");
    }
}

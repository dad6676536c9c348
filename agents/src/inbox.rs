//! What a node keeps of the V2V states it receives: the newest few per hunter, each with the
//! tick from which it may be used, so that "the newest state usable before tick k" is the same
//! whether or not some states of k have arrived yet, and whatever the link delayed. That is what
//! makes a node's inputs independent of message timing (SPEC §3). One hunter's states arrive in
//! tick order (one publisher, one queue), so anything not newer is rejected.

use swarmhunt_shared::domain::{PeerState, Track};
use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::messages::{HunterState, Window};

use crate::links::Link;

/// What became of an offered state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Offer {
    Kept,
    /// The link lost it.
    Lost,
    /// Invalid, or not newer than what is kept.
    Rejected,
}

#[derive(Debug, Clone)]
pub struct StateInbox {
    /// `keep` places per hunter, side by side: hunter h's are `kept[h * keep..][..keep]`, a ring
    /// of (state, first tick it may be used) whose oldest is at `oldest[h]`. One block for all:
    /// states arrive in hunter order and are read in it, so it is walked front to back.
    kept: Vec<(PeerState, u64)>,
    /// Per hunter: the place of its oldest state, and how many it has.
    oldest: Vec<usize>,
    count: Vec<usize>,
    /// States kept per hunter: enough that the newest usable one is among them whatever the
    /// delays were (two without any).
    keep: usize,
}

impl StateInbox {
    /// An inbox for states that arrive at once (the next tick).
    pub fn new(hunters: usize) -> Self {
        Self::with_delays_up_to(hunters, 0)
    }

    /// An inbox for states delayed by up to `max_delay_ticks`.
    pub fn with_delays_up_to(hunters: usize, max_delay_ticks: u64) -> Self {
        let keep = 2 + max_delay_ticks as usize;
        // Never read: a place holds a state only once its hunter's count covers it.
        let empty = PeerState {
            id: 0,
            tick: 0,
            epoch: 0,
            track: Track {
                position: Vec3::zeros(),
                velocity: Vec3::zeros(),
            },
            next_waypoint: Vec3::zeros(),
            target_estimate: None,
        };
        Self {
            kept: vec![(empty, 0); hunters * keep],
            oldest: vec![0; hunters],
            count: vec![0; hunters],
            keep,
        }
    }

    /// Parses `s` against `window` and keeps it as its hunter's newest, usable from the next
    /// tick. Returns false if it was rejected (invalid, or not newer than what is kept).
    pub fn offer(&mut self, s: HunterState, window: &Window) -> bool {
        self.offer_through(s, window, &Link::ideal()) == Offer::Kept
    }

    /// As [`Self::offer`], for a state that came through `link`: it may be lost, or usable
    /// only some ticks later.
    pub fn offer_through(&mut self, s: HunterState, window: &Window, link: &Link) -> Offer {
        let Ok(s) = s.parse(window) else {
            return Offer::Rejected;
        };
        let h = s.id as usize;
        if h >= self.count.len() {
            return Offer::Rejected;
        }
        // Each hunter's ticks only move forward: a repeated or older one is stale (or forged).
        // The kept ticks rise from oldest to newest, so the newest is the one to beat.
        if self.newest(h).is_some_and(|(x, _)| x.tick >= s.tick) {
            return Offer::Rejected;
        }
        let Some(usable_from) = link.usable_from(s.id, s.tick) else {
            return Offer::Lost;
        };
        let (keep, oldest, count) = (self.keep, self.oldest[h], self.count[h]);
        if count < keep {
            self.kept[h * keep + (oldest + count) % keep] = (s, usable_from);
            self.count[h] += 1;
        } else {
            // Full: the newest takes the oldest's place.
            self.kept[h * keep + oldest] = (s, usable_from);
            self.oldest[h] = (oldest + 1) % keep;
        }
        Offer::Kept
    }

    /// Hunter `h`'s kept states, newest first.
    fn newest_first(&self, h: usize) -> impl Iterator<Item = &(PeerState, u64)> {
        let (keep, oldest) = (self.keep, self.oldest[h]);
        (0..self.count[h])
            .rev()
            .map(move |i| &self.kept[h * keep + (oldest + i) % keep])
    }

    fn newest(&self, h: usize) -> Option<&(PeerState, u64)> {
        self.newest_first(h).next()
    }

    /// Per hunter, its newest state from before tick `k` that may be used at `k`.
    pub fn newest_before(&self, k: u64) -> Vec<Option<PeerState>> {
        (0..self.count.len())
            .map(|h| self.newest_usable(h, k))
            .collect()
    }

    /// [`Self::newest_before`] without the hunters that have none, in hunter order, into `out`
    /// (cleared first): a hunter asks for it every tick, and a kept buffer saves two vectors.
    pub fn newest_before_into(&self, k: u64, out: &mut Vec<PeerState>) {
        out.clear();
        out.extend((0..self.count.len()).filter_map(|h| self.newest_usable(h, k)));
    }

    /// The newest usable state is the newest of those usable (the ticks rise): found from the
    /// newest end, and copied once.
    fn newest_usable(&self, h: usize, k: u64) -> Option<PeerState> {
        self.newest_first(h)
            .find(|(s, usable_from)| s.tick < k && *usable_from <= k)
            .map(|(s, _)| *s)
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

    const WINDOW: Window = Window {
        hunters: 2,
        min_tick: 0,
        max_tick: 100,
    };

    #[test]
    fn newest_before_ignores_arrival_order() {
        let window = WINDOW;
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

    #[test]
    fn a_delayed_state_is_used_only_once_it_is_due_and_a_lost_one_never() {
        let link = Link::new(4, 0, 0.3, 0.3, 0.1);
        let mut inbox = StateInbox::with_delays_up_to(2, link.max_delay_ticks());
        let mut fates = Vec::new();
        for t in 0..60 {
            fates.push((t, inbox.offer_through(state(1, t), &WINDOW, &link)));
            // What the inbox gives at t + 1 is the newest state already due.
            let due = (0..=t)
                .filter(|&j| link.usable_from(1, j).is_some_and(|u| u <= t + 1))
                .max();
            assert_eq!(
                inbox.newest_before(t + 1)[1].map(|s| s.tick),
                due,
                "at {}",
                t + 1
            );
        }
        assert!(fates.iter().any(|(_, f)| *f == Offer::Lost), "{fates:?}");
        assert!(
            fates
                .iter()
                .filter(|(t, f)| *f == Offer::Lost && link.usable_from(1, *t).is_some())
                .count()
                == 0
        );
    }
}

//! The radio between the drones as a receiver has it (`[links]`): whether a message reaches it,
//! and from which tick on it may be used. A message's fate is drawn from the receiver's link
//! stream at the place of (sender, tick) ([`seeding::link_draws`]), never in arrival order, so
//! one message is lost in process exactly when it is lost over any transport.

use swarmhunt_shared::MAX_HUNTERS;
use swarmhunt_shared::seeding;

/// The sender id the coordinator's assignments are drawn under (hunters are 0..MAX_HUNTERS).
pub const COORDINATOR: u32 = MAX_HUNTERS as u32;

/// One kind of message on its way to one receiver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    seed: u64,
    receiver: u32,
    loss: f64,
    max_delay_ticks: u64,
}

impl Link {
    /// A link that loses `loss` of the messages and delays the others by 0 to `max_delay_s`
    /// (whole control periods of `dt` s).
    pub fn new(seed: u64, receiver: u32, loss: f64, max_delay_s: f64, dt: f64) -> Self {
        Self {
            seed,
            receiver,
            loss,
            max_delay_ticks: (max_delay_s / dt).round() as u64,
        }
    }

    /// A link that neither loses nor delays.
    pub fn ideal() -> Self {
        Self::new(0, 0, 0.0, 0.0, 1.0)
    }

    /// The longest delay, in ticks.
    pub fn max_delay_ticks(&self) -> u64 {
        self.max_delay_ticks
    }

    /// The first tick at which a message `sender` sent at `tick` may be used (at once, the next
    /// tick), or `None` if the link lost it.
    pub fn usable_from(&self, sender: u32, tick: u64) -> Option<u64> {
        if self.loss <= 0.0 && self.max_delay_ticks == 0 {
            return Some(tick + 1);
        }
        let [lost, late] = seeding::link_draws(self.seed, self.receiver, sender, tick);
        if lost < self.loss {
            return None;
        }
        let delay = ((late * (self.max_delay_ticks + 1) as f64) as u64).min(self.max_delay_ticks);
        Some(tick + 1 + delay)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_ideal_link_hands_everything_on_at_the_next_tick() {
        let link = Link::ideal();
        for t in 0..100 {
            assert_eq!(link.usable_from(3, t), Some(t + 1));
        }
    }

    #[test]
    fn a_lossy_late_link_loses_its_share_and_delays_up_to_its_bound() {
        let link = Link::new(9, 1, 0.2, 0.3, 0.1);
        assert_eq!(link.max_delay_ticks(), 3);
        let fates: Vec<Option<u64>> = (0..20_000).map(|t| link.usable_from(2, t)).collect();
        let lost = fates.iter().filter(|f| f.is_none()).count() as f64 / fates.len() as f64;
        assert!((lost - 0.2).abs() < 0.01, "{lost}");
        let mut delays = [0usize; 4];
        for (t, f) in fates.iter().enumerate() {
            if let Some(u) = f {
                delays[(u - t as u64 - 1) as usize] += 1;
            }
        }
        // Each of 0, 1, 2 and 3 ticks about as often.
        let kept = delays.iter().sum::<usize>() as f64;
        assert!(
            delays
                .iter()
                .all(|&d| (d as f64 / kept - 0.25).abs() < 0.02),
            "{delays:?}"
        );
        // The same message, the same fate; another receiver, its own.
        assert_eq!(fates[17], link.usable_from(2, 17));
        let other = Link::new(9, 2, 0.2, 0.3, 0.1);
        let differ = (0..1000).filter(|&t| other.usable_from(2, t) != link.usable_from(2, t));
        assert!(differ.count() > 300);
    }
}

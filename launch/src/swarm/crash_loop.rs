//! The brakes on a restart loop. An agent that keeps dying on its own just after it starts (its
//! shared memory blocked, a broken binary, a bad environment) would otherwise be restarted as
//! fast as the launcher watches, forever. A death within [`QUICK_DEATH`] of starting puts off the
//! next start by a delay that doubles each time in a row (100 ms up to 5 s); after
//! [`MAX_QUICK_DEATHS`] in a row the run fails. A death after a longer life starts the count
//! again. Planned kills are the user's and never count.

use std::collections::BTreeMap;
use std::time::Duration;

use swarmhunt_shared::AgentId;

/// A death this soon after starting counts toward a restart loop.
pub(super) const QUICK_DEATH: Duration = Duration::from_secs(2);
/// Quick deaths in a row after which the run fails.
pub(super) const MAX_QUICK_DEATHS: u32 = 8;
const FIRST_BACKOFF: Duration = Duration::from_millis(100);
const MAX_BACKOFF: Duration = Duration::from_secs(5);

/// What to do about an agent that died.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Verdict {
    /// Restart it, not sooner than this after its death.
    Restart { after: Duration },
    /// It died this many times in a row just after starting: the run fails.
    GiveUp { quick_deaths: u32 },
}

/// Quick deaths in a row, per agent.
#[derive(Debug, Default)]
pub(super) struct CrashLoops {
    in_a_row: BTreeMap<AgentId, u32>,
}

impl CrashLoops {
    /// `agent` died on its own after living `lived`.
    pub fn death(&mut self, agent: AgentId, lived: Duration) -> Verdict {
        let count = self.in_a_row.entry(agent).or_insert(0);
        if lived >= QUICK_DEATH {
            *count = 0;
            return Verdict::Restart {
                after: Duration::ZERO,
            };
        }
        *count += 1;
        if *count >= MAX_QUICK_DEATHS {
            return Verdict::GiveUp {
                quick_deaths: *count,
            };
        }
        let after = FIRST_BACKOFF.saturating_mul(1 << (*count - 1).min(16));
        Verdict::Restart {
            after: after.min(MAX_BACKOFF),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const QUICK: Duration = Duration::from_millis(50);

    #[test]
    fn quick_deaths_back_off_doubling_then_give_up() {
        let mut loops = CrashLoops::default();
        let c = AgentId::Coordinator;
        let delays: Vec<Verdict> = (0..MAX_QUICK_DEATHS)
            .map(|_| loops.death(c, QUICK))
            .collect();
        let ms = |m| Verdict::Restart {
            after: Duration::from_millis(m),
        };
        assert_eq!(
            delays,
            [
                ms(100),
                ms(200),
                ms(400),
                ms(800),
                ms(1600),
                ms(3200),
                ms(5000),
                Verdict::GiveUp {
                    quick_deaths: MAX_QUICK_DEATHS
                }
            ]
        );
    }

    #[test]
    fn a_long_life_starts_the_count_again_and_agents_count_apart() {
        let mut loops = CrashLoops::default();
        let (h0, h1) = (AgentId::Hunter(0), AgentId::Hunter(1));
        for _ in 0..MAX_QUICK_DEATHS - 1 {
            loops.death(h0, QUICK);
        }
        assert_eq!(
            loops.death(h1, QUICK),
            Verdict::Restart {
                after: FIRST_BACKOFF
            }
        );
        assert_eq!(
            loops.death(h0, QUICK_DEATH),
            Verdict::Restart {
                after: Duration::ZERO
            }
        );
        assert_eq!(
            loops.death(h0, QUICK),
            Verdict::Restart {
                after: FIRST_BACKOFF
            }
        );
    }
}

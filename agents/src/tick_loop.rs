//! The loop every agent process runs: a hello at its start, repeated until the first tick, then
//! one computation per new tick, sleeping on the tick event in between. It ends on the world's
//! stopping tick, on SIGINT/SIGTERM, or — within a second — when the world's node is gone.

use std::time::{Duration, Instant};

use swarmhunt_shared::ipc::TickSource;
use swarmhunt_shared::messages::{RUN_HOLDING, RUN_STOPPING, TickMsg};
use swarmhunt_shared::process::StopFlag;

/// How long an agent waits for a tick before it checks that the world is still there.
const WORLD_CHECK_AFTER: Duration = Duration::from_millis(200);

/// Is the world's node still alive? (Absent counts as gone once the run has started.)
fn world_alive(ep: &impl TickSource) -> bool {
    ep.nodes()
        .map(|nodes| nodes.is_alive("world"))
        .unwrap_or(true)
}

/// Accepts ticks that move forward; counts the others. A hold is not a tick: it is skipped
/// uncounted.
#[derive(Debug, Default)]
struct TickGate {
    last: Option<u64>,
    rejected: u64,
}

impl TickGate {
    fn accept(&mut self, t: &TickMsg, ticks: u64) -> bool {
        if t.run_state == RUN_HOLDING {
            return false;
        }
        let fresh =
            t.sim_time_s.is_finite() && t.tick <= ticks && self.last.is_none_or(|l| t.tick > l);
        if fresh || t.run_state == RUN_STOPPING {
            self.last = Some(t.tick);
            true
        } else {
            self.rejected += 1;
            false
        }
    }
}

/// Runs `on_tick` once per new tick of a run of `ticks` ticks, until the run ends; returns how
/// many ticks were rejected (stale or malformed).
pub(crate) fn drive<E: TickSource>(
    ep: &mut E,
    stop: &StopFlag,
    ticks: u64,
    mut on_tick: impl FnMut(&mut E, &TickMsg) -> anyhow::Result<()>,
) -> anyhow::Result<u64> {
    let mut gate = TickGate::default();
    let mut quiet_since = Instant::now();
    let mut started = false;
    // Once at least, even if a tick is already there (in real time the world publishes on, and
    // a restarted agent may find a tick before it ever waited): the hello tells the world a new
    // process has taken over, so the one before it is gone.
    ep.say_hello()?;
    while !stop.stopped() {
        let wait = if started {
            Duration::from_millis(100)
        } else {
            Duration::from_millis(20)
        };
        match ep.wait_tick(wait)? {
            Some(t) if gate.accept(&t, ticks) => {
                started = true;
                quiet_since = Instant::now();
                if t.run_state == RUN_STOPPING {
                    break;
                }
                on_tick(ep, &t)?;
            }
            Some(_) => {}
            None if !started => ep.say_hello()?,
            None => {
                if quiet_since.elapsed() >= WORLD_CHECK_AFTER {
                    if !world_alive(ep) {
                        anyhow::bail!("the world is gone; stopping");
                    }
                    quiet_since = Instant::now();
                }
            }
        }
    }
    Ok(gate.rejected)
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmhunt_shared::messages::{RUN_HOLDING, RUN_RUNNING};

    fn tick(tick: u64, run_state: u32) -> TickMsg {
        TickMsg {
            tick,
            run_state,
            ..TickMsg::default()
        }
    }

    #[test]
    fn a_hold_is_not_a_tick_and_not_a_rejection() {
        let mut gate = TickGate::default();
        assert!(gate.accept(&tick(4, RUN_RUNNING), 100));
        assert!(!gate.accept(&tick(5, RUN_HOLDING), 100));
        assert_eq!(gate.rejected, 0);
        // The tick held for comes after the hold, and is computed.
        assert!(gate.accept(&tick(5, RUN_RUNNING), 100));
        assert!(!gate.accept(&tick(5, RUN_RUNNING), 100));
        assert_eq!(gate.rejected, 1);
    }
}

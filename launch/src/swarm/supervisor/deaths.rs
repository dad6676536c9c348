//! Deaths and comebacks in a supervised run: the planned kills (the fault plan, which the world
//! reads too, is the one truth of who is killed and when they are back), the deaths noticed
//! (planned or not, a restart loop, an agent that ended before the world's last tick), and the
//! respawns that are due.

use std::time::{Duration, Instant};

use swarmhunt_shared::AgentId;
use swarmhunt_shared::runfolder::RunEvent;
use swarmhunt_shared::scenario::to_ticks;

use super::Supervisor;
use crate::agent_process::write_pids;
use crate::swarm::crash_loop::{QUICK_DEATH, Verdict};

/// An agent to restart at a tick, and not before a moment (a restart loop's backoff).
#[derive(Debug, Clone, Copy)]
pub(super) struct Respawn {
    pub(super) agent: AgentId,
    pub(super) tick: u64,
    pub(super) not_before: Instant,
    /// Of the fault plan (the world waits for it), not of a death the launcher saw.
    pub(super) planned: bool,
}

/// Clean exits of agents, noticed before the world's stopping tick was seen. An agent ends well
/// on that tick, and news of its exit can outrun it: over a host's bridge the exit is reported
/// before the bridged tick arrives. So a clean exit is judged once the tick is in, or once the
/// wait for it is over.
#[derive(Debug, Default)]
pub(super) struct CleanExits(Vec<CleanExit>);

#[derive(Debug, Clone, Copy)]
struct CleanExit {
    pid: u32,
    /// The newest tick seen, and its simulated time, when it was noticed.
    tick: u64,
    sim_t: f64,
    noticed: Instant,
}

/// What a clean exit is, so far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum CleanExitVerdict {
    /// Not yet known: the stopping tick may still come.
    Wait,
    /// The run's ending.
    Ending,
    /// Left early, and the run is stopping now: it fails, at the exit's time.
    EarlyAtStop { sim_t: f64 },
    /// Left early while the run goes on: an unplanned death.
    Early,
}

/// How long a clean exit waits for the stopping tick to be seen (wall time).
const STOP_NEWS_WAIT: Duration = Duration::from_secs(2);

/// How far behind the stopping tick a clean exit may be noticed and still be the run's ending:
/// news of a remote exit outruns the bridged tick by a tick or two.
const STOP_NEWS_TICKS: u64 = 10;

impl CleanExits {
    /// The clean exit of `pid`, seen at `now` with `tick` (at `sim_t`) the newest tick and
    /// `stopping` whether the world has said the run is over.
    pub(super) fn verdict(
        &mut self,
        pid: u32,
        tick: u64,
        sim_t: f64,
        stopping: bool,
        now: Instant,
    ) -> CleanExitVerdict {
        let first = match self.0.iter().find(|e| e.pid == pid) {
            Some(e) => *e,
            None => {
                let e = CleanExit {
                    pid,
                    tick,
                    sim_t,
                    noticed: now,
                };
                self.0.push(e);
                e
            }
        };
        if stopping {
            if first.tick + STOP_NEWS_TICKS < tick {
                CleanExitVerdict::EarlyAtStop { sim_t: first.sim_t }
            } else {
                CleanExitVerdict::Ending
            }
        } else if now.duration_since(first.noticed) < STOP_NEWS_WAIT {
            CleanExitVerdict::Wait
        } else {
            CleanExitVerdict::Early
        }
    }
}

/// Whether the deaths of a pass caught an agent in a restart loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Caught {
    Nothing,
    InARestartLoop,
}

impl Supervisor<'_> {
    /// The planned kills due at the current simulated time (the world holds the tick until they
    /// are done). The plan is the one truth the world shares: a victim whose process runs is
    /// killed (alive though the world gave it up as silent), one dead already is not, and
    /// either way it comes back at the planned respawn's tick, where the world waits for it.
    pub(super) fn apply_due_kills(&mut self) {
        if self.stopping {
            return;
        }
        for k in self.faults.due(self.tick) {
            let agent = k.agent;
            let Some(r) = self.children.iter_mut().find(|r| r.agent == agent) else {
                continue;
            };
            if r.status.is_none() {
                let pid = r.pid();
                r.kill_now();
                self.killed_by_plan.push(pid);
                let kill = RunEvent::Kill {
                    agent: agent.to_string(),
                    pid,
                    signal: "SIGKILL".into(),
                };
                self.log(kill.at(self.sim_t));
                if agent == AgentId::World {
                    self.failure = Some("the world process was killed".into());
                }
            }
            // The planned tick, as the world computes it, not the tick it was seen at; in
            // place of a respawn that a death before the kill asked for (the plan's own
            // respawns all stay: the world waits for each that finds the agent dead).
            if let Some(at) = k.respawn_tick {
                let unplanned = |r: &Respawn| r.agent == agent && !r.planned;
                // A crash loop's back-off still holds.
                let not_before = self
                    .respawns
                    .iter()
                    .filter(|r| unplanned(r))
                    .map(|r| r.not_before)
                    .max()
                    .unwrap_or_else(Instant::now);
                self.respawns.retain(|r| !unplanned(r));
                self.respawns.push(Respawn {
                    agent,
                    tick: at,
                    not_before,
                    planned: true,
                });
            }
        }
    }

    /// Agents that died: the swarm carries on, and the coordinator always comes back. Once the
    /// world has said the run is over, agents leaving is the normal ending, not a fault. An
    /// agent caught in a restart loop is restarted later each time, and then fails the run.
    pub(super) fn note_deaths(&mut self) -> Caught {
        let mut exits = Vec::new();
        for r in self
            .children
            .iter_mut()
            .filter(|r| r.agent != AgentId::World)
        {
            let Some(status) = r.status else {
                continue;
            };
            if r.handled {
                continue;
            }
            let pid = r.pid();
            if status.success() && !self.killed_by_plan.contains(&pid) {
                let (tick, sim_t, stopping) = (self.tick, self.sim_t, self.stopping);
                match self
                    .clean_exits
                    .verdict(pid, tick, sim_t, stopping, Instant::now())
                {
                    CleanExitVerdict::Wait => continue,
                    CleanExitVerdict::Ending => {
                        r.handled = true;
                        continue;
                    }
                    CleanExitVerdict::EarlyAtStop { sim_t } => {
                        r.handled = true;
                        self.failure
                            .get_or_insert_with(|| left_early(r.agent, sim_t));
                        continue;
                    }
                    // An unplanned death, as any other.
                    CleanExitVerdict::Early => {}
                }
            }
            r.handled = true;
            if !self.stopping {
                exits.push((r.agent, pid, status, r.started.elapsed()));
            }
        }
        for (agent, pid, status, lived) in exits {
            let mut not_before = Instant::now();
            if !self.killed_by_plan.contains(&pid) {
                let exit = RunEvent::Exit {
                    agent: agent.to_string(),
                    pid,
                    status: status.to_string(),
                };
                self.log(exit.at(self.sim_t));
                if status.success() && self.failure.is_none() {
                    self.failure = Some(left_early(agent, self.sim_t));
                }
                match self.crash_loops.death(agent, lived) {
                    Verdict::Restart { after } => not_before += after,
                    Verdict::GiveUp { quick_deaths } => {
                        self.failure = Some(format!(
                            "{agent} died {quick_deaths} times in a row within {} s of starting \
                             (last: {status}); the run was ended",
                            QUICK_DEATH.as_secs()
                        ));
                        return Caught::InARestartLoop;
                    }
                }
                if let (AgentId::Hunter(_), Some(after)) = (agent, self.respawn_after_s) {
                    let after = to_ticks(after, self.cfg.control_dt_s);
                    self.respawns.push(Respawn {
                        agent,
                        tick: self.tick + after,
                        not_before,
                        planned: false,
                    });
                }
            }
            // Free the dead node's resources so its successor finds its ports' slots.
            let _ = self.run.clean_dead_nodes();
            if agent == AgentId::Coordinator {
                self.respawns.push(Respawn {
                    agent,
                    tick: self.tick,
                    not_before,
                    planned: false,
                });
            }
        }
        Caught::Nothing
    }

    /// Restarts the agents that are due back; a restarted coordinator resumes.
    pub(super) fn respawn_due(&mut self) -> anyhow::Result<()> {
        let (tick, now) = (self.tick, Instant::now());
        let (due, later): (Vec<_>, Vec<_>) = self
            .respawns
            .iter()
            .partition(|r| r.tick <= tick && r.not_before <= now);
        self.respawns = later;
        for Respawn { agent, .. } in due {
            if self.grounded.contains(&agent) {
                continue;
            }
            // Running already (back by an earlier respawn): one process per agent.
            if self
                .children
                .iter()
                .any(|c| c.agent == agent && c.status.is_none())
            {
                continue;
            }
            if agent.is_hunter() && drone_crashed(self.spawner.run_dir, agent) {
                // Its drone is wreckage: a new process would have nothing to fly, and the
                // world, which knows it too, does not wait for it.
                self.grounded.push(agent);
                let not = RunEvent::NotRespawned {
                    agent: agent.to_string(),
                    reason: "drone crashed".into(),
                };
                self.log(not.at(self.sim_t));
                continue;
            }
            let r = self.spawn(agent, agent == AgentId::Coordinator)?;
            let respawn = RunEvent::Respawn {
                agent: agent.to_string(),
                pid: r.pid(),
            };
            self.log(respawn.at(self.sim_t));
            if let Some(slot) = self.children.iter_mut().find(|c| c.agent == agent) {
                *slot = r;
            }
            write_pids(self.spawner.run_dir, &self.children)?;
        }
        Ok(())
    }
}

/// Why a run fails when `agent` ended well before the world said the run was over. An agent
/// ends well only on the world's stopping tick (or a SIGTERM): one that does it early was told
/// to stop by a tick the world never sent — forged by a peer that can reach a host — or was
/// stopped by hand. Either way the run is not what it claims to be.
fn left_early(agent: AgentId, sim_t: f64) -> String {
    format!(
        "{agent} ended at {sim_t:.1} s, before the world ended the run: it was told to stop by a \
         tick the world did not send (forged by a peer that can reach its host?) or was sent \
         SIGTERM"
    )
}

/// Has the world logged a crash of `agent`'s drone? The world writes each tick's events before
/// it publishes the next tick, so a respawn due at a tick the launcher has seen sees every
/// crash before it.
fn drone_crashed(dir: &std::path::Path, agent: AgentId) -> bool {
    let name = agent.to_string();
    swarmhunt_shared::runfolder::read_events(dir)
        .iter()
        .any(|e| e.event.crashes(&name))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The race of a remote agent's exit and the bridged stopping tick: news of the exit one tick
    /// before the stopping tick is the run's ending; an exit long before it (a forged stopping
    /// tick) left early; one with no stopping tick in sight left early once the wait is over.
    #[test]
    fn a_clean_exit_is_judged_by_the_stopping_tick_it_comes_with() {
        let t0 = Instant::now();
        let mut exits = CleanExits::default();
        // Noticed at tick 599 of 600, before the stopping tick is seen: wait; then the tick.
        assert_eq!(
            exits.verdict(7, 599, 59.9, false, t0),
            CleanExitVerdict::Wait
        );
        let later = t0 + Duration::from_millis(30);
        assert_eq!(
            exits.verdict(7, 600, 60.0, true, later),
            CleanExitVerdict::Ending
        );
        // Noticed at tick 50 of a 3000-tick run, the run stopping later: left early, at 5 s.
        assert_eq!(exits.verdict(8, 50, 5.0, false, t0), CleanExitVerdict::Wait);
        assert_eq!(
            exits.verdict(8, 3000, 300.0, true, later),
            CleanExitVerdict::EarlyAtStop { sim_t: 5.0 }
        );
        // No stopping tick within the wait: an unplanned death.
        assert_eq!(exits.verdict(9, 50, 5.0, false, t0), CleanExitVerdict::Wait);
        let waited = t0 + STOP_NEWS_WAIT;
        assert_eq!(
            exits.verdict(9, 70, 7.0, false, waited),
            CleanExitVerdict::Early
        );
    }
}

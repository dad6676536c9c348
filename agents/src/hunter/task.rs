//! [`HunterTask`]: a [`Hunter`] on a transport. It validates what arrives, keeps the neighbour
//! states and assignments by tick, and hands the hunter exactly the inputs of SPEC §3.

use swarmhunt_shared::messages::{Assignment, Expect, HunterState, TickMsg, Validate};
use swarmhunt_shared::scenario::Scenario;
use swarmhunt_shared::transport::{self, HunterPort};

use super::{Decision, Hunter};
use crate::inbox::StateInbox;
use crate::timing::StageTimer;

/// Counts of dropped messages, by port.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rejected {
    pub observations: u64,
    pub states: u64,
    pub assignments: u64,
}

impl Rejected {
    pub fn total(&self) -> u64 {
        self.observations + self.states + self.assignments
    }
}

/// Hunter i as a task on a transport.
#[derive(Debug)]
pub struct HunterTask {
    hunter: Hunter,
    hunters: u32,
    states: StateInbox,
    /// The newest assignments, a few ticks deep.
    assignments: Vec<Assignment>,
    pub rejected: Rejected,
    scratch_states: Vec<HunterState>,
    scratch_assign: Vec<Assignment>,
}

impl HunterTask {
    pub fn new(cfg: &Scenario, id: u32) -> Self {
        let n = cfg.hunters.len();
        Self {
            hunter: Hunter::new(cfg, id),
            hunters: n as u32,
            states: StateInbox::new(n),
            assignments: Vec::new(),
            rejected: Rejected::default(),
            scratch_states: Vec::new(),
            scratch_assign: Vec::new(),
        }
    }

    pub fn id(&self) -> u32 {
        self.hunter.id()
    }

    /// Takes in everything waiting on the ports (validated) without computing.
    pub fn absorb(
        &mut self,
        port: &mut dyn HunterPort,
        current_tick: u64,
    ) -> transport::Result<()> {
        let window = Expect {
            hunters: self.hunters,
            min_tick: current_tick.saturating_sub(8),
            max_tick: current_tick + 1,
        };
        self.scratch_states.clear();
        port.receive_states(&mut self.scratch_states)?;
        for s in self.scratch_states.drain(..) {
            if s.id == self.hunter.id() || !self.states.offer(s, &window) {
                self.rejected.states += 1;
            }
        }
        self.scratch_assign.clear();
        port.receive_assignments(&mut self.scratch_assign)?;
        for a in self.scratch_assign.drain(..) {
            // Ticks only move forward: a repeated or older tick is stale (or forged).
            let old = self.assignments.last().is_some_and(|x| a.tick <= x.tick);
            if a.valid == 0 && a.validate(&window).is_ok() {
                // A restarted coordinator still gathering states: keep flying the last one.
                continue;
            }
            if old || a.validate(&window).is_err() {
                self.rejected.assignments += 1;
                continue;
            }
            self.assignments.push(a);
            if self.assignments.len() > 4 {
                self.assignments.remove(0);
            }
        }
        Ok(())
    }

    /// Computes `tick` if its observation is there; publishes state and command.
    /// Returns `Ok(None)` when the observation has not arrived (yet).
    pub fn on_tick(
        &mut self,
        tick: &TickMsg,
        port: &mut dyn HunterPort,
        timer: &mut dyn StageTimer,
    ) -> transport::Result<Option<Decision>> {
        let k = tick.tick;
        self.absorb(port, k)?;
        let Some(obs) = port.receive_observation()? else {
            return Ok(None);
        };
        let window = Expect {
            hunters: self.hunters,
            min_tick: k,
            max_tick: k,
        };
        if obs.validate(&window).is_err() || obs.hunter_id != self.hunter.id() {
            self.rejected.observations += 1;
            return Ok(None);
        }
        // Neighbour states strictly before k; the newest of them.
        let neighbours: Vec<HunterState> =
            self.states.newest_before(k).into_iter().flatten().collect();
        let assignment = self.assignments.iter().rev().find(|a| a.tick < k).copied();
        let mut decision = self
            .hunter
            .step(&obs, &neighbours, assignment.as_ref(), timer);
        decision.command.stage_ns = timer.stages_ns();
        port.publish_state(&decision.state)?;
        port.publish_command(&decision.command)?;
        Ok(Some(decision))
    }
}

//! [`CoordinatorTask`]: a [`Coordinator`] on a transport. It validates what arrives, keeps the
//! hunters' states by tick and the target of the tick, folds the evidence of lost processes into
//! liveness, and publishes the orders as the wire assignment.

use swarmhunt_shared::domain::{self, Track};
use swarmhunt_shared::messages::{HunterState, TickMsg, Window};
use swarmhunt_shared::runfolder::Event;
use swarmhunt_shared::scenario::Scenario;
use swarmhunt_shared::transport::{self, CoordinatorPort};

use super::Coordinator;
use crate::inbox::StateInbox;

/// The coordinator as a task on a transport.
#[derive(Debug)]
pub struct CoordinatorTask {
    coordinator: Coordinator,
    hunters: u32,
    states: StateInbox,
    /// The newest target fix, with its tick.
    target: Option<(u64, Track)>,
    pub rejected: u64,
    scratch: Vec<HunterState>,
    /// Hunters a node-state sweep found dead (until they are heard from again).
    node_dead: Vec<bool>,
}

impl CoordinatorTask {
    pub fn new(cfg: &Scenario) -> Self {
        let n = cfg.hunters.len();
        Self {
            coordinator: Coordinator::new(cfg),
            hunters: n as u32,
            states: StateInbox::new(n),
            target: None,
            rejected: 0,
            scratch: Vec::new(),
            node_dead: vec![false; n],
        }
    }

    pub fn coordinator_mut(&mut self) -> &mut Coordinator {
        &mut self.coordinator
    }

    /// A coordinator task restarted mid-run (see [`Coordinator::resuming`]).
    pub fn resuming(cfg: &Scenario) -> Self {
        Self {
            coordinator: Coordinator::resuming(cfg),
            ..Self::new(cfg)
        }
    }

    /// Takes in the states waiting on the port (validated) without deciding anything.
    fn absorb(&mut self, k: u64, port: &mut dyn CoordinatorPort) -> transport::Result<()> {
        let window = Window {
            hunters: self.hunters,
            min_tick: k.saturating_sub(8),
            max_tick: k + 1,
        };
        self.scratch.clear();
        port.receive_states(&mut self.scratch)?;
        for s in self.scratch.drain(..) {
            if !self.states.offer(s, &window) {
                self.rejected += 1;
            }
        }
        Ok(())
    }

    /// Hunters without a state of tick k−1 (and not already known dead): worth a look at their
    /// node state before deciding tick `k`.
    pub fn stale_hunters(
        &mut self,
        k: u64,
        port: &mut dyn CoordinatorPort,
    ) -> transport::Result<Vec<usize>> {
        self.absorb(k, port)?;
        let newest = self.states.newest_before(k);
        Ok((0..self.hunters as usize)
            .filter(|&i| !self.node_dead[i] && newest[i].is_none_or(|s| s.tick + 1 < k))
            .collect())
    }

    /// The verdict of a node-state sweep: hunter `i`'s process is gone.
    pub fn set_node_dead(&mut self, i: usize) {
        if let Some(d) = self.node_dead.get_mut(i) {
            *d = true;
        }
    }

    /// Decides `tick`: publishes the assignment and returns the events to log. The world's
    /// view of lost processes comes with the tick.
    pub fn on_tick(
        &mut self,
        tick: &TickMsg,
        port: &mut dyn CoordinatorPort,
    ) -> transport::Result<Vec<Event>> {
        let k = tick.tick;
        self.absorb(k, port)?;
        let newest = self.states.newest_before(k);
        for (i, state) in newest.iter().enumerate() {
            // A state of k−1 means the process is back (a respawn); otherwise trust the evidence.
            if state.is_some_and(|s| s.tick + 1 == k) {
                self.node_dead[i] = false;
            }
            let world_lost = i < u64::BITS as usize && tick.lost & (1 << i) != 0;
            self.coordinator
                .set_known_dead(i, world_lost || self.node_dead[i]);
        }
        self.decide(k, port)
    }

    fn decide(&mut self, k: u64, port: &mut dyn CoordinatorPort) -> transport::Result<Vec<Event>> {
        if let Some(m) = port.receive_target()? {
            let exact = Window::exact(self.hunters, k);
            match m.parse(&exact) {
                Ok(track) => self.target = Some((m.tick, track)),
                Err(_) => self.rejected += 1,
            }
        }
        let target = self.target.filter(|(tick, _)| *tick == k).map(|(_, t)| t);
        let newest = self.states.newest_before(k);
        let (orders, events) = self.coordinator.step(k, target.as_ref(), &newest);
        let assignment = match orders {
            Some(o) => o.to_wire(),
            None => domain::waiting(k, self.coordinator.epoch(), self.hunters as usize, target),
        };
        port.publish_assignment(&assignment)?;
        Ok(events)
    }
}

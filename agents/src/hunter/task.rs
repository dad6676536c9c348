//! [`HunterTask`]: a [`Hunter`] on a transport. It validates what arrives, keeps the neighbour
//! states and orders by tick, and hands the hunter exactly the inputs of SPEC §3.

use swarmhunt_shared::domain::{Orders, Parsed, PeerState, Perception, Track};
use swarmhunt_shared::geometry::{Vec3, arr};
use swarmhunt_shared::messages::{Assignment, Command, HunterState, Observation, TickMsg, Window};
use swarmhunt_shared::scenario::{PlannerKind, Scenario};
use swarmhunt_shared::transport::{self, HunterPort};

use super::{Decision, Hunter};
use crate::inbox::{Offer, StateInbox};
use crate::leader_follower::LeaderFollower;
use crate::links::{self, Link};
use crate::sensing::Recall;
use crate::timing::StageTimer;

/// Who flies the hunter: the paper's method, or the §7 baseline it is compared with.
#[derive(Debug)]
enum Method {
    Paper(Box<Hunter>),
    LeaderFollower(Box<LeaderFollower>),
}

impl Method {
    fn new(cfg: &Scenario, id: u32) -> Self {
        match cfg.planner.kind {
            PlannerKind::LeaderFollower => {
                Method::LeaderFollower(Box::new(LeaderFollower::new(cfg, id)))
            }
            PlannerKind::PsoStar | PlannerKind::Pso => {
                Method::Paper(Box::new(Hunter::new(cfg, id)))
            }
        }
    }

    fn id(&self) -> u32 {
        match self {
            Method::Paper(h) => h.id(),
            Method::LeaderFollower(h) => h.id(),
        }
    }

    fn step(
        &mut self,
        seen: &Perception,
        neighbours: &[PeerState],
        orders: Option<&Orders>,
        timer: &mut dyn StageTimer,
    ) -> Decision {
        match self {
            Method::Paper(h) => h.step(seen, neighbours, orders, timer),
            Method::LeaderFollower(h) => h.step(seen, neighbours, orders, timer),
        }
    }
}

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

/// Counts of valid messages the links lost (`[links]`), by kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Lost {
    pub states: u64,
    pub assignments: u64,
}

/// What a hunter task published for one tick, and how it decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Published {
    pub command: Command,
    /// The acceleration the command was made from (see [`Decision::accel`]).
    pub accel: Vec3,
    pub state: HunterState,
    /// Whether it holds (gate) or tracks its vertex.
    pub holding: bool,
    pub tangent_rule: bool,
}

/// Hunter i as a task on a transport.
#[derive(Debug)]
pub struct HunterTask {
    hunter: Method,
    hunters: u32,
    states: StateInbox,
    /// The newest orders, a few ticks deep, each with the tick from which it may be used.
    orders: Vec<(Orders, u64)>,
    /// How many orders are kept: enough for the longest assignment delay.
    orders_kept: usize,
    /// The links neighbour states and assignments reach this hunter through.
    state_link: Link,
    assign_link: Link,
    /// The sensing delay (s): what it senses of the others is that old, and it predicts it on.
    sensing_delay_s: f64,
    /// With missed detections (`sensing.dropout`): what it sensed lately and missed since.
    recall: Option<Recall>,
    /// How many states it has published.
    heartbeat: u64,
    pub rejected: Rejected,
    pub lost: Lost,
    scratch_states: Vec<HunterState>,
    scratch_assign: Vec<Assignment>,
    scratch_neighbours: Vec<PeerState>,
    /// The last observation received, kept in one place: it is kilobytes.
    observation: Box<Observation>,
}

impl HunterTask {
    pub fn new(cfg: &Scenario, id: u32) -> Self {
        let n = cfg.hunters.len();
        let (l, dt) = (&cfg.links, cfg.control_dt_s);
        let state_link = Link::new(cfg.seed, id, l.state_loss, l.state_delay_s, dt);
        let assign_link = Link::new(cfg.seed, id, l.assign_loss, l.assign_delay_s, dt);
        let delay_ticks = cfg.sensing.delay_ticks(dt);
        Self {
            hunter: Method::new(cfg, id),
            hunters: n as u32,
            states: StateInbox::with_delays_up_to(n, state_link.max_delay_ticks()),
            orders: Vec::new(),
            orders_kept: 4 + assign_link.max_delay_ticks() as usize,
            state_link,
            assign_link,
            sensing_delay_s: delay_ticks as f64 * dt,
            recall: (cfg.sensing.dropout > 0.0).then(|| Recall::new(dt)),
            heartbeat: 0,
            rejected: Rejected::default(),
            lost: Lost::default(),
            scratch_states: Vec::new(),
            scratch_assign: Vec::new(),
            scratch_neighbours: Vec::new(),
            observation: Box::default(),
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
        let window = Window {
            hunters: self.hunters,
            min_tick: current_tick.saturating_sub(8),
            max_tick: current_tick + 1,
        };
        self.scratch_states.clear();
        port.receive_states(&mut self.scratch_states)?;
        for s in self.scratch_states.drain(..) {
            if s.id == self.hunter.id() {
                self.rejected.states += 1;
                continue;
            }
            match self.states.offer_through(s, &window, &self.state_link) {
                Offer::Kept => {}
                Offer::Lost => self.lost.states += 1,
                Offer::Rejected => self.rejected.states += 1,
            }
        }
        self.scratch_assign.clear();
        port.receive_assignments(&mut self.scratch_assign)?;
        for a in self.scratch_assign.drain(..) {
            // Ticks only move forward: a repeated or older tick is stale (or forged).
            let old = self.orders.last().is_some_and(|(x, _)| a.tick <= x.tick);
            match a.parse(&window) {
                // A restarted coordinator still gathering states: keep flying the last orders.
                Ok(Parsed::Gathering) => {}
                Ok(Parsed::Orders(o)) if !old => {
                    let Some(usable_from) =
                        self.assign_link.usable_from(links::COORDINATOR, o.tick)
                    else {
                        self.lost.assignments += 1;
                        continue;
                    };
                    self.orders.push((o, usable_from));
                    if self.orders.len() > self.orders_kept {
                        self.orders.remove(0);
                    }
                }
                _ => self.rejected.assignments += 1,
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
    ) -> transport::Result<Option<Published>> {
        let k = tick.tick;
        self.absorb(port, k)?;
        if !port.receive_observation_into(&mut self.observation)? {
            return Ok(None);
        }
        let window = Window::exact(self.hunters, k);
        let Ok(seen) = self.observation.parse(&window, self.hunter.id()) else {
            self.rejected.observations += 1;
            return Ok(None);
        };
        // What it senses of the others is as old as its sensor's latency: on to now.
        let mut seen = seen.predicted(self.sensing_delay_s);
        if let Some(recall) = self.recall.as_mut() {
            seen = recall.fill_in(seen);
        }
        // Neighbour states strictly before k; the newest of them.
        let mut neighbours = std::mem::take(&mut self.scratch_neighbours);
        self.states.newest_before_into(k, &mut neighbours);
        let orders = self
            .orders
            .iter()
            .rev()
            .find(|(o, usable_from)| o.tick < k && *usable_from <= k)
            .map(|(o, _)| o);
        let decision = self.hunter.step(&seen, &neighbours, orders, timer);
        let epoch = orders.map_or(0, |o| o.epoch);
        self.scratch_neighbours = neighbours;
        let published = self.publish(k, &decision, epoch, timer);
        port.publish_state(&published.state)?;
        port.publish_command(&published.command)?;
        Ok(Some(published))
    }

    /// The wire records of `decision` for tick `k`, flown under the orders of `epoch`.
    fn publish(
        &mut self,
        k: u64,
        decision: &Decision,
        epoch: u64,
        timer: &dyn StageTimer,
    ) -> Published {
        let id = self.hunter.id();
        self.heartbeat += 1;
        let command = Command {
            stage_ns: timer.stages_ns(),
            ..decision.attitude.to_wire(id, k)
        };
        let estimate = decision.target_estimate.unwrap_or(Track {
            position: Vec3::zeros(),
            velocity: Vec3::zeros(),
        });
        let state = HunterState {
            id,
            tick: k,
            heartbeat: self.heartbeat,
            epoch: epoch as u32,
            position: arr(&decision.own.position),
            velocity: arr(&decision.own.velocity),
            next_waypoint: arr(&decision.next_waypoint),
            estimate_valid: u32::from(decision.target_estimate.is_some()),
            estimate_position: arr(&estimate.position),
            estimate_velocity: arr(&estimate.velocity),
            ..HunterState::default()
        };
        Published {
            command,
            accel: decision.accel,
            state,
            holding: decision.holding,
            tangent_rule: decision.tangent_rule,
        }
    }
}

//! The coordinator: liveness, formation for the live count, Hungarian assignment (eq 22) and the
//! simultaneous-encirclement gate (Algorithm 1), once per tick.
//!
//! The assignment is computed when the live set changes (a new epoch), not every tick: a
//! re-assignment mid-flight would send hunters across each other's paths, which is what eq 22
//! is there to prevent. [`Coordinator`] is pure; [`CoordinatorTask`] adapts it to a transport.

mod task;

pub use task::CoordinatorTask;

use swarmhunt_shared::AgentId;
use swarmhunt_shared::domain::{Orders, PeerState, Slot, Track};
use swarmhunt_shared::geometry::{Vec3, arr, v3};
use swarmhunt_shared::runfolder::{Event, RunEvent};
use swarmhunt_shared::scenario::{AssignmentKind, Scenario};

use crate::assignment::assign;
use crate::formation::{self, Cylinder};
use crate::gate::Gate;

/// Vertices stacked one above the other keep this much more than the cylinder's half-height
/// apart (m): 3.5 m below a drone that is manoeuvring, not hovering, its jet still exceeds the
/// tolerance (icosahedron pairs stacked 4.0 m apart were a third of all team-12 exposure).
const STACK_MARGIN_M: f64 = 0.3;

/// The pure coordinator.
#[derive(Debug, Clone)]
pub struct Coordinator {
    n: usize,
    dt: f64,
    radius_m: f64,
    /// Radius and gate range: the gate moves out with a grown formation.
    formation_cfg: swarmhunt_shared::scenario::FormationCfg,
    cylinder: Cylinder,
    kind: AssignmentKind,
    stale_ticks: u64,
    starts: Vec<Vec3>,
    gate: Gate,
    epoch: u64,
    live: Vec<bool>,
    offsets: Vec<Vec3>,
    /// Liveness vetoes from outside the messages (a dead iceoryx2 node, a reaped process).
    known_dead: Vec<bool>,
    /// The sphere radius of the current formation (m), at least `radius_m`.
    radius_used: f64,
    /// The first tick this coordinator decided: the start-up grace counts from it.
    first_tick: Option<u64>,
    resuming: bool,
}

impl Coordinator {
    pub fn new(cfg: &Scenario) -> Self {
        let n = cfg.hunters.len();
        Self {
            n,
            dt: cfg.control_dt_s,
            radius_m: cfg.formation.radius_m,
            formation_cfg: cfg.formation.clone(),
            // Vertices keep out of each other's cylinders with a margin of the capture tolerance:
            // two hunters that hold their vertices only to within the tolerance must still be
            // out of each other's wake (with a 0.9 m cylinder a cube at 2 m cleared it by 0.18 m,
            // and hunters holding it sat in the wake in a third of the team-8 runs). The solids
            // grow to fit: 2.6 m for 4 and 6 hunters, 3.5 m for 8, 3.9 m for 12, 5.6 m for 20.
            cylinder: Cylinder::from(&cfg.avoidance)
                .grown(cfg.formation.capture_tolerance_m, STACK_MARGIN_M),
            kind: cfg.formation.assignment,
            stale_ticks: u64::from(cfg.failsafe.silent_ticks),
            starts: cfg.hunters.iter().map(|h| v3(h.start)).collect(),
            gate: Gate::default(),
            epoch: 0,
            live: vec![false; n],
            offsets: vec![Vec3::zeros(); n],
            known_dead: vec![false; n],
            radius_used: cfg.formation.radius_m,
            first_tick: None,
            resuming: false,
        }
    }

    /// A coordinator restarted mid-run: it gathers the hunters' states first (its `step` gives
    /// no orders meanwhile, and its task publishes a placeholder marked not valid, so the hunters
    /// keep their last orders), then re-forms from the current positions in the epoch after the
    /// hunters' newest.
    pub fn resuming(cfg: &Scenario) -> Self {
        Self {
            resuming: true,
            ..Self::new(cfg)
        }
    }

    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    pub fn live(&self) -> &[bool] {
        &self.live
    }

    /// Marks hunter `i` dead (or alive again) from evidence outside the messages.
    pub fn set_known_dead(&mut self, i: usize, dead: bool) {
        if let Some(d) = self.known_dead.get_mut(i) {
            *d = dead;
        }
    }

    /// Decides tick `k` from the target at k and each hunter's newest state (of k−1 or older):
    /// the orders, or `None` while a resuming coordinator still gathers the hunters' states
    /// (they keep flying the orders they have).
    pub fn step(
        &mut self,
        k: u64,
        target: Option<&Track>,
        states: &[Option<PeerState>],
    ) -> (Option<Orders>, Vec<Event>) {
        let t = k as f64 * self.dt;
        let mut events = Vec::new();
        let first = *self.first_tick.get_or_insert(k);
        let live = self.liveness(k, first, states);
        if !self.resume_or_detect(k, first, t, states, &live, &mut events) {
            return (None, events);
        }
        let positions: Vec<Vec3> = (0..self.n)
            .map(|i| {
                states
                    .get(i)
                    .copied()
                    .flatten()
                    .map_or(self.starts[i], |s| s.track.position)
            })
            .collect();
        let target_position = target.map(|m| m.position);
        if let Some(tp) = target_position {
            self.reform_if_changed(t, &live, &positions, tp, &mut events);
        }
        let mut orders = Orders {
            tick: k,
            epoch: self.epoch,
            go: false,
            target: target.copied(),
            slots: (0..self.n)
                .map(|i| Slot {
                    live: self.live[i],
                    hold: false,
                    offset: self.offsets[i],
                })
                .collect(),
        };
        self.gate(t, &mut orders, &positions, target_position, &mut events);
        (Some(orders), events)
    }

    /// Who is live at tick `k`. A hunter that has not reported yet is live during the start-up
    /// grace (from the `first` tick decided); after that it must have a fresh heartbeat, and its
    /// process must not be known dead.
    fn liveness(&self, k: u64, first: u64, states: &[Option<PeerState>]) -> Vec<bool> {
        let fresh = |i: usize| match states.get(i).copied().flatten() {
            Some(s) => s.tick + self.stale_ticks >= k,
            None => k < first + self.stale_ticks,
        };
        (0..self.n)
            .map(|i| !self.known_dead[i] && fresh(i))
            .collect()
    }

    /// A resuming coordinator waits until it has heard from every hunter not known dead (or the
    /// grace is over), then takes up the hunters' newest epoch and the live set as it is, so
    /// only later changes count as detections: `false` while it waits. Otherwise every hunter
    /// that has dropped out of the live set is a detection.
    fn resume_or_detect(
        &mut self,
        k: u64,
        first: u64,
        t: f64,
        states: &[Option<PeerState>],
        live: &[bool],
        events: &mut Vec<Event>,
    ) -> bool {
        if !self.resuming {
            for (i, now_live) in live.iter().enumerate() {
                if self.live.get(i) == Some(&true) && !now_live {
                    let via = if self.known_dead[i] {
                        "node state"
                    } else {
                        "heartbeat"
                    };
                    let detection = RunEvent::Detection {
                        agent: AgentId::Hunter(i).to_string(),
                        via: via.to_string(),
                    };
                    events.push(detection.at(t));
                }
            }
            return true;
        }
        let heard_all =
            (0..self.n).all(|i| self.known_dead[i] || states.get(i).copied().flatten().is_some());
        if !heard_all && k < first + self.stale_ticks {
            return false;
        }
        self.resuming = false;
        self.epoch = states.iter().flatten().map(|s| s.epoch).max().unwrap_or(0);
        events.push(RunEvent::Resume { epoch: self.epoch }.at(t));
        true
    }

    /// A new formation (and epoch) when the live set has changed, logged as an `assignment`
    /// event.
    fn reform_if_changed(
        &mut self,
        t: f64,
        live: &[bool],
        positions: &[Vec3],
        target: Vec3,
        events: &mut Vec<Event>,
    ) {
        if live == self.live {
            return;
        }
        self.reform(live, positions, target);
        let ids: Vec<String> = (0..self.n)
            .filter(|&i| live[i])
            .map(|i| AgentId::Hunter(i).to_string())
            .collect();
        let offsets: Vec<Vec<f64>> = (0..self.n)
            .filter(|&i| live[i])
            .map(|i| arr(&self.offsets[i]).to_vec())
            .collect();
        let assignment = RunEvent::Assignment {
            epoch: self.epoch,
            live: ids,
            shape: formation::shape_name(live.iter().filter(|l| **l).count()).to_string(),
            radius_m: self.radius_used,
            offsets,
        };
        events.push(assignment.at(t));
    }

    /// Algorithm 1's gate on `orders`: who holds, and whether they all go, from the live
    /// hunters' distances to the target. With no target yet everyone holds.
    fn gate(
        &mut self,
        t: f64,
        orders: &mut Orders,
        positions: &[Vec3],
        target: Option<Vec3>,
        events: &mut Vec<Event>,
    ) {
        let Some(tp) = target else {
            for (slot, live) in orders.slots.iter_mut().zip(&self.live) {
                slot.hold = *live;
            }
            return;
        };
        let live_ids: Vec<usize> = (0..self.n).filter(|&i| self.live[i]).collect();
        let distances: Vec<f64> = live_ids
            .iter()
            .map(|&i| (positions[i] - tp).norm())
            .collect();
        let was_go = self.gate.go;
        let range = self.formation_cfg.gate_range_for(self.radius_used);
        let d = self.gate.update(&distances, range);
        for (slot, &i) in live_ids.iter().enumerate() {
            orders.slots[i].hold = d.hold[slot];
        }
        orders.go = d.go;
        if d.go != was_go {
            let gate = RunEvent::Gate {
                go: d.go,
                epoch: self.epoch,
            };
            events.push(gate.at(t));
        }
    }

    fn reform(&mut self, live: &[bool], positions: &[Vec3], target: Vec3) {
        self.live = live.to_vec();
        self.epoch += 1;
        let ids: Vec<usize> = (0..self.n).filter(|&i| live[i]).collect();
        // Some solids (icosahedron, dodecahedron) do not fit the downwash cylinders at small
        // radii: grow the sphere just enough rather than park hunters in each other's wakes.
        let radius = self
            .radius_m
            .max(formation::min_feasible_radius(ids.len(), self.cylinder) * 1.05);
        self.radius_used = radius;
        let vertices = formation::formation(ids.len(), radius, self.cylinder);
        let mapping: Vec<usize> = match self.kind {
            AssignmentKind::Hungarian => {
                let hunters: Vec<Vec3> = ids.iter().map(|&i| positions[i]).collect();
                assign(&hunters, target, &vertices)
            }
            AssignmentKind::Index => (0..ids.len()).collect(),
        };
        self.offsets = vec![Vec3::zeros(); self.n];
        for (slot, &i) in ids.iter().enumerate() {
            if let Some(v) = mapping.get(slot).and_then(|&j| vertices.get(j)) {
                self.offsets[i] = *v;
            }
        }
        // A new formation starts with the gate closed: Algorithm 1 again for the new set.
        self.gate = Gate::default();
    }
}

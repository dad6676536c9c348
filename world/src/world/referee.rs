//! The referee: collisions (counted once per contact, the drones crashed), the metrics fed at
//! the end of every control period, and the capture events.

use swarmhunt_shared::clutter::{
    Flyable, Moving, formation_shift, neighbour_wakes, safe_goal, wake_column,
};
use swarmhunt_shared::domain::Orders;
use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::runfolder::{Collision, Event, RunEvent, UavStatus};

use super::{Judged, World};
use crate::metrics::{CollisionKind, Encirclement, Slot};
use crate::vehicle::AttitudeCmd;

impl World {
    /// Drones `who` crash in one collision of `kind`, told by `event`: their motors stop, and
    /// the collision is counted and logged once.
    pub(super) fn crash(&mut self, who: &[usize], kind: CollisionKind, event: Event) {
        for &i in who {
            self.uavs[i].status = UavStatus::Crashed;
            self.uavs[i].cmd = AttitudeCmd::default();
        }
        self.metrics.collisions.record(kind);
        self.events.push(event);
    }

    /// Drones that touch each other or an obstacle at time `t` crash.
    pub(super) fn check_collisions(&mut self, t: f64) {
        let body = self.cfg.vehicle.body_radius_m;
        let m = self.uavs.len();
        // Beyond this (squared, widened far past rounding) two drones are not touching; such a
        // pair not on record as a contact changes nothing, and skipping it skips its square root.
        // A crash moves no drone, so the pairs are screened on the positions laid side by side,
        // swept in height order: a pair farther apart in height than √apart2 is apart. The
        // pairs left, and those on record, are then judged in the order of the full double loop.
        let apart2 = (2.0 * body) * (2.0 * body) * (1.0 + 1e-9) + 1e-12;
        let mut positions = std::mem::take(&mut self.positions);
        positions.clear();
        positions.extend(self.uavs.iter().map(|u| u.state.position));
        let mut pairs = std::mem::take(&mut self.pairs);
        pairs.clear();
        if positions.iter().flatten().all(|c| c.is_finite()) {
            let tall = apart2.sqrt() * (1.0 + 1e-9) + 1e-12;
            let by_z = &mut self.by_z;
            if by_z.len() != m {
                *by_z = (0..m).collect();
            }
            // Insertion sort from the last step's order: the drones have barely moved.
            for k in 1..m {
                let mut n = k;
                while n > 0 && positions[by_z[n - 1]].z > positions[by_z[n]].z {
                    by_z.swap(n - 1, n);
                    n -= 1;
                }
            }
            for (a, &i) in by_z.iter().enumerate() {
                let p = positions[i];
                for &j in &by_z[a + 1..] {
                    if positions[j].z - p.z > tall {
                        break;
                    }
                    if (p - positions[j]).norm_squared() <= apart2 {
                        pairs.push((i.min(j), i.max(j)));
                    }
                }
            }
        } else {
            for i in 0..m {
                for j in i + 1..m {
                    if (positions[i] - positions[j]).norm_squared() > apart2 {
                        continue;
                    }
                    pairs.push((i, j));
                }
            }
        }
        pairs.extend(self.contacts.iter().copied());
        pairs.sort_unstable();
        pairs.dedup();
        for &(i, j) in &pairs {
            let (a, b) = (&self.uavs[i], &self.uavs[j]);
            let d = (a.state.position - b.state.position).norm();
            let touching =
                d < 2.0 * body && a.status != UavStatus::Crashed && b.status != UavStatus::Crashed;
            // Two drones idle on the ground next to each other are not a collision.
            let parked = a.state.on_ground() && b.state.on_ground();
            let known = self.contacts.iter().position(|c| *c == (i, j));
            match (touching && !parked, known) {
                (true, None) => {
                    let event = RunEvent::Collision(Collision::Uav {
                        agents: vec![a.name.clone(), b.name.clone()],
                        distance_m: d,
                    })
                    .at(t);
                    self.contacts.push((i, j));
                    let kind = CollisionKind::Uav {
                        with_target: j == m - 1,
                    };
                    self.crash(&[i, j], kind, event);
                }
                (false, Some(idx)) => {
                    self.contacts.swap_remove(idx);
                }
                _ => {}
            }
        }
        (self.positions, self.pairs) = (positions, pairs);
        for i in 0..m {
            let u = &self.uavs[i];
            if u.status == UavStatus::Crashed {
                continue;
            }
            let p = u.state.position;
            if let Some(k) = self.obstacles.iter().position(|o| o.touches(&p, body)) {
                // Down already: it did not fly into anything, something walked into it.
                let downed = i < m - 1
                    && (u.status == UavStatus::Landed
                        || u.status == UavStatus::Failsafe && u.state.on_ground());
                let event = RunEvent::Collision(Collision::Obstacle {
                    agent: u.name.clone(),
                    obstacle: k,
                    downed,
                })
                .at(t);
                let kind = if downed {
                    CollisionKind::DownedObstacle
                } else {
                    CollisionKind::Obstacle { target: i == m - 1 }
                };
                self.crash(&[i], kind, event);
            }
        }
    }

    /// Metrics at the end of a control period, for the `n` hunters.
    pub(super) fn after_period(&mut self, n: usize) {
        let m = self.uavs.len();
        for i in 0..m {
            for j in i + 1..m {
                let d = (self.uavs[i].state.position - self.uavs[j].state.position).norm();
                self.metrics.record_separation(d);
            }
        }
        let body = self.cfg.vehicle.body_radius_m;
        for u in &self.uavs[..n] {
            for o in &self.obstacles {
                self.metrics
                    .record_clearance(o.clearance(&u.state.position).0 - body);
            }
        }
        let positions: Vec<Vec3> = self.uavs[..n].iter().map(|u| u.state.position).collect();
        self.metrics.record_positions(&positions);
        self.judge_encirclement(n, &positions);
    }

    /// Feeds the encirclement metric with every live hunter against its vertex, and logs
    /// capture, recapture and loss.
    fn judge_encirclement(&mut self, n: usize, positions: &[Vec3]) {
        let t = self.time_s();
        let target = self.target().state.position;
        // Every hunter the coordinator counts as live must be flying its vertex, and the target
        // must still be flying: a crashed target or hunter is no encirclement.
        let target_flying = self.target().status == UavStatus::Alive;
        // The same whole-formation shift the hunters make (see `clutter::formation_shift`).
        let shift = self.orders.as_ref().map_or(Vec3::zeros(), |o| {
            formation_shift(target, &o.live_offsets(), &self.flyable())
        });
        let keep_clear = self.vertex_keep_clear();
        let live = |o: &Orders, i: usize| o.slot(i).is_some_and(|s| s.live);
        let judged: Vec<Judged> = match &self.orders {
            Some(o) if target_flying && (0..n).all(|i| !live(o, i) || self.is_controlled(i)) => (0
                ..n)
                .filter(|&i| live(o, i))
                .map(|i| {
                    let raw = target + o.slots[i].offset + shift;
                    // Out of the other live hunters' wakes too, as the hunter keeps its goal.
                    let others = (0..n)
                        .filter(|&j| j != i && live(o, j))
                        .map(|j| positions[j]);
                    let wakes: Vec<Moving> = self
                        .neighbour_wake()
                        .map(|(radius, half)| neighbour_wakes(raw, others, radius, half).collect())
                        .unwrap_or_default();
                    // A copy of the shared list only for a vertex that has wakes to add.
                    let vertex = if wakes.is_empty() {
                        self.holdable_vertex(raw, positions[i], &keep_clear)
                    } else {
                        let all: Vec<Moving> = keep_clear.iter().copied().chain(wakes).collect();
                        self.holdable_vertex(raw, positions[i], &all)
                    };
                    Judged {
                        agent: i,
                        vertex,
                        distance_m: (positions[i] - vertex).norm(),
                    }
                })
                .collect(),
            _ => Vec::new(),
        };
        let slots: Vec<Slot> = judged
            .iter()
            .map(|j| Slot {
                position: positions[j.agent],
                vertex: j.vertex,
            })
            .collect();
        // Kept for vertices.csv: the report plots exactly what was judged here.
        self.judged = judged;
        let live = slots.len();
        let event = match self.metrics.record_encirclement(t, &target, &slots) {
            Some(Encirclement::Captured { since }) => RunEvent::Capture {
                capture_time_s: since,
                hunters: live,
            },
            Some(Encirclement::Recaptured { since }) => RunEvent::Recapture {
                since_s: since,
                hunters: live,
            },
            Some(Encirclement::Lost) => RunEvent::EncirclementLost,
            None => return,
        };
        self.events.push(event.at(t));
    }

    /// Where hunters may aim: inside the bounds, above the ground margin.
    fn flyable(&self) -> Flyable {
        let c = &self.cfg;
        Flyable::new(
            &c.bounds,
            c.vehicle.body_radius_m,
            c.formation.ground_margin_m,
        )
    }

    /// What a vertex keeps clear of this tick: the obstacles and the target's wake column.
    fn vertex_keep_clear(&self) -> Vec<Moving> {
        let c = &self.cfg;
        let mut keep_clear = self.moving_obstacles();
        if c.avoidance.enabled {
            keep_clear.push(wake_column(
                self.target().state.position,
                c.avoidance.r_sens_m - self.goal_clearance_m(),
            ));
        }
        keep_clear
    }

    /// The radius and half-height (m) of the wake column a vertex keeps out of around each
    /// other live hunter, as the hunters keep their goals (`None` without avoidance).
    fn neighbour_wake(&self) -> Option<(f64, f64)> {
        let a = &self.cfg.avoidance;
        a.enabled
            .then(|| (a.r_sens_m - self.goal_clearance_m(), a.h_sens_m))
    }

    /// How far a goal keeps from an obstacle's surface (m): body radius and planner margin.
    fn goal_clearance_m(&self) -> f64 {
        self.cfg.vehicle.body_radius_m + self.cfg.planner.margin_m
    }

    /// Where the hunter at `holder` can hold the vertex `v`: the same correction the hunters
    /// make (inside the bounds, above the ground margin, clear of `keep_clear` on the hunter's
    /// side of each obstacle, see [`Self::vertex_keep_clear`]), so the capture check judges
    /// them against the point they can reach.
    pub fn holdable_vertex(&self, v: Vec3, holder: Vec3, keep_clear: &[Moving]) -> Vec3 {
        safe_goal(
            v,
            holder,
            &self.flyable(),
            keep_clear,
            self.goal_clearance_m(),
            self.cfg.planner.obstacle_horizon_s,
        )
    }
}

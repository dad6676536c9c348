//! One hunter: sensing → goal → PSO* → flocking avoidance → cascade PI, once per tick.
//!
//! [`Hunter`] is the pure algorithm; [`HunterNode`] adapts it to a transport: it validates what
//! arrives, keeps the neighbour states and assignments by tick, and picks exactly the inputs of
//! SPEC §3 (own sensing at k, neighbours at k−1, assignment of k−1), so the result does not
//! depend on the order in which messages arrive.

use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::clutter::{
    Flyable, Moving, floor_under, formation_shift, safe_goal, slide_along, wake_column,
};
use swarmhunt_shared::geometry::{Solid, Vec3, arr, v3};
use swarmhunt_shared::messages::{
    Assignment, Command, Expect, HunterState, Observation, STAGE_AVOIDANCE, STAGE_CONTROL,
    STAGE_PLANNING, STAGE_SENSING, TickMsg, UAV_HUNTER, UAV_UNCONTROLLED, Validate,
};
use swarmhunt_shared::scenario::{FormationCfg, Scenario};
use swarmhunt_shared::seeding;
use swarmhunt_shared::transport::{self, HunterPort};

use crate::avoidance::{Flocking, Neighbour};
use crate::control::CascadePi;
use crate::inbox::StateInbox;
use crate::planner::{self, PlanObstacle, PlanRequest, Planner};
use crate::sensing::{AlphaFilter, Estimate};
use crate::timing::StageTimer;

/// Staging points lie at this fraction of the gate range: inside it, with room for tracking error.
const STAGING_FRACTION: f64 = 0.9;

/// What a hunter decides in one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    pub command: Command,
    pub state: HunterState,
    /// Whether it holds (gate) or tracks its vertex.
    pub holding: bool,
    pub tangent_rule: bool,
}

/// The pure hunter algorithm.
pub struct Hunter {
    id: u32,
    dt: f64,
    stale_ticks: u64,
    bounds_min: Vec3,
    bounds_max: Vec3,
    planner: Box<dyn Planner + Send>,
    flocking: Flocking,
    pi: CascadePi,
    rng: ChaCha8Rng,
    own: AlphaFilter,
    target: AlphaFilter,
    /// Where a holding hunter stays (Algorithm 1), set when the hold begins.
    hold_anchor: Option<Vec3>,
    heartbeat: u64,
    lookahead_m: f64,
    body_radius_m: f64,
    /// Body radius + planner margin: how far from an obstacle's surface a goal must lie.
    planning_clearance_m: f64,
    /// Where goals may lie: inside the bounds, above the ground margin.
    flyable: Flyable,
    /// Moving obstacles are predicted this far ahead (s).
    horizon_s: f64,
    /// The avoidance cylinder's radius and half-height (m): where another drone's wake is felt.
    /// `None` with avoidance off: then nothing steers clear of the wakes.
    wake: Option<(f64, f64)>,
    /// Within this gap of an obstacle (m) the tracking slides along it.
    obstacle_range_m: f64,
    /// The formation settings staging needs (radius and gate range); `None`: Algorithm 1
    /// literally.
    staging: Option<FormationCfg>,
}

impl std::fmt::Debug for Hunter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hunter")
            .field("id", &self.id)
            .field("heartbeat", &self.heartbeat)
            .finish_non_exhaustive()
    }
}

impl Hunter {
    pub fn new(cfg: &Scenario, id: u32) -> Self {
        let v = &cfg.vehicle;
        let pad = v.body_radius_m;
        Self {
            id,
            dt: cfg.control_dt_s,
            stale_ticks: u64::from(cfg.failsafe.silent_ticks),
            bounds_min: v3(cfg.bounds.min) + Vec3::new(pad, pad, 0.0),
            bounds_max: v3(cfg.bounds.max) - Vec3::repeat(pad),
            planner: planner::build(
                &cfg.planner,
                v.body_radius_m + cfg.planner.margin_m,
                v.max_speed_mps,
            ),
            flocking: Flocking::new(
                &cfg.avoidance,
                v.body_radius_m,
                cfg.control_dt_s + v.attitude_tau_s,
            ),
            flyable: Flyable::new(&cfg.bounds, v.body_radius_m, cfg.formation.ground_margin_m),
            horizon_s: cfg.planner.obstacle_horizon_s,
            obstacle_range_m: cfg.avoidance.obstacle_range_m,
            staging: cfg.formation.staging.then(|| cfg.formation.clone()),
            wake: cfg
                .avoidance
                .enabled
                .then_some((cfg.avoidance.r_sens_m, cfg.avoidance.h_sens_m)),
            planning_clearance_m: v.body_radius_m + cfg.planner.margin_m,
            pi: CascadePi::new(&cfg.control, v).with_speed_cap(cfg.planner.cruise_speed_mps),
            rng: seeding::stream(cfg.seed, seeding::Stream::Hunter(id)),
            own: AlphaFilter::new(cfg.sensing.filter_gain),
            target: AlphaFilter::new(cfg.sensing.filter_gain),
            hold_anchor: None,
            heartbeat: 0,
            lookahead_m: cfg.planner.cruise_speed_mps.min(v.max_speed_mps)
                * cfg.planner.lookahead_s,
            body_radius_m: v.body_radius_m,
        }
    }

    pub fn id(&self) -> u32 {
        self.id
    }

    /// `goal` made holdable: see [`safe_goal`] and [`Self::goal_obstacles`].
    fn holdable(
        &self,
        goal: Vec3,
        obstacles: &[Moving],
        target: Option<Estimate>,
        flock: &[Neighbour],
    ) -> Vec3 {
        safe_goal(
            goal,
            &self.flyable,
            &self.goal_obstacles(obstacles, target, goal, flock),
            self.planning_clearance_m,
            self.horizon_s,
        )
    }

    /// What a goal must keep clear of: the obstacles, the target's wake (a vertex pushed under
    /// the target by an obstacle would sit in its downwash), and the other hunters' cylinders
    /// (a goal pushed aside by an obstacle must not land in a neighbour's wake, nor put the
    /// neighbour in its own).
    fn goal_obstacles(
        &self,
        obstacles: &[Moving],
        target: Option<Estimate>,
        goal: Vec3,
        flock: &[Neighbour],
    ) -> Vec<Moving> {
        let mut all = obstacles.to_vec();
        let Some((radius, half_height)) = self.wake else {
            return all;
        };
        let column = radius - self.planning_clearance_m;
        // Columns are not swept ahead like obstacles: a vertex moves with the target and its
        // neighbours, so their motion does not close on it.
        if let Some(t) = target {
            all.push(wake_column(t.position, column));
        }
        for n in flock.iter().filter(|n| n.consensus) {
            // Only neighbours within the cylinder's height of the goal: a column stands on the
            // ground and reaches `half_height` above the neighbour.
            if (n.position.z - goal.z).abs() < half_height {
                let top = n.position + Vec3::new(0.0, 0.0, half_height);
                all.push(wake_column(top, column));
            }
        }
        all
    }

    /// Computes tick `obs.tick` from the hunter's own sensing, the neighbours' states of the
    /// previous tick and the latest assignment (of the previous tick or older).
    pub fn step(
        &mut self,
        obs: &Observation,
        neighbours: &[HunterState],
        assignment: Option<&Assignment>,
        timer: &mut dyn StageTimer,
    ) -> Decision {
        let k = obs.tick;
        // 1. Sensing.
        let me = self.own.update(v3(obs.position), v3(obs.velocity), self.dt);
        let target = if obs.target_visible == 1 {
            Some(
                self.target
                    .update(v3(obs.target_position), v3(obs.target_velocity), self.dt),
            )
        } else {
            assignment.filter(|a| a.target_valid == 1).map(|a| {
                self.target
                    .update(v3(a.target_position), v3(a.target_velocity), self.dt)
            })
        };
        let obstacles: Vec<Moving> = obs
            .obstacles()
            .iter()
            .map(|o| Moving::new(o.solid(), v3(o.velocity)))
            .collect();
        let mut flock: Vec<Neighbour> = Vec::with_capacity(neighbours.len() + 2);
        let fresh = |s: &&HunterState| s.id != self.id && s.tick + self.stale_ticks >= k;
        for s in neighbours.iter().filter(fresh) {
            // V2V states are at least a tick old: where the neighbour is now.
            let age = k.saturating_sub(s.tick) as f64 * self.dt;
            flock.push(Neighbour {
                id: s.id,
                position: v3(s.position) + v3(s.velocity) * age,
                velocity: v3(s.velocity),
                consensus: true,
            });
        }
        for u in obs.uavs() {
            let covered_by_v2v =
                u.kind == UAV_HUNTER && neighbours.iter().filter(fresh).any(|s| s.id == u.id);
            if covered_by_v2v {
                continue;
            }
            if u.kind == UAV_UNCONTROLLED {
                // Its last V2V state is stale by now; the sensed one is the truth.
                flock.retain(|n| n.id != u.id);
            }
            flock.push(Neighbour {
                id: u.id,
                position: v3(u.position),
                velocity: v3(u.velocity),
                consensus: false,
            });
        }
        timer.lap(STAGE_SENSING);

        // 2. Goal (Algorithm 1: hold, or the assigned vertex). With staging, until the gate opens
        // every hunter flies to, and waits at, its own vertex pushed out to just inside the gate
        // range instead of wherever it crossed the range: the formation scaled up is as clear of
        // the wakes as the formation itself, and the radial paths in from it never cross.
        // Every goal is then made holdable (`safe_goal`): above the ground margin, inside the
        // bounds, clear of obstacles, their paths and the other drones' wakes.
        let my = self.id as usize;
        let formation = match (assignment, target) {
            (Some(a), Some(t)) if a.live.get(my) == Some(&1) => Some((a, t)),
            _ => None,
        };
        let holding = formation.is_none_or(|(a, _)| a.hold[my] == 1 && self.staging.is_none());
        let (goal, goal_velocity) = match formation {
            Some((a, t)) if !holding => {
                self.hold_anchor = None;
                let offsets = a.live_offsets();
                let radius = offsets.iter().map(|o| o.norm()).fold(0.0, f64::max);
                let goal_at = |scale: f64| {
                    let scaled: Vec<Vec3> = offsets.iter().map(|o| o * scale).collect();
                    let shift = formation_shift(t.position, &scaled, &self.flyable);
                    let g = t.position + v3(a.offsets[my]) * scale + shift;
                    self.holdable(g, &obstacles, Some(t), &flock)
                };
                let goal = match &self.staging {
                    Some(f) if a.go == 0 && radius > 1e-9 => {
                        let gate = f.gate_range_for(radius);
                        let scale = (STAGING_FRACTION * gate / radius).max(1.0);
                        // Lifted off the floor or pushed aside, a staging point may leave the
                        // gate range, and the gate would never open: step it in until it is
                        // inside.
                        (0..=4)
                            .map(|k| goal_at(scale - (scale - 1.0) * k as f64 / 4.0))
                            .find(|g| (g - t.position).norm() <= 0.95 * gate)
                            .unwrap_or_else(|| goal_at(1.0))
                    }
                    _ => goal_at(1.0),
                };
                (goal, t.velocity)
            }
            _ => {
                let anchor = *self.hold_anchor.get_or_insert(me.position);
                (
                    self.holdable(anchor, &obstacles, target, &flock),
                    Vec3::zeros(),
                )
            }
        };

        // 3. PSO* towards the goal; close to it the goal itself is the waypoint.
        let mut tangent_rule = false;
        let waypoint = if (goal - me.position).norm() <= self.lookahead_m
            && segment_clear(
                &me.position,
                &goal,
                &obstacles,
                self.planning_clearance_m,
                self.horizon_s,
            ) {
            goal
        } else {
            // A moving obstacle is planned around where it is and where it will be over the
            // horizon: copies along its path, spaced less than its inflated radius apart.
            let mut plan_obstacles: Vec<PlanObstacle> = Vec::with_capacity(obstacles.len() * 3);
            for o in &obstacles {
                let copies = if o.is_moving() { 3 } else { 1 };
                for c in 0..copies {
                    let t = self.horizon_s * c as f64 / 2.0;
                    plan_obstacles.push(match o.at(t) {
                        Solid::Cylinder {
                            center,
                            radius_m,
                            height_m,
                        } => PlanObstacle::Cylinder {
                            center: Vec3::new(center.x, center.y, 0.0),
                            radius: radius_m,
                            height: height_m,
                        },
                        Solid::Sphere { center, radius_m } => PlanObstacle::Sphere {
                            center,
                            radius: radius_m,
                        },
                    });
                }
            }
            // The target and uncontrolled drones are in the way too: a hunter bound for the far
            // side of the target must fly around it, not through it. They are planned around as
            // spheres of one body radius (the planner adds its own inflation).
            if let Some(t) = target {
                plan_obstacles.push(PlanObstacle::Sphere {
                    center: t.position,
                    radius: self.body_radius_m,
                });
            }
            for u in obs.uavs().iter().filter(|u| u.kind == UAV_UNCONTROLLED) {
                plan_obstacles.push(PlanObstacle::Sphere {
                    center: v3(u.position),
                    radius: self.body_radius_m,
                });
            }
            // Every other drone's downwash cylinder is in the way too (beyond the paper, whose
            // avoidance only reacts inside the cylinder): a path that passes under a drone
            // spends seconds in its wake. Planned as a vertical capsule that the inflation
            // widens to the cylinder's radius.
            if let Some((radius, half_height)) = self.wake {
                let wake_radius = (radius - self.planning_clearance_m).max(0.05);
                for n in &flock {
                    plan_obstacles.push(PlanObstacle::Cylinder {
                        center: n.position - Vec3::new(0.0, 0.0, half_height),
                        radius: wake_radius,
                        height: 2.0 * half_height,
                    });
                }
            }
            let plan = self.planner.plan(
                &PlanRequest {
                    start: me.position,
                    goal,
                    obstacles: &plan_obstacles,
                    bounds_min: self.bounds_min,
                    bounds_max: self.bounds_max,
                },
                &mut self.rng,
            );
            tangent_rule = plan.tangent_rule;
            let first_leg_blocked = !segment_clear(
                &me.position,
                &plan.waypoint,
                &obstacles,
                self.body_radius_m + 0.1,
                0.0,
            );
            if plan.violation > 0.0 && first_leg_blocked {
                // No way found, and the first leg runs into something: wait here for a plan
                // (the next tick draws new particles, and moving obstacles move) rather than fly
                // at a wall and be thrown back by the repulsion.
                me.position
            } else {
                plan.waypoint
            }
        };
        timer.lap(STAGE_PLANNING);

        // 4. Flocking avoidance inside the downwash cylinder.
        // The floor repels too: a hunter pushed down by wakes or by its neighbours must not
        // sink into the ground while its goal is held above it.
        let mut repelling = obstacles.clone();
        repelling.push(floor_under(me.position, self.bounds_min.z));
        let avoid = self
            .flocking
            .accel(self.id, me.position, me.velocity, &flock, &repelling);
        timer.lap(STAGE_AVOIDANCE);

        // 5. Cascade PI to the waypoint, plus the avoidance acceleration.
        // Near an obstacle the tracking slides along it instead of pressing into it, as the
        // target's autopilot does: two-sided repulsion in a narrow gap cancels out, and the
        // tracking alone must not push the hunter into either side.
        let (body, range) = (self.body_radius_m, self.obstacle_range_m);
        // Only standing obstacles: a walking one is dodged by prediction (its swept volume),
        // and sliding along where it is now would stop the dodge.
        let standing: Vec<Moving> = obstacles
            .iter()
            .filter(|o| !o.is_moving())
            .copied()
            .collect();
        let sp = self.pi.next_setpoint_shaped(
            me.position,
            me.velocity,
            waypoint,
            goal_velocity,
            avoid,
            self.dt,
            |a| {
                let a = self.flocking.yield_to_wakes(a, me.position, &flock);
                slide_along(a, me.position, &standing, body, range)
            },
        );
        timer.lap(STAGE_CONTROL);

        self.heartbeat += 1;
        Decision {
            command: Command {
                id: self.id,
                tick: k,
                roll: sp.roll,
                pitch: sp.pitch,
                yaw: sp.yaw,
                thrust_n: sp.thrust_n,
                ..Command::default()
            },
            state: HunterState {
                id: self.id,
                tick: k,
                heartbeat: self.heartbeat,
                epoch: assignment.map_or(0, |a| a.epoch as u32),
                position: arr(&me.position),
                velocity: arr(&me.velocity),
                next_waypoint: arr(&waypoint),
                ..HunterState::default()
            },
            holding,
            tangent_rule,
        }
    }
}

/// Does the straight segment `a`–`b` keep `clearance` m from what every obstacle sweeps in the
/// next `horizon_s`?
fn segment_clear(a: &Vec3, b: &Vec3, obstacles: &[Moving], clearance: f64, horizon_s: f64) -> bool {
    const SAMPLES: usize = 12;
    obstacles.iter().all(|o| {
        (0..=SAMPLES).all(|k| {
            let p = a + (b - a) * (k as f64 / SAMPLES as f64);
            o.swept_clearance(&p, horizon_s).0 >= clearance
        })
    })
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

/// Hunter i as a node on a transport.
#[derive(Debug)]
pub struct HunterNode {
    hunter: Hunter,
    hunters: u32,
    states: StateInbox,
    /// The newest assignments, a few ticks deep.
    assignments: Vec<Assignment>,
    pub rejected: Rejected,
    scratch_states: Vec<HunterState>,
    scratch_assign: Vec<Assignment>,
}

impl HunterNode {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timing::NoTimer;
    use swarmhunt_shared::scenario;

    fn four_hunters() -> Scenario {
        scenario::parse(
            "name = \"t\"\n[[hunters]]\nstart = [3.0, 0.0, 3.0]\n[[hunters]]\nstart = [-3.0, 0.0, 3.0]\n\
             [[hunters]]\nstart = [0.0, 3.0, 3.0]\n[[hunters]]\nstart = [0.0, -3.0, 3.0]\n\
             [target]\nstart = [0.0, 0.0, 3.0]\n",
            "test.toml",
        )
        .expect("valid")
    }

    /// Tick `tick`'s assignment for four live hunters, gate open, hunter 0 at `offset`.
    fn go_assignment(tick: u64, offset: [f64; 3]) -> Assignment {
        let mut a = Assignment {
            tick,
            n_hunters: 4,
            target_valid: 1,
            valid: 1,
            go: 1,
            ..Assignment::default()
        };
        a.live[..4].fill(1);
        a.offsets[0] = offset;
        a
    }

    /// A target that crashed and falls: the hunter's vertex below it must not lead the hunter
    /// into the ground (regression: hunters followed a falling target down at 1.5 m/s).
    #[test]
    fn a_falling_target_does_not_drag_its_hunter_into_the_ground() {
        let cfg = four_hunters();
        let floor = cfg.bounds.min[2] + cfg.formation.ground_margin_m;
        let mut hunter = Hunter::new(&cfg, 0);
        let mut position = Vec3::new(1.0, 1.0, 1.5);
        let mut lowest = f64::INFINITY;
        for k in 0..40u64 {
            // From 3 m down to the ground at 1.5 m/s, then lying there.
            let target_z = (3.0 - 0.15 * k as f64).max(0.0);
            let obs = Observation {
                tick: k,
                hunter_id: 0,
                position: arr(&position),
                target_visible: 1,
                target_position: [0.0, 0.0, target_z],
                target_velocity: [0.0, 0.0, if target_z > 0.0 { -1.5 } else { 0.0 }],
                ..Observation::default()
            };
            // The vertex lies 1.2 m below the target.
            let a = go_assignment(k.saturating_sub(1), [1.0, 1.0, -1.2]);
            let d = hunter.step(&obs, &[], Some(&a), &mut NoTimer);
            let waypoint = v3(d.state.next_waypoint);
            lowest = lowest.min(waypoint.z);
            position = waypoint;
        }
        assert!(
            lowest >= floor - 1e-9,
            "waypoint {lowest:.2} m, below the ground margin {floor} m"
        );
    }

    #[test]
    fn a_vertex_inside_an_obstacle_is_moved_out_of_it() {
        let mut cfg = four_hunters();
        cfg.obstacles
            .push(scenario::ObstacleSpec::Cylinder(scenario::CylinderSpec {
                center: [1.0, 0.0],
                radius_m: 0.5,
                height_m: 10.0,
                velocity: [0.0; 3],
            }));
        let mut hunter = Hunter::new(&cfg, 0);
        let mut obs = Observation {
            tick: 1,
            hunter_id: 0,
            position: [3.0, 0.0, 3.0],
            target_visible: 1,
            target_position: [0.0, 0.0, 3.0],
            n_obstacles: 1,
            ..Observation::default()
        };
        obs.obstacles[0] = swarmhunt_shared::messages::SensedObstacle {
            kind: swarmhunt_shared::messages::OBSTACLE_CYLINDER,
            _pad: 0,
            center: [1.0, 0.0, 0.0],
            radius_m: 0.5,
            height_m: 10.0,
            velocity: [0.0; 3],
        };
        let a = go_assignment(0, [1.0, 0.0, 0.0]);
        let d = hunter.step(&obs, &[], Some(&a), &mut NoTimer);
        let w = v3(d.state.next_waypoint);
        let gap = ((w.x - 1.0).hypot(w.y) - 0.5) - 0.25;
        assert!(
            gap > 0.0,
            "waypoint {w:?} inside the obstacle (gap {gap:.2})"
        );
    }
}

//! One hunter: sensing → goal → PSO* → flocking avoidance → cascade PI, once per tick.
//!
//! [`Hunter`] is the pure algorithm, on domain types; [`HunterTask`] adapts it to a transport:
//! it validates and parses what arrives, keeps the neighbour states and orders by tick, and
//! picks exactly the inputs of SPEC §3 (own sensing at k, neighbours at k−1, orders of k−1), so
//! the result does not depend on the order in which messages arrive.

mod keep_clear;
mod task;

pub use task::{HunterTask, Lost, Published, Rejected};

use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::clutter::{Flyable, Moving, floor_under, formation_shift, slide_along};
use swarmhunt_shared::dodge::Dodge;
use swarmhunt_shared::domain::{AttitudeCmd, DroneKind, Orders, PeerState, Perception, Track};
use swarmhunt_shared::geometry::{Vec3, v3};
use swarmhunt_shared::messages::{STAGE_AVOIDANCE, STAGE_CONTROL, STAGE_PLANNING, STAGE_SENSING};
use swarmhunt_shared::scenario::{FormationCfg, Replan, Scenario};
use swarmhunt_shared::seeding;

use crate::avoidance::{Flocking, Neighbour};
use crate::control::CascadePi;
use crate::planner::{self, KeptPlan, PlanRequest, Planner};
use crate::sensing::{Estimate, OwnEstimator, TARGET_PROCESS_ACCEL_MPS2, TrackEstimator};
use crate::timing::StageTimer;
use keep_clear::segment_clear;

/// Staging points lie at this fraction of the gate range: inside it, with room for tracking error.
const STAGING_FRACTION: f64 = 0.9;

/// The fastest a dodge flies (m/s): beyond cruise speed, a walking cylinder must be outrun.
const DODGE_SPEED_MPS: f64 = 2.5;

/// With `planner.replan = "when_needed"`, a collision-free kept path may come this share of
/// `planner.margin_m` closer to an obstacle than a new plan would, before it is made again.
const REPLAN_SLACK: f64 = 0.5;

/// What a hunter decides in one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    pub attitude: AttitudeCmd,
    /// The acceleration (m/s², world frame, gravity not included) `attitude` was made from
    /// (`attitude_for_accel`, yaw 0): the built-in hunter's action in `swarmhunt.env`.
    pub accel: Vec3,
    /// Its own filtered state: what it tells the others.
    pub own: Track,
    pub next_waypoint: Vec3,
    /// Whether it holds (gate) or tracks its vertex.
    pub holding: bool,
    pub tangent_rule: bool,
    /// What it tells the others of the target (the leader–follower's observer; the paper's
    /// hunters share none).
    pub target_estimate: Option<Track>,
}

/// What the hunter knows after sensing (stage 1).
struct Sensed {
    /// Its own filtered state.
    me: Estimate,
    /// The target's filtered state: sensed, or else from the orders.
    target: Option<Estimate>,
    obstacles: Vec<Moving>,
    /// Every other drone it knows of (see [`Hunter::flock`]).
    flock: Vec<Neighbour>,
    /// Where the sensed drones nobody flies any more are.
    uncontrolled: Vec<Vec3>,
}

/// Where the hunter is bound this tick (stage 2).
struct Goal {
    position: Vec3,
    /// How the goal moves (m/s): with the target, or not at all when holding.
    velocity: Vec3,
    /// Whether it holds (gate) or tracks its vertex.
    holding: bool,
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
    own: OwnEstimator,
    target: TrackEstimator,
    /// Where a holding hunter stays (Algorithm 1), set when the hold begins.
    hold_anchor: Option<Vec3>,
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
    /// `None` with `avoidance.dodge` off.
    dodge: Option<Dodge>,
    /// The velocity the last tick dodged with, if it dodged.
    dodging: Option<Vec3>,
    /// Kpx of the position loop and the cruise speed: what the hunter means to fly toward a
    /// waypoint, the motion a dodge is judged against.
    kpx: Vec3,
    cruise_speed_mps: f64,
    /// The plan flown on while it holds, with `planner.replan = "when_needed"`; `None` with
    /// `every_tick`.
    kept: Option<KeptPlan>,
}

impl std::fmt::Debug for Hunter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hunter")
            .field("id", &self.id)
            .finish_non_exhaustive()
    }
}

impl Hunter {
    pub fn new(cfg: &Scenario, id: u32) -> Self {
        let v = &cfg.vehicle;
        let pad = v.body_radius_m;
        let wake = cfg
            .avoidance
            .enabled
            .then_some((cfg.avoidance.r_sens_m, cfg.avoidance.h_sens_m));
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
            dodge: cfg.avoidance.dodge.then(|| Dodge {
                horizon_s: cfg.avoidance.dodge_horizon_s,
                body_radius_m: v.body_radius_m,
                margin_m: cfg.avoidance.dodge_margin_m,
                reaction_s: cfg.control_dt_s + v.attitude_tau_s,
                max_accel_mps2: cfg.avoidance.max_accel_mps2,
                max_speed_mps: DODGE_SPEED_MPS.min(v.max_speed_mps),
                wake,
                walls: Flyable::new(&cfg.bounds, v.body_radius_m, 0.0),
            }),
            dodging: None,
            kpx: v3(cfg.control.kpx),
            cruise_speed_mps: cfg.planner.cruise_speed_mps,
            kept: (cfg.planner.replan == Replan::WhenNeeded).then(|| {
                KeptPlan::new(
                    v.body_radius_m + cfg.planner.margin_m,
                    REPLAN_SLACK * cfg.planner.margin_m,
                    cfg.planner.replan_shift_m,
                    planner::lookahead_m(&cfg.planner, v.max_speed_mps),
                )
            }),
            wake,
            planning_clearance_m: v.body_radius_m + cfg.planner.margin_m,
            pi: CascadePi::new(&cfg.control, v).with_speed_cap(cfg.planner.cruise_speed_mps),
            rng: seeding::stream(cfg.seed, seeding::Stream::Hunter(id)),
            own: OwnEstimator::new(cfg),
            target: TrackEstimator::new(&cfg.sensing, TARGET_PROCESS_ACCEL_MPS2),
            hold_anchor: None,
            lookahead_m: planner::lookahead_m(&cfg.planner, v.max_speed_mps),
            body_radius_m: v.body_radius_m,
        }
    }

    pub fn id(&self) -> u32 {
        self.id
    }

    /// Computes tick `seen.tick` from the hunter's own sensing, the neighbours' states of the
    /// previous tick and the latest orders (of the previous tick or older): it senses, picks
    /// a goal, plans a waypoint towards it, avoids its neighbours and controls towards the
    /// waypoint.
    pub fn step(
        &mut self,
        seen: &Perception,
        neighbours: &[PeerState],
        orders: Option<&Orders>,
        timer: &mut dyn StageTimer,
    ) -> Decision {
        let sensed = self.sense(seen, neighbours, orders);
        timer.lap(STAGE_SENSING);
        let goal = self.goal(&sensed, orders);
        let (waypoint, tangent_rule) = self.plan(&sensed, goal.position);
        timer.lap(STAGE_PLANNING);
        let avoid = self.avoid(&sensed);
        // A dodge is flown from where the hunter is at the dodge's velocity, its acceleration
        // added to the avoidance (which still repels from every obstacle).
        let (reference, reference_velocity, avoid) =
            match self.dodge_walkers(&sensed, waypoint, goal.velocity) {
                Some((w, accel)) => (sensed.me.position, w, avoid + accel),
                None => (waypoint, goal.velocity, avoid),
            };
        timer.lap(STAGE_AVOIDANCE);
        let sp = self.control(&sensed, reference, reference_velocity, avoid);
        timer.lap(STAGE_CONTROL);

        Decision {
            attitude: sp,
            accel: self.pi.last_accel(),
            own: Track {
                position: sensed.me.position,
                velocity: sensed.me.velocity,
            },
            next_waypoint: waypoint,
            holding: goal.holding,
            tangent_rule,
            target_estimate: None,
        }
    }

    /// Stage 1, sensing: the filtered own and target states (the target from the orders when it
    /// is out of sight), the obstacles, and every other drone.
    fn sense(
        &mut self,
        seen: &Perception,
        neighbours: &[PeerState],
        orders: Option<&Orders>,
    ) -> Sensed {
        let me = self.own.update(seen, self.dt);
        let target = seen
            .target
            .or_else(|| orders.and_then(|o| o.target))
            .map(|t| self.target.update(t.position, t.velocity, self.dt));
        let uncontrolled = seen
            .drones
            .iter()
            .filter(|u| u.kind == DroneKind::Uncontrolled)
            .map(|u| u.track.position)
            .collect();
        Sensed {
            me,
            target,
            obstacles: seen.obstacles.clone(),
            flock: self.flock(seen, neighbours),
            uncontrolled,
        }
    }

    /// The other drones: the fresh V2V states, moved on to now, and the sensed drones they do
    /// not cover (the target, drones nobody flies, and hunters not heard from).
    fn flock(&self, seen: &Perception, neighbours: &[PeerState]) -> Vec<Neighbour> {
        let k = seen.tick;
        let mut flock: Vec<Neighbour> = Vec::with_capacity(neighbours.len() + 2);
        let fresh = |s: &&PeerState| s.id != self.id && s.tick + self.stale_ticks >= k;
        for s in neighbours.iter().filter(fresh) {
            // V2V states are at least a tick old: where the neighbour is now.
            let age = k.saturating_sub(s.tick) as f64 * self.dt;
            flock.push(Neighbour {
                id: s.id,
                position: s.track.position + s.track.velocity * age,
                velocity: s.track.velocity,
                consensus: true,
            });
        }
        for u in &seen.drones {
            let covered_by_v2v = u.kind == DroneKind::Hunter
                && neighbours.iter().filter(fresh).any(|s| s.id == u.id);
            if covered_by_v2v {
                continue;
            }
            if u.kind == DroneKind::Uncontrolled {
                // Its last V2V state is stale by now; the sensed one is the truth.
                flock.retain(|n| n.id != u.id);
            }
            flock.push(Neighbour {
                id: u.id,
                position: u.track.position,
                velocity: u.track.velocity,
                consensus: false,
            });
        }
        flock
    }

    /// Stage 2, the goal (Algorithm 1: hold, or the assigned vertex), made holdable (`safe_goal`):
    /// above the ground margin, inside the bounds, clear of obstacles, their paths and the other
    /// drones' wakes.
    fn goal(&mut self, s: &Sensed, orders: Option<&Orders>) -> Goal {
        let my = self.id as usize;
        let formation = match (orders, s.target) {
            (Some(o), Some(t)) if o.slot(my).is_some_and(|slot| slot.live) => Some((o, t)),
            _ => None,
        };
        let holding = formation.is_none_or(|(o, _)| o.slots[my].hold && self.staging.is_none());
        match formation {
            Some((a, t)) if !holding => {
                self.hold_anchor = None;
                Goal {
                    position: self.vertex_goal(a, t, s),
                    velocity: t.velocity,
                    holding,
                }
            }
            _ => {
                let anchor = *self.hold_anchor.get_or_insert(s.me.position);
                Goal {
                    position: self.holdable(
                        anchor,
                        s.me.position,
                        &s.obstacles,
                        s.target,
                        &s.flock,
                    ),
                    velocity: Vec3::zeros(),
                    holding,
                }
            }
        }
    }

    /// The vertex `o` assigns around the target `t`, holdable. With staging, until the gate
    /// opens every hunter flies to, and waits at, its own vertex pushed out to just inside the
    /// gate range instead of wherever it crossed the range: the formation scaled up is as clear
    /// of the wakes as the formation itself, and the radial paths in from it never cross.
    fn vertex_goal(&self, o: &Orders, t: Estimate, s: &Sensed) -> Vec3 {
        let my = self.id as usize;
        let offsets = o.live_offsets();
        let radius = offsets.iter().map(|o| o.norm()).fold(0.0, f64::max);
        let goal_at = |scale: f64| {
            let scaled: Vec<Vec3> = offsets.iter().map(|o| o * scale).collect();
            let shift = formation_shift(t.position, &scaled, &self.flyable);
            let g = t.position + o.slots[my].offset * scale + shift;
            self.holdable(g, s.me.position, &s.obstacles, Some(t), &s.flock)
        };
        match &self.staging {
            Some(f) if !o.go && radius > 1e-9 => {
                let gate = f.gate_range_for(radius);
                let scale = (STAGING_FRACTION * gate / radius).max(1.0);
                // Lifted off the floor or pushed aside, a staging point may leave the gate
                // range, and the gate would never open: step it in until it is inside.
                (0..=4)
                    .map(|k| goal_at(scale - (scale - 1.0) * k as f64 / 4.0))
                    .find(|g| (g - t.position).norm() <= 0.95 * gate)
                    .unwrap_or_else(|| goal_at(1.0))
            }
            _ => goal_at(1.0),
        }
    }

    /// Stage 3, planning: PSO* towards the goal; close to it the goal itself is the waypoint.
    /// Returns the waypoint and whether the tangent-line rule set it.
    fn plan(&mut self, s: &Sensed, goal: Vec3) -> (Vec3, bool) {
        let me = s.me.position;
        if (goal - me).norm() <= self.lookahead_m
            && segment_clear(
                &me,
                &goal,
                &s.obstacles,
                self.planning_clearance_m,
                self.horizon_s,
            )
        {
            if let Some(kept) = &mut self.kept {
                kept.forget();
            }
            return (goal, false);
        }
        let obstacles = self.plan_obstacles(s);
        let flown_on = self.kept.as_mut().and_then(|k| {
            let collides = k.collides();
            k.waypoint(me, goal, &obstacles).map(|w| (w, collides))
        });
        if let Some(((waypoint, tangent_rule), collides)) = flown_on {
            // A colliding path is flown on only while its first leg is open (see below).
            if !collides || !self.first_leg_blocked(s, &waypoint) {
                return (waypoint, tangent_rule);
            }
            if let Some(kept) = &mut self.kept {
                kept.forget();
            }
        }
        let plan = self.planner.plan(
            &PlanRequest {
                start: me,
                goal,
                obstacles: &obstacles,
                bounds_min: self.bounds_min,
                bounds_max: self.bounds_max,
            },
            &mut self.rng,
        );
        if plan.violation > 0.0 && self.first_leg_blocked(s, &plan.waypoint) {
            // No way found, and the first leg runs into something: wait here for a plan (the
            // next tick draws new particles, and moving obstacles move) rather than fly at a
            // wall and be thrown back by the repulsion. Not kept: waiting on it would wait
            // forever.
            if let Some(kept) = &mut self.kept {
                kept.forget();
            }
            (me, plan.tangent_rule)
        } else {
            if let Some(kept) = &mut self.kept {
                kept.keep(&plan, goal, &obstacles);
            }
            (plan.waypoint, plan.tangent_rule)
        }
    }

    /// Does the straight leg from the hunter to `waypoint` come within 0.1 m of an obstacle?
    fn first_leg_blocked(&self, s: &Sensed, waypoint: &Vec3) -> bool {
        !segment_clear(
            &s.me.position,
            waypoint,
            &s.obstacles,
            self.body_radius_m + 0.1,
            0.0,
        )
    }

    /// Stage 4, flocking avoidance inside the downwash cylinder. The floor repels too: a hunter
    /// pushed down by wakes or by its neighbours must not sink into the ground while its goal is
    /// held above it.
    fn avoid(&self, s: &Sensed) -> Vec3 {
        let mut repelling = s.obstacles.clone();
        repelling.push(floor_under(s.me.position, self.bounds_min.z));
        self.flocking
            .accel(self.id, s.me.position, s.me.velocity, &s.flock, &repelling)
    }

    /// Stage 5, control: cascade PI to the waypoint, plus the avoidance acceleration. Near an
    /// obstacle the tracking slides along it instead of pressing into it, as the target's autopilot
    /// does: two-sided repulsion in a narrow gap cancels out, and the tracking alone must not push
    /// the hunter into either side.
    fn control(
        &mut self,
        s: &Sensed,
        waypoint: Vec3,
        goal_velocity: Vec3,
        avoid: Vec3,
    ) -> AttitudeCmd {
        let (body, range) = (self.body_radius_m, self.obstacle_range_m);
        // Only standing obstacles: a walking one is dodged by prediction (its swept volume),
        // and sliding along where it is now would stop the dodge.
        let standing: Vec<Moving> = s
            .obstacles
            .iter()
            .filter(|o| !o.is_moving())
            .copied()
            .collect();
        let me = s.me;
        self.pi.next_setpoint_shaped(
            me.position,
            me.velocity,
            waypoint,
            goal_velocity,
            avoid,
            self.dt,
            |a| {
                let a = self.flocking.yield_to_wakes(a, me.position, &s.flock);
                slide_along(a, me.position, me.velocity, &standing, body, range)
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timing::NoTimer;
    use swarmhunt_shared::domain::Slot;
    use swarmhunt_shared::geometry::Solid;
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

    /// Tick `tick`'s orders for four live hunters, gate open, hunter 0 at `offset`.
    fn go_orders(tick: u64, offset: Vec3) -> Orders {
        let mut slots = vec![
            Slot {
                live: true,
                ..Slot::default()
            };
            4
        ];
        slots[0].offset = offset;
        Orders {
            tick,
            epoch: 0,
            go: true,
            target: Some(still(Vec3::zeros())),
            slots,
        }
    }

    fn still(position: Vec3) -> Track {
        Track {
            position,
            velocity: Vec3::zeros(),
        }
    }

    /// Hunter 0 at `position` sees the target at `target`, and `obstacles`.
    fn seen(tick: u64, position: Vec3, target: Track, obstacles: Vec<Moving>) -> Perception {
        Perception {
            tick,
            hunter: 0,
            own: still(position),
            attitude: Vec3::zeros(),
            thrust_n: 0.0,
            target: Some(target),
            drones: Vec::new(),
            obstacles,
        }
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
            let target = Track {
                position: Vec3::new(0.0, 0.0, target_z),
                velocity: Vec3::new(0.0, 0.0, if target_z > 0.0 { -1.5 } else { 0.0 }),
            };
            let obs = seen(k, position, target, Vec::new());
            // The vertex lies 1.2 m below the target.
            let a = go_orders(k.saturating_sub(1), Vec3::new(1.0, 1.0, -1.2));
            let d = hunter.step(&obs, &[], Some(&a), &mut NoTimer);
            let waypoint = d.next_waypoint;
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
        let post = Moving::new(
            Solid::Cylinder {
                center: Vec3::new(1.0, 0.0, 0.0),
                radius_m: 0.5,
                height_m: 10.0,
            },
            Vec3::zeros(),
        );
        let target = still(Vec3::new(0.0, 0.0, 3.0));
        let obs = seen(1, Vec3::new(3.0, 0.0, 3.0), target, vec![post]);
        let a = go_orders(0, Vec3::new(1.0, 0.0, 0.0));
        let d = hunter.step(&obs, &[], Some(&a), &mut NoTimer);
        let w = d.next_waypoint;
        let gap = ((w.x - 1.0).hypot(w.y) - 0.5) - 0.25;
        assert!(
            gap > 0.0,
            "waypoint {w:?} inside the obstacle (gap {gap:.2})"
        );
    }

    /// `planner.replan = "when_needed"`: the second tick flies on the first tick's plan (no
    /// random draw, so no swarm run), and a post put across that plan makes a new one.
    #[test]
    fn when_needed_a_hunter_flies_on_its_plan_until_it_is_blocked() {
        let mut cfg = four_hunters();
        cfg.planner.replan = Replan::WhenNeeded;
        // The tangent rule would answer the post below without a random draw.
        cfg.planner.tangent_rule = false;
        let mut hunter = Hunter::new(&cfg, 0);
        // The target stands between the hunter and its vertex: the straight line is blocked.
        let target = still(Vec3::new(0.0, 0.0, 3.0));
        let at = Vec3::new(6.0, 0.0, 3.0);
        let orders = go_orders(0, Vec3::new(-3.0, 0.0, 0.0));
        let fresh = hunter.rng.clone();
        let first = hunter.step(
            &seen(1, at, target, Vec::new()),
            &[],
            Some(&orders),
            &mut NoTimer,
        );
        assert_ne!(hunter.rng, fresh, "the first tick runs the swarm");
        assert!(hunter.kept.as_ref().is_some_and(KeptPlan::is_kept));
        let drawn = hunter.rng.clone();
        let second = hunter.step(
            &seen(2, at, target, Vec::new()),
            &[],
            Some(&orders),
            &mut NoTimer,
        );
        assert_eq!(hunter.rng, drawn, "the second tick flies on");
        assert!((second.next_waypoint - first.next_waypoint).norm() < 0.05);
        // A post on the path ahead: planned anew.
        let w = first.next_waypoint;
        let post = Moving::new(
            Solid::Cylinder {
                center: Vec3::new(w.x, w.y, 0.0),
                radius_m: 0.3,
                height_m: 10.0,
            },
            Vec3::zeros(),
        );
        hunter.step(
            &seen(3, at, target, vec![post]),
            &[],
            Some(&orders),
            &mut NoTimer,
        );
        assert_ne!(hunter.rng, drawn, "blocked: a new plan");

        // Every tick, as the paper: the second tick plans again.
        cfg.planner.replan = Replan::EveryTick;
        let mut paper = Hunter::new(&cfg, 0);
        paper.step(
            &seen(1, at, target, Vec::new()),
            &[],
            Some(&orders),
            &mut NoTimer,
        );
        let drawn = paper.rng.clone();
        paper.step(
            &seen(2, at, target, Vec::new()),
            &[],
            Some(&orders),
            &mut NoTimer,
        );
        assert_ne!(paper.rng, drawn);
        assert!(paper.kept.is_none());
    }
}

//! The paper's §7.1 baseline, Song & Peng's leader–follower encirclement: flown by the same hunter
//! processes as the paper's own method (`planner.kind = "leader_follower"`), for `swarmhunt
//! compare`.
//!
//! - The leader, the lowest live id, knows the target (its own sensing, else the ground
//!   station's fix that comes with the orders). The followers do not use either: each estimates
//!   the target with a distributed fixed-time observer ([`observer`]) over the estimates its
//!   neighbours share on V2V.
//! - Each hunter's place is its formation vertex around its estimate. The formation and the
//!   vertex are the coordinator's, as for the paper's method, so both are judged against the
//!   same encirclement; the gate (Algorithm 1) is not part of this method and is ignored.
//! - A sliding-mode position controller flies there, an artificial potential field keeps it off
//!   obstacles, the floor and other drones ([`sliding_mode`]). No path planner, no downwash
//!   cylinder.
//! - Its reference speed is held to `planner.cruise_speed_mps`, the speed the paper's hunters
//!   cruise at, so that a comparison compares the methods and not two speeds (the paper sets the
//!   same limits for both); `vehicle.max_speed_mps` bounds it as ever.

mod observer;
mod sliding_mode;

pub use observer::FixedTimeObserver;
pub use sliding_mode::{PotentialField, SlidingMode};

use swarmhunt_shared::GRAVITY;
use swarmhunt_shared::clutter::{
    Flyable, Moving, floor_under, formation_shift, safe_goal, wake_column,
};
use swarmhunt_shared::domain::{AttitudeCmd, Orders, PeerState, Perception, Track};
use swarmhunt_shared::geometry::{Vec3, attitude_for_accel};
use swarmhunt_shared::messages::{STAGE_AVOIDANCE, STAGE_CONTROL, STAGE_PLANNING, STAGE_SENSING};
use swarmhunt_shared::scenario::{LeaderFollowerCfg, Scenario};

use crate::hunter::Decision;
use crate::sensing::AlphaFilter;
use crate::timing::StageTimer;

/// One hunter flown by the leader–follower baseline.
#[derive(Debug)]
pub struct LeaderFollower {
    id: u32,
    dt: f64,
    stale_ticks: u64,
    cfg: LeaderFollowerCfg,
    own: AlphaFilter,
    /// The leader's filter on what it knows of the target.
    target: AlphaFilter,
    /// Created at the first tick, from where the hunter is.
    observer: Option<FixedTimeObserver>,
    smc: SlidingMode,
    field: PotentialField,
    flyable: Flyable,
    /// How far a vertex keeps from obstacles (m), how far ahead walking ones are predicted (s),
    /// and the radius of the target's wake column (m; `None` with avoidance off): what the
    /// world's capture check holds a vertex to.
    goal_clearance_m: f64,
    horizon_s: f64,
    target_wake_m: Option<f64>,
    floor_z: f64,
    /// Where it waits while it has no place in a formation.
    anchor: Option<Vec3>,
    mass_kg: f64,
    max_tilt: f64,
    max_thrust_n: f64,
}

impl LeaderFollower {
    pub fn new(cfg: &Scenario, id: u32) -> Self {
        let v = &cfg.vehicle;
        Self {
            id,
            dt: cfg.control_dt_s,
            stale_ticks: u64::from(cfg.failsafe.silent_ticks),
            cfg: cfg.leader_follower.clone(),
            own: AlphaFilter::new(cfg.sensing.filter_gain),
            target: AlphaFilter::new(cfg.sensing.filter_gain),
            observer: None,
            smc: SlidingMode::new(&cfg.leader_follower, v, cfg.planner.cruise_speed_mps),
            field: PotentialField::new(&cfg.leader_follower, v),
            flyable: Flyable::new(&cfg.bounds, v.body_radius_m, cfg.formation.ground_margin_m),
            goal_clearance_m: v.body_radius_m + cfg.planner.margin_m,
            horizon_s: cfg.planner.obstacle_horizon_s,
            target_wake_m: cfg
                .avoidance
                .enabled
                .then_some(cfg.avoidance.r_sens_m - (v.body_radius_m + cfg.planner.margin_m)),
            floor_z: cfg.bounds.min[2],
            anchor: None,
            mass_kg: v.mass_kg,
            max_tilt: v.max_tilt_deg.to_radians(),
            max_thrust_n: v.max_thrust_ratio * v.mass_kg * GRAVITY,
        }
    }

    pub fn id(&self) -> u32 {
        self.id
    }

    /// Computes tick `seen.tick` from the same inputs as the paper's hunter
    /// ([`crate::hunter::Hunter::step`]).
    pub fn step(
        &mut self,
        seen: &Perception,
        neighbours: &[PeerState],
        orders: Option<&Orders>,
        timer: &mut dyn StageTimer,
    ) -> Decision {
        let me = self
            .own
            .update(seen.own.position, seen.own.velocity, self.dt);
        let estimate = self.estimate(seen, neighbours, orders, me.position);
        timer.lap(STAGE_SENSING);
        let (goal, goal_velocity, holding) = self.place(seen, orders, &estimate, me.position);
        timer.lap(STAGE_PLANNING);
        let mut repelling = seen.obstacles.clone();
        repelling.push(floor_under(me.position, self.floor_z));
        let drones: Vec<Vec3> = seen.drones.iter().map(|d| d.track.position).collect();
        let repulsion = self.field.accel(me.position, &repelling, &drones);
        timer.lap(STAGE_AVOIDANCE);
        let accel = self
            .smc
            .accel(me.position, me.velocity, goal, goal_velocity, repulsion);
        let (roll, pitch, thrust_n) =
            attitude_for_accel(accel, 0.0, self.mass_kg, self.max_tilt, self.max_thrust_n);
        timer.lap(STAGE_CONTROL);
        Decision {
            attitude: AttitudeCmd {
                roll,
                pitch,
                yaw: 0.0,
                thrust_n,
            },
            accel,
            own: Track {
                position: me.position,
                velocity: me.velocity,
            },
            next_waypoint: goal,
            holding,
            tangent_rule: false,
            target_estimate: Some(estimate),
        }
    }

    /// The target as this hunter knows it: the leader from its sensing (or the orders' fix),
    /// a follower from its observer over the estimates of the live hunters before it.
    fn estimate(
        &mut self,
        seen: &Perception,
        neighbours: &[PeerState],
        orders: Option<&Orders>,
        me: Vec3,
    ) -> Track {
        let k = seen.tick;
        let leader = orders
            .and_then(|o| o.slots.iter().position(|s| s.live))
            .unwrap_or(0) as u32;
        let prior = Track {
            position: me,
            velocity: Vec3::zeros(),
        };
        let cfg = &self.cfg;
        let observer = self
            .observer
            .get_or_insert_with(|| FixedTimeObserver::new(cfg, prior));
        if self.id == leader {
            match seen.target.or_else(|| orders.and_then(|o| o.target)) {
                Some(t) => {
                    let f = self.target.update(t.position, t.velocity, self.dt);
                    observer.pin(Track {
                        position: f.position,
                        velocity: f.velocity,
                    });
                }
                None => observer.follow(&[], self.dt),
            }
        } else {
            let upstream: Vec<Track> = neighbours
                .iter()
                .filter(|s| s.id < self.id && s.tick + self.stale_ticks >= k)
                .filter_map(|s| {
                    // Shared at its tick: where it is estimated to be now.
                    let age = k.saturating_sub(s.tick) as f64 * self.dt;
                    s.target_estimate.map(|t| Track {
                        position: t.position + t.velocity * age,
                        velocity: t.velocity,
                    })
                })
                .collect();
            observer.follow(&upstream, self.dt);
        }
        observer.estimate()
    }

    /// Its vertex around `estimate` (moving with it) while it has one; else where it is. The
    /// vertex is made holdable as the world's capture check makes it (`clutter::safe_goal`:
    /// inside the bounds, clear of walking obstacles and of the target's wake column), so both
    /// methods are judged against the point they aim for.
    fn place(
        &mut self,
        seen: &Perception,
        orders: Option<&Orders>,
        estimate: &Track,
        me: Vec3,
    ) -> (Vec3, Vec3, bool) {
        let id = self.id as usize;
        let Some((o, s)) = orders.and_then(|o| o.slot(id).filter(|s| s.live).map(|s| (o, s)))
        else {
            return (*self.anchor.get_or_insert(me), Vec3::zeros(), true);
        };
        self.anchor = None;
        let shift = formation_shift(estimate.position, &o.live_offsets(), &self.flyable);
        let mut keep_clear: Vec<Moving> = seen
            .obstacles
            .iter()
            .filter(|o| o.is_moving())
            .copied()
            .collect();
        if let Some(radius) = self.target_wake_m {
            keep_clear.push(wake_column(estimate.position, radius));
        }
        let goal = safe_goal(
            estimate.position + s.offset + shift,
            me,
            &self.flyable,
            &keep_clear,
            self.goal_clearance_m,
            self.horizon_s,
        );
        (goal, estimate.velocity, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timing::NoTimer;
    use swarmhunt_shared::domain::Slot;
    use swarmhunt_shared::scenario;

    fn fig21() -> Scenario {
        let mut cfg = scenario::load("fig21").expect("built-in");
        cfg.planner.kind = scenario::PlannerKind::LeaderFollower;
        cfg
    }

    fn still(position: Vec3) -> Track {
        Track {
            position,
            velocity: Vec3::zeros(),
        }
    }

    const TARGET: Vec3 = Vec3::new(0.0, 0.0, 8.0);

    /// Hunter `id` at `at`, the target in plain sight.
    fn seen(tick: u64, id: u32, at: Vec3) -> Perception {
        Perception {
            tick,
            hunter: id,
            own: still(at),
            attitude: Vec3::zeros(),
            thrust_n: 0.0,
            target: Some(still(TARGET)),
            drones: Vec::new(),
            obstacles: Vec::new(),
        }
    }

    /// Orders of `tick` with hunters `live` live, each at offset (2, 0, 0) (outside the target's
    /// wake column), and the target fix.
    fn orders(tick: u64, live: &[bool]) -> Orders {
        Orders {
            tick,
            epoch: 1,
            go: false,
            target: Some(still(TARGET)),
            slots: live
                .iter()
                .map(|&live| Slot {
                    live,
                    hold: true,
                    offset: Vec3::new(2.0, 0.0, 0.0),
                })
                .collect(),
        }
    }

    fn peer(id: u32, tick: u64, estimate: Option<Track>) -> PeerState {
        PeerState {
            id,
            tick,
            epoch: 1,
            track: still(Vec3::zeros()),
            next_waypoint: Vec3::zeros(),
            target_estimate: estimate,
        }
    }

    #[test]
    fn the_leader_knows_the_target_and_a_follower_does_not_look() {
        let cfg = fig21();
        let o = orders(0, &[true; 4]);
        let at = Vec3::new(4.0, -4.0, 3.0);
        let mut leader = LeaderFollower::new(&cfg, 0);
        let d = leader.step(&seen(1, 0, at), &[], Some(&o), &mut NoTimer);
        assert_eq!(d.target_estimate.map(|t| t.position), Some(TARGET));
        // The gate is not this method's: it goes for its vertex although told to hold.
        assert!(!d.holding);
        assert_eq!(d.next_waypoint, TARGET + Vec3::new(2.0, 0.0, 0.0));
        // A follower sees the target too, but with nobody sharing an estimate it keeps its
        // prior (where it started), and flies to its place around that.
        let mut follower = LeaderFollower::new(&cfg, 1);
        let d = follower.step(&seen(1, 1, at), &[], Some(&o), &mut NoTimer);
        assert_eq!(d.target_estimate.map(|t| t.position), Some(at));
    }

    #[test]
    fn a_follower_converges_on_what_the_hunters_before_it_share() {
        let cfg = fig21();
        let o = orders(0, &[true; 4]);
        let at = Vec3::new(-4.0, 4.0, 3.0);
        let mut follower = LeaderFollower::new(&cfg, 2);
        let shared = Some(still(TARGET));
        // Hunter 3 comes after it: what it says is not listened to.
        let liar = peer(3, 0, Some(still(Vec3::new(9.0, 9.0, 9.0))));
        let mut estimate = None;
        for k in 1..40 {
            let neighbours = [peer(0, k - 1, shared), liar];
            let d = follower.step(&seen(k, 2, at), &neighbours, Some(&o), &mut NoTimer);
            estimate = d.target_estimate;
        }
        let e = estimate.expect("an estimate");
        assert!((e.position - TARGET).norm() < 1e-6, "{:?}", e.position);
    }

    /// With hunter 0 gone from the orders, hunter 1 leads: it pins its estimate to the target.
    #[test]
    fn the_lowest_live_hunter_leads() {
        let cfg = fig21();
        let o = orders(0, &[false, true, true, true]);
        let mut next = LeaderFollower::new(&cfg, 1);
        let d = next.step(
            &seen(1, 1, Vec3::new(4.0, -4.0, 3.0)),
            &[],
            Some(&o),
            &mut NoTimer,
        );
        assert_eq!(d.target_estimate.map(|t| t.position), Some(TARGET));
    }

    /// A hunter without a place in the formation stays where it is.
    #[test]
    fn without_a_slot_it_holds_where_it_is() {
        let cfg = fig21();
        let at = Vec3::new(4.0, 4.0, 5.0);
        let mut h = LeaderFollower::new(&cfg, 0);
        let d = h.step(&seen(0, 0, at), &[], None, &mut NoTimer);
        assert!(d.holding);
        assert_eq!(d.next_waypoint, at);
    }
}

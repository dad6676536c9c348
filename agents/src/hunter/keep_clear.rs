//! What a hunter's goal and path keep clear of: obstacles (swept ahead when they move), the
//! target, drones nobody flies, and the other drones' downwash cylinders; and the dodge out of
//! the way of walking obstacles.

use swarmhunt_shared::clutter::{Moving, neighbour_wakes, safe_goal, wake_column};
use swarmhunt_shared::dodge::{Drone, Surroundings};
use swarmhunt_shared::geometry::{Vec3, clamp_norm};

use super::{Hunter, Sensed};
use crate::avoidance::Neighbour;
use crate::planner::PlanObstacle;
use crate::sensing::Estimate;

impl Hunter {
    /// `goal` made holdable from where the hunter is, `me`: see [`safe_goal`] and
    /// [`Self::goal_obstacles`].
    pub(super) fn holdable(
        &self,
        goal: Vec3,
        me: Vec3,
        obstacles: &[Moving],
        target: Option<Estimate>,
        flock: &[Neighbour],
    ) -> Vec3 {
        safe_goal(
            goal,
            me,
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
        let neighbours = flock.iter().filter(|n| n.consensus).map(|n| n.position);
        all.extend(neighbour_wakes(goal, neighbours, column, half_height));
        all
    }

    /// The velocity to dodge with instead of flying to `waypoint`, and the acceleration that
    /// gets there, if a walking obstacle is about to touch the hunter (see
    /// [`swarmhunt_shared::dodge`]).
    pub(super) fn dodge_walkers(
        &mut self,
        s: &Sensed,
        waypoint: Vec3,
        goal_velocity: Vec3,
    ) -> Option<(Vec3, Vec3)> {
        let d = self.dodge.as_ref()?;
        let me = s.me;
        let cap = goal_velocity.norm() + self.cruise_speed_mps;
        let meant = clamp_norm(
            goal_velocity + self.kpx.component_mul(&(waypoint - me.position)),
            cap,
        );
        let drones: Vec<Drone> = s
            .flock
            .iter()
            .map(|n| Drone {
                position: n.position,
                velocity: n.velocity,
            })
            .collect();
        let around = Surroundings {
            obstacles: &s.obstacles,
            drones: &drones,
            walls: true,
        };
        self.dodging = d.choose(me.position, me.velocity, meant, self.dodging, &around);
        self.dodging.map(|w| (w, d.accel(me.velocity, w)))
    }

    /// What the planner flies around. A moving obstacle is planned around where it is and
    /// where it will be over the horizon: copies along its path, spaced less than its inflated
    /// radius apart.
    pub(super) fn plan_obstacles(&self, s: &Sensed) -> Vec<PlanObstacle> {
        let mut plan_obstacles: Vec<PlanObstacle> = Vec::with_capacity(s.obstacles.len() * 3);
        for o in &s.obstacles {
            let copies = if o.is_moving() { 3 } else { 1 };
            for c in 0..copies {
                let t = self.horizon_s * c as f64 / 2.0;
                plan_obstacles.push(PlanObstacle::from(o.at(t)));
            }
        }
        // The target and uncontrolled drones are in the way too: a hunter bound for the far
        // side of the target must fly around it, not through it. They are planned around as
        // spheres of one body radius (the planner adds its own inflation).
        if let Some(t) = s.target {
            plan_obstacles.push(PlanObstacle::Sphere {
                center: t.position,
                radius: self.body_radius_m,
            });
        }
        for &u in &s.uncontrolled {
            plan_obstacles.push(PlanObstacle::Sphere {
                center: u,
                radius: self.body_radius_m,
            });
        }
        // Every other drone's downwash cylinder is in the way too (beyond the paper, whose
        // avoidance only reacts inside the cylinder): a path that passes under a drone spends
        // seconds in its wake. Planned as a vertical capsule that the inflation widens to the
        // cylinder's radius.
        if let Some((radius, half_height)) = self.wake {
            let wake_radius = (radius - self.planning_clearance_m).max(0.05);
            for n in &s.flock {
                plan_obstacles.push(PlanObstacle::Cylinder {
                    center: n.position - Vec3::new(0.0, 0.0, half_height),
                    radius: wake_radius,
                    height: 2.0 * half_height,
                });
            }
        }
        plan_obstacles
    }
}

/// Does the straight segment `a`–`b` keep `clearance` m from what every obstacle sweeps in the
/// next `horizon_s`?
pub(super) fn segment_clear(
    a: &Vec3,
    b: &Vec3,
    obstacles: &[Moving],
    clearance: f64,
    horizon_s: f64,
) -> bool {
    const SAMPLES: usize = 12;
    obstacles.iter().all(|o| {
        (0..=SAMPLES).all(|k| {
            let p = a + (b - a) * (k as f64 / SAMPLES as f64);
            o.swept_clearance(&p, horizon_s).0 >= clearance
        })
    })
}

//! The last plan, flown on while it still holds (`planner.replan = "when_needed"`).
//!
//! The paper plans afresh every control period. A plan's path stays good for many periods,
//! though: the goal creeps with the target and the obstacles move a few centimetres. A kept path
//! is flown on, its waypoint advanced along it, until the goal has moved `shift_m` from where
//! the path ends, the hunter has strayed `shift_m` off it, or what is left of it has got worse
//! against the obstacles as sensed now (the inflated shapes and the eq 7 sum the planner scores
//! with):
//! - a collision-free plan must stay clear of the obstacles inflated by `slack_m` less than the
//!   planner inflates them (a path the swarm laid along an inflated surface would otherwise be
//!   dropped by a centimetre of obstacle motion);
//! - a colliding plan (no way was found, often because the hunter starts inside a neighbour's
//!   inflated wake) must collide no more than when it was made: its eq 7 sum over what is left
//!   no larger than over the whole path then.

use swarmhunt_shared::geometry::Vec3;

use super::{Inflated, Plan, PlanObstacle, inflate_into, measure, point_at_arc_length};

/// A kept plan and the scratch space its checks use.
#[derive(Debug, Clone)]
pub struct KeptPlan {
    /// Obstacles are inflated by this (m), as the planner inflates them.
    inflate_m: f64,
    /// See the module (m).
    slack_m: f64,
    shift_m: f64,
    /// The waypoint lies this far along the path (m).
    lookahead_m: f64,
    /// The path still to fly; empty when nothing is kept.
    path: Vec<Vec3>,
    /// The goal the path was planned for.
    goal: Vec3,
    /// The segment of `path` the hunter was last nearest to: it never goes back.
    from: usize,
    tangent_rule: bool,
    /// The plan's eq 7 sum when it was made: 0 for a collision-free plan.
    planned_sum: f64,
    obs: Vec<Inflated>,
    rest: Vec<Vec3>,
}

impl KeptPlan {
    /// Nothing kept yet; see the module for `slack_m` and `shift_m` (m).
    pub fn new(inflate_m: f64, slack_m: f64, shift_m: f64, lookahead_m: f64) -> Self {
        Self {
            inflate_m,
            slack_m,
            shift_m,
            lookahead_m,
            path: Vec::new(),
            goal: Vec3::zeros(),
            from: 0,
            tangent_rule: false,
            planned_sum: 0.0,
            obs: Vec::new(),
            rest: Vec::new(),
        }
    }

    /// Keeps `plan`, made for `goal` among `obstacles`.
    pub fn keep(&mut self, plan: &Plan, goal: Vec3, obstacles: &[PlanObstacle]) {
        self.path.clear();
        if plan.path.len() < 2 {
            return;
        }
        self.planned_sum = if plan.violation == 0.0 {
            0.0
        } else {
            inflate_into(obstacles, self.inflate_m, &mut self.obs);
            measure(&plan.path, &self.obs).1
        };
        if self.planned_sum.is_finite() {
            self.path.extend_from_slice(&plan.path);
            self.goal = goal;
            self.from = 0;
            self.tangent_rule = plan.tangent_rule;
        }
    }

    /// Does the kept plan collide (eq 7's sum above 0 when it was made)?
    pub fn collides(&self) -> bool {
        self.planned_sum > 0.0
    }

    /// Forgets the kept plan.
    pub fn forget(&mut self) {
        self.path.clear();
    }

    /// Is a plan kept?
    pub fn is_kept(&self) -> bool {
        !self.path.is_empty()
    }

    /// The waypoint `lookahead_m` along the kept path from the point of it nearest to `me`, and
    /// whether the tangent rule made the path, if the plan still holds for a hunter at `me`
    /// bound for `goal` among `obstacles`; `None` (and the plan forgotten) if it must be made
    /// again.
    pub fn waypoint(
        &mut self,
        me: Vec3,
        goal: Vec3,
        obstacles: &[PlanObstacle],
    ) -> Option<(Vec3, bool)> {
        if !self.holds(me, goal, obstacles) {
            self.forget();
            return None;
        }
        let w = point_at_arc_length(&self.rest, self.lookahead_m);
        Some((w, self.tangent_rule))
    }

    /// Leaves in `rest` the path from the point nearest `me` on, if the plan holds.
    fn holds(&mut self, me: Vec3, goal: Vec3, obstacles: &[PlanObstacle]) -> bool {
        let shift_m = self.shift_m;
        if self.path.len() < 2 || !within((goal - self.goal).norm(), shift_m) {
            return false;
        }
        let Some((seg, near, gap)) = nearest(&self.path[self.from..], &me) else {
            return false;
        };
        if !within(gap, shift_m) {
            return false;
        }
        self.from += seg;
        self.rest.clear();
        self.rest.push(near);
        self.rest.extend_from_slice(&self.path[self.from + 1..]);
        let free = self.planned_sum == 0.0;
        let inflate = if free {
            self.inflate_m - self.slack_m
        } else {
            self.inflate_m
        };
        inflate_into(obstacles, inflate, &mut self.obs);
        let (_, sum) = measure(&self.rest, &self.obs);
        sum <= self.planned_sum
    }
}

/// `x <= limit`, false for NaN: a goal or a position gone bad replans.
fn within(x: f64, limit: f64) -> bool {
    x <= limit
}

/// The segment of the polyline `path` (≥ 2 points) nearest to `p`: its index, the nearest point
/// on it and the distance (m). `None` if nothing is finite.
fn nearest(path: &[Vec3], p: &Vec3) -> Option<(usize, Vec3, f64)> {
    let mut best: Option<(usize, Vec3, f64)> = None;
    for (i, w) in path.windows(2).enumerate() {
        let d = w[1] - w[0];
        let len2 = d.norm_squared();
        let t = if len2 > 0.0 {
            ((p - w[0]).dot(&d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = w[0] + d * t;
        let gap = (q - p).norm();
        if best.is_none_or(|b| gap < b.2) {
            best = Some((i, q, gap));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    const INFLATE: f64 = 0.6;

    /// A collision-free plan along the x axis from (0, 0, 5) to (10, 0, 5), in 1 m segments.
    fn straight() -> Plan {
        Plan {
            waypoint: Vec3::new(1.5, 0.0, 5.0),
            path: (0..=10).map(|k| Vec3::new(k as f64, 0.0, 5.0)).collect(),
            length: 10.0,
            violation: 0.0,
            cost: 10.0,
            tangent_rule: false,
            evaluations: 1,
        }
    }

    fn goal() -> Vec3 {
        Vec3::new(10.0, 0.0, 5.0)
    }

    /// Inflation 0.6 m, slack 0.1 m, shift 0.5 m, lookahead 1.5 m.
    fn fresh() -> KeptPlan {
        KeptPlan::new(INFLATE, 0.1, 0.5, 1.5)
    }

    fn kept() -> KeptPlan {
        let mut k = fresh();
        k.keep(&straight(), goal(), &[]);
        assert!(k.is_kept());
        k
    }

    fn pole(x: f64, y: f64) -> PlanObstacle {
        PlanObstacle::Cylinder {
            center: Vec3::new(x, y, 0.0),
            radius: 0.3,
            height: 10.0,
        }
    }

    #[test]
    fn a_kept_plan_advances_its_waypoint_along_the_path() {
        let mut k = kept();
        let clear = [pole(5.0, 3.0)];
        let me = Vec3::new(3.2, 0.1, 5.0);
        let (w, tangent) = k.waypoint(me, goal(), &clear).unwrap();
        assert!(!tangent);
        assert!((w - Vec3::new(4.7, 0.0, 5.0)).norm() < 1e-12, "{w:?}");
        // Further on, further along; a goal that crept a little keeps it.
        let me = Vec3::new(6.0, -0.2, 5.0);
        let crept = goal() + Vec3::new(0.0, 0.3, 0.0);
        let (w, _) = k.waypoint(me, crept, &clear).unwrap();
        assert!((w - Vec3::new(7.5, 0.0, 5.0)).norm() < 1e-12, "{w:?}");
        assert!(k.is_kept());
    }

    #[test]
    fn an_obstacle_across_the_rest_of_the_path_drops_it() {
        let mut k = kept();
        let me = Vec3::new(2.0, 0.0, 5.0);
        // Clear of the inflated pole (0.9 m) by 0.1 m, or 5 cm into it (within the 0.1 m
        // slack): kept.
        assert!(k.waypoint(me, goal(), &[pole(6.0, 1.0)]).is_some());
        assert!(k.waypoint(me, goal(), &[pole(6.0, 0.85)]).is_some());
        assert!(!k.collides());
        // The pole walks onto the path ahead, 0.15 m into its inflation: dropped, and it stays
        // dropped.
        let blocked = [pole(6.0, 0.75)];
        assert_eq!(k.waypoint(me, goal(), &blocked), None);
        assert!(!k.is_kept());
        assert_eq!(k.waypoint(me, goal(), &[]), None);
    }

    #[test]
    fn an_obstacle_behind_the_hunter_does_not_drop_it() {
        let mut k = kept();
        let me = Vec3::new(5.0, 0.0, 5.0);
        assert!(k.waypoint(me, goal(), &[pole(2.0, 0.0)]).is_some());
    }

    #[test]
    fn a_goal_that_moved_drops_it() {
        let mut k = kept();
        let me = Vec3::new(2.0, 0.0, 5.0);
        let moved = goal() + Vec3::new(0.0, 0.0, 0.6);
        assert_eq!(k.waypoint(me, moved, &[]), None);
        assert!(!k.is_kept());
    }

    #[test]
    fn a_hunter_pushed_off_the_path_drops_it() {
        let mut k = kept();
        let off = Vec3::new(4.0, 0.7, 5.0);
        assert_eq!(k.waypoint(off, goal(), &[]), None);
    }

    #[test]
    fn a_colliding_plan_is_kept_while_it_collides_no_more() {
        let mut k = kept();
        let colliding = Plan {
            violation: 0.01,
            ..straight()
        };
        let poles = [pole(5.0, 0.0)];
        k.keep(&colliding, goal(), &poles);
        assert!(k.is_kept() && k.collides());
        let me = Vec3::new(2.0, 0.0, 5.0);
        assert!(k.waypoint(me, goal(), &poles).is_some());
        // Past the pole, what is left collides less: still kept.
        assert!(
            k.waypoint(Vec3::new(6.0, 0.0, 5.0), goal(), &poles)
                .is_some()
        );
        // Two more poles across what is left: it collides more than when made.
        let more = [pole(5.0, 0.0), pole(7.5, 0.0), pole(9.0, 0.0)];
        assert_eq!(k.waypoint(Vec3::new(6.0, 0.0, 5.0), goal(), &more), None);
        assert!(!k.is_kept());
    }

    #[test]
    fn it_never_goes_back_along_a_path_that_folds() {
        // Out along y = 0 and back along y = 0.4: a hunter on the way back, nearer the first leg
        // than the second, keeps flying the second.
        let mut path: Vec<Vec3> = (0..=5).map(|k| Vec3::new(k as f64, 0.0, 5.0)).collect();
        path.extend((0..=5).rev().map(|k| Vec3::new(k as f64, 0.4, 5.0)));
        let end = *path.last().unwrap();
        let plan = Plan { path, ..straight() };
        let mut k = KeptPlan::new(INFLATE, 0.1, 0.5, 1.0);
        k.keep(&plan, end, &[]);
        let (w, _) = k.waypoint(Vec3::new(4.8, 0.3, 5.0), end, &[]).unwrap();
        assert!(w.y > 0.39, "{w:?}");
        let (w, _) = k.waypoint(Vec3::new(3.0, 0.1, 5.0), end, &[]).unwrap();
        assert!(w.y > 0.39 && w.x < 3.0, "{w:?}");
    }
}

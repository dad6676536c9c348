//! Standard PSO (paper §2.2, eqs 8–12, Fig. 8), the baseline PSO* is compared against: a step
//! planner.
//!
//! One optimisation chooses the next step. Each particle is a candidate next position p within
//! the maximum step V_rmax (`step_m`) of the agent's current position s; its cost is eq 11,
//! |p − s| + |goal − p| + Penalty (eq 12), lengths in 3D, and the inertia weight ramps linearly
//! from `inertia_start` to `inertia_end` (eq 10). The plan is s→p→goal with p the best particle;
//! [`Pso::plan_stepped`] repeats it from p until the goal is reached (the paper's whole
//! trajectory). Choices where the paper is open:
//! - Particles start in a 3D ball of radius `step_m` (eq 3's spherical draw: the 3D form of
//!   eqs 8–9) around s, at rest, and stay in it: after each update a particle is clamped to the
//!   request's box, then pulled back onto the ball along its ray from s. The goal is never
//!   clamped to the ball (eq 11's second term is the distance to the true goal).
//! - `step_m` defaults to the lookahead distance (cruise speed × lookahead time, what a hunter
//!   is asked to fly per plan); [`Pso::with_step_m`] sets it (the bench uses v_max·dt).
//! - Speed limit: |v| ≤ `step_m` per axis per iteration, the same rule as PSO*'s.
//! - Penalty: for every obstacle that a straight segment comes closer to than its inflated
//!   radius R, the shorter arc R·θ of its circle cut by the segment, θ = 2·acos(d/R) with d
//!   the segment's distance from the centre. Cylinders are cut in the horizontal plane (and only
//!   when the segment dips below their inflated top), spheres on the great circle through the
//!   segment. Using the segment's distance, not the line's, keeps the penalty growing as a
//!   particle sinks into an obstacle.
//! - As in PSO*, pbest and gbest compare by feasibility first (no penalty beats any penalty),
//!   then by eq 11's cost; `planner.ranking = "cost"` ranks by eq 11 alone.
//! - Straight-line shortcut (not in the paper; on by default, `planner.shortcut = false` or
//!   [`Pso::with_shortcut`] turns it off, as the reproduction does): a clear straight line is returned without running the
//!   swarm, and it stays a candidate after the swarm has run.
//! - With the goal within one step and the straight segment to it clear, the step is the goal
//!   (no optimisation): the last step of a stepped path.

use std::f64::consts::{PI, TAU};

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::scenario::PlannerCfg;

use super::{Base, Plan, PlanRequest, Planner, Score, clamp_box, clampf, point_at_arc_length};

/// The standard PSO planner; one per hunter, its buffers reused between calls.
#[derive(Debug, Clone)]
pub struct Pso {
    base: Base,
    /// Particle positions (m).
    pub(crate) pos: Vec<Vec3>,
    /// Particle velocities (m per iteration).
    pub(crate) vel: Vec<Vec3>,
    pbest: Vec<Vec3>,
    pbest_cost: Vec<Score>,
    /// V_rmax, the maximum step (m).
    step_m: f64,
    shortcut: bool,
}

/// A whole start→goal trajectory of [`Pso::plan_stepped`]: one optimisation per step.
#[derive(Debug, Clone, PartialEq)]
pub struct SteppedPath {
    /// The positions visited, from the start; the goal last if it was reached.
    pub path: Vec<Vec3>,
    /// Length of `path` (m).
    pub length: f64,
    /// Steps taken (`path.len() − 1`).
    pub steps: usize,
    /// Steps that ran the swarm (the others were the clear last step, or shortcuts).
    pub optimisations: usize,
    /// Cost-function calls over all steps.
    pub evaluations: u64,
    /// False if `max_steps` ran out (or the request was degenerate) before the goal.
    pub reached: bool,
}

/// The best particle so far: where it is and its score.
#[derive(Debug, Clone, Copy)]
struct Best {
    at: Vec3,
    score: Score,
}

impl Pso {
    /// `inflate_m` (m) is added to every obstacle's radius; `max_speed_mps` caps the cruise
    /// speed that sets the lookahead distance.
    pub fn new(cfg: &PlannerCfg, inflate_m: f64, max_speed_mps: f64) -> Self {
        let base = Base::new(cfg, inflate_m, max_speed_mps);
        let lookahead = if base.lookahead_m > 0.0 {
            base.lookahead_m
        } else {
            1.0
        };
        Self {
            base,
            pos: Vec::with_capacity(cfg.particles),
            vel: Vec::with_capacity(cfg.particles),
            pbest: Vec::with_capacity(cfg.particles),
            pbest_cost: Vec::with_capacity(cfg.particles),
            step_m: lookahead,
            shortcut: cfg.shortcut,
        }
    }

    /// The same planner with the maximum step V_rmax set to `step_m` (m; a non-finite or
    /// non-positive value keeps the current one).
    pub fn with_step_m(mut self, step_m: f64) -> Self {
        if step_m.is_finite() && step_m > 0.0 {
            self.step_m = step_m;
        }
        self
    }

    /// The same planner with the straight-line shortcut on or off.
    pub fn with_shortcut(mut self, on: bool) -> Self {
        self.shortcut = on;
        self
    }

    /// V_rmax (m): the radius of the ball the particles are drawn and kept in.
    pub fn step_m(&self) -> f64 {
        self.step_m
    }

    /// `p` clamped to the box, then pulled back onto the step ball around `s` (`s` is in the box,
    /// so the result stays in it).
    fn confine(&self, s: &Vec3, p: &Vec3, lo: &Vec3, hi: &Vec3) -> Vec3 {
        let p = clamp_box(p, lo, hi);
        let d = p - s;
        let n = d.norm();
        if n > self.step_m {
            s + d * (self.step_m / n)
        } else {
            p
        }
    }

    /// The whole trajectory the paper's standard PSO flies: [`Planner::plan`] from the start,
    /// a step to the best particle, and again from there until the goal is reached or
    /// `max_steps` steps are spent.
    pub fn plan_stepped(
        &mut self,
        req: &PlanRequest<'_>,
        rng: &mut ChaCha8Rng,
        max_steps: usize,
    ) -> SteppedPath {
        let mut out = SteppedPath {
            path: Vec::new(),
            length: 0.0,
            steps: 0,
            optimisations: 0,
            evaluations: 0,
            reached: false,
        };
        let (s, g, _) = match self.base.prepare(req) {
            Ok(v) => v,
            Err(plan) => {
                out.path = plan.path;
                out.reached = plan.waypoint == req.goal;
                return out;
            }
        };
        out.path.push(s);
        let mut pos = s;
        while out.steps < max_steps {
            let plan = self.plan(
                &PlanRequest {
                    start: pos,
                    goal: g,
                    ..*req
                },
                rng,
            );
            let Some(&next) = plan.path.get(1) else {
                break;
            };
            out.evaluations += plan.evaluations;
            if plan.evaluations > 1 {
                out.optimisations += 1;
            }
            out.length += (next - pos).norm();
            out.path.push(next);
            out.steps += 1;
            pos = next;
            if pos == g {
                out.reached = true;
                break;
            }
        }
        out
    }

    /// Eq 12 for one straight segment a–b (m of arc).
    fn penalty(&self, a: &Vec3, b: &Vec3) -> f64 {
        let mut sum = 0.0;
        for o in &self.base.obs {
            let d = if o.sphere {
                o.distance(a, b)
            } else {
                if a.z.min(b.z) >= o.top_z {
                    continue;
                }
                let flat = |p: &Vec3| Vec3::new(p.x, p.y, 0.0);
                let c = flat(&o.a);
                super::segment_segment_dist2(&flat(a), &flat(b), &c, &c).sqrt()
            };
            if d < o.radius {
                sum += o.radius * 2.0 * clampf(d / o.radius, 0.0, 1.0).acos();
            }
        }
        sum
    }

    /// Eq 11 for the path start→p→goal: its length, its penalty, and their sum as the cost.
    fn cost(&self, s: &Vec3, p: &Vec3, g: &Vec3) -> Score {
        let penalty = self.penalty(s, p) + self.penalty(p, g);
        let length = (p - s).norm() + (g - p).norm();
        Score {
            length,
            violation: penalty,
            cost: length + penalty,
        }
    }

    fn output(&self, s: Vec3, best: Best, g: Vec3, evaluations: u64) -> Plan {
        let path = vec![s, best.at, g];
        Plan {
            waypoint: point_at_arc_length(&path, self.base.lookahead_m),
            length: best.score.length,
            violation: best.score.violation,
            cost: best.score.cost,
            path,
            tangent_rule: false,
            evaluations,
        }
    }

    /// Eqs 8–9 in 3D: particles in a ball of the step radius around the start, at rest; each
    /// scored, the first pbest. Returns the best of them.
    fn seed_swarm(
        &mut self,
        s: &Vec3,
        g: &Vec3,
        (lo, hi): (&Vec3, &Vec3),
        rng: &mut ChaCha8Rng,
    ) -> Best {
        let sets = self.base.cfg.particles;
        let radius = self.step_m;
        self.pos.clear();
        self.vel.clear();
        self.pbest.clear();
        self.pbest_cost.clear();
        for _ in 0..sets {
            let rad = radius * rng.random::<f64>();
            let theta = PI * rng.random::<f64>();
            let phi = TAU * rng.random::<f64>();
            let dir = Vec3::new(
                phi.cos() * theta.sin(),
                phi.sin() * theta.sin(),
                theta.cos(),
            );
            self.pos.push(self.confine(s, &(s + dir * rad), lo, hi));
        }
        self.vel.resize(sets, Vec3::zeros());
        self.pbest.extend_from_slice(&self.pos);
        let mut gbest = Best {
            at: self.pos[0],
            score: Score::WORST,
        };
        for i in 0..sets {
            let c = self.cost(s, &self.pos[i], g);
            self.pbest_cost.push(c);
            if c.beats(&gbest.score, self.base.cfg.ranking) {
                gbest = Best {
                    at: self.pos[i],
                    score: c,
                };
            }
        }
        gbest
    }

    /// Eqs 4–5 with ω ramped by eq 10, the speed limited to the step per axis, positions kept
    /// in the step ball.
    fn iterate(
        &mut self,
        s: &Vec3,
        g: &Vec3,
        (lo, hi): (&Vec3, &Vec3),
        rng: &mut ChaCha8Rng,
        gbest: &mut Best,
    ) {
        let vmax = self.step_m;
        let iters = self.base.cfg.iterations;
        let (w0, w1) = (self.base.cfg.inertia_start, self.base.cfg.inertia_end);
        let (c1, c2) = (self.base.cfg.c1, self.base.cfg.c2);
        for t in 0..iters {
            let w = w0 - (w0 - w1) / iters as f64 * t as f64;
            for i in 0..self.base.cfg.particles {
                let r1 = rng.random::<f64>();
                let r2 = rng.random::<f64>();
                let p = self.pos[i];
                let v =
                    self.vel[i] * w + (self.pbest[i] - p) * (c1 * r1) + (gbest.at - p) * (c2 * r2);
                let v = Vec3::new(
                    clampf(v.x, -vmax, vmax),
                    clampf(v.y, -vmax, vmax),
                    clampf(v.z, -vmax, vmax),
                );
                let p = self.confine(s, &(p + v), lo, hi);
                self.vel[i] = v;
                self.pos[i] = p;
                let c = self.cost(s, &p, g);
                if c.beats(&self.pbest_cost[i], self.base.cfg.ranking) {
                    self.pbest_cost[i] = c;
                    self.pbest[i] = p;
                }
                if c.beats(&gbest.score, self.base.cfg.ranking) {
                    *gbest = Best { at: p, score: c };
                }
            }
        }
    }
}

impl Planner for Pso {
    fn plan(&mut self, req: &PlanRequest<'_>, rng: &mut ChaCha8Rng) -> Plan {
        let (lo, hi) = (req.bounds_min, req.bounds_max);
        let (s, g, dist) = match self.base.prepare(req) {
            Ok(v) => v,
            Err(plan) => return plan,
        };
        // The last step: the goal itself, when it is within reach and the way is clear.
        if dist <= self.step_m && self.penalty(&s, &g) == 0.0 {
            let path = vec![s, g];
            return Plan {
                waypoint: g,
                path,
                length: dist,
                violation: 0.0,
                cost: dist,
                tangent_rule: false,
                evaluations: 1,
            };
        }
        // The straight line, with its middle point one step (or the lookahead) along.
        let on_line = s + (g - s) * (self.base.lookahead_m.min(self.step_m).min(dist) / dist);
        let straight = Best {
            at: on_line,
            score: self.cost(&s, &on_line, &g),
        };
        let sets = self.base.cfg.particles;
        if (self.shortcut && straight.score.violation == 0.0) || sets == 0 {
            return self.output(s, straight, g, 1);
        }
        let mut gbest = self.seed_swarm(&s, &g, (&lo, &hi), rng);
        self.iterate(&s, &g, (&lo, &hi), rng, &mut gbest);
        // Every particle of the first swarm and of each iteration, and the straight line.
        let evaluations = 1 + (sets + sets * self.base.cfg.iterations) as u64;
        if self.shortcut && !gbest.score.beats(&straight.score, self.base.cfg.ranking) {
            return self.output(s, straight, g, evaluations);
        }
        self.output(s, gbest, g, evaluations)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{PlanObstacle, min_clearance};
    use super::*;
    use rand::SeedableRng;

    const INFLATE: f64 = 0.6;

    fn request(obstacles: &[PlanObstacle]) -> PlanRequest<'_> {
        PlanRequest {
            start: Vec3::new(-5.0, 0.0, 5.0),
            goal: Vec3::new(5.0, 0.0, 5.0),
            obstacles,
            bounds_min: Vec3::new(-10.0, -10.0, 0.0),
            bounds_max: Vec3::new(10.0, 10.0, 12.0),
        }
    }

    fn blocking() -> [PlanObstacle; 1] {
        [PlanObstacle::Cylinder {
            center: Vec3::zeros(),
            radius: 0.5,
            height: 10.0,
        }]
    }

    #[test]
    fn standard_pso_finds_a_collision_free_step() {
        let obs = blocking();
        let mut planner = Pso::new(&PlannerCfg::default(), INFLATE, 5.0);
        for seed in 0..20 {
            let plan = planner.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(seed));
            assert_eq!(plan.path.len(), 3);
            // The step is clear; the rest is eq 11's straight estimate, which may cross.
            assert!(
                min_clearance(&plan.path[..2], &obs, INFLATE) >= 0.0,
                "seed {seed}: {plan:?}"
            );
            assert!((plan.path[1] - plan.path[0]).norm() <= 1.5 + 1e-9);
            assert!((plan.waypoint - plan.path[0]).norm() <= 1.5 + 1e-9);
            assert!((plan.cost - plan.length - plan.violation).abs() < 1e-12);
        }
    }

    #[test]
    fn penalty_is_the_shorter_arc() {
        let obs = blocking();
        let mut planner = Pso::new(&PlannerCfg::default(), 0.5, 5.0);
        crate::planner::inflate_into(&obs, 0.5, &mut planner.base.obs);
        // Through the centre: half the circle, π·R.
        let p = planner.penalty(&Vec3::new(-3.0, 0.0, 5.0), &Vec3::new(3.0, 0.0, 5.0));
        assert!((p - PI).abs() < 1e-12);
        // At half the radius: θ = 2·acos(½) = 2π/3.
        let p = planner.penalty(&Vec3::new(-3.0, 0.5, 5.0), &Vec3::new(3.0, 0.5, 5.0));
        assert!((p - 2.0 * PI / 3.0).abs() < 1e-12);
        // Above the inflated top: no penalty.
        let p = planner.penalty(&Vec3::new(-3.0, 0.0, 10.6), &Vec3::new(3.0, 0.0, 10.6));
        assert_eq!(p, 0.0);
    }

    #[test]
    fn standard_pso_is_deterministic_and_respects_limits() {
        let obs = blocking();
        let mut req = request(&obs);
        req.bounds_min = Vec3::new(-6.0, -2.0, 4.5);
        req.bounds_max = Vec3::new(6.0, 2.0, 5.5);
        let mut a = Pso::new(&PlannerCfg::default(), INFLATE, 5.0);
        let mut b = Pso::new(&PlannerCfg::default(), INFLATE, 5.0);
        let pa = a.plan(&req, &mut ChaCha8Rng::seed_from_u64(9));
        let pb = b.plan(&req, &mut ChaCha8Rng::seed_from_u64(9));
        assert_eq!(pa, pb);
        let vmax = a.step_m();
        assert!(a.vel.iter().all(|v| v.amax() <= vmax));
        let inside =
            |p: &Vec3| (0..3).all(|k| p[k] >= req.bounds_min[k] && p[k] <= req.bounds_max[k]);
        assert!(a.pos.iter().all(inside) && pa.path.iter().all(inside));
    }

    /// The paper's standard PSO, stepped (Fig. 8): from (−5, 0) to (5, 0) around a cylinder on
    /// the line, no shortcut, steps of 0.5 m. It must arrive, never leave the step ball, and
    /// never cut the obstacle.
    #[test]
    fn stepped_standard_pso_reaches_the_goal_in_steps_no_longer_than_v_rmax() {
        let obs = blocking();
        let step = 0.5;
        for seed in 0..10 {
            let mut planner = Pso::new(&PlannerCfg::default(), INFLATE, 5.0)
                .with_step_m(step)
                .with_shortcut(false);
            let req = request(&obs);
            let out = planner.plan_stepped(&req, &mut ChaCha8Rng::seed_from_u64(seed), 2000);
            assert!(out.reached, "seed {seed}: {} steps", out.steps);
            assert_eq!(out.path.last(), Some(&req.goal));
            assert_eq!(out.steps + 1, out.path.len());
            // Straight is 10 m; at least 10 / 0.5 steps, most of them optimised.
            assert!(
                out.steps >= 20 && out.optimisations + 1 >= out.steps,
                "seed {seed}"
            );
            for w in out.path.windows(2) {
                assert!((w[1] - w[0]).norm() <= step + 1e-9, "seed {seed}: {w:?}");
            }
            let clearance = min_clearance(&out.path, &obs, INFLATE);
            assert!(clearance >= 0.0, "seed {seed}: clearance {clearance}");
            // It went round, not through: longer than the straight line, yet not absurdly.
            assert!(
                out.length > 10.0 && out.length < 14.0,
                "seed {seed}: {}",
                out.length
            );
        }
    }

    #[test]
    fn particles_stay_within_the_step_of_the_start_and_the_goal_is_not_clamped() {
        let obs = blocking();
        let req = PlanRequest {
            start: Vec3::new(-1.6, 0.0, 5.0),
            ..request(&obs)
        };
        let mut planner = Pso::new(&PlannerCfg::default(), INFLATE, 5.0)
            .with_step_m(0.4)
            .with_shortcut(false);
        let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(3));
        assert!(
            planner
                .pos
                .iter()
                .all(|p| (p - req.start).norm() <= 0.4 + 1e-9)
        );
        assert_eq!(plan.path, vec![req.start, plan.path[1], req.goal]);
        assert!((plan.path[1] - req.start).norm() <= 0.4 + 1e-9);
        // Eq 11 with the true goal: both legs, and the arc the second one cuts (it still
        // crosses the cylinder, 1.6 m ahead).
        let legs = (plan.path[1] - req.start).norm() + (req.goal - plan.path[1]).norm();
        assert!(plan.violation > 0.0 && plan.violation < PI * 1.1);
        assert!((plan.cost - legs - plan.violation).abs() < 1e-12);
        assert!(min_clearance(&plan.path[..2], &obs, INFLATE) >= 0.0);
    }

    /// The swarm of eqs 4–5 and 8–10 written out from the paper (3D draw, documented clamps),
    /// with nothing in the way so that eq 11's cost is the two legs: replayed from the same seed,
    /// it must give the planner's particles to the last bit of rounding.
    struct Replay {
        pos: Vec<Vec3>,
        vel: Vec<Vec3>,
        gbest: Vec3,
        gbest_cost: f64,
        /// How often the speed limit, the box and the step ball bound.
        bound: [usize; 3],
    }

    fn replay(cfg: &PlannerCfg, req: &PlanRequest<'_>, step: f64, seed: u64) -> Replay {
        let (s, g) = (req.start, req.goal);
        let (lo, hi) = (req.bounds_min, req.bounds_max);
        let bound = std::cell::Cell::new([0usize; 3]);
        let confine = |p: Vec3| {
            let boxed = Vec3::new(
                p.x.max(lo.x).min(hi.x),
                p.y.max(lo.y).min(hi.y),
                p.z.max(lo.z).min(hi.z),
            );
            let mut b = bound.get();
            b[1] += usize::from(boxed != p);
            let d = boxed - s;
            let out = if d.norm() > step {
                b[2] += 1;
                s + d.normalize() * step
            } else {
                boxed
            };
            bound.set(b);
            out
        };
        let cost = |p: &Vec3| (p - s).norm() + (g - p).norm();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = cfg.particles;
        let mut pos = Vec::new();
        for _ in 0..n {
            // R ∈ [0, V_rmax), θ ∈ [0, π), φ ∈ [0, 2π): eqs 8–9 on the sphere (eq 3's form).
            let rad = step * rng.random::<f64>();
            let theta = PI * rng.random::<f64>();
            let phi = 2.0 * PI * rng.random::<f64>();
            let dir = Vec3::new(
                phi.cos() * theta.sin(),
                phi.sin() * theta.sin(),
                theta.cos(),
            );
            pos.push(confine(s + dir * rad));
        }
        let mut vel = vec![Vec3::zeros(); n];
        let mut pbest = pos.clone();
        let mut pcost: Vec<f64> = pos.iter().map(cost).collect();
        let mut gbest = pos[0];
        let mut gbest_cost = f64::INFINITY;
        for i in 0..n {
            if pcost[i] < gbest_cost {
                (gbest, gbest_cost) = (pos[i], pcost[i]);
            }
        }
        let it = cfg.iterations as f64;
        for t in 0..cfg.iterations {
            // Eq 10.
            let w = cfg.inertia_start - (cfg.inertia_start - cfg.inertia_end) * t as f64 / it;
            for i in 0..n {
                let (r1, r2) = (rng.random::<f64>(), rng.random::<f64>());
                // Eq 4, limited to ±V_rmax per axis; eq 5, kept in the box and the step ball.
                let v = vel[i] * w
                    + (pbest[i] - pos[i]) * (cfg.c1 * r1)
                    + (gbest - pos[i]) * (cfg.c2 * r2);
                let limited = v.map(|c| c.clamp(-step, step));
                let mut b = bound.get();
                b[0] += usize::from(limited != v);
                bound.set(b);
                let v = limited;
                let p = confine(pos[i] + v);
                (vel[i], pos[i]) = (v, p);
                let c = cost(&p);
                if c < pcost[i] {
                    (pbest[i], pcost[i]) = (p, c);
                }
                if c < gbest_cost {
                    (gbest, gbest_cost) = (p, c);
                }
            }
        }
        Replay {
            pos,
            vel,
            gbest,
            gbest_cost,
            bound: bound.get(),
        }
    }

    fn near(a: &[Vec3], b: &[Vec3]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).norm() < 1e-9)
    }

    fn open_request() -> PlanRequest<'static> {
        PlanRequest {
            start: Vec3::new(0.0, 0.0, 5.0),
            goal: Vec3::new(10.0, 3.0, 5.2),
            obstacles: &[],
            // Tight in z, so the box clamp binds as well as the step ball.
            bounds_min: Vec3::new(-10.0, -10.0, 4.7),
            bounds_max: Vec3::new(10.0, 10.0, 5.3),
        }
    }

    #[test]
    fn eqs_4_5_8_to_10_replayed_from_the_paper() {
        // Strong pulls, so that particles overshoot: every limit binds on the way.
        let cfg = PlannerCfg {
            particles: 5,
            iterations: 6,
            c1: 2.0,
            c2: 2.5,
            ..PlannerCfg::default()
        };
        let req = open_request();
        let mut bound = [0; 3];
        for seed in 1..=6 {
            let mut planner = Pso::new(&cfg, INFLATE, 5.0)
                .with_step_m(1.0)
                .with_shortcut(false);
            let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(seed));
            let want = replay(&cfg, &req, 1.0, seed);
            assert!(near(&planner.pos, &want.pos), "seed {seed}: positions");
            assert!(near(&planner.vel, &want.vel), "seed {seed}: velocities");
            assert!(
                (plan.path[1] - want.gbest).norm() < 1e-9,
                "seed {seed}: gbest"
            );
            assert!((plan.cost - want.gbest_cost).abs() < 1e-9);
            assert_eq!(plan.path, vec![req.start, plan.path[1], req.goal]);
            assert_eq!(plan.evaluations, 1 + 5 + 5 * 6);
            for (b, w) in bound.iter_mut().zip(want.bound) {
                *b += w;
            }
            assert_eq!(plan.violation, 0.0);
            assert_eq!(
                plan.waypoint,
                point_at_arc_length(&plan.path, planner.base.lookahead_m)
            );
        }
        // The layout makes every limit bind: speed, box, step ball.
        assert!(bound.iter().all(|&n| n > 0), "{bound:?}");
        // The seeding alone (no iterations).
        let cfg = PlannerCfg {
            particles: 8,
            iterations: 0,
            ..PlannerCfg::default()
        };
        let mut planner = Pso::new(&cfg, INFLATE, 5.0)
            .with_step_m(1.0)
            .with_shortcut(false);
        let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(5));
        let want = replay(&cfg, &req, 1.0, 5);
        assert!(near(&planner.pos, &want.pos));
        assert!(planner.vel.iter().all(|v| *v == Vec3::zeros()));
        assert!((plan.path[1] - want.gbest).norm() < 1e-9);
        assert_eq!(plan.evaluations, 1 + 8);
    }

    #[test]
    fn the_step_setting() {
        let p = Pso::new(&PlannerCfg::default(), INFLATE, 5.0);
        assert_eq!(p.step_m(), 1.5);
        assert_eq!(p.clone().with_step_m(0.7).step_m(), 0.7);
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(p.clone().with_step_m(bad).step_m(), 1.5, "{bad}");
        }
        // Without a lookahead the step defaults to 1 m.
        let still = PlannerCfg {
            cruise_speed_mps: 0.0,
            ..PlannerCfg::default()
        };
        assert_eq!(Pso::new(&still, INFLATE, 5.0).step_m(), 1.0);
    }

    #[test]
    fn shortcut_last_step_and_empty_swarm() {
        let mut planner = Pso::new(&PlannerCfg::default(), INFLATE, 5.0).with_step_m(1.0);
        let req = open_request();
        let s = req.start;
        // Clear: the straight line, its middle point one step (1 m, under the 1.5 m lookahead)
        // along; the waypoint the lookahead along s → p → g.
        let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(1));
        let u = (req.goal - s).normalize();
        assert_eq!(plan.evaluations, 1);
        assert!((plan.path[1] - (s + u)).norm() < 1e-12, "{plan:?}");
        assert!((plan.waypoint - (s + u * 1.5)).norm() < 1e-12);
        let dist = (req.goal - s).norm();
        assert!((plan.length - dist).abs() < 1e-12 && (plan.cost - dist).abs() < 1e-12);
        // The goal within one step (exactly one, here) and clear: the goal itself.
        let near_goal = PlanRequest {
            goal: s + Vec3::new(0.6, 0.8, 0.0),
            ..req
        };
        let plan = planner.plan(&near_goal, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(plan.path, vec![s, near_goal.goal]);
        assert_eq!(plan.waypoint, near_goal.goal);
        assert_eq!((plan.length, plan.cost, plan.evaluations), (1.0, 1.0, 1));
        // No particles, no shortcut: still the straight line.
        let none = PlannerCfg {
            particles: 0,
            ..PlannerCfg::default()
        };
        let mut empty = Pso::new(&none, INFLATE, 5.0)
            .with_step_m(1.0)
            .with_shortcut(false);
        let plan = empty.plan(&req, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(plan.evaluations, 1);
        assert!((plan.path[1] - (s + u)).norm() < 1e-12);
    }

    #[test]
    fn with_the_shortcut_a_better_swarm_answer_replaces_a_blocked_line() {
        let obs = blocking();
        let req = request(&obs);
        let mut planner = Pso::new(&PlannerCfg::default(), INFLATE, 5.0);
        crate::planner::inflate_into(&obs, INFLATE, &mut planner.base.obs);
        let s = req.start;
        let on_line = s + Vec3::new(1.5, 0.0, 0.0);
        let straight = planner.cost(&s, &on_line, &req.goal);
        assert!(straight.violation > 0.0);
        for seed in 0..5 {
            let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(seed));
            assert!(plan.evaluations > 1);
            assert!(plan.path[1] != on_line, "seed {seed}");
            assert!(plan.cost < straight.cost, "seed {seed}");
            assert!(plan.violation < straight.violation, "seed {seed}");
        }
    }

    #[test]
    fn eq_11_cost_and_eq_12_penalty_by_hand() {
        let sphere = [PlanObstacle::Sphere {
            center: Vec3::new(0.0, 0.0, 5.0),
            radius: 1.0,
        }];
        let mut planner = Pso::new(&PlannerCfg::default(), 0.0, 5.0);
        crate::planner::inflate_into(&sphere, 0.0, &mut planner.base.obs);
        // A sphere is cut on the great circle: at d = ½ R the shorter arc is R·2π/3, in any plane.
        let p = planner.penalty(&Vec3::new(-3.0, 0.0, 5.5), &Vec3::new(3.0, 0.0, 5.5));
        assert!((p - 2.0 * PI / 3.0).abs() < 1e-12, "{p}");
        let p = planner.penalty(&Vec3::new(0.0, 0.5, 2.0), &Vec3::new(0.0, 0.5, 8.0));
        assert!((p - 2.0 * PI / 3.0).abs() < 1e-12, "{p}");
        assert_eq!(
            planner.penalty(&Vec3::new(-3.0, 0.0, 6.5), &Vec3::new(3.0, 0.0, 6.5)),
            0.0
        );
        // Eq 11 on s → p → g, both legs through the centre: √8 + √18 + π + π.
        let s = Vec3::new(-1.0, -1.0, 5.0);
        let q = Vec3::new(1.0, 1.0, 5.0);
        let g = Vec3::new(-1.0, 1.0, 5.0);
        let c = planner.cost(&s, &q, &Vec3::new(-2.0, -2.0, 5.0));
        assert!((c.length - 8.0f64.sqrt() - 18.0f64.sqrt()).abs() < 1e-12);
        assert!((c.violation - 2.0 * PI).abs() < 1e-12);
        assert!((c.cost - c.length - c.violation).abs() < 1e-12);
        // One leg through, one clear of it (s → q passes through, q → g at d = 1 = R).
        let c = planner.cost(&s, &q, &g);
        assert!((c.length - 8.0f64.sqrt() - 2.0).abs() < 1e-12);
        assert!((c.violation - PI).abs() < 1e-12);
        // A cylinder is cut in the plane, whatever the segment's climb, while below its top.
        let obs = blocking(); // r 0.5, 10 m high
        crate::planner::inflate_into(&obs, 0.5, &mut planner.base.obs);
        let p = planner.penalty(&Vec3::new(-3.0, 0.5, 2.0), &Vec3::new(3.0, 0.5, 12.0));
        assert!((p - 2.0 * PI / 3.0).abs() < 1e-12, "{p}");
        let p = planner.penalty(&Vec3::new(-3.0, 0.5, 10.5), &Vec3::new(3.0, 0.5, 12.0));
        assert_eq!(p, 0.0);
    }

    #[test]
    fn stepped_in_free_space_is_straight_steps() {
        let req = PlanRequest {
            start: Vec3::new(0.0, 0.0, 5.0),
            goal: Vec3::new(2.2, 0.0, 5.0),
            obstacles: &[],
            bounds_min: Vec3::new(-10.0, -10.0, 0.0),
            bounds_max: Vec3::new(10.0, 10.0, 12.0),
        };
        let mut planner = Pso::new(&PlannerCfg::default(), INFLATE, 5.0).with_step_m(0.5);
        let out = planner.plan_stepped(&req, &mut ChaCha8Rng::seed_from_u64(1), 100);
        // Four shortcut steps of 0.5 m, then the goal within a step.
        assert!(out.reached);
        assert_eq!(out.steps, 5);
        assert_eq!(out.path.len(), 6);
        assert_eq!(out.optimisations, 0);
        assert_eq!(out.evaluations, 5);
        assert!((out.length - 2.2).abs() < 1e-12);
        for (k, p) in out.path.iter().take(5).enumerate() {
            assert!((p.x - 0.5 * k as f64).abs() < 1e-12, "{k}: {p:?}");
        }
        // Out of steps: not reached, exactly `max_steps` taken.
        let out = planner.plan_stepped(&req, &mut ChaCha8Rng::seed_from_u64(1), 3);
        assert!(!out.reached);
        assert_eq!((out.steps, out.path.len()), (3, 4));
        // Degenerate requests: already there is reached, a non-finite start is not.
        let there = PlanRequest {
            goal: req.start,
            ..req
        };
        let out = planner.plan_stepped(&there, &mut ChaCha8Rng::seed_from_u64(1), 3);
        assert!(out.reached && out.steps == 0 && out.path == vec![req.start]);
        let lost = PlanRequest {
            start: Vec3::new(f64::NAN, 0.0, 0.0),
            ..req
        };
        let out = planner.plan_stepped(&lost, &mut ChaCha8Rng::seed_from_u64(1), 3);
        assert!(!out.reached && out.steps == 0);
        // With obstacles the steps are optimised and their evaluations summed.
        let obs = blocking();
        let mut planner = Pso::new(&PlannerCfg::default(), INFLATE, 5.0)
            .with_step_m(0.5)
            .with_shortcut(false);
        let out = planner.plan_stepped(&request(&obs), &mut ChaCha8Rng::seed_from_u64(2), 2);
        let per_swarm = 1 + 24 + 24 * 25;
        assert_eq!((out.optimisations, out.evaluations), (2, 2 * per_swarm));
    }

    #[test]
    fn built_by_kind() {
        let cfg = PlannerCfg {
            kind: swarmhunt_shared::scenario::PlannerKind::Pso,
            ..PlannerCfg::default()
        };
        let obs = blocking();
        let mut planner = super::super::build(&cfg, INFLATE, 5.0);
        let plan = planner.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(plan.path.len(), 3);
        let mut star = super::super::build(&PlannerCfg::default(), INFLATE, 5.0);
        let plan = star.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(1));
        assert!(plan.path.len() > 3);
    }
}

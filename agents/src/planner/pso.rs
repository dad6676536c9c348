//! Standard PSO (paper §2.2, eqs 8–12), the baseline PSO* is compared against.
//!
//! Each particle is one intermediate point p; its path is start→p→goal and its cost is eq 11,
//! |p − start| + |goal − p| + Penalty (eq 12), lengths in 3D. Choices where the paper is open:
//! - Particles start in a 3D ball (eq 3's spherical draw: the 3D form of eqs 8–9) around the
//!   start, of radius twice the lookahead distance: the paper's "maximum step size", taken as
//!   two ticks' worth of planned travel so the swarm can see around a nearby obstacle.
//! - Speed limit: |v| ≤ that radius per axis per iteration, the same rule as PSO*'s (the search
//!   radius per step); positions clamped to the request's box.
//! - Penalty: for every obstacle that a straight segment comes closer to than its inflated
//!   radius R, the shorter arc R·θ of its circle cut by the segment, θ = 2·acos(d/R) with d
//!   the segment's distance from the centre. Cylinders are cut in the horizontal plane (and only
//!   when the segment dips below their inflated top), spheres on the great circle through the
//!   segment. Using the segment's distance, not the line's, keeps the penalty growing as a
//!   particle sinks into an obstacle.
//! - As in PSO*, pbest and gbest compare by feasibility first (no penalty beats any penalty),
//!   then by eq 11's cost.
//! - As in PSO*, a straight line with no penalty is returned without running the swarm.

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
        Self {
            base: Base::new(cfg, inflate_m, max_speed_mps),
            pos: Vec::with_capacity(cfg.particles),
            vel: Vec::with_capacity(cfg.particles),
            pbest: Vec::with_capacity(cfg.particles),
            pbest_cost: Vec::with_capacity(cfg.particles),
        }
    }

    /// Radius of the ball the particles start in (m): the "maximum step size".
    fn step_radius_m(&self) -> f64 {
        2.0 * self.base.lookahead_m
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
        let radius = self.step_radius_m();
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
            self.pos.push(clamp_box(&(s + dir * rad), lo, hi));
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
            if c.better_than(&gbest.score) {
                gbest = Best {
                    at: self.pos[i],
                    score: c,
                };
            }
        }
        gbest
    }

    /// Eqs 4–5 with ω ramped by eq 10, the speed limited to the step radius per axis.
    fn iterate(
        &mut self,
        s: &Vec3,
        g: &Vec3,
        (lo, hi): (&Vec3, &Vec3),
        rng: &mut ChaCha8Rng,
        gbest: &mut Best,
    ) {
        let vmax = self.step_radius_m();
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
                let p = clamp_box(&(p + v), lo, hi);
                self.vel[i] = v;
                self.pos[i] = p;
                let c = self.cost(s, &p, g);
                if c.better_than(&self.pbest_cost[i]) {
                    self.pbest_cost[i] = c;
                    self.pbest[i] = p;
                }
                if c.better_than(&gbest.score) {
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

        // The straight line, with its middle point at the lookahead distance.
        let on_line = s + (g - s) * (self.base.lookahead_m.min(dist) / dist);
        let straight = Best {
            at: on_line,
            score: self.cost(&s, &on_line, &g),
        };
        let sets = self.base.cfg.particles;
        if straight.score.violation == 0.0 || sets == 0 {
            return self.output(s, straight, g, 1);
        }
        let mut gbest = self.seed_swarm(&s, &g, (&lo, &hi), rng);
        self.iterate(&s, &g, (&lo, &hi), rng, &mut gbest);
        // The straight line, then every particle of the first swarm and of each iteration.
        let evaluations = 1 + (sets + sets * self.base.cfg.iterations) as u64;
        if !gbest.score.better_than(&straight.score) {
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
    fn standard_pso_finds_a_collision_free_waypoint() {
        let obs = blocking();
        let mut planner = Pso::new(&PlannerCfg::default(), INFLATE, 5.0);
        for seed in 0..20 {
            let plan = planner.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(seed));
            assert_eq!(plan.violation, 0.0, "seed {seed}: {plan:?}");
            assert!(
                min_clearance(&plan.path, &obs, INFLATE) >= 0.0,
                "seed {seed}"
            );
            assert!(min_clearance(&[plan.waypoint, plan.waypoint], &obs, INFLATE) >= 0.0);
            assert_eq!(plan.path.len(), 3);
            assert!((plan.waypoint - plan.path[0]).norm() <= 1.5 + 1e-9);
            // Eq 11 sums the two legs and the (zero) penalty.
            assert!((plan.cost - plan.length).abs() < 1e-12);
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
        let vmax = a.step_radius_m();
        assert!(a.vel.iter().all(|v| v.amax() <= vmax));
        let inside =
            |p: &Vec3| (0..3).all(|k| p[k] >= req.bounds_min[k] && p[k] <= req.bounds_max[k]);
        assert!(a.pos.iter().all(inside) && pa.path.iter().all(inside));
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

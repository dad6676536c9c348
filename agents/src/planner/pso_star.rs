//! PSO*, the paper's revised PSO (§2.1, eqs 1–7), with the tangent-line rule of Fig. 5–6.
//!
//! A candidate path is a "particle set": one particle per intermediate waypoint of the straight
//! line start→goal (eq 1), seeded in a ball of radius r (eq 2) around it (eq 3). The trajectory
//! of a set is the centripetal Catmull–Rom spline through start, its particles and goal, cut
//! into `segments` line segments; its cost is J = L + β·C_vio (eqs 6–7). Sets move by eqs 4–5,
//! clamped to the position limits (the request's box) and to a per-axis speed limit.
//!
//! Choices where the paper is open:
//! - Speed limit: |v| ≤ r per axis per iteration. r is the radius of the search balls, so a
//!   particle can cross its own ball in one step but cannot jump across the map and overshoot.
//! - r1, r2 ∈ [0, 1) are drawn per axis of every particle update (the usual reading of eq 4).
//!   One scalar per particle lets a set collapse onto a plane more often: on the 5-cylinder
//!   bench the share of collision-free plans rose from 0.72 to 0.76 with per-axis draws.
//! - pbest and gbest compare by feasibility first (a collision-free path beats a colliding one),
//!   then by J (see `Score::better_than`); `planner.ranking = "cost"` ranks by J alone (eq 6).
//! - gbest is updated as soon as a set improves on it (asynchronous PSO): fewer iterations to
//!   converge, and just as deterministic.
//! - The straight line is scored first; if it violates nothing it is the global optimum of J
//!   (shortest possible L, C_vio = 0) and the swarm is not run (`planner.shortcut = false` runs
//!   it anyway). Either way it stays a candidate for the output but never attracts the swarm.

use std::f64::consts::{PI, TAU};

use nalgebra::Vector2;
use rand::{Rng, RngExt};
use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::scenario::PlannerCfg;

use super::lanes::Points;
use super::spline::Sampler;
use super::{
    Base, Matters, Plan, PlanRequest, Planner, Ranking, Score, Scratch, clamp_box, clampf, measure,
    measure_points, point_at_arc_length,
};

type V2 = Vector2<f64>;

/// Angle step (rad) of the polygon that replaces the arc of a tangent-rule detour: its vertices
/// stand off the circle by < 2 % of the radius.
const ARC_STEP_RAD: f64 = PI / 8.0;

/// What the limits test looks at: the worst excess over the speed and position limits seen in
/// any particle update (0 when the limits hold).
#[cfg(test)]
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct LimitTrace {
    pub(crate) max_speed_excess: f64,
    pub(crate) max_bounds_excess: f64,
    pub(crate) updates: u64,
}

/// The PSO* planner; one per hunter, its buffers reused between calls.
#[derive(Debug, Clone)]
pub struct PsoStar {
    base: Base,
    /// Particle positions (m), set-major: set i's particle k is at `i * n_inter + k`.
    pub(crate) pos: Vec<Vec3>,
    /// Particle velocities (m per iteration), same layout.
    pub(crate) vel: Vec<Vec3>,
    pbest: Vec<Vec3>,
    pbest_score: Vec<Score>,
    gbest: Vec<Vec3>,
    ctrl: Vec<Vec3>,
    /// The straight line's samples (the samples of a path being scored are in `points`).
    samples: Vec<Vec3>,
    best_samples: Vec<Vec3>,
    /// The spline's sample table, kept from plan to plan.
    sampler: Sampler,
    /// The samples of the path last scored, one array per axis.
    points: Points,
    /// Scratch space of the scoring.
    scratch: Scratch,
    /// Scratch: a set's random numbers for eqs 4–5, and their bytes.
    draws: Vec<f64>,
    draw_bytes: Vec<u8>,
    /// Per-axis particle speed limit of the last plan (m per iteration).
    pub(crate) speed_limit: f64,
    #[cfg(test)]
    pub(crate) trace: LimitTrace,
    /// Run the swarm as compiled for the build's CPU even where AVX2 would be taken.
    #[cfg(test)]
    pub(crate) portable_only: bool,
}

impl PsoStar {
    /// `inflate_m` (m) is added to every obstacle's radius; `max_speed_mps` caps the cruise
    /// speed that sets the lookahead distance.
    pub fn new(cfg: &PlannerCfg, inflate_m: f64, max_speed_mps: f64) -> Self {
        let n = cfg.n_inter;
        let sets = cfg.particles;
        let samples = cfg.segments.max(1) + 1;
        Self {
            base: Base::new(cfg, inflate_m, max_speed_mps),
            pos: Vec::with_capacity(sets * n),
            vel: Vec::with_capacity(sets * n),
            pbest: Vec::with_capacity(sets * n),
            pbest_score: Vec::with_capacity(sets),
            gbest: Vec::with_capacity(n),
            ctrl: Vec::with_capacity(n + 2),
            samples: Vec::with_capacity(samples),
            best_samples: Vec::with_capacity(samples),
            sampler: Sampler::default(),
            points: Points::default(),
            scratch: Scratch::default(),
            draws: Vec::new(),
            draw_bytes: Vec::new(),
            speed_limit: 0.0,
            #[cfg(test)]
            trace: LimitTrace::default(),
            #[cfg(test)]
            portable_only: false,
        }
    }

    /// Scores the trajectory through `self.ctrl`, leaving its samples in `self.points`.
    #[inline(always)]
    fn score_ctrl(&mut self, lo: &Vec3, hi: &Vec3) -> Score {
        match self.score_ctrl_within(lo, hi, Matters::Always) {
            Some(sc) => sc,
            None => unreachable!("measure_within gives up only against a bound"),
        }
    }

    /// [`PsoStar::score_ctrl`], or `None` once the trajectory certainly does not matter; see
    /// [`measure_within`].
    #[inline(always)]
    fn score_ctrl_within(&mut self, lo: &Vec3, hi: &Vec3, matters: Matters) -> Option<Score> {
        let segments = self.base.cfg.segments;
        self.sampler
            .sample_clamped(&self.ctrl, segments, (lo, hi), &mut self.points);
        self.measured(matters)
    }

    /// The trajectory of particle set `i` scored as [`PsoStar::score_ctrl_within`] scores the
    /// control points: start, the set's particles, goal (read where they are).
    #[inline(always)]
    fn score_set_within(
        &mut self,
        i: usize,
        (lo, hi): (&Vec3, &Vec3),
        matters: Matters,
    ) -> Option<Score> {
        let (segments, n) = (self.base.cfg.segments, self.base.cfg.n_inter);
        let (start, goal) = (self.ctrl[0], self.ctrl[n + 1]);
        self.sampler.sample_clamped_through(
            &start,
            &self.pos[i * n..(i + 1) * n],
            &goal,
            segments,
            (lo, hi),
            &mut self.points,
        );
        self.measured(matters)
    }

    /// The score of the samples in `points`, or `None` once they certainly do not matter.
    #[inline(always)]
    fn measured(&mut self, matters: Matters) -> Option<Score> {
        let (length, sum) =
            measure_points(&self.points, &self.base.obs, &mut self.scratch, matters)?;
        let violation = sum / self.points.len.saturating_sub(1).max(1) as f64;
        Some(Score {
            length,
            violation,
            cost: length + self.base.cfg.beta * violation,
        })
    }

    /// Scores particle set `i`.
    #[inline(always)]
    fn score_set(&mut self, i: usize, lo: &Vec3, hi: &Vec3) -> Score {
        match self.score_set_within(i, (lo, hi), Matters::Always) {
            Some(sc) => sc,
            None => unreachable!("measure_within gives up only against a bound"),
        }
    }

    /// Scores particle set `i` if its score can matter: `None` when it certainly beats neither
    /// its pbest nor gbest. Only under `Ranking::FeasibleFirst`, and only when gbest is no
    /// worse than pbest by the same rule (it never is, by construction; checked all the same):
    /// - pbest collision-free: only a collision-free path shorter than it can beat it (the cost
    ///   of a collision-free path is its length, β·0 adding 0);
    /// - pbest colliding: a collision-free path, or a cheaper one.
    #[inline(always)]
    fn score_set_if_it_matters(
        &mut self,
        i: usize,
        (lo, hi): (&Vec3, &Vec3),
        gbest: &Score,
    ) -> Option<Score> {
        let pbest = self.pbest_score[i];
        let beta = self.base.cfg.beta;
        let gbest_no_worse = match (gbest.violation == 0.0, pbest.violation == 0.0) {
            (true, false) => true,
            (false, true) => false,
            _ => gbest.cost <= pbest.cost,
        };
        let usable = self.base.cfg.ranking == Ranking::FeasibleFirst
            && pbest.cost.is_finite()
            && gbest_no_worse;
        let matters = match (usable, pbest.violation == 0.0) {
            (false, _) => Matters::Always,
            (true, true) => Matters::FreeAndShorter(pbest.cost),
            (true, false) if beta >= 0.0 && beta.is_finite() => Matters::FreeOrCheaper {
                cost: pbest.cost,
                beta,
            },
            (true, false) => Matters::Always,
        };
        self.score_set_within(i, (lo, hi), matters)
    }

    fn output(&self, best: Score, tangent_rule: bool, evaluations: u64) -> Plan {
        Plan {
            waypoint: point_at_arc_length(&self.best_samples, self.base.lookahead_m),
            path: self.best_samples.clone(),
            length: best.length,
            violation: best.violation,
            cost: best.cost,
            tangent_rule,
            evaluations,
        }
    }

    /// The tangent-line rule's test (Fig. 5): in the horizontal plane, the two tangents from the
    /// start to the circle of radius `r` around the first intermediate waypoint, each as long as
    /// the distance to that waypoint. Returns the nearest obstacle whose inflated cross-section
    /// at the start's altitude both of them cross: its centre and radius (m). Obstacles holding
    /// the start or the goal are skipped: no tangent leaves from inside, and a goal inside can
    /// not be reached around; avoidance handles the first, the swarm the second.
    fn tangent_blocker(&self, s: &Vec3, g: &Vec3, r: f64) -> Option<(V2, f64)> {
        let sh = V2::new(s.x, s.y);
        let gh = V2::new(g.x, g.y);
        let dh = (gh - sh).norm();
        let d1 = dh / (self.base.cfg.n_inter + 1) as f64;
        // A steep climb puts the start inside the circle: no tangents.
        if d1.is_nan() || d1 <= r {
            return None;
        }
        let u = (gh - sh) / dh;
        let alpha = (r / d1).asin();
        let ends = [sh + rotate(&u, alpha) * d1, sh + rotate(&u, -alpha) * d1];
        let mut best: Option<(f64, V2, f64)> = None;
        for o in &self.base.obs {
            let Some(rho) = o.cross_section(s.z) else {
                continue;
            };
            let c = V2::new(o.a.x, o.a.y);
            let dc = (c - sh).norm();
            if dc <= rho || (c - gh).norm() <= rho {
                continue;
            }
            if ends.iter().all(|e| point_segment_dist(&c, &sh, e) < rho) {
                let gap = dc - rho;
                if best.is_none_or(|b| gap < b.0) {
                    best = Some((gap, c, rho));
                }
            }
        }
        best.map(|(_, c, rho)| (c, rho))
    }

    /// The tangent-line move (Fig. 6): leave along the tangent of the blocker's inflated circle
    /// on the side nearer the goal direction (left on a tie), follow the circle, leave along the
    /// tangent to the goal. The arc is a circumscribed polygon, so every segment stays on or
    /// outside the circle. Altitude goes linearly from start to goal along the horizontal length.
    fn detour(&mut self, s: &Vec3, g: &Vec3, c: V2, rho: f64, lo: &Vec3, hi: &Vec3) -> Plan {
        let sh = V2::new(s.x, s.y);
        let gh = V2::new(g.x, g.y);
        let ds = (sh - c).norm();
        let dg = (gh - c).norm();
        let phi_s = (sh.y - c.y).atan2(sh.x - c.x);
        let phi_g = (gh.y - c.y).atan2(gh.x - c.x);
        let gam_s = clampf(rho / ds, -1.0, 1.0).acos();
        let gam_g = clampf(rho / dg, -1.0, 1.0).acos();
        let u = (c - sh) / ds;
        let half = clampf(rho / ds, -1.0, 1.0).asin();
        let goal_dir = (gh - sh).normalize();
        let left = rotate(&u, half).dot(&goal_dir) >= rotate(&u, -half).dot(&goal_dir) - 1e-12;
        // Left of the centre line ⇒ the obstacle on the right ⇒ clockwise around it.
        let (theta1, mut sweep, sign) = if left {
            let t1 = phi_s - gam_s;
            (t1, (t1 - (phi_g + gam_g)).rem_euclid(TAU), -1.0)
        } else {
            let t1 = phi_s + gam_s;
            (t1, ((phi_g - gam_g) - t1).rem_euclid(TAU), 1.0)
        };
        if sweep > TAU - 1e-9 {
            sweep = 0.0; // rounding of an empty arc
        }
        let m = ((sweep / ARC_STEP_RAD).ceil() as usize).max(1);
        let delta = sweep / m as f64;
        let ring = rho / (0.5 * delta).cos();

        let path = &mut self.best_samples;
        path.clear();
        path.push(Vec3::new(sh.x, sh.y, s.z));
        for j in 1..=m {
            let ang = theta1 + sign * (j as f64 - 0.5) * delta;
            path.push(Vec3::new(
                c.x + ring * ang.cos(),
                c.y + ring * ang.sin(),
                0.0,
            ));
        }
        path.push(*g);
        let total: f64 = path
            .windows(2)
            .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
            .sum();
        let mut run = 0.0;
        let last = path.len() - 1;
        for i in 1..last {
            run += (path[i].x - path[i - 1].x).hypot(path[i].y - path[i - 1].y);
            let f = if total > 0.0 { run / total } else { 0.0 };
            path[i].z = s.z + (g.z - s.z) * f;
        }
        for p in path.iter_mut() {
            *p = clamp_box(p, lo, hi);
        }
        let (length, sum) = measure(path, &self.base.obs);
        let violation = sum / last.max(1) as f64;
        let score = Score {
            length,
            violation,
            cost: length + self.base.cfg.beta * violation,
        };
        self.output(score, true, 1)
    }
}

/// The best trajectories of a search so far and what they cost to find.
struct Search {
    /// The best trajectory of all, the straight line included (its samples in `best_samples`).
    best: Score,
    /// The best particle set (its particles in `gbest`): the swarm's attractor.
    gbest: Score,
    /// Cost-function calls spent.
    evaluations: u64,
}

impl PsoStar {
    /// Eq 1: the intermediate waypoints, set as control points that make the straight line
    /// start→goal; scored, and kept as the best so far.
    fn straight_line(&mut self, s: &Vec3, g: &Vec3, lo: &Vec3, hi: &Vec3) -> Score {
        let n = self.base.cfg.n_inter;
        self.ctrl.clear();
        self.ctrl.push(*s);
        self.ctrl
            .extend((1..=n).map(|k| s + (g - s) * (k as f64 / (n + 1) as f64)));
        self.ctrl.push(*g);
        let best = self.score_ctrl(lo, hi);
        self.points.to_vec3s(&mut self.samples);
        self.best_samples.clone_from(&self.samples);
        best
    }

    /// Eq 3: each set's particles in balls of radius `r` around the waypoints, at rest; each
    /// set scored, the first pbest.
    #[inline(always)]
    fn seed_swarm(
        &mut self,
        r: f64,
        (lo, hi): (&Vec3, &Vec3),
        rng: &mut ChaCha8Rng,
        search: &mut Search,
    ) {
        let n = self.base.cfg.n_inter;
        let sets = self.base.cfg.particles;
        self.pos.clear();
        self.vel.clear();
        self.pbest.clear();
        self.pbest_score.clear();
        self.gbest.clear();
        self.gbest.extend_from_slice(&self.ctrl[1..=n]);
        for _ in 0..sets {
            for k in 1..=n {
                let rad = r * rng.random::<f64>();
                let theta = PI * rng.random::<f64>();
                let phi = TAU * rng.random::<f64>();
                let dir = Vec3::new(
                    phi.cos() * theta.sin(),
                    phi.sin() * theta.sin(),
                    theta.cos(),
                );
                self.pos
                    .push(clamp_box(&(self.ctrl[k] + dir * rad), lo, hi));
            }
        }
        self.vel.resize(sets * n, Vec3::zeros());
        self.pbest.extend_from_slice(&self.pos);
        for i in 0..sets {
            let sc = self.score_set(i, lo, hi);
            search.evaluations += 1;
            self.pbest_score.push(sc);
            self.offer(i, sc, search);
        }
    }

    /// Eqs 4–5 with the speed limit `vmax` and the position limits, for the configured number
    /// of iterations.
    #[inline(always)]
    fn iterate(
        &mut self,
        vmax: f64,
        (lo, hi): (&Vec3, &Vec3),
        rng: &mut ChaCha8Rng,
        search: &mut Search,
    ) {
        self.speed_limit = vmax;
        for _ in 0..self.base.cfg.iterations {
            for i in 0..self.base.cfg.particles {
                self.move_set(i, vmax, (lo, hi), rng);
                search.evaluations += 1;
                let Some(sc) = self.score_set_if_it_matters(i, (lo, hi), &search.gbest) else {
                    continue; // beats neither pbest nor gbest: nothing would change
                };
                if sc.beats(&self.pbest_score[i], self.base.cfg.ranking) {
                    self.pbest_score[i] = sc;
                    let n = self.base.cfg.n_inter;
                    let (from, to) = (i * n, (i + 1) * n);
                    self.pbest[from..to].copy_from_slice(&self.pos[from..to]);
                }
                self.offer(i, sc, search);
            }
        }
    }

    /// Eqs 4–5 for the particles of set `i`.
    #[inline(always)]
    fn move_set(&mut self, i: usize, vmax: f64, (lo, hi): (&Vec3, &Vec3), rng: &mut ChaCha8Rng) {
        let (w, c1, c2) = (self.base.cfg.inertia, self.base.cfg.c1, self.base.cfg.c2);
        let n = self.base.cfg.n_inter;
        // Per particle its r1 then its r2, x, y, z: the order they were drawn one by one.
        self.draws.resize(6 * n, 0.0);
        fill_unit(rng, &mut self.draw_bytes, &mut self.draws);
        let set = i * n..(i + 1) * n;
        let particles = self.pos[set.clone()]
            .iter_mut()
            .zip(&mut self.vel[set.clone()])
            .zip(&self.pbest[set.clone()])
            .zip(&self.gbest)
            .zip(self.draws.chunks_exact(6));
        for ((((pos, vel), pbest), gbest), r) in particles {
            let r1 = Vec3::new(r[0], r[1], r[2]);
            let r2 = Vec3::new(r[3], r[4], r[5]);
            let p = *pos;
            let v = *vel * w
                + (pbest - p).component_mul(&r1) * c1
                + (gbest - p).component_mul(&r2) * c2;
            let v = Vec3::new(
                clampf(v.x, -vmax, vmax),
                clampf(v.y, -vmax, vmax),
                clampf(v.z, -vmax, vmax),
            );
            *vel = v;
            *pos = clamp_box(&(p + v), lo, hi);
        }
        #[cfg(test)]
        for k in set {
            let (v, p) = (self.vel[k], self.pos[k]);
            self.trace_update(&v, &p, vmax, lo, hi);
        }
    }

    /// Set `i`, just scored `sc` (its samples in `points`), becomes gbest if it beats it, and
    /// then the best trajectory too if it beats that.
    #[inline(always)]
    fn offer(&mut self, i: usize, sc: Score, search: &mut Search) {
        let ranking = self.base.cfg.ranking;
        if sc.beats(&search.gbest, ranking) {
            search.gbest = sc;
            let n = self.base.cfg.n_inter;
            self.gbest.copy_from_slice(&self.pos[i * n..(i + 1) * n]);
            if sc.beats(&search.best, ranking) {
                search.best = sc;
                self.points.to_vec3s(&mut self.best_samples);
            }
        }
    }
}

impl PsoStar {
    /// Eqs 3–5: the swarm seeded in balls of radius `r`, then run with `r` as its speed limit.
    /// Compiled twice: for the CPU the build targets, and for AVX2, taken where the CPU has it
    /// (the four lanes of `lanes.rs` are then one instruction each, not two). The same
    /// operations either way (AVX2 adds no fused multiply-add, and Rust would not contract
    /// one), so the same plans bit for bit; `the_avx2_build_plans_the_portable_bits` checks it.
    ///
    /// Dispatched by hand, not with the `multiversion` crate: its macro hides the versions, and
    /// the test needs to run both.
    fn swarm(&mut self, r: f64, bounds: (&Vec3, &Vec3), rng: &mut ChaCha8Rng, search: &mut Search) {
        #[cfg(target_arch = "x86_64")]
        if !self.portable_only() && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: `swarm_avx2` needs AVX2, and the CPU has it (detected just above).
            #[allow(unsafe_code)]
            unsafe {
                self.swarm_avx2(r, bounds, rng, search);
            }
            return;
        }
        self.swarm_portable(r, bounds, rng, search);
    }

    /// [`PsoStar::swarm_portable`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn swarm_avx2(
        &mut self,
        r: f64,
        bounds: (&Vec3, &Vec3),
        rng: &mut ChaCha8Rng,
        search: &mut Search,
    ) {
        self.swarm_portable(r, bounds, rng, search);
    }

    /// Inlined whole into each caller, so that each compiles all of it for its CPU.
    #[inline(always)]
    fn swarm_portable(
        &mut self,
        r: f64,
        bounds: (&Vec3, &Vec3),
        rng: &mut ChaCha8Rng,
        search: &mut Search,
    ) {
        self.seed_swarm(r, bounds, rng, search);
        // The speed limit is the search radius.
        self.iterate(r, bounds, rng, search);
    }

    #[cfg(not(test))]
    fn portable_only(&self) -> bool {
        false
    }

    #[cfg(test)]
    fn portable_only(&self) -> bool {
        self.portable_only
    }
}

impl Planner for PsoStar {
    fn plan(&mut self, req: &PlanRequest<'_>, rng: &mut ChaCha8Rng) -> Plan {
        let (lo, hi) = (req.bounds_min, req.bounds_max);
        let (s, g, dist) = match self.base.prepare(req) {
            Ok(v) => v,
            Err(plan) => return plan,
        };
        let n = self.base.cfg.n_inter;
        let r = dist / (2.0 * (n + 1) as f64); // eq 2

        if self.base.cfg.tangent_rule
            && n > 0
            && let Some((c, rho)) = self.tangent_blocker(&s, &g, r)
        {
            return self.detour(&s, &g, c, rho, &lo, &hi);
        }

        let best = self.straight_line(&s, &g, &lo, &hi);
        if (self.base.cfg.shortcut && best.violation == 0.0)
            || n == 0
            || self.base.cfg.particles == 0
        {
            return self.output(best, false, 1);
        }
        let mut search = Search {
            best,
            gbest: Score::WORST,
            evaluations: 1,
        };
        self.swarm(r, (&lo, &hi), rng, &mut search);
        self.output(search.best, false, search.evaluations)
    }
}

#[cfg(test)]
impl PsoStar {
    fn trace_update(&mut self, v: &Vec3, p: &Vec3, vmax: f64, lo: &Vec3, hi: &Vec3) {
        let t = &mut self.trace;
        t.updates += 1;
        t.max_speed_excess = t.max_speed_excess.max(v.amax() - vmax);
        let out = (lo - p).sup(&(p - hi)).max();
        t.max_bounds_excess = t.max_bounds_excess.max(out);
    }
}

/// `out.len()` draws of `rng.random::<f64>()`, bit for bit, and the RNG left as those draws
/// leave it, at a fraction of the cost: the words come in one `fill_bytes` (the same 32-bit
/// words in the same order: `next_u64` takes two words low one first, as `fill_bytes` lays
/// them out, and neither skips a word at a refill), and each 64 bits become a number in [0, 1)
/// as `rand`'s `StandardUniform` makes an `f64`: the top 53 bits times 2⁻⁵³.
/// `fill_unit_is_random_f64` checks both.
#[inline(always)]
fn fill_unit(rng: &mut ChaCha8Rng, bytes: &mut Vec<u8>, out: &mut [f64]) {
    const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
    bytes.resize(8 * out.len(), 0);
    rng.fill_bytes(bytes);
    for (o, b) in out.iter_mut().zip(bytes.chunks_exact(8)) {
        let mut word = [0u8; 8];
        word.copy_from_slice(b);
        *o = SCALE * (u64::from_le_bytes(word) >> 11) as f64;
    }
}

/// `v` turned by `angle` rad counter-clockwise.
fn rotate(v: &V2, angle: f64) -> V2 {
    let (s, c) = angle.sin_cos();
    V2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// Distance from `p` to the segment a–b in the plane.
fn point_segment_dist(p: &V2, a: &V2, b: &V2) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        clampf((p - a).dot(&ab) / len2, 0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).norm()
}

#[cfg(test)]
mod tests {
    use super::super::spline::sample_centripetal;
    use super::super::{PlanObstacle, min_clearance};
    use super::*;
    use rand::SeedableRng;

    const INFLATE: f64 = 0.6;

    fn cylinder(x: f64, y: f64, r: f64) -> PlanObstacle {
        PlanObstacle::Cylinder {
            center: Vec3::new(x, y, 0.0),
            radius: r,
            height: 10.0,
        }
    }

    fn request(obstacles: &[PlanObstacle]) -> PlanRequest<'_> {
        PlanRequest {
            start: Vec3::new(-5.0, 0.0, 5.0),
            goal: Vec3::new(5.0, 0.0, 5.0),
            obstacles,
            bounds_min: Vec3::new(-10.0, -10.0, 0.0),
            bounds_max: Vec3::new(10.0, 10.0, 12.0),
        }
    }

    /// Shortest horizontal path from (−h, 0) to (h, 0) around a circle of radius `rr` at the
    /// origin: two tangents and the arc between them.
    fn shortest_detour(h: f64, rr: f64) -> f64 {
        2.0 * (h * h - rr * rr).sqrt() + 2.0 * rr * (rr / h).asin()
    }

    #[test]
    fn detours_around_a_blocking_cylinder() {
        let obs = [cylinder(0.0, 0.0, 0.5)];
        let best = shortest_detour(5.0, 0.5 + INFLATE);
        let mut planner = PsoStar::new(&PlannerCfg::default(), INFLATE, 5.0);
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let plan = planner.plan(&request(&obs), &mut rng);
            assert!(!plan.tangent_rule, "seed {seed}");
            let clearance = min_clearance(&plan.path, &obs, INFLATE);
            assert!(clearance >= 0.0, "seed {seed}: clearance {clearance}");
            assert_eq!(plan.violation, 0.0, "seed {seed}");
            assert!(
                plan.length <= 1.15 * best,
                "seed {seed}: {} vs {best}",
                plan.length
            );
            assert_eq!(plan.path.first(), Some(&request(&obs).start));
            assert_eq!(plan.path.last(), Some(&request(&obs).goal));
            // The waypoint is the lookahead (1.5 m) along the path, off the straight line.
            let along = (plan.waypoint - plan.path[0]).norm();
            assert!(along > 1.3 && along <= 1.5 + 1e-9, "seed {seed}: {along}");
            assert!(plan.evaluations > 1);
        }
    }

    #[test]
    fn straight_line_when_the_way_is_clear() {
        let obs = [cylinder(0.0, 4.0, 0.5)];
        let mut planner = PsoStar::new(&PlannerCfg::default(), INFLATE, 5.0);
        let plan = planner.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(plan.evaluations, 1);
        assert!((plan.length - 10.0).abs() < 1e-9);
        assert!((plan.waypoint - Vec3::new(-3.5, 0.0, 5.0)).norm() < 1e-9);
    }

    #[test]
    fn tangent_rule_triggers_when_both_tangents_are_blocked() {
        // A wide cylinder close ahead: the inflated circle (r 1.8 m at (−2, 0)) covers both
        // tangents towards the first waypoint's circle.
        let obs = [cylinder(-2.0, 0.0, 1.2)];
        // The geometry below is laid out for two intermediate waypoints (the first at a third
        // of the way); the rule itself does not depend on the count.
        let two = PlannerCfg {
            n_inter: 2,
            ..PlannerCfg::default()
        };
        let mut planner = PsoStar::new(&two, INFLATE, 5.0);
        let plan = planner.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(3));
        assert!(plan.tangent_rule);
        assert_eq!(plan.violation, 0.0);
        assert!(min_clearance(&plan.path, &obs, INFLATE) >= -1e-9);
        // Symmetric case: the tie goes left (+y); the waypoint leaves the centre line.
        assert!(plan.waypoint.y > 0.5, "{:?}", plan.waypoint);
        assert!((plan.waypoint.z - 5.0).abs() < 1e-9);
        assert_eq!(plan.path.last(), Some(&request(&obs).goal));

        // Goal a little to the right: the detour goes right.
        let mut req = request(&obs);
        req.goal = Vec3::new(5.0, -1.0, 7.0);
        let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(3));
        assert!(plan.tangent_rule && plan.waypoint.y < -0.5, "{plan:?}");
        assert!(min_clearance(&plan.path, &obs, INFLATE) >= -1e-9);
        // Altitude rises towards the goal's.
        assert!(plan.waypoint.z > 5.0 && plan.waypoint.z < 7.0);
    }

    #[test]
    fn tangent_rule_idle_when_clear_or_off_to_the_side() {
        let mut planner = PsoStar::new(&PlannerCfg::default(), INFLATE, 5.0);
        let plan = planner.plan(&request(&[]), &mut ChaCha8Rng::seed_from_u64(3));
        assert!(!plan.tangent_rule);
        for obs in [
            [cylinder(-2.0, 3.0, 1.0)], // off to the side
            [cylinder(0.0, 0.0, 0.5)],  // narrow: only the straight line is blocked
            [PlanObstacle::Cylinder {
                center: Vec3::new(-2.0, 0.0, 0.0),
                radius: 1.0,
                height: 3.0, // low: flown over at 5 m
            }],
        ] {
            let plan = planner.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(3));
            assert!(!plan.tangent_rule, "{obs:?}");
        }
        // Switched off by the config.
        let cfg = PlannerCfg {
            tangent_rule: false,
            ..PlannerCfg::default()
        };
        let mut planner = PsoStar::new(&cfg, INFLATE, 5.0);
        let plan = planner.plan(
            &request(&[cylinder(-2.0, 0.0, 1.0)]),
            &mut ChaCha8Rng::seed_from_u64(3),
        );
        assert!(!plan.tangent_rule);
    }

    #[test]
    fn sphere_blocks_through_its_cross_section() {
        let obs = [PlanObstacle::Sphere {
            center: Vec3::new(-2.0, 0.0, 5.5),
            radius: 1.1,
        }];
        let mut planner = PsoStar::new(&PlannerCfg::default(), INFLATE, 5.0);
        let plan = planner.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(3));
        assert!(plan.tangent_rule);
    }

    #[test]
    fn particles_respect_position_and_speed_limits() {
        // A tight box: the detour has to press against the walls.
        let obs = [cylinder(0.0, 0.0, 0.5)];
        let mut req = request(&obs);
        req.bounds_min = Vec3::new(-6.0, -1.5, 4.8);
        req.bounds_max = Vec3::new(6.0, 1.5, 5.2);
        let mut planner = PsoStar::new(&PlannerCfg::default(), INFLATE, 5.0);
        for seed in 0..5 {
            planner.trace = LimitTrace::default();
            let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(seed));
            let t = planner.trace;
            assert!(t.updates > 0);
            assert!(t.max_speed_excess <= 0.0, "{t:?}");
            assert!(t.max_bounds_excess <= 0.0, "{t:?}");
            let vmax = planner.speed_limit;
            // Eq 2's radius for the 10 m request: the speed limit is one radius per iteration.
            let n_inter = PlannerCfg::default().n_inter as f64;
            assert!((vmax - 10.0 / (2.0 * (1.0 + n_inter))).abs() < 1e-12);
            assert!(planner.vel.iter().all(|v| v.amax() <= vmax));
            let inside =
                |p: &Vec3| (0..3).all(|a| p[a] >= req.bounds_min[a] && p[a] <= req.bounds_max[a]);
            assert!(planner.pos.iter().all(inside));
            assert!(plan.path.iter().all(inside));
            assert!(inside(&plan.waypoint));
        }
    }

    #[test]
    fn same_seed_same_plan() {
        let obs = [cylinder(0.0, 0.0, 0.5), cylinder(2.0, 1.5, 0.4)];
        let mut a = PsoStar::new(&PlannerCfg::default(), INFLATE, 5.0);
        let mut b = PsoStar::new(&PlannerCfg::default(), INFLATE, 5.0);
        let pa = a.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(42));
        // A used planner gives the same answer as a fresh one.
        let _ = b.plan(&request(&[]), &mut ChaCha8Rng::seed_from_u64(7));
        let pb = b.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(42));
        assert_eq!(pa, pb);
        let pc = b.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(43));
        assert_ne!(pa.path, pc.path);
    }

    #[test]
    fn start_inside_an_inflated_obstacle_still_plans() {
        let obs = [cylinder(-4.5, 0.2, 0.5)];
        let mut planner = PsoStar::new(&PlannerCfg::default(), INFLATE, 5.0);
        let plan = planner.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(5));
        assert!(plan.waypoint.iter().all(|c| c.is_finite()));
        assert!(plan.path.len() > 2);
        assert!(plan.violation > 0.0);
    }

    #[test]
    fn eqs_1_6_7_straight_line_by_hand() {
        // Four waypoints at k/5 of the line (eq 1); the spline through collinear, evenly spaced
        // points is the line itself, cut into 25 segments of 0.4 m.
        let cfg = PlannerCfg {
            n_inter: 4,
            segments: 25,
            ..PlannerCfg::default()
        };
        let ball = |x: f64, y: f64| PlanObstacle::Sphere {
            center: Vec3::new(x, y, 5.0),
            radius: 0.1,
        };
        // Inflated to r_k = 0.2: the first two hold a segment's midpoint (d = 0, term 1) and no
        // neighbour reaches them (d = 0.2 = r_k, term 0); the third is 0.1 off the line
        // (term 1 − 0.1/0.2 = ½). Σ = 2.5 over 25 segments: C_vio = 0.1 (eq 7's mean).
        let obs = [ball(5.0, 0.0), ball(2.2, 0.0), ball(7.0, 0.1)];
        let mut planner = PsoStar::new(&cfg, 0.1, 5.0);
        crate::planner::inflate_into(&obs, 0.1, &mut planner.base.obs);
        let (s, g) = (Vec3::new(0.0, 0.0, 5.0), Vec3::new(10.0, 0.0, 5.0));
        let (lo, hi) = (Vec3::new(-20.0, -20.0, 0.0), Vec3::new(20.0, 20.0, 20.0));
        let score = planner.straight_line(&s, &g, &lo, &hi);
        let want_ctrl: Vec<Vec3> = (0..=5)
            .map(|k| Vec3::new(2.0 * k as f64, 0.0, 5.0))
            .collect();
        assert!(
            planner
                .ctrl
                .iter()
                .zip(&want_ctrl)
                .all(|(a, b)| (a - b).norm() < 1e-12)
                && planner.ctrl.len() == 6,
            "{:?}",
            planner.ctrl
        );
        assert_eq!(planner.samples.len(), 26);
        for (k, p) in planner.samples.iter().enumerate() {
            assert!(
                (p - Vec3::new(0.4 * k as f64, 0.0, 5.0)).norm() < 1e-9,
                "{k}: {p:?}"
            );
        }
        assert!((score.length - 10.0).abs() < 1e-9);
        assert!((score.violation - 0.1).abs() < 1e-9, "{score:?}");
        // Eq 6 with β = 60.
        assert!((score.cost - 16.0).abs() < 1e-9, "{score:?}");
        assert_eq!(planner.best_samples, planner.samples);
        // The whole plan keeps the line as its best candidate until the swarm beats it.
        let plan = planner.plan(
            &PlanRequest {
                start: s,
                goal: g,
                obstacles: &obs,
                bounds_min: lo,
                bounds_max: hi,
            },
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert!(plan.cost < 16.0 && plan.evaluations > 1, "{plan:?}");
    }

    /// PSO* written out from the paper (eqs 1–5 with the documented per-axis r1, r2, limits
    /// and asynchronous gbest), scored with the same spline and eq 7 helpers: replayed from the
    /// same seed, it must give the planner's swarm and plan.
    struct Replay {
        pos: Vec<Vec3>,
        vel: Vec<Vec3>,
        gbest: Vec<Vec3>,
        best_samples: Vec<Vec3>,
        best: Score,
        /// How often the speed limit and the box bound.
        bound: [usize; 2],
    }

    fn replay(cfg: &PlannerCfg, req: &PlanRequest<'_>, seed: u64) -> Replay {
        let (s, g) = (req.start, req.goal);
        let (lo, hi) = (req.bounds_min, req.bounds_max);
        let mut obs = Vec::new();
        crate::planner::inflate_into(req.obstacles, INFLATE, &mut obs);
        let n = cfg.n_inter;
        let score = |ctrl: &[Vec3]| {
            let mut samples = Vec::new();
            sample_centripetal(ctrl, cfg.segments, &mut samples);
            let samples: Vec<Vec3> = samples.iter().map(|p| clamp_box(p, &lo, &hi)).collect();
            let (length, sum) = measure(&samples, &obs);
            let violation = sum / (samples.len() - 1) as f64;
            let sc = Score {
                length,
                violation,
                cost: length + cfg.beta * violation,
            };
            (sc, samples)
        };
        let (mut speeds, mut boxes) = (0, 0);
        let mut boxed = |p: Vec3| {
            let q = clamp_box(&p, &lo, &hi);
            boxes += usize::from(q != p);
            q
        };
        let wp: Vec<Vec3> = (1..=n)
            .map(|k| s + (g - s) * (k as f64 / (n + 1) as f64))
            .collect();
        let ctrl_of = |set: &[Vec3]| {
            let mut c = vec![s];
            c.extend_from_slice(set);
            c.push(g);
            c
        };
        let (mut best, mut best_samples) = score(&ctrl_of(&wp));
        assert!(best.violation > 0.0, "the layout must block the line");
        let r = (g - s).norm() / (2.0 * (1 + n) as f64); // eq 2
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut pos = Vec::new();
        for _ in 0..cfg.particles {
            for c in &wp {
                // Eq 3: V_rad ∈ [0, r), θ ∈ [0, π), φ ∈ [0, 2π).
                let rad = r * rng.random::<f64>();
                let theta = PI * rng.random::<f64>();
                let phi = 2.0 * PI * rng.random::<f64>();
                let dir = Vec3::new(
                    phi.cos() * theta.sin(),
                    phi.sin() * theta.sin(),
                    theta.cos(),
                );
                pos.push(boxed(c + dir * rad));
            }
        }
        let mut vel = vec![Vec3::zeros(); pos.len()];
        let mut pbest = pos.clone();
        let mut pbest_score = Vec::new();
        let mut gbest = wp.clone();
        let mut gbest_score = Score::WORST;
        let set = |v: &[Vec3], i: usize| v[i * n..(i + 1) * n].to_vec();
        let mut offer = |sc: Score,
                         particles: Vec<Vec3>,
                         samples: Vec<Vec3>,
                         gbest: &mut Vec<Vec3>,
                         gbest_score: &mut Score| {
            if sc.better_than(gbest_score) {
                (*gbest, *gbest_score) = (particles, sc);
                if sc.better_than(&best) {
                    (best, best_samples) = (sc, samples);
                }
            }
        };
        for i in 0..cfg.particles {
            let (sc, samples) = score(&ctrl_of(&set(&pos, i)));
            pbest_score.push(sc);
            offer(sc, set(&pos, i), samples, &mut gbest, &mut gbest_score);
        }
        for _ in 0..cfg.iterations {
            for i in 0..cfg.particles {
                for (k, gk) in gbest.iter().enumerate() {
                    let j = i * n + k;
                    let mut draw = || {
                        Vec3::new(
                            rng.random::<f64>(),
                            rng.random::<f64>(),
                            rng.random::<f64>(),
                        )
                    };
                    let (r1, r2) = (draw(), draw());
                    // Eq 4, per-axis r1, r2, limited to ±r per axis; eq 5 in the box.
                    let v = vel[j] * cfg.inertia
                        + (pbest[j] - pos[j]).component_mul(&r1) * cfg.c1
                        + (gk - pos[j]).component_mul(&r2) * cfg.c2;
                    let limited = v.map(|c| c.clamp(-r, r));
                    speeds += usize::from(limited != v);
                    vel[j] = limited;
                    pos[j] = boxed(pos[j] + limited);
                }
                let (sc, samples) = score(&ctrl_of(&set(&pos, i)));
                if sc.better_than(&pbest_score[i]) {
                    pbest_score[i] = sc;
                    pbest[i * n..(i + 1) * n].copy_from_slice(&pos[i * n..(i + 1) * n]);
                }
                offer(sc, set(&pos, i), samples, &mut gbest, &mut gbest_score);
            }
        }
        Replay {
            pos,
            vel,
            gbest,
            best_samples,
            best,
            bound: [speeds, boxes],
        }
    }

    #[test]
    fn eqs_1_to_5_replayed_from_the_paper() {
        let cfg = PlannerCfg {
            particles: 4,
            iterations: 5,
            n_inter: 2,
            c1: 2.0,
            c2: 2.5,
            tangent_rule: false,
            ..PlannerCfg::default()
        };
        let obs = [cylinder(0.0, 0.0, 0.5)];
        let mut req = request(&obs);
        // Tight in z so that the position limits bind.
        req.bounds_min.z = 4.8;
        req.bounds_max.z = 5.2;
        let close = |a: &[Vec3], b: &[Vec3]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).norm() < 1e-9)
        };
        let mut bound = [0; 2];
        for seed in 1..=4 {
            let mut planner = PsoStar::new(&cfg, INFLATE, 5.0);
            let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(seed));
            let want = replay(&cfg, &req, seed);
            assert!(close(&planner.pos, &want.pos), "seed {seed}: positions");
            assert!(close(&planner.vel, &want.vel), "seed {seed}: velocities");
            assert!(close(&planner.gbest, &want.gbest), "seed {seed}: gbest");
            assert!(close(&plan.path, &want.best_samples), "seed {seed}: path");
            assert!((plan.cost - want.best.cost).abs() < 1e-9, "seed {seed}");
            assert!((plan.length - want.best.length).abs() < 1e-9);
            assert!((plan.violation - want.best.violation).abs() < 1e-9);
            assert_eq!(plan.evaluations, 1 + 4 + 4 * 5);
            assert_eq!(
                plan.waypoint,
                point_at_arc_length(&plan.path, planner.base.lookahead_m)
            );
            assert!((planner.speed_limit - 10.0 / 6.0).abs() < 1e-12);
            for (b, w) in bound.iter_mut().zip(want.bound) {
                *b += w;
            }
        }
        assert!(bound.iter().all(|&b| b > 0), "{bound:?}");
        // The seeding alone (eq 3, no iterations): the particles as drawn.
        let seeded = PlannerCfg {
            iterations: 0,
            ..cfg
        };
        let mut planner = PsoStar::new(&seeded, INFLATE, 5.0);
        let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(9));
        let want = replay(&seeded, &req, 9);
        assert!(close(&planner.pos, &want.pos));
        assert!(planner.vel.iter().all(|v| *v == Vec3::zeros()));
        assert_eq!(plan.evaluations, 1 + 4);
    }

    /// The planner's early exits, obstacle culling and sample table change how fast it is, not
    /// what it finds: at the defaults, on layouts from one cylinder to thirty obstacles, its
    /// swarm and plan are the replay's, bit for bit.
    /// Every coordinate's bits.
    fn bits(v: &[Vec3]) -> Vec<u64> {
        v.iter()
            .flat_map(|p| p.iter().map(|c| c.to_bits()))
            .collect()
    }

    /// One cylinder on the line, then for each of `counts` that many obstacles: one on the
    /// line, the rest cylinders and (every third) spheres strewn around it.
    fn layouts(seed: u64, counts: &[usize]) -> Vec<Vec<PlanObstacle>> {
        let mut layouts = vec![vec![cylinder(0.0, 0.0, 0.5)]];
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for &count in counts {
            let mut obs = vec![cylinder(0.1, -0.1, 0.4)]; // always on the line
            obs.extend((1..count).map(|k| {
                let (x, y) = (rng.random_range(-4.0..4.0), rng.random_range(-3.0..3.0));
                if k % 3 == 0 {
                    PlanObstacle::Sphere {
                        center: Vec3::new(x, y, rng.random_range(3.0..7.0)),
                        radius: 0.25,
                    }
                } else {
                    cylinder(x, y, rng.random_range(0.2..0.6))
                }
            }));
            layouts.push(obs);
        }
        layouts
    }

    #[test]
    fn the_planner_is_the_replay_bit_for_bit() {
        let cfg = PlannerCfg {
            tangent_rule: false,
            ..PlannerCfg::default()
        };
        let layouts = layouts(32, &[3, 10, 30]);
        let mut planner = PsoStar::new(&cfg, INFLATE, 5.0);
        for (l, obs) in layouts.iter().enumerate() {
            let req = request(obs);
            for seed in 1..=6 {
                // One planner for every plan, as a hunter keeps it.
                let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(seed));
                let want = replay(&cfg, &req, seed);
                let what = format!("layout {l}, seed {seed}");
                assert_eq!(bits(&planner.pos), bits(&want.pos), "{what}: positions");
                assert_eq!(bits(&planner.vel), bits(&want.vel), "{what}: velocities");
                assert_eq!(bits(&planner.gbest), bits(&want.gbest), "{what}: gbest");
                assert_eq!(bits(&plan.path), bits(&want.best_samples), "{what}: path");
                assert_eq!(plan.cost.to_bits(), want.best.cost.to_bits(), "{what}");
                assert_eq!(plan.length.to_bits(), want.best.length.to_bits(), "{what}");
                assert_eq!(plan.violation.to_bits(), want.best.violation.to_bits());
                assert_eq!(plan.evaluations, (1 + 24 + 24 * 25) as u64, "{what}");
            }
        }
    }

    /// The swarm as compiled for AVX2 (taken where this CPU has it) plans the bits of the swarm
    /// as compiled for the build's CPU: one cylinder to thirty obstacles, in a roomy box and in
    /// one tight enough that the limits bind. (Without AVX2 both run the same code.)
    #[test]
    fn the_avx2_build_plans_the_portable_bits() {
        let cfg = PlannerCfg {
            tangent_rule: false,
            ..PlannerCfg::default()
        };
        let layouts = layouts(33, &[5, 30]);
        let mut fast = PsoStar::new(&cfg, INFLATE, 5.0);
        let mut portable = PsoStar::new(&cfg, INFLATE, 5.0);
        portable.portable_only = true;
        for (l, obs) in layouts.iter().enumerate() {
            for tight in [false, true] {
                let mut req = request(obs);
                if tight {
                    req.bounds_min = Vec3::new(-6.0, -1.5, 4.8);
                    req.bounds_max = Vec3::new(6.0, 1.5, 5.2);
                }
                for seed in 1..=4 {
                    let a = fast.plan(&req, &mut ChaCha8Rng::seed_from_u64(seed));
                    let b = portable.plan(&req, &mut ChaCha8Rng::seed_from_u64(seed));
                    let what = format!("layout {l}, tight {tight}, seed {seed}");
                    assert_eq!(bits(&fast.pos), bits(&portable.pos), "{what}");
                    assert_eq!(bits(&fast.vel), bits(&portable.vel), "{what}");
                    assert_eq!(bits(&fast.gbest), bits(&portable.gbest), "{what}");
                    assert_eq!(bits(&a.path), bits(&b.path), "{what}");
                    let sc = |p: &Plan| [p.length, p.violation, p.cost].map(f64::to_bits);
                    assert_eq!(sc(&a), sc(&b), "{what}");
                    assert_eq!(a.evaluations, b.evaluations, "{what}");
                }
            }
        }
    }

    /// The bulk draws are `random::<f64>()` one by one, and leave the RNG where those leave
    /// it: every count up to three refills, from every word offset (odd ones too).
    #[test]
    fn fill_unit_is_random_f64() {
        let mut bytes = Vec::new();
        for skip in 0..5u32 {
            for count in 0..200 {
                let mut one = ChaCha8Rng::seed_from_u64(u64::from(skip) * 1000 + count as u64);
                for _ in 0..skip * 13 {
                    one.next_u32();
                }
                let mut bulk = one.clone();
                let want: Vec<u64> = (0..count).map(|_| one.random::<f64>().to_bits()).collect();
                let mut got = vec![0.0; count];
                fill_unit(&mut bulk, &mut bytes, &mut got);
                let got: Vec<u64> = got.iter().map(|x| x.to_bits()).collect();
                assert_eq!(got, want, "skip {skip}, count {count}");
                assert_eq!(bulk.get_word_pos(), one.get_word_pos());
                assert_eq!(bulk.next_u64(), one.next_u64());
                assert_eq!(bulk.next_u32(), one.next_u32());
            }
        }
    }

    #[test]
    fn tangent_blocker_by_hand() {
        // Two waypoints: the first at d1 = 10/3 m, r = 10/6 m (eq 2), so the tangents leave at
        // ±30° and end at (−5 + d1 cos 30°, ±d1/2) ≈ (−2.113, ±1.667).
        let two = PlannerCfg {
            n_inter: 2,
            ..PlannerCfg::default()
        };
        let (s, g) = (Vec3::new(-5.0, 0.0, 5.0), Vec3::new(5.0, 0.0, 5.0));
        let r = 10.0 / 6.0;
        let blocker = |obs: &[PlanObstacle]| {
            let mut planner = PsoStar::new(&two, INFLATE, 5.0);
            crate::planner::inflate_into(obs, INFLATE, &mut planner.base.obs);
            planner.tangent_blocker(&s, &g, r)
        };
        // A: centre 3 m ahead, inflated radius 1.8; the tangents pass it at 1.5 m: blocked.
        let a = cylinder(-2.0, 0.0, 1.2);
        // B: 4 m ahead, inflated 2.6; the tangents end 2.0 m from it: blocked, but further
        // (gap 1.4 m against A's 1.2 m).
        let b = cylinder(-1.0, 0.0, 2.0);
        let want = Some((V2::new(-2.0, 0.0), 1.2 + INFLATE));
        assert_eq!(blocker(&[a]), want);
        assert_eq!(blocker(&[b]), Some((V2::new(-1.0, 0.0), 2.0 + INFLATE)));
        assert_eq!(blocker(&[b, a]), want);
        assert_eq!(blocker(&[a, b]), want);
        // C: ahead but off to one side: only one tangent crosses it.
        assert_eq!(blocker(&[cylinder(-2.5, 1.6, 0.4)]), None);
        // Obstacles holding the start or the goal are skipped.
        assert_eq!(blocker(&[cylinder(-5.0, 0.5, 1.0), a]), want);
        assert_eq!(blocker(&[cylinder(4.5, 0.0, 1.0), a]), want);
        assert_eq!(blocker(&[cylinder(4.5, 0.0, 1.0)]), None);
        // D: bigger and a little further than A, but its surface is nearer (gap 1.0 m).
        let d = cylinder(-1.5, 0.0, 1.9);
        assert_eq!(blocker(&[a, d]), Some((V2::new(-1.5, 0.0), 1.9 + INFLATE)));
        // E: 4.5 m ahead, inflated 1.8: the tangents stop at d1 = 10/3 m, 2.3 m short of it.
        assert_eq!(blocker(&[cylinder(-0.5, 0.0, 1.2)]), None);
        // G: 5 m ahead, inflated 2.6. The tangent lines pass it at 5·sin 30° = 2.5 m, but the
        // tangents are only d1 long: their ends (−2.113, ±1.667) are 2.69 m from it. Not blocked.
        assert_eq!(blocker(&[cylinder(0.0, 0.0, 2.0)]), None);
        // Just wider (inflated 2.75): the ends are inside it, blocked.
        let wide = cylinder(0.0, 0.0, 2.15);
        assert_eq!(blocker(&[wide]), Some((V2::new(0.0, 0.0), 2.15 + INFLATE)));
        // F: holds the goal (1.33 m from it, inflated 1.73) and would cross both tangents.
        let mut planner = PsoStar::new(&two, INFLATE, 5.0);
        let f = cylinder(-5.0 + 8.0 / 3.0, 0.0, 1.3 * 4.0 / 3.0 - INFLATE);
        crate::planner::inflate_into(&[f], INFLATE, &mut planner.base.obs);
        let near_goal = Vec3::new(-1.0, 0.0, 5.0);
        assert_eq!(planner.tangent_blocker(&s, &near_goal, 4.0 / 6.0), None);
        // Too steep a climb (d1 ≤ r): no tangents at all.
        let mut planner = PsoStar::new(&two, INFLATE, 5.0);
        crate::planner::inflate_into(&[a], INFLATE, &mut planner.base.obs);
        let up = Vec3::new(-4.9, 0.0, 15.0);
        assert_eq!(planner.tangent_blocker(&s, &up, 10.0 / 6.0), None);
    }

    /// Checks a detour around the circle (c, ρ) from the geometry alone: the first leg lies on
    /// a tangent from the start, the last on a tangent from the goal, the vertices between are a
    /// circumscribed polygon (equal turns of at most π/8, clockwise when `left`), and the
    /// altitude is linear in the horizontal distance flown. Returns the number of vertices.
    fn check_detour(plan: &Plan, s: Vec3, g: Vec3, c: V2, rho: f64, left: bool) -> usize {
        let p = &plan.path;
        let m = p.len() - 2;
        assert!(m >= 1, "{p:?}");
        assert_eq!((p[0], p[m + 1]), (s, g));
        let at = |q: &Vec3| V2::new(q.x, q.y) - c;
        let angle = |q: &Vec3| at(q).y.atan2(at(q).x);
        // Distance from c to the line through a and b, and where its foot falls (0..1 on a–b).
        let line = |a: &Vec3, b: &Vec3| {
            let (a, b) = (at(a), at(b));
            let ab = b - a;
            let t = -a.dot(&ab) / ab.norm_squared();
            ((a + ab * t).norm(), t)
        };
        let (d, t) = line(&s, &p[1]);
        assert!(
            (d - rho).abs() < 1e-9 && (0.0..=1.0).contains(&t),
            "first leg: {d} {t}"
        );
        let (d, t) = line(&p[m], &g);
        assert!(
            (d - rho).abs() < 1e-9 && (0.0..=1.0).contains(&t),
            "last leg: {d} {t}"
        );
        let turn = if m > 1 {
            (angle(&p[2]) - angle(&p[1]) + 3.0 * PI).rem_euclid(TAU) - PI
        } else {
            0.0
        };
        let delta = turn.abs();
        assert!(delta <= PI / 8.0 + 1e-12, "{turn}");
        let sweep = delta * m as f64;
        assert_eq!(
            m,
            ((sweep / (PI / 8.0) - 1e-9).ceil() as usize).max(1),
            "{sweep}"
        );
        let ring = rho / (0.5 * delta).cos();
        let mut run = 0.0;
        let total: f64 = p.windows(2).map(|w| (w[1] - w[0]).xy().norm()).sum();
        for j in 1..=m {
            assert!((at(&p[j]).norm() - ring).abs() < 1e-9, "vertex {j}");
            if j > 1 {
                let t = (angle(&p[j]) - angle(&p[j - 1]) + 3.0 * PI).rem_euclid(TAU) - PI;
                assert!((t - turn).abs() < 1e-9, "vertex {j}: {t} vs {turn}");
            }
            run += (p[j] - p[j - 1]).xy().norm();
            assert!((p[j].z - (s.z + (g.z - s.z) * run / total)).abs() < 1e-9);
        }
        if m > 1 {
            assert_eq!(turn < 0.0, left, "clockwise iff left");
        }
        let length: f64 = p.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        assert!((plan.length - length).abs() < 1e-9);
        assert!(plan.tangent_rule && plan.evaluations == 1);
        assert_eq!(plan.waypoint, point_at_arc_length(p, 1.5));
        m
    }

    #[test]
    fn detour_geometry_by_hand() {
        let cfg = PlannerCfg::default();
        let mut planner = PsoStar::new(&cfg, 0.0, 5.0);
        let (lo, hi) = (Vec3::new(-10.0, -10.0, 0.0), Vec3::new(10.0, 10.0, 12.0));
        let c = V2::new(1.0, -0.5);
        let rho = 1.8;
        // Symmetric about the centre line: a tie, so left (+y side), clockwise, from the
        // start's tangent point at π − γ to the goal's at γ (γ = acos(ρ/6)): ⌈(π − 2γ)/(π/8)⌉.
        let (s, g) = (Vec3::new(-5.0, -0.5, 5.0), Vec3::new(7.0, -0.5, 7.0));
        let plan = planner.detour(&s, &g, c, rho, &lo, &hi);
        let gamma = (rho / 6.0f64).acos();
        let m = check_detour(&plan, s, g, c, rho, true);
        assert_eq!(m, ((PI - 2.0 * gamma) / (PI / 8.0)).ceil() as usize);
        assert!(plan.path[1..=m].iter().all(|p| p.y > c.y));
        assert_eq!((plan.violation, plan.cost), (0.0, plan.length));
        // Goal to the right of the centre line: counter-clockwise, below.
        let g2 = Vec3::new(6.0, -1.5, 5.0);
        let plan = planner.detour(&s, &g2, c, rho, &lo, &hi);
        let m = check_detour(&plan, s, g2, c, rho, false);
        assert!(
            plan.path[1..=m].iter().all(|p| p.y < c.y),
            "{:?}",
            plan.path
        );
        // Asymmetric distances: start 3 m out, goal 8 m out, above the centre line.
        let (s3, g3) = (Vec3::new(-2.0, 0.0, 4.0), Vec3::new(6.0, 5.0, 9.0));
        let plan = planner.detour(&s3, &g3, c, rho, &lo, &hi);
        check_detour(&plan, s3, g3, c, rho, true);
        // The goal on the start's own tangent line: the arc is empty (its sweep rounds to just
        // under 2π here), one vertex, the tangent point.
        let (s4, g4) = (Vec3::new(-1.8, -2.0, 5.0), Vec3::new(-1.8, 2.0, 5.0));
        let plan = planner.detour(&s4, &g4, V2::zeros(), rho, &lo, &hi);
        assert_eq!(plan.path.len(), 3, "{:?}", plan.path);
        assert!((plan.path[1] - Vec3::new(-1.8, 0.0, 5.0)).norm() < 1e-9);
        // A sensed obstacle in the way is scored: eq 7's mean over the detour's segments.
        let obs = [PlanObstacle::Sphere {
            center: s,
            radius: 0.5,
        }];
        crate::planner::inflate_into(&obs, 0.0, &mut planner.base.obs);
        let plan = planner.detour(&s, &g, c, rho, &lo, &hi);
        let m = plan.path.len() - 2;
        // Only the first leg touches it, at d = 0: 1 over m + 1 segments.
        assert!(
            (plan.violation - 1.0 / (m + 1) as f64).abs() < 1e-9,
            "{plan:?}"
        );
        assert!((plan.cost - plan.length - cfg.beta * plan.violation).abs() < 1e-9);
    }

    #[test]
    fn rotate_and_point_segment_distance_by_hand() {
        let v = V2::new(1.0, 2.0);
        assert!((rotate(&v, PI / 2.0) - V2::new(-2.0, 1.0)).norm() < 1e-12);
        assert!((rotate(&v, -PI / 2.0) - V2::new(2.0, -1.0)).norm() < 1e-12);
        let (sn, cs) = 0.3f64.sin_cos();
        let w = V2::new(3.0, -1.0);
        assert!((rotate(&w, 0.3) - V2::new(3.0 * cs + sn, 3.0 * sn - cs)).norm() < 1e-12);
        let (a, b) = (V2::new(1.0, 1.0), V2::new(4.0, 5.0));
        assert!((point_segment_dist(&V2::new(5.0, 1.0), &a, &b) - 3.2).abs() < 1e-12);
        assert!((point_segment_dist(&V2::new(0.0, -2.0), &a, &b) - 10f64.sqrt()).abs() < 1e-12);
        assert!((point_segment_dist(&V2::new(8.0, 8.0), &a, &b) - 5.0).abs() < 1e-12);
        assert!((point_segment_dist(&V2::new(4.0, 5.0), &a, &a) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn no_waypoints_means_the_straight_line() {
        // n_inter = 0: nothing to draw particles around, and no first waypoint for the tangent
        // rule: the straight line, even through an obstacle.
        let none = PlannerCfg {
            n_inter: 0,
            ..PlannerCfg::default()
        };
        let mut planner = PsoStar::new(&none, INFLATE, 5.0);
        let obs = [cylinder(-2.0, 0.0, 1.2)];
        let plan = planner.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(3));
        assert!(!plan.tangent_rule);
        assert_eq!(plan.evaluations, 1);
        assert!(plan.violation > 0.0);
        assert!((plan.length - 10.0).abs() < 1e-9);
        // No particle sets: the same.
        let empty = PlannerCfg {
            particles: 0,
            tangent_rule: false,
            ..PlannerCfg::default()
        };
        let mut planner = PsoStar::new(&empty, INFLATE, 5.0);
        let plan = planner.plan(&request(&obs), &mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!(plan.evaluations, 1);
        assert!((plan.length - 10.0).abs() < 1e-9);
    }

    #[test]
    fn degenerate_requests_hold() {
        let mut planner = PsoStar::new(&PlannerCfg::default(), INFLATE, 5.0);
        let mut req = request(&[]);
        req.goal = req.start;
        let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(5));
        assert_eq!(plan.waypoint, req.start);
        req.goal = Vec3::new(f64::NAN, 0.0, 0.0);
        let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(5));
        assert_eq!(plan.waypoint, req.start);
        // A goal outside the box is clamped into it.
        req.goal = Vec3::new(50.0, 0.0, 5.0);
        let plan = planner.plan(&req, &mut ChaCha8Rng::seed_from_u64(5));
        assert_eq!(plan.path.last(), Some(&Vec3::new(10.0, 0.0, 5.0)));
    }
}

//! Path planners of the hunter (SPEC §5 step 3): PSO* (paper eqs 1–7 with the tangent-line rule
//! of Fig. 5–6) and standard PSO (eqs 8–12) for comparison.
//!
//! Pure: a request and an RNG in, a [`Plan`] out; no clock, no IO, no globals. All randomness
//! comes from the `ChaCha8Rng` passed in and is drawn in a fixed order, so the same request and
//! RNG state give the same plan bit for bit. Scratch buffers live in the planner and are reused,
//! so after the first call a plan allocates only the path it returns.

mod kept;
mod lanes;
pub mod pso;
pub mod pso_star;
mod scoring;
mod spline;

use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::geometry::{Solid, Vec3};
use swarmhunt_shared::scenario::{PlannerCfg, PlannerKind, Ranking};

pub use kept::KeptPlan;
pub use pso::{Pso, SteppedPath};
pub use pso_star::PsoStar;
#[doc(hidden)]
pub use scoring::hot;
pub(crate) use scoring::{Matters, Scratch, measure, measure_points};

/// An obstacle as sensed, at its true size: the planner inflates it by the `inflate_m` it was
/// built with (body radius + margin), so callers pass what the world reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlanObstacle {
    /// Vertical cylinder: `center` is the centre of its base (z = ground, normally 0), `radius`
    /// and `height` in m.
    Cylinder {
        center: Vec3,
        radius: f64,
        height: f64,
    },
    /// Sphere of `radius` m around `center`.
    Sphere { center: Vec3, radius: f64 },
}

impl From<Solid> for PlanObstacle {
    /// A sensed solid as the planner takes it: a cylinder stands on the ground (its `center.z` is
    /// ignored, see [`Solid`]).
    fn from(solid: Solid) -> Self {
        match solid {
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
        }
    }
}

/// One planning problem: from `start` to `goal` among `obstacles`, inside the box
/// `bounds_min..bounds_max` (m). Start and goal are clamped into the box first; shrink the world
/// bounds by the body radius before passing them if the body must stay inside too.
#[derive(Debug, Clone, Copy)]
pub struct PlanRequest<'a> {
    pub start: Vec3,
    pub goal: Vec3,
    /// The sensed obstacles; every one is considered (the caller filters by sensing range).
    pub obstacles: &'a [PlanObstacle],
    pub bounds_min: Vec3,
    pub bounds_max: Vec3,
}

/// A planner's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Where to fly next: the point `lookahead` metres along `path` (the goal if it is nearer).
    pub waypoint: Vec3,
    /// The best trajectory, sampled, from start to goal (m).
    pub path: Vec<Vec3>,
    /// Length of `path` (m).
    pub length: f64,
    /// Collision cost of `path`: PSO* gives eq 7's C_vio (dimensionless; 0 ⇔ every segment clear
    /// of every inflated obstacle), standard PSO gives eq 12's Penalty (m of arc).
    pub violation: f64,
    /// The optimised cost: eq 6 (PSO*) or eq 11 (standard PSO).
    pub cost: f64,
    /// True if the tangent-line rule (Fig. 5–6) set the waypoint instead of the swarm.
    pub tangent_rule: bool,
    /// Cost-function calls spent, for benchmarks.
    pub evaluations: u64,
}

/// A path planner: stateful only for its scratch buffers, so each hunter owns one.
pub trait Planner {
    fn plan(&mut self, req: &PlanRequest<'_>, rng: &mut ChaCha8Rng) -> Plan;
}

/// The planner `cfg.kind` names. `inflate_m` (m) is added to every obstacle radius (body radius +
/// `cfg.margin_m`, normally); `max_speed_mps` caps the cruise speed that sets the lookahead.
pub fn build(cfg: &PlannerCfg, inflate_m: f64, max_speed_mps: f64) -> Box<dyn Planner + Send> {
    match cfg.kind {
        // A leader–follower hunter flies without a planner (`HunterTask` picks the method);
        // anything that builds one for it anyway gets PSO*.
        PlannerKind::PsoStar | PlannerKind::LeaderFollower => {
            Box::new(PsoStar::new(cfg, inflate_m, max_speed_mps))
        }
        PlannerKind::Pso => Box::new(Pso::new(cfg, inflate_m, max_speed_mps)),
    }
}

/// What both planners are built with and keep between calls: their settings, the obstacle
/// inflation (m; finite and never below 0), the lookahead distance (m), and the current
/// request's obstacles, inflated.
#[derive(Debug, Clone)]
pub(crate) struct Base {
    pub(crate) cfg: PlannerCfg,
    pub(crate) inflate_m: f64,
    pub(crate) lookahead_m: f64,
    pub(crate) obs: Vec<Inflated>,
}

impl Base {
    /// See [`build`] for `inflate_m` and `max_speed_mps`.
    pub(crate) fn new(cfg: &PlannerCfg, inflate_m: f64, max_speed_mps: f64) -> Self {
        Self {
            cfg: cfg.clone(),
            inflate_m: if inflate_m.is_finite() {
                inflate_m.max(0.0)
            } else {
                0.0
            },
            lookahead_m: lookahead_m(cfg, max_speed_mps),
            obs: Vec::new(),
        }
    }

    /// [`prepare`] with this planner's inflation, into its obstacle buffer.
    pub(crate) fn prepare(&mut self, req: &PlanRequest<'_>) -> Result<(Vec3, Vec3, f64), Plan> {
        prepare(req, self.inflate_m, &mut self.obs)
    }
}

/// One scored trajectory: its length (m), its collision cost (eq 7's C_vio for PSO*, eq 12's
/// Penalty for standard PSO) and the cost both planners minimise (eq 6 or eq 11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Score {
    pub(crate) length: f64,
    pub(crate) violation: f64,
    pub(crate) cost: f64,
}

impl Score {
    pub(crate) const WORST: Score = Score {
        length: f64::INFINITY,
        violation: f64::INFINITY,
        cost: f64::INFINITY,
    };

    /// Is `self` better than `other`? A collision-free path beats any colliding one, else the
    /// lower cost wins. The cost alone would let a path that grazes an obstacle by a fraction of
    /// a millimetre win by a shorter length (β·C_vio is tiny at the surface), so the swarm
    /// settles on the wrong side of the surface as often as not; the rule keeps the cost's
    /// ranking among collision-free paths and among colliding ones.
    pub(crate) fn better_than(&self, other: &Score) -> bool {
        let (a, b) = (self.violation == 0.0, other.violation == 0.0);
        if a != b { a } else { self.cost < other.cost }
    }

    /// Is `self` better than `other` under `ranking`: [`Score::better_than`], or the cost alone
    /// (the paper's eqs 6 and 11, `planner.ranking = "cost"`).
    pub(crate) fn beats(&self, other: &Score, ranking: Ranking) -> bool {
        match ranking {
            Ranking::FeasibleFirst => self.better_than(other),
            Ranking::Cost => self.cost < other.cost,
        }
    }
}

/// Distance along the path to the output waypoint (m): cruise speed (capped by the vehicle's max
/// speed) times the lookahead time. Never negative, never NaN.
pub(crate) fn lookahead_m(cfg: &PlannerCfg, max_speed_mps: f64) -> f64 {
    let speed = if max_speed_mps.is_finite() && max_speed_mps > 0.0 {
        cfg.cruise_speed_mps.min(max_speed_mps)
    } else {
        cfg.cruise_speed_mps
    };
    let d = speed * cfg.lookahead_s;
    if d.is_finite() { d.max(0.0) } else { 0.0 }
}

/// An obstacle inflated and laid out for distance queries: every point within `radius` of the
/// axis segment `a`–`b` is inside. For a sphere `a == b`. For a cylinder the axis runs from its
/// base to its top, so the inflated shape is a capsule: it contains the cylinder grown by the
/// inflation everywhere (on the sides exactly; above the top it reaches up to the true radius
/// further), which keeps the distance one closed-form segment–segment query.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Inflated {
    pub(crate) a: Vec3,
    pub(crate) b: Vec3,
    /// Inflated radius r_k of eq 7 (m), > 0.
    pub(crate) radius: f64,
    inv_radius: f64,
    /// Top of the true cylinder + inflation (m); +∞ for a sphere. Used by eq 12's penalty.
    pub(crate) top_z: f64,
    pub(crate) sphere: bool,
    /// Bounding box of the inflated shape, for a cheap reject before the distance.
    lo: Vec3,
    hi: Vec3,
}

impl Inflated {
    fn new(o: &PlanObstacle, inflate_m: f64) -> Option<Self> {
        let (a, b, r, sphere, top_z) = match *o {
            PlanObstacle::Cylinder {
                center,
                radius,
                height,
            } => {
                let top = center + Vec3::new(0.0, 0.0, height.max(0.0));
                (center, top, radius, false, top.z + inflate_m.max(0.0))
            }
            PlanObstacle::Sphere { center, radius } => {
                (center, center, radius, true, f64::INFINITY)
            }
        };
        let radius = r + inflate_m.max(0.0);
        let finite = a.iter().chain(b.iter()).all(|c| c.is_finite()) && radius.is_finite();
        if !finite || radius <= 0.0 {
            return None;
        }
        let pad = Vec3::repeat(radius);
        Some(Self {
            a,
            b,
            radius,
            inv_radius: 1.0 / radius,
            top_z,
            sphere,
            lo: a.inf(&b) - pad,
            hi: a.sup(&b) + pad,
        })
    }

    /// Radius (m) of the horizontal cross-section at altitude `z`, if the altitude cuts it.
    pub(crate) fn cross_section(&self, z: f64) -> Option<f64> {
        let dz = if z < self.a.z {
            self.a.z - z
        } else if z > self.b.z {
            z - self.b.z
        } else {
            0.0
        };
        (dz < self.radius).then(|| (self.radius * self.radius - dz * dz).sqrt())
    }

    /// Shortest distance (m) from the segment p–q to the axis.
    pub(crate) fn distance(&self, p: &Vec3, q: &Vec3) -> f64 {
        segment_segment_dist2(p, q, &self.a, &self.b).sqrt()
    }

    /// Does the box `lo..=hi` meet this obstacle's box? `false` means the violation of any
    /// segment inside it is 0.
    #[inline]
    fn box_meets(&self, lo: &Vec3, hi: &Vec3) -> bool {
        !(hi.x < self.lo.x
            || hi.y < self.lo.y
            || hi.z < self.lo.z
            || lo.x > self.hi.x
            || lo.y > self.hi.y
            || lo.z > self.hi.z)
    }

    /// Eq 7's term for one segment: max(1 − d/r_k, 0), with a box reject first and, for a
    /// cylinder, a second one on the ground plane: the segment's distance to the axis is at
    /// least its shadow's distance to the axis's foot, so a shadow clear of the radius by a
    /// margin far above any rounding means the term is the 0 the full distance would give.
    #[inline]
    fn violation(&self, p: &Vec3, q: &Vec3) -> f64 {
        if !self.box_meets(&p.inf(q), &p.sup(q)) {
            return 0.0;
        }
        self.violation_in_box(p, q)
    }

    /// [`Inflated::violation`] of a segment with finite ends: there its box misses this box
    /// exactly when both ends lie beyond the same face, which plain comparisons tell without
    /// `inf`/`sup` and their NaN rules.
    #[inline]
    fn violation_finite(&self, p: &Vec3, q: &Vec3) -> f64 {
        let (lo, hi) = (&self.lo, &self.hi);
        let beyond = (p.x < lo.x && q.x < lo.x)
            || (p.y < lo.y && q.y < lo.y)
            || (p.z < lo.z && q.z < lo.z)
            || (p.x > hi.x && q.x > hi.x)
            || (p.y > hi.y && q.y > hi.y)
            || (p.z > hi.z && q.z > hi.z);
        if beyond {
            return 0.0;
        }
        self.violation_in_box(p, q)
    }

    /// Eq 7's term of a segment whose box meets this one's.
    #[inline]
    fn violation_in_box(&self, p: &Vec3, q: &Vec3) -> f64 {
        let r2 = self.radius * self.radius;
        if !self.sphere && shadow_dist2(p, q, &self.a) > r2 * (1.0 + 1e-9) + 1e-9 {
            return 0.0;
        }
        let d2 = segment_segment_dist2(p, q, &self.a, &self.b);
        if d2 >= self.radius * self.radius {
            0.0
        } else {
            1.0 - d2.sqrt() * self.inv_radius
        }
    }
}

/// Inflates `obstacles` into `out` (cleared first), dropping malformed ones (non-finite, or no
/// size even after inflation). Keeps the input order.
pub(crate) fn inflate_into(obstacles: &[PlanObstacle], inflate_m: f64, out: &mut Vec<Inflated>) {
    out.clear();
    out.extend(obstacles.iter().filter_map(|o| Inflated::new(o, inflate_m)));
}

/// The point `dist` metres along the polyline; its last point if it is shorter.
pub(crate) fn point_at_arc_length(path: &[Vec3], dist: f64) -> Vec3 {
    let mut left = dist.max(0.0);
    for w in path.windows(2) {
        let seg = (w[1] - w[0]).norm();
        if seg > 0.0 && seg >= left {
            return w[0] + (w[1] - w[0]) * (left / seg);
        }
        left -= seg;
    }
    path.last().copied().unwrap_or_else(Vec3::zeros)
}

/// `x` limited to `lo..=hi` without `f64::clamp`'s panic on an inverted range (gives `hi` then).
/// Strictly inside, `max`/`min` give `x` back unchanged, so two plain comparisons settle the
/// common case; `max`/`min` and their NaN rules run only at or beyond the limits (the planners
/// clamp every sample of every path they score).
#[inline]
pub(crate) fn clampf(x: f64, lo: f64, hi: f64) -> f64 {
    if x > lo && x < hi {
        x
    } else {
        x.max(lo).min(hi)
    }
}

/// `p` limited to the box `lo..=hi` per axis.
#[inline]
pub(crate) fn clamp_box(p: &Vec3, lo: &Vec3, hi: &Vec3) -> Vec3 {
    Vec3::new(
        clampf(p.x, lo.x, hi.x),
        clampf(p.y, lo.y, hi.y),
        clampf(p.z, lo.z, hi.z),
    )
}

/// The plan that holds position: for degenerate or non-finite requests.
pub(crate) fn hold_plan(at: Vec3) -> Plan {
    Plan {
        waypoint: at,
        path: vec![at],
        length: 0.0,
        violation: 0.0,
        cost: 0.0,
        tangent_rule: false,
        evaluations: 0,
    }
}

/// Squared distance on the ground plane from the segment p–q's shadow to the point `c`'s.
/// NaN (never above a bound) when an end is not finite.
#[inline]
fn shadow_dist2(p: &Vec3, q: &Vec3, c: &Vec3) -> f64 {
    let (dx, dy) = (q.x - p.x, q.y - p.y);
    let (cx, cy) = (c.x - p.x, c.y - p.y);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        clampf((cx * dx + cy * dy) / len2, 0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ey) = (dx * t - cx, dy * t - cy);
    ex * ex + ey * ey
}

/// Squared distance between segments p1–q1 and p2–q2 (closest points by clamped parameters; the
/// standard construction, robust to degenerate and parallel segments).
pub(crate) fn segment_segment_dist2(p1: &Vec3, q1: &Vec3, p2: &Vec3, q2: &Vec3) -> f64 {
    const EPS: f64 = 1e-12;
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let (s, t);
    if a <= EPS && e <= EPS {
        return r.norm_squared();
    }
    if a <= EPS {
        s = 0.0;
        t = clampf(f / e, 0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= EPS {
            t = 0.0;
            s = clampf(-c / a, 0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let s0 = if denom > EPS * a * e {
                clampf((b * f - c * e) / denom, 0.0, 1.0)
            } else {
                0.0
            };
            let t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t = 0.0;
                s = clampf(-c / a, 0.0, 1.0);
            } else if t0 > 1.0 {
                t = 1.0;
                s = clampf((b - c) / a, 0.0, 1.0);
            } else {
                t = t0;
                s = s0;
            }
        }
    }
    (p1 + d1 * s - (p2 + d2 * t)).norm_squared()
}

/// Smallest clearance (m) of the polyline's segments from the obstacles inflated by `inflate_m`:
/// negative inside. The one collision check the planner comparison (`swarmhunt bench pso`) scores
/// every planner's path with.
pub fn min_clearance(path: &[Vec3], obstacles: &[PlanObstacle], inflate_m: f64) -> f64 {
    let mut obs = Vec::new();
    inflate_into(obstacles, inflate_m, &mut obs);
    let mut best = f64::INFINITY;
    for w in path.windows(2) {
        for o in &obs {
            best = best.min(o.distance(&w[0], &w[1]) - o.radius);
        }
    }
    best
}

/// The part of a request both planners read the same way: start and goal clamped into the box,
/// their distance, and the obstacles inflated into `obs`. `Err` holds the plan to return at
/// once (non-finite start, or nothing to plan).
pub(crate) fn prepare(
    req: &PlanRequest<'_>,
    inflate_m: f64,
    obs: &mut Vec<Inflated>,
) -> Result<(Vec3, Vec3, f64), Plan> {
    let (lo, hi) = (req.bounds_min, req.bounds_max);
    if !req.start.iter().all(|c| c.is_finite()) {
        return Err(hold_plan(req.start));
    }
    let s = clamp_box(&req.start, &lo, &hi);
    let g = if req.goal.iter().all(|c| c.is_finite()) {
        clamp_box(&req.goal, &lo, &hi)
    } else {
        s
    };
    let dist = (g - s).norm();
    if dist < 1e-9 {
        return Err(hold_plan(g));
    }
    inflate_into(req.obstacles, inflate_m, obs);
    Ok((s, g, dist))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cyl(x: f64, y: f64, r: f64, h: f64) -> PlanObstacle {
        PlanObstacle::Cylinder {
            center: Vec3::new(x, y, 0.0),
            radius: r,
            height: h,
        }
    }

    /// Eq 7's term as it was first written: the box reject, then the full distance.
    fn plain_violation(o: &Inflated, p: &Vec3, q: &Vec3) -> f64 {
        if !o.box_meets(&p.inf(q), &p.sup(q)) {
            return 0.0;
        }
        let d2 = segment_segment_dist2(p, q, &o.a, &o.b);
        if d2 >= o.radius * o.radius {
            0.0
        } else {
            1.0 - d2.sqrt() * o.inv_radius
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(3000))]
        /// The ground-plane reject and the comparison box test change no term by a bit, for
        /// segments long and very short, grazing a cylinder or a sphere or passing it.
        #[test]
        fn the_quick_rejects_change_no_term(
            (cx, cy, r, h, sphere) in (-3.0..3.0f64, -3.0..3.0f64, 0.05..1.5f64, 0.5..6.0f64, proptest::bool::ANY),
            (px, py, pz) in (-5.0..5.0f64, -5.0..5.0f64, -1.0..8.0f64),
            (dx, dy, dz) in (-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64),
            scale in proptest::sample::select(vec![1.0, 1e-3, 1e-7, 1e-12, 0.0]),
            inflate in 0.0..0.6f64,
        ) {
            let o = if sphere {
                PlanObstacle::Sphere { center: Vec3::new(cx, cy, 3.0), radius: r }
            } else {
                cyl(cx, cy, r, h)
            };
            let mut obs = Vec::new();
            inflate_into(&[o], inflate, &mut obs);
            let o = obs[0];
            let p = Vec3::new(px, py, pz);
            let q = p + Vec3::new(dx, dy, dz) * scale;
            let want = plain_violation(&o, &p, &q).to_bits();
            proptest::prop_assert_eq!(o.violation(&p, &q).to_bits(), want);
            proptest::prop_assert_eq!(o.violation_finite(&p, &q).to_bits(), want);
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(3000))]
        /// The same at the edge: a segment setting out from just inside, on or just outside
        /// the inflated radius, along the tangent or a little across it, beside the cylinder.
        #[test]
        fn the_quick_rejects_change_no_term_at_the_edge(
            (cx, cy, r, inflate) in (-3.0..3.0f64, -3.0..3.0f64, 0.05..1.5f64, 0.0..0.6f64),
            theta in 0.0..std::f64::consts::TAU,
            off in proptest::sample::select(vec![-1e-3, -1e-6, -1e-9, -1e-12, 0.0, 1e-12, 1e-9, 1e-6, 1e-3]),
            (turn, len, z) in (-0.2..0.2f64, 0.0..2.0f64, 0.2..3.8f64),
        ) {
            let mut obs = Vec::new();
            inflate_into(&[cyl(cx, cy, r, 4.0)], inflate, &mut obs);
            let o = obs[0];
            let rho = o.radius * (1.0 + off);
            let (s, c) = theta.sin_cos();
            let p = Vec3::new(cx + rho * c, cy + rho * s, z);
            let (s2, c2) = (theta + std::f64::consts::FRAC_PI_2 + turn).sin_cos();
            let q = p + Vec3::new(c2, s2, 0.0) * len;
            let want = plain_violation(&o, &p, &q).to_bits();
            proptest::prop_assert_eq!(o.violation(&p, &q).to_bits(), want);
            proptest::prop_assert_eq!(o.violation_finite(&p, &q).to_bits(), want);
        }
    }

    #[test]
    fn cylinder_distance_beside_and_above() {
        let mut obs = Vec::new();
        inflate_into(&[cyl(0.0, 0.0, 0.5, 4.0)], 0.5, &mut obs);
        let o = obs[0];
        assert_eq!(o.radius, 1.0);
        // Beside: horizontal distance to the axis.
        let d = o.distance(&Vec3::new(3.0, -1.0, 2.0), &Vec3::new(3.0, 1.0, 2.5));
        assert!((d - 3.0).abs() < 1e-12);
        // Above: 3D distance to the top centre.
        let d = o.distance(&Vec3::new(-1.0, 0.0, 7.0), &Vec3::new(1.0, 0.0, 7.0));
        assert!((d - 3.0).abs() < 1e-12);
        // Crossing the axis below the top: zero distance, full violation.
        let (len, vio) = measure(&[Vec3::new(-2.0, 0.0, 1.0), Vec3::new(2.0, 0.0, 1.0)], &obs);
        assert!((len - 4.0).abs() < 1e-12 && (vio - 1.0).abs() < 1e-12);
        // Far away: rejected by the box, no violation.
        let (_, vio) = measure(&[Vec3::new(5.0, 5.0, 1.0), Vec3::new(6.0, 5.0, 1.0)], &obs);
        assert_eq!(vio, 0.0);
    }

    #[test]
    fn sphere_distance_and_cross_section() {
        let mut obs = Vec::new();
        let s = PlanObstacle::Sphere {
            center: Vec3::new(0.0, 0.0, 5.0),
            radius: 1.0,
        };
        inflate_into(&[s], 0.0, &mut obs);
        let o = obs[0];
        let d = o.distance(&Vec3::new(-1.0, 0.5, 5.0), &Vec3::new(1.0, 0.5, 5.0));
        assert!((d - 0.5).abs() < 1e-12);
        let rho = o.cross_section(5.6).expect("cuts");
        assert!((rho - 0.8).abs() < 1e-12);
        assert!(o.cross_section(6.1).is_none());
    }

    #[test]
    fn malformed_obstacles_are_dropped() {
        let mut obs = Vec::new();
        inflate_into(
            &[cyl(f64::NAN, 0.0, 1.0, 1.0), cyl(0.0, 0.0, 0.0, 1.0)],
            0.0,
            &mut obs,
        );
        assert!(obs.is_empty());
    }

    #[test]
    fn arc_length_point() {
        let path = [
            Vec3::zeros(),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 2.0, 0.0),
        ];
        assert_eq!(point_at_arc_length(&path, 0.5), Vec3::new(0.5, 0.0, 0.0));
        assert_eq!(point_at_arc_length(&path, 2.0), Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(point_at_arc_length(&path, 9.0), path[2]);
    }

    fn sc(violation: f64, cost: f64) -> Score {
        Score {
            length: cost,
            violation,
            cost,
        }
    }

    #[test]
    fn feasible_first_then_cost() {
        // A clear path beats any colliding one, however long.
        assert!(sc(0.0, 50.0).better_than(&sc(0.1, 1.0)));
        assert!(!sc(0.1, 1.0).better_than(&sc(0.0, 50.0)));
        // Among clear paths and among colliding ones the lower cost wins; a tie is no win.
        assert!(sc(0.0, 9.0).better_than(&sc(0.0, 10.0)));
        assert!(!sc(0.0, 10.0).better_than(&sc(0.0, 9.0)));
        assert!(!sc(0.0, 10.0).better_than(&sc(0.0, 10.0)));
        assert!(sc(0.5, 9.0).better_than(&sc(0.2, 10.0)));
        assert!(!sc(0.2, 10.0).better_than(&sc(0.5, 9.0)));
        assert!(sc(3.0, 1e9).better_than(&Score::WORST));
        assert!(sc(0.0, 1e9).better_than(&Score::WORST));
    }

    #[test]
    fn ranking_feasible_first_or_the_papers_cost_alone() {
        let (clear_long, grazing_short) = (sc(0.0, 50.0), sc(0.1, 1.0));
        // Feasible first (the default): the clear path wins however long.
        let ff = Ranking::FeasibleFirst;
        assert!(clear_long.beats(&grazing_short, ff));
        assert!(!grazing_short.beats(&clear_long, ff));
        // Eqs 6 and 11 alone (`planner.ranking = "cost"`): the lower J wins, collision or not.
        let cost = Ranking::Cost;
        assert!(grazing_short.beats(&clear_long, cost));
        assert!(!clear_long.beats(&grazing_short, cost));
        // A tie is no win under either ranking.
        assert!(!sc(0.2, 7.0).beats(&sc(0.0, 7.0), cost));
        assert!(!sc(0.0, 7.0).beats(&sc(0.2, 7.0), cost));
        assert!(!sc(0.0, 7.0).beats(&sc(0.0, 7.0), ff));
    }

    #[test]
    fn lookahead_is_cruise_speed_times_time() {
        let cfg = PlannerCfg::default(); // 1.5 m/s, 1 s
        assert_eq!(lookahead_m(&cfg, 5.0), 1.5);
        assert_eq!(lookahead_m(&cfg, 1.0), 1.0);
        // A max speed that is no limit is ignored.
        for max in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            assert_eq!(lookahead_m(&cfg, max), 1.5, "{max}");
        }
        let c = PlannerCfg {
            lookahead_s: 2.0,
            ..cfg.clone()
        };
        assert_eq!(lookahead_m(&c, 5.0), 3.0);
        let c = PlannerCfg {
            lookahead_s: -1.0,
            ..cfg.clone()
        };
        assert_eq!(lookahead_m(&c, 5.0), 0.0);
        let c = PlannerCfg {
            cruise_speed_mps: f64::INFINITY,
            ..cfg
        };
        assert_eq!(lookahead_m(&c, f64::INFINITY), 0.0);
    }

    #[test]
    fn inflation_lays_out_the_capsule() {
        let mut obs = Vec::new();
        let sphere = PlanObstacle::Sphere {
            center: Vec3::new(1.0, 2.0, 3.0),
            radius: 0.5,
        };
        inflate_into(&[cyl(4.0, -1.0, 0.5, 3.0), sphere], 0.25, &mut obs);
        assert_eq!(obs.len(), 2);
        let c = obs[0];
        assert_eq!(
            (c.a, c.b),
            (Vec3::new(4.0, -1.0, 0.0), Vec3::new(4.0, -1.0, 3.0))
        );
        assert_eq!(c.radius, 0.75);
        assert!((c.inv_radius - 1.0 / 0.75).abs() < 1e-15);
        assert_eq!(c.top_z, 3.25);
        assert!(!c.sphere);
        assert_eq!(c.lo, Vec3::new(3.25, -1.75, -0.75));
        assert_eq!(c.hi, Vec3::new(4.75, -0.25, 3.75));
        let s = obs[1];
        assert_eq!(
            (s.a, s.b),
            (Vec3::new(1.0, 2.0, 3.0), Vec3::new(1.0, 2.0, 3.0))
        );
        assert_eq!(s.radius, 0.75);
        assert!(s.sphere && s.top_z == f64::INFINITY);
        // A negative inflation counts as none; a point obstacle is kept once inflated.
        inflate_into(&[cyl(0.0, 0.0, 0.5, 2.0)], -1.0, &mut obs);
        assert_eq!((obs[0].radius, obs[0].top_z), (0.5, 2.0));
        inflate_into(&[cyl(0.0, 0.0, 0.0, 2.0)], 0.1, &mut obs);
        assert_eq!(obs.len(), 1);
        // Non-finite anywhere: dropped.
        inflate_into(
            &[
                cyl(0.0, 0.0, f64::INFINITY, 2.0),
                PlanObstacle::Sphere {
                    center: Vec3::new(0.0, f64::NAN, 0.0),
                    radius: 1.0,
                },
            ],
            0.0,
            &mut obs,
        );
        assert!(obs.is_empty(), "{obs:?}");
        // A sensed solid: a cylinder stands on the ground whatever its centre's z.
        let solid = Solid::Cylinder {
            center: Vec3::new(1.0, 2.0, 7.0),
            radius_m: 0.4,
            height_m: 3.0,
        };
        assert_eq!(PlanObstacle::from(solid), cyl(1.0, 2.0, 0.4, 3.0));
        let ball = Solid::Sphere {
            center: Vec3::new(1.0, 2.0, 7.0),
            radius_m: 0.4,
        };
        assert_eq!(
            PlanObstacle::from(ball),
            PlanObstacle::Sphere {
                center: Vec3::new(1.0, 2.0, 7.0),
                radius: 0.4
            }
        );
    }

    #[test]
    fn cylinder_cross_sections() {
        let mut obs = Vec::new();
        inflate_into(&[cyl(0.0, 0.0, 0.5, 4.0)], 0.5, &mut obs);
        let o = obs[0];
        assert_eq!(o.cross_section(2.0), Some(1.0));
        assert_eq!(o.cross_section(0.0), Some(1.0));
        assert_eq!(o.cross_section(4.0), Some(1.0));
        // 0.6 m beyond either end of the axis: √(1 − 0.36).
        assert!((o.cross_section(4.6).expect("cuts") - 0.8).abs() < 1e-12);
        assert!((o.cross_section(-0.6).expect("cuts") - 0.8).abs() < 1e-12);
        // A whole radius beyond: no longer cut.
        assert_eq!(o.cross_section(5.0), None);
        assert_eq!(o.cross_section(-1.0), None);
        assert_eq!(o.cross_section(7.0), None);
    }

    #[test]
    fn eq_7_terms_per_segment() {
        let mut obs = Vec::new();
        inflate_into(&[cyl(0.0, 0.0, 0.5, 4.0)], 0.5, &mut obs);
        let o = obs[0];
        // max(1 − d/r, 0) at d = 0.5 r, 0.25 r, above the top, and beyond r.
        let at = |y: f64, z: f64| o.violation(&Vec3::new(-2.0, y, z), &Vec3::new(2.0, y, z));
        assert!((at(0.5, 2.0) - 0.5).abs() < 1e-12);
        assert!((at(-0.25, 1.0) - 0.75).abs() < 1e-12);
        assert!((at(0.0, 4.6) - 0.4).abs() < 1e-12);
        assert_eq!(at(1.2, 2.0), 0.0);
        assert_eq!(at(1.0, 2.0), 0.0);
        // Segments along each axis and in either direction, each crossing the axis.
        for (p, q) in [
            (Vec3::new(0.0, -3.0, 1.0), Vec3::new(0.0, 3.0, 1.0)),
            (Vec3::new(0.0, 3.0, 1.0), Vec3::new(0.0, -3.0, 1.0)),
            (Vec3::new(3.0, 0.0, 1.0), Vec3::new(-3.0, 0.0, 1.0)),
            (Vec3::new(0.0, 0.0, 6.0), Vec3::new(0.0, 0.0, 3.0)),
            (Vec3::new(0.0, 0.0, -2.0), Vec3::new(0.0, 0.0, 0.5)),
        ] {
            assert_eq!(o.violation(&p, &q), 1.0, "{p:?}–{q:?}");
        }
        // Σ over segments and obstacles, and the length.
        inflate_into(
            &[
                cyl(0.0, 0.0, 0.5, 4.0),
                PlanObstacle::Sphere {
                    center: Vec3::new(4.0, 0.5, 2.0),
                    radius: 1.0,
                },
            ],
            0.0,
            &mut obs,
        );
        let path = [
            Vec3::new(-2.0, 0.0, 2.0),
            Vec3::new(2.0, 0.0, 2.0),
            Vec3::new(2.0, 3.0, 2.0),
            Vec3::new(6.0, 3.0, 2.0),
        ];
        let (len, vio) = measure(&path, &obs);
        assert!((len - 11.0).abs() < 1e-12);
        // Segment 1 through the cylinder (1), segment 2 at 1.5 from the sphere's centre (0),
        // the others clear.
        assert!((vio - 1.0).abs() < 1e-12, "{vio}");
        let path = [
            Vec3::new(-2.0, 0.0, 2.0),
            Vec3::new(4.0, 0.0, 2.0),
            Vec3::new(4.0, 4.0, 2.0),
        ];
        // Segment 1: cylinder 1 + sphere (d = 0.5) 0.5; segment 2: sphere (d = 0) 1.
        let (len, vio) = measure(&path, &obs);
        assert!((len - 10.0).abs() < 1e-12);
        assert!((vio - 2.5).abs() < 1e-12, "{vio}");
        assert_eq!(measure(&path[..1], &obs), (0.0, 0.0));
    }

    #[test]
    fn min_clearance_is_gap_to_the_inflated_surface() {
        let obs = [cyl(0.0, 0.0, 0.5, 4.0)];
        let path = [Vec3::new(-3.0, 2.0, 1.0), Vec3::new(3.0, 2.0, 1.0)];
        assert!((min_clearance(&path, &obs, 0.25) - 1.25).abs() < 1e-12);
        let path = [Vec3::new(-3.0, 0.5, 1.0), Vec3::new(3.0, 0.5, 1.0)];
        assert!((min_clearance(&path, &obs, 0.25) + 0.25).abs() < 1e-12);
        assert_eq!(min_clearance(&path, &[], 0.25), f64::INFINITY);
    }

    #[test]
    fn arc_length_point_skips_empty_segments() {
        let p = Vec3::new(1.0, 1.0, 1.0);
        let path = [p, p, Vec3::new(1.0, 3.0, 1.0)];
        assert_eq!(point_at_arc_length(&path, 0.0), p);
        assert_eq!(point_at_arc_length(&path, -1.0), p);
        assert_eq!(point_at_arc_length(&path, 0.5), Vec3::new(1.0, 1.5, 1.0));
        assert_eq!(point_at_arc_length(&[], 1.0), Vec3::zeros());
        assert_eq!(point_at_arc_length(&[p], 1.0), p);
    }

    #[test]
    fn clamps() {
        assert_eq!(clampf(5.0, 0.0, 1.0), 1.0);
        assert_eq!(clampf(-5.0, 0.0, 1.0), 0.0);
        assert_eq!(clampf(0.25, 0.0, 1.0), 0.25);
        assert_eq!(clampf(0.25, 2.0, 1.0), 1.0);
        let (lo, hi) = (Vec3::new(-1.0, 0.0, 2.0), Vec3::new(1.0, 5.0, 3.0));
        assert_eq!(
            clamp_box(&Vec3::new(-4.0, 2.5, 9.0), &lo, &hi),
            Vec3::new(-1.0, 2.5, 3.0)
        );
        assert_eq!(
            clamp_box(&Vec3::new(4.0, -2.5, 2.5), &lo, &hi),
            Vec3::new(1.0, 0.0, 2.5)
        );
    }

    #[test]
    fn prepare_clamps_and_refuses_degenerate_requests() {
        let obs = [cyl(0.0, 0.0, 0.5, 4.0)];
        let mut buf = Vec::new();
        let req = PlanRequest {
            start: Vec3::new(-20.0, 1.0, 5.0),
            goal: Vec3::new(3.0, 30.0, 5.0),
            obstacles: &obs,
            bounds_min: Vec3::new(-10.0, -10.0, 0.0),
            bounds_max: Vec3::new(10.0, 10.0, 12.0),
        };
        let (s, g, d) = prepare(&req, 0.5, &mut buf).expect("plans");
        assert_eq!(s, Vec3::new(-10.0, 1.0, 5.0));
        assert_eq!(g, Vec3::new(3.0, 10.0, 5.0));
        assert!((d - (169.0f64 + 81.0).sqrt()).abs() < 1e-12);
        assert_eq!(buf.len(), 1);
        assert_eq!(buf[0].radius, 1.0);
        // A non-finite start holds where it is; a non-finite goal holds at the start.
        let bad = Vec3::new(f64::NAN, 0.0, 5.0);
        let held = prepare(&PlanRequest { start: bad, ..req }, 0.5, &mut buf).expect_err("holds");
        assert!(held.waypoint.x.is_nan());
        let held = prepare(&PlanRequest { goal: bad, ..req }, 0.5, &mut buf).expect_err("holds");
        assert_eq!(held, hold_plan(Vec3::new(-10.0, 1.0, 5.0)));
        assert_eq!(held.path, vec![held.waypoint]);
        // Nothing to plan below 1e-9 m; from 1e-9 m on, a plan.
        let at = |d: f64| PlanRequest {
            start: Vec3::zeros(),
            goal: Vec3::new(d, 0.0, 0.0),
            ..req
        };
        assert!(prepare(&at(0.5e-9), 0.5, &mut buf).is_err());
        assert!(prepare(&at(1e-9), 0.5, &mut buf).is_ok());
    }

    /// Squared distance between segments by brute force: for each s the best t is the
    /// clamped projection, and the remaining function of s is convex: ternary search.
    fn brute_dist2(p1: &Vec3, q1: &Vec3, p2: &Vec3, q2: &Vec3) -> f64 {
        let d2 = q2 - p2;
        let at = |s: f64| {
            let x = p1 + (q1 - p1) * s;
            let e = d2.norm_squared();
            let t = if e > 0.0 {
                ((x - p2).dot(&d2) / e).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (x - (p2 + d2 * t)).norm_squared()
        };
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..200 {
            let m1 = lo + (hi - lo) / 3.0;
            let m2 = hi - (hi - lo) / 3.0;
            if at(m1) <= at(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        at(0.5 * (lo + hi)).min(at(0.0)).min(at(1.0))
    }

    #[test]
    fn short_segments_are_not_taken_for_parallel_ones() {
        // The parallel test is relative (denominator against 1e-12·a·e): a 10 µm segment at
        // 6° to a 2 m one is not parallel, and its far end is the closer one.
        let cases = [
            (
                [Vec3::zeros(), Vec3::new(1e-5, 1e-6, 0.0)],
                [Vec3::new(-1.0, 1.0, 0.0), Vec3::new(1.0, 1.0, 0.0)],
            ),
            // The other way round: a 10 µm segment across the end of a 1.5 m one.
            (
                [Vec3::new(0.0, -1.0, 0.0), Vec3::new(0.0, 0.5, 0.0)],
                [Vec3::new(0.0, 1.0, 0.0), Vec3::new(1e-5, 1.0, 0.0)],
            ),
        ];
        for ([p1, q1], [p2, q2]) in cases {
            let got = segment_segment_dist2(&p1, &q1, &p2, &q2);
            let want = brute_dist2(&p1, &q1, &p2, &q2);
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        assert!(
            (segment_segment_dist2(
                &Vec3::zeros(),
                &Vec3::new(1e-5, 1e-6, 0.0),
                &Vec3::new(-1.0, 1.0, 0.0),
                &Vec3::new(1.0, 1.0, 0.0)
            ) - (1.0f64 - 1e-6).powi(2))
            .abs()
                < 1e-12
        );
    }

    fn point() -> impl proptest::strategy::Strategy<Value = Vec3> {
        use proptest::prelude::*;
        (-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]
        #[test]
        fn segment_distance_equals_brute_force(
            p1 in point(), q1 in point(), p2 in point(), q2 in point(),
            k in -2.0..2.0f64, kind in 0u8..5,
        ) {
            // 0: general; 1: first a point; 2: second a point; 3: both; 4: parallel.
            let q1 = if kind == 1 || kind == 3 { p1 } else { q1 };
            let q2 = match kind {
                2 | 3 => p2,
                4 => p2 + (q1 - p1) * k,
                _ => q2,
            };
            let got = segment_segment_dist2(&p1, &q1, &p2, &q2);
            let want = brute_dist2(&p1, &q1, &p2, &q2);
            proptest::prop_assert!(
                (got - want).abs() < 1e-9 * (1.0 + want),
                "{got} vs {want} for {p1:?}–{q1:?}, {p2:?}–{q2:?}"
            );
            let swapped = segment_segment_dist2(&p2, &q2, &p1, &q1);
            proptest::prop_assert!((swapped - want).abs() < 1e-9 * (1.0 + want));
        }
    }

    #[test]
    fn parallel_and_degenerate_segments() {
        let d = segment_segment_dist2(
            &Vec3::new(0.0, 0.0, 0.0),
            &Vec3::new(1.0, 0.0, 0.0),
            &Vec3::new(0.5, 1.0, 0.0),
            &Vec3::new(3.0, 1.0, 0.0),
        );
        assert!((d - 1.0).abs() < 1e-12);
        let p = Vec3::new(0.0, 2.0, 0.0);
        let d = segment_segment_dist2(&p, &p, &Vec3::zeros(), &Vec3::new(1.0, 0.0, 0.0));
        assert!((d - 4.0).abs() < 1e-12);
    }
}

//! Flocking avoidance in the downwash cylinder (eqs 13–21): u = f_g + f_d.
//!
//! Where the paper is open, swarmhunt reads it as follows (SPEC §5):
//! - Distances are measured in cylinder-normalised coordinates, Δxy/r_sens and Δz/h_sens, so
//!   "inside the cylinder" is a norm below 1 and the bump ρ = ρ_h(|Δxy|/r_sens)·ρ_v(|Δz|/h_sens)
//!   (eqs 17–18) is zero outside it.
//! - φ_α (eq 15) acts on the σ-norm (eq 21) of that normalised offset, with d_β the σ-norm of
//!   the cylinder's edge; inside, σ(·) − 1 < 0, so the term always repels.
//! - n_ij (eq 14) is the gradient of the normalised distance. Because h_sens ≫ r_sens it points
//!   mostly sideways, which is the way out of a wake; when one drone is straight above the other
//!   the tie is broken sideways by id, so neither is pushed down into the ground.
//! - Obstacles repel along their surface normal once the gap between body and surface is below
//!   `obstacle_range_m`, with the same bump, growing as 1/gap close in so contact always loses;
//!   the gap is shortened by the reaction and braking distance of the closing speed, relative to
//!   the obstacle, and measured to the volume a moving obstacle sweeps while the hunter stops
//!   (`shared::clutter`, the same law that keeps the target clear).

pub use swarmhunt_shared::clutter::bump;
use swarmhunt_shared::clutter::{Moving, Repulsion};
use swarmhunt_shared::geometry::{Solid, Vec3, clamp_norm};
use swarmhunt_shared::scenario::AvoidanceCfg;

/// A UAV near the hunter: a hunter from V2V, or the target and uncontrolled drones sensed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Agent id, used only to break symmetric ties deterministically.
    pub id: u32,
    pub position: Vec3,
    pub velocity: Vec3,
    /// Hunters take part in velocity consensus (eq 19); other UAVs are only avoided.
    pub consensus: bool,
}

/// σ-norm of eq 21.
pub fn sigma_norm(z: f64, epsilon: f64) -> f64 {
    ((1.0 + epsilon * z * z).sqrt() - 1.0) / epsilon
}

/// σ of eq 16.
fn sigma1(z: f64) -> f64 {
    z / (1.0 + z * z).sqrt()
}

/// The avoidance law of one hunter.
#[derive(Debug, Clone)]
pub struct Flocking {
    cfg: AvoidanceCfg,
    repulsion: Repulsion,
}

/// The two terms of eq 13, for logging and tests.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AvoidanceTerms {
    pub gradient: Vec3,
    pub consensus: Vec3,
    pub obstacles: Vec3,
    /// Beyond the paper: other drones' bodies repel like obstacles, with the closing speed, so
    /// two hunters never meet even where the cylinder term (which acts sideways, against the
    /// wake) is too weak or too late.
    pub contact: Vec3,
}

impl AvoidanceTerms {
    pub fn total(&self) -> Vec3 {
        self.gradient + self.consensus + self.obstacles + self.contact
    }
}

impl Flocking {
    /// `reaction_s`: how long from sensing to acting (a control period and the attitude lag).
    pub fn new(cfg: &AvoidanceCfg, body_radius_m: f64, reaction_s: f64) -> Self {
        Self {
            cfg: cfg.clone(),
            repulsion: Repulsion::new(cfg, body_radius_m, reaction_s),
        }
    }

    /// Is `other` inside my cylinder?
    pub fn inside(&self, me: &Vec3, other: &Vec3) -> bool {
        let d = other - me;
        d.xy().norm() < self.cfg.r_sens_m && d.z.abs() < self.cfg.h_sens_m
    }

    /// The avoidance acceleration (m/s²) of a hunter `id` at `position` with `velocity`.
    pub fn accel(
        &self,
        id: u32,
        position: Vec3,
        velocity: Vec3,
        neighbours: &[Neighbour],
        obstacles: &[Moving],
    ) -> Vec3 {
        clamp_norm(
            self.terms(id, position, velocity, neighbours, obstacles)
                .total(),
            self.cfg.max_accel_mps2,
        )
    }

    /// `tracking` without the horizontal part that drives into a neighbour's cylinder (weighted
    /// by the cylinder's bump, fully from half way in). Beyond the paper: its eq 13 adds the
    /// avoidance to the tracking, and a tracking term with most of the acceleration budget can
    /// carry a hunter through a neighbour's wake towards a goal on the far side; here the
    /// avoidance has the right of way in direction too, not only in budget.
    pub fn yield_to_wakes(&self, tracking: Vec3, position: Vec3, neighbours: &[Neighbour]) -> Vec3 {
        let c = &self.cfg;
        if !c.enabled {
            return tracking;
        }
        let mut a = tracking;
        for n in neighbours {
            let d = n.position - position;
            let rho =
                bump(d.xy().norm() / c.r_sens_m, c.r_bet) * bump(d.z.abs() / c.h_sens_m, c.h_bet);
            let horizontal = Vec3::new(d.x, d.y, 0.0);
            let len = horizontal.norm();
            if rho <= 0.0 || len < 1e-9 {
                continue;
            }
            let towards = horizontal / len;
            let into = a.dot(&towards);
            if into > 0.0 {
                a -= towards * (into * (2.0 * rho).min(1.0));
            }
        }
        a
    }

    pub fn terms(
        &self,
        id: u32,
        position: Vec3,
        velocity: Vec3,
        neighbours: &[Neighbour],
        obstacles: &[Moving],
    ) -> AvoidanceTerms {
        let c = &self.cfg;
        let mut t = AvoidanceTerms::default();
        if !c.enabled {
            return t;
        }
        let d_beta = sigma_norm(1.0, c.epsilon);
        for n in neighbours {
            let d = n.position - position;
            let h = d.xy().norm() / c.r_sens_m;
            let w = d.z.abs() / c.h_sens_m;
            let rho = bump(h, c.r_bet) * bump(w, c.h_bet);
            if rho <= 0.0 {
                continue;
            }
            let z = (h * h + w * w).sqrt();
            let z_sigma = sigma_norm(z, c.epsilon);
            let phi = rho * (sigma1(z_sigma - d_beta) - 1.0);
            // Gradient of the normalised distance, pointing from me to the neighbour.
            let mut grad = Vec3::new(
                d.x / c.r_sens_m.powi(2),
                d.y / c.r_sens_m.powi(2),
                d.z / c.h_sens_m.powi(2),
            );
            if d.xy().norm() < 0.05 * c.r_sens_m {
                // Stacked: step aside, each to its own side, instead of up and down.
                let side = if id < n.id { 1.0 } else { -1.0 };
                grad = Vec3::new(side * 1.0 / c.r_sens_m, 0.0, d.z / c.h_sens_m.powi(2));
            }
            let norm = grad.norm();
            if norm > 1e-12 {
                t.gradient += grad / norm * (c.a1 * phi);
            }
            if n.consensus {
                t.consensus += (n.velocity - velocity) * (c.a2 * rho);
            }
        }
        t.obstacles = self.repulsion.accel(position, velocity, obstacles);
        let bodies: Vec<Moving> = neighbours
            .iter()
            .map(|n| {
                Moving::new(
                    Solid::Sphere {
                        center: n.position,
                        radius_m: self.repulsion.body_radius_m,
                    },
                    n.velocity,
                )
            })
            .collect();
        t.contact = self.repulsion.accel(position, velocity, &bodies);
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hunter(id: u32, p: Vec3) -> Neighbour {
        Neighbour {
            id,
            position: p,
            velocity: Vec3::zeros(),
            consensus: true,
        }
    }

    #[test]
    fn bump_and_sigma_norm_shapes() {
        assert_eq!(bump(0.1, 0.3), 1.0);
        assert!((bump(0.65, 0.3) - 0.5).abs() < 1e-12);
        assert_eq!(bump(1.2, 0.3), 0.0);
        assert!(sigma_norm(2.0, 0.1) < 2.0 && sigma_norm(2.0, 0.1) > 0.0);
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    fn assert_vec(got: Vec3, want: Vec3, what: &str) {
        assert!((got - want).norm() < 1e-9, "{what}: {got:?} != {want:?}");
    }

    #[test]
    fn eq_21_sigma_norm_by_hand() {
        // (√(1 + ε z²) − 1) / ε.
        assert_eq!(sigma_norm(0.0, 0.1), 0.0);
        assert!(close(sigma_norm(2.0, 0.1), 10.0 * (1.4f64.sqrt() - 1.0)));
        assert!(close(sigma_norm(2.0, 0.1), 1.832_159_566_199_231_8));
        assert!(close(sigma_norm(3.0, 0.5), 2.0 * (5.5f64.sqrt() - 1.0)));
        assert!(close(sigma_norm(-3.0, 0.5), sigma_norm(3.0, 0.5)));
        // Close to z²/2 for small ε·z², not to z.
        assert!((sigma_norm(0.01, 0.1) - 0.5e-4).abs() < 1e-9);
    }

    #[test]
    fn eq_16_sigma_by_hand() {
        // z / √(1 + z²): 0.75 / 1.25.
        assert!(close(sigma1(0.75), 0.6));
        assert!(close(sigma1(-0.75), -0.6));
        assert_eq!(sigma1(0.0), 0.0);
        assert!(close(sigma1(2.0), 2.0 / 5.0f64.sqrt()));
    }

    #[test]
    fn eqs_17_18_bump_is_a_raised_cosine() {
        // Between bet and 1: ½·(1 + cos(π (z − bet)/(1 − bet))). A quarter of the way down the
        // slope that is ½·(1 + cos(π/4)) ≈ 0.854, where a linear ramp would give 0.75.
        assert!(close(
            bump(0.475, 0.3),
            0.5 * (1.0 + std::f64::consts::FRAC_1_SQRT_2)
        ));
        assert!(close(
            bump(0.7, 0.6),
            0.5 * (1.0 + (std::f64::consts::PI / 4.0).cos())
        ));
        assert!(close(bump(0.3, 0.3), 1.0));
        assert!(close(bump(1.0, 0.3), 0.0));
        assert_eq!(bump(0.29, 0.3), 1.0);
        assert_eq!(bump(-0.1, 0.3), 0.0);
    }

    #[test]
    fn eqs_14_15_19_20_by_hand_with_a_moving_neighbour() {
        let f = Flocking::new(&AvoidanceCfg::default(), 0.25, 0.2);
        let me = Vec3::new(1.0, 2.0, 5.0);
        let my_velocity = Vec3::new(0.1, 0.1, 0.0);
        let n = Neighbour {
            id: 1,
            position: me + Vec3::new(0.6, 0.0, 0.7),
            velocity: Vec3::new(0.5, -0.2, 0.1),
            consensus: true,
        };
        // Cylinder 1.5 m × 3.5 m: h = 0.6/1.5 = 0.4, w = 0.7/3.5 = 0.2.
        // ρ = ρ(0.4; r_bet 0.3)·ρ(0.2; h_bet 0.6) = ½(1 + cos(π/7))·1 ≈ 0.950484.
        let rho = 0.5 * (1.0 + (std::f64::consts::PI / 7.0).cos());
        // Δp = ‖(0.4, 0.2)‖_σ = 10(√1.02 − 1), d_β = ‖1‖_σ = 10(√1.1 − 1) (eq 21, ε = 0.1).
        let dp = 10.0 * (1.02f64.sqrt() - 1.0);
        let d_beta = 10.0 * (1.1f64.sqrt() - 1.0);
        // Eq 15: φ_α = ρ·(σ(Δp − d_β) − 1) ≈ −1.29475.
        let phi = rho * (sigma1(dp - d_beta) - 1.0);
        assert!(close(phi, -1.294_748_968_630_459_2), "{phi}");
        // Eq 14: a1 φ_α n, n the unit gradient of the normalised distance, (0.6/1.5², 0, 0.7/3.5²).
        let n_ij = Vec3::new(0.6 / 2.25, 0.0, 0.7 / 12.25).normalize();
        let t = f.terms(0, me, my_velocity, &[n], &[]);
        assert_vec(t.gradient, n_ij * (3.0 * phi), "f_g");
        assert_vec(
            t.gradient,
            Vec3::new(-3.798_026_001_453_297_6, 0.0, -0.813_862_714_597_135_2),
            "f_g by number",
        );
        // Eqs 19–20: a2 ρ (p_j − p_i) with a2 = 0.4.
        assert_vec(t.consensus, (n.velocity - my_velocity) * (0.4 * rho), "f_d");
        assert_vec(
            t.consensus,
            Vec3::new(
                0.152_077_509_432_193_56,
                -0.114_058_132_074_145_17,
                0.038_019_377_358_048_39,
            ),
            "f_d by number",
        );
        // A neighbour that is not a hunter (the target) is avoided, not followed.
        let target = Neighbour {
            consensus: false,
            ..n
        };
        let t2 = f.terms(0, me, my_velocity, &[target], &[]);
        assert_vec(t2.gradient, t.gradient, "target f_g");
        assert_eq!(t2.consensus, Vec3::zeros());
        // Two neighbours add up.
        let both = f.terms(0, me, my_velocity, &[n, target], &[]);
        assert_vec(both.gradient, t.gradient * 2.0, "two f_g");
        assert_vec(both.consensus, t.consensus, "one f_d");
    }

    #[test]
    fn eq_14_direction_is_the_normalised_gradient_in_all_three_axes() {
        let cfg = AvoidanceCfg::default(); // 1.5 m × 3.5 m
        let f = Flocking::new(&cfg, 0.25, 0.2);
        let me = Vec3::new(-2.0, 1.0, 4.0);
        let d = Vec3::new(0.3, -0.4, -0.7);
        // h = 0.5/1.5, w = 0.2: ρ = ½(1 + cos(π (1/3 − 0.3)/0.7)), both in the falling part or
        // flat; n = unit(0.3/2.25, −0.4/2.25, −0.7/12.25).
        let (h, w): (f64, f64) = (0.5 / 1.5, 0.2);
        let rho = 0.5 * (1.0 + (std::f64::consts::PI * (h - 0.3) / 0.7).cos());
        let dp = sigma_norm((h * h + w * w).sqrt(), 0.1);
        let phi = rho * (sigma1(dp - sigma_norm(1.0, 0.1)) - 1.0);
        let n_ij = Vec3::new(0.3 / 2.25, -0.4 / 2.25, -0.7 / 12.25).normalize();
        let t = f.terms(3, me, Vec3::zeros(), &[hunter(1, me + d)], &[]);
        assert_vec(t.gradient, n_ij * (3.0 * phi), "f_g");
        assert!(t.gradient.x < 0.0 && t.gradient.y > 0.0 && t.gradient.z > 0.0);
    }

    #[test]
    fn eq_19_consensus_matches_a_moving_hunter_and_vanishes_when_matched() {
        let f = Flocking::new(&narrow(), 0.25, 0.2);
        let me = Vec3::new(0.0, 0.0, 5.0);
        let mut n = hunter(1, me + Vec3::new(0.2, 0.0, 0.5));
        n.velocity = Vec3::new(0.0, 1.0, 0.0);
        // Well inside both flat parts of the bumps (0.22 < 0.3, 0.14 < 0.6): ρ = 1.
        let t = f.terms(0, me, Vec3::zeros(), &[n], &[]);
        assert_vec(t.consensus, Vec3::new(0.0, 0.4, 0.0), "a2·(v_j − v_i)");
        let t = f.terms(0, me, Vec3::new(0.0, 1.0, 0.0), &[n], &[]);
        assert_vec(t.consensus, Vec3::zeros(), "matched");
    }

    #[test]
    fn stacked_hunters_step_aside_by_id() {
        let f = Flocking::new(&narrow(), 0.25, 0.2);
        let me = Vec3::new(0.0, 0.0, 5.0);
        // Straight above, 1.4 m (w = 0.4, ρ = 1): n = unit(1/0.9, 0, 1.4/3.5²) for the lower id.
        let up = hunter(1, me + Vec3::new(0.0, 0.0, 1.4));
        let d_beta = sigma_norm(1.0, 0.1);
        let phi = sigma1(sigma_norm(0.4, 0.1) - d_beta) - 1.0;
        let n_ij = Vec3::new(1.0 / 0.9, 0.0, 1.4 / 12.25).normalize();
        let t = f.terms(0, me, Vec3::zeros(), &[up], &[]);
        assert_vec(t.gradient, n_ij * (3.0 * phi), "id 0 under id 1");
        assert!(t.gradient.x < 0.0);
        // The higher id goes the other way.
        let t = f.terms(2, me, Vec3::zeros(), &[up], &[]);
        assert!(t.gradient.x > 0.0, "{t:?}");
        // Exactly at the stacking threshold (5 % of r_sens) the offset is used, not the id.
        let edge = hunter(1, me + Vec3::new(0.05 * 0.9, 0.0, 1.4));
        let t = f.terms(0, me, Vec3::zeros(), &[edge], &[]);
        let n_ij = Vec3::new(0.05 * 0.9 / 0.81, 0.0, 1.4 / 12.25).normalize();
        assert!((t.gradient.normalize() + n_ij).norm() < 1e-6, "{t:?}");
    }

    #[test]
    fn total_adds_the_four_terms() {
        let t = AvoidanceTerms {
            gradient: Vec3::new(1.0, 0.0, 0.0),
            consensus: Vec3::new(0.0, 2.0, 0.0),
            obstacles: Vec3::new(0.0, 0.0, 3.0),
            contact: Vec3::new(0.5, 0.5, 0.5),
        };
        assert_eq!(t.total(), Vec3::new(1.5, 2.5, 3.5));
    }

    #[test]
    fn inside_is_the_open_cylinder() {
        let f = Flocking::new(&narrow(), 0.25, 0.2);
        let me = Vec3::new(1.0, -1.0, 5.0);
        assert!(f.inside(&me, &(me + Vec3::new(0.5, 0.3, -2.0))));
        assert!(f.inside(&me, &me));
        // Outside radially, axially, or both; the boundary is outside.
        for d in [
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 3.6),
            Vec3::new(0.0, 0.0, -3.6),
            Vec3::new(0.0, 1.0, 4.0),
        ] {
            assert!(!f.inside(&me, &(me + d)), "{d:?}");
        }
        let origin = Vec3::zeros();
        assert!(!f.inside(&origin, &Vec3::new(0.9, 0.0, 0.0)));
        assert!(!f.inside(&origin, &Vec3::new(0.0, 0.0, 3.5)));
    }

    #[test]
    fn yield_to_wakes_drops_the_push_into_a_cylinder() {
        let f = Flocking::new(&narrow(), 0.25, 0.2);
        let me = Vec3::new(2.0, 1.0, 5.0);
        let tracking = Vec3::new(0.5, 2.0, -1.0);
        // Below and to +y: h = 0.45/0.9 = 0.5, w = 2.8/3.5 = 0.8, ρ = ρ_h·ρ_v ≈ 0.8117·0.5
        // ≈ 0.4059 < ½, so 2ρ of the push along +y goes: 2 − 2·2ρ ≈ 0.3765.
        let below = hunter(1, me + Vec3::new(0.0, 0.45, -2.8));
        assert_vec(
            f.yield_to_wakes(tracking, me, &[below]),
            Vec3::new(0.5, 0.376_510_198_141_265_96, -1.0),
            "partial",
        );
        // Level, to +y at h = 0.8: ρ ≈ 0.18826.
        let side = hunter(1, me + Vec3::new(0.0, 0.72, 0.0));
        assert_vec(
            f.yield_to_wakes(tracking, me, &[side]),
            Vec3::new(0.5, 1.246_979_603_717_467, -1.0),
            "partial, level",
        );
        // Half way in or more (ρ ≥ ½): the whole push along the offset goes.
        let near = hunter(1, me + Vec3::new(0.3, 0.0, 0.0));
        assert_vec(
            f.yield_to_wakes(tracking, me, &[near]),
            Vec3::new(0.0, 2.0, -1.0),
            "full",
        );
        // Pulling away from it, or outside the cylinder: untouched.
        let behind = hunter(1, me + Vec3::new(0.0, -0.3, 0.0));
        assert_eq!(f.yield_to_wakes(tracking, me, &[behind]), tracking);
        let out = hunter(1, me + Vec3::new(0.0, 1.0, 0.0));
        assert_eq!(f.yield_to_wakes(tracking, me, &[out]), tracking);
        // Straight above (no horizontal direction) it is skipped, down to 1e-9 m off the axis.
        for dx in [0.0, 1e-10] {
            let up = hunter(1, Vec3::new(dx, 0.0, 1.0));
            assert_eq!(
                f.yield_to_wakes(Vec3::x(), Vec3::zeros(), &[up]),
                Vec3::x(),
                "{dx}"
            );
        }
        let up = hunter(1, Vec3::new(1e-9, 0.0, 1.0));
        assert_vec(
            f.yield_to_wakes(Vec3::x(), Vec3::zeros(), &[up]),
            Vec3::zeros(),
            "1e-9 off the axis",
        );
        // Disabled: untouched.
        let off = Flocking::new(
            &AvoidanceCfg {
                enabled: false,
                ..narrow()
            },
            0.25,
            0.2,
        );
        assert_eq!(off.yield_to_wakes(tracking, me, &[near]), tracking);
    }

    /// The cylinder these tests are laid out for (0.9 m × ±3.5 m, the hovering-wake bound).
    fn narrow() -> AvoidanceCfg {
        AvoidanceCfg {
            r_sens_m: 0.9,
            ..AvoidanceCfg::default()
        }
    }

    #[test]
    fn nothing_outside_the_cylinder() {
        let f = Flocking::new(&narrow(), 0.25, 0.2);
        let me = Vec3::new(0.0, 0.0, 5.0);
        for p in [
            Vec3::new(1.0, 0.0, 5.0),
            Vec3::new(0.0, 0.0, 9.0),
            Vec3::new(0.7, 0.7, 5.0),
        ] {
            let t = f.terms(0, me, Vec3::zeros(), &[hunter(1, p)], &[]);
            assert_eq!(t.gradient + t.consensus, Vec3::zeros(), "{p:?}");
        }
        // Far enough that not even the bodies' repulsion reaches.
        let far = hunter(1, Vec3::new(1.5, 0.0, 5.0));
        assert_eq!(f.accel(0, me, Vec3::zeros(), &[far], &[]), Vec3::zeros());
    }

    #[test]
    fn two_hunters_closing_fast_repel_before_their_cylinders_meet() {
        let f = Flocking::new(&AvoidanceCfg::default(), 0.25, 0.2);
        let me = Vec3::new(0.0, 0.0, 5.0);
        let mut other = hunter(1, Vec3::new(2.0, 0.0, 5.0));
        assert_eq!(f.accel(0, me, Vec3::zeros(), &[other], &[]), Vec3::zeros());
        other.velocity = Vec3::new(-2.0, 0.0, 0.0);
        let a = f.accel(0, me, Vec3::new(1.0, 0.0, 0.0), &[other], &[]);
        assert!(a.x < -1.0, "brakes away from it: {a:?}");
    }

    #[test]
    fn a_drone_above_pushes_me_mostly_sideways() {
        let f = Flocking::new(&narrow(), 0.25, 0.2);
        let me = Vec3::new(0.0, 0.0, 5.0);
        let above = hunter(1, Vec3::new(0.2, 0.0, 6.5));
        let a = f.accel(0, me, Vec3::zeros(), &[above], &[]);
        assert!(a.x < 0.0, "away from it: {a:?}");
        assert!(a.x.abs() > a.z.abs(), "sideways more than down: {a:?}");
        // Straight above: the tie is broken sideways, in opposite directions for the two.
        let mine = f.accel(
            0,
            me,
            Vec3::zeros(),
            &[hunter(1, Vec3::new(0.0, 0.0, 6.5))],
            &[],
        );
        let theirs = f.accel(
            1,
            Vec3::new(0.0, 0.0, 6.5),
            Vec3::zeros(),
            &[hunter(0, me)],
            &[],
        );
        assert!(
            mine.x.abs() > 0.5 && (mine.x * theirs.x) < 0.0,
            "{mine:?} {theirs:?}"
        );
    }

    #[test]
    fn closer_is_stronger_and_disabled_is_zero() {
        let cfg = AvoidanceCfg::default();
        let f = Flocking::new(&cfg, 0.25, 0.2);
        let me = Vec3::zeros();
        let near = f
            .accel(
                0,
                me,
                Vec3::zeros(),
                &[hunter(1, Vec3::new(0.3, 0.0, 0.0))],
                &[],
            )
            .norm();
        let far = f
            .accel(
                0,
                me,
                Vec3::zeros(),
                &[hunter(1, Vec3::new(0.8, 0.0, 0.0))],
                &[],
            )
            .norm();
        assert!(near > far && far > 0.0);
        let off = Flocking::new(
            &AvoidanceCfg {
                enabled: false,
                ..cfg
            },
            0.25,
            0.2,
        );
        assert_eq!(
            off.accel(
                0,
                me,
                Vec3::zeros(),
                &[hunter(1, Vec3::new(0.3, 0.0, 0.0))],
                &[]
            ),
            Vec3::zeros()
        );
    }

    #[test]
    fn obstacles_push_outwards() {
        let f = Flocking::new(&AvoidanceCfg::default(), 0.25, 0.2);
        let wall = Moving::new(
            swarmhunt_shared::geometry::Solid::Cylinder {
                center: Vec3::zeros(),
                radius_m: 0.5,
                height_m: 10.0,
            },
            Vec3::zeros(),
        );
        // Hovering close in, and closing from further out: both pushed out along the normal.
        let a = f.accel(0, Vec3::new(0.85, 0.0, 5.0), Vec3::zeros(), &[], &[wall]);
        assert!(a.x > 0.0 && a.y.abs() < 1e-12, "{a:?}");
        let closing = Vec3::new(-0.5, 0.0, 0.0);
        let a = f.accel(0, Vec3::new(1.2, 0.0, 5.0), closing, &[], &[wall]);
        assert!(a.x > 0.0 && a.y.abs() < 1e-12, "{a:?}");
        assert_eq!(
            f.accel(0, Vec3::new(3.0, 0.0, 5.0), Vec3::zeros(), &[], &[wall]),
            Vec3::zeros()
        );
    }
}

//! The leader–follower baseline's motion (§7.1): "the desired trajectory generated from the
//! [observer and the obstacle avoidance] … is sent to this sliding mode position controller".
//! So the artificial potential field shapes the reference — its repulsion from obstacles, the
//! floor and other drones is a velocity added to the one that leads to the hunter's place — and
//! the sliding-mode controller tracks that reference.

use swarmhunt_shared::clutter::Moving;
use swarmhunt_shared::geometry::{Vec3, clamp_norm};
use swarmhunt_shared::scenario::{LeaderFollowerCfg, VehicleCfg};

/// Gaps closer than this (m) repel as if this close: the field is finite at contact.
const MIN_GAP_M: f64 = 0.02;

/// The repulsive velocity is held to this many times the speed limit.
const REPULSION_CAP: f64 = 2.0;

/// Sliding-mode position control with a boundary layer. The reference velocity is
/// `v_r = v_d − λ(p − p_d) + v_apf`; on the surface `s = v − v_r` (= (v − v_d) + λ(p − p_d)
/// without repulsion) the law `a = −λ(v − v_d) − K·sat(s/Φ)` makes `ṡ = −K·sat(s/Φ)` (the
/// target's acceleration and the field's rate of change are unknown and taken as zero). The
/// reference's speed is held to v_max; the output to ±a_max per axis, as the paper's limits are
/// written (±5 m/s²).
#[derive(Debug, Clone)]
pub struct SlidingMode {
    lambda: f64,
    gain: f64,
    boundary_mps: f64,
    max_speed_mps: f64,
    max_accel_mps2: f64,
}

impl SlidingMode {
    /// Its reference is held within `max_speed_mps` (at most the vehicle's).
    pub fn new(cfg: &LeaderFollowerCfg, v: &VehicleCfg, max_speed_mps: f64) -> Self {
        Self {
            lambda: cfg.smc_lambda,
            gain: cfg.smc_gain,
            boundary_mps: cfg.smc_boundary_mps,
            max_speed_mps: max_speed_mps.min(v.max_speed_mps),
            max_accel_mps2: v.max_accel_mps2,
        }
    }

    /// The acceleration (m/s²) that brings a drone at `p` moving at `v` onto `goal`, which moves
    /// at `goal_velocity`, pushed off by the field's `repulsion` (m/s).
    pub fn accel(
        &self,
        p: Vec3,
        v: Vec3,
        goal: Vec3,
        goal_velocity: Vec3,
        repulsion: Vec3,
    ) -> Vec3 {
        let (vmax, amax) = (self.max_speed_mps, self.max_accel_mps2);
        // The field's 1/ρ² grows without bound at contact; held to twice the speed limit it
        // still overrules the attraction, and the sum keeps its direction when it is held to
        // the speed limit (clipped per axis, a strong push off one obstacle would turn
        // towards the next one).
        let wanted =
            goal_velocity - (p - goal) * self.lambda + clamp_norm(repulsion, REPULSION_CAP * vmax);
        let reference = clamp_norm(wanted, vmax);
        // The equivalent control holds s still while the reference follows the goal; a held
        // reference, or one the field bends, is tracked as it is.
        let equivalent = if reference == wanted && repulsion == Vec3::zeros() {
            -(v - goal_velocity) * self.lambda
        } else {
            Vec3::zeros()
        };
        let s = v - reference;
        let switching = (s / self.boundary_mps).map(|x| -self.gain * x.clamp(-1.0, 1.0));
        (equivalent + switching).map(|a| a.clamp(-amax, amax))
    }
}

/// The repulsive potential `U = ½η(1/ρ − 1/ρ0)²` of every obstacle and drone whose gap ρ to
/// the body (surface to surface) is under ρ0; its negative gradient, `η(1/ρ − 1/ρ0)/ρ²` along
/// the outward normal, is the repulsive velocity. The paper measures to an obstacle's centre; a
/// gap to its surface is the same field for a point obstacle and the only one that works for a
/// wide one.
#[derive(Debug, Clone)]
pub struct PotentialField {
    eta: f64,
    range_m: f64,
    body_radius_m: f64,
}

impl PotentialField {
    pub fn new(cfg: &LeaderFollowerCfg, v: &VehicleCfg) -> Self {
        Self {
            eta: cfg.apf_eta,
            range_m: cfg.apf_range_m,
            body_radius_m: v.body_radius_m,
        }
    }

    /// The repulsive velocity (m/s) of a drone at `p` from `obstacles` (where they are now) and the
    /// drones at `drones`.
    pub fn accel(&self, p: Vec3, obstacles: &[Moving], drones: &[Vec3]) -> Vec3 {
        let body = self.body_radius_m;
        let from_obstacles = obstacles.iter().map(|o| {
            let (clearance, normal) = o.solid.clearance(&p);
            self.push(clearance - body, normal)
        });
        let from_drones = drones.iter().filter_map(|q| {
            let d = p - q;
            let n = d.norm();
            (n > 1e-9).then(|| self.push(n - 2.0 * body, d / n))
        });
        from_obstacles.chain(from_drones).sum()
    }

    fn push(&self, gap_m: f64, normal: Vec3) -> Vec3 {
        if gap_m >= self.range_m {
            return Vec3::zeros();
        }
        let rho = gap_m.max(MIN_GAP_M);
        normal * (self.eta * (1.0 / rho - 1.0 / self.range_m) / (rho * rho))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmhunt_shared::geometry::Solid;

    fn vehicle() -> VehicleCfg {
        VehicleCfg {
            max_speed_mps: 5.0,
            max_accel_mps2: 5.0,
            ..VehicleCfg::default()
        }
    }

    /// Double integrator under the controller from 30 m away: it arrives, and on the way it
    /// flies at, and not beyond, the speed limit and keeps within the acceleration limit.
    #[test]
    fn the_sliding_mode_brings_a_point_mass_to_its_goal_within_the_limits() {
        let smc = SlidingMode::new(&LeaderFollowerCfg::default(), &vehicle(), 5.0);
        let goal = Vec3::new(30.0, -3.0, 2.0);
        let (mut p, mut v) = (Vec3::zeros(), Vec3::zeros());
        let dt = 0.01;
        let mut fastest: f64 = 0.0;
        for _ in 0..3000 {
            let a = smc.accel(p, v, goal, Vec3::zeros(), Vec3::zeros());
            assert!(a.amax() <= 5.0 + 1e-9, "{a:?}");
            v += a * dt;
            p += v * dt;
            fastest = fastest.max(v.amax());
        }
        assert!((p - goal).norm() < 0.05, "at {p:?}");
        assert!(fastest <= 5.0 + 0.05, "{fastest} m/s");
        assert!(fastest > 4.9, "{fastest} m/s");
    }

    /// On the sliding surface the law is the equivalent control: s stays zero.
    #[test]
    fn on_the_surface_the_reaching_term_is_zero() {
        let cfg = LeaderFollowerCfg::default();
        let smc = SlidingMode::new(&cfg, &vehicle(), 5.0);
        let lambda = cfg.smc_lambda;
        // e = 1, ė = −λ·e: s = 0, and a = −λ·ė = λ².
        let a = smc.accel(
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(-lambda, 0.0, 0.0),
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::zeros(),
        );
        assert!(
            (a - Vec3::new(lambda * lambda, 0.0, 0.0)).norm() < 1e-12,
            "{a:?}"
        );
        // Off the surface the switching term pushes back with K·s/Φ inside the layer.
        let off = smc.accel(
            Vec3::zeros(),
            Vec3::new(0.3, 0.0, 0.0),
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::zeros(),
        );
        let expected = -lambda * 0.3 - cfg.smc_gain * 0.3 / cfg.smc_boundary_mps;
        assert!((off.x - expected).abs() < 1e-12, "{off:?}");
    }

    #[test]
    fn the_field_repels_along_the_normal_and_only_within_range() {
        let cfg = LeaderFollowerCfg::default();
        let field = PotentialField::new(&cfg, &vehicle());
        let body = vehicle().body_radius_m;
        let post = Moving::new(
            Solid::Cylinder {
                center: Vec3::zeros(),
                radius_m: 0.5,
                height_m: 10.0,
            },
            Vec3::zeros(),
        );
        // Gap 0.5 m: η(1/0.5 − 1/ρ0)/0.25, straight out along +x.
        let p = Vec3::new(0.5 + body + 0.5, 0.0, 3.0);
        let a = field.accel(p, &[post], &[]);
        let expected = cfg.apf_eta * (2.0 - 1.0 / cfg.apf_range_m) / 0.25;
        assert!((a - Vec3::new(expected, 0.0, 0.0)).norm() < 1e-9, "{a:?}");
        let far = Vec3::new(0.5 + body + cfg.apf_range_m + 0.01, 0.0, 3.0);
        assert_eq!(field.accel(far, &[post], &[]), Vec3::zeros());
        // A drone 0.5 m below (gap 0.5 − 2·body) pushes up.
        let up = field.accel(Vec3::zeros(), &[], &[Vec3::new(0.0, 0.0, -0.5)]);
        assert!(up.z > 0.0 && up.x == 0.0 && up.y == 0.0, "{up:?}");
        // Closer is stronger.
        let nearer = Vec3::new(0.5 + body + 0.25, 0.0, 3.0);
        assert!(field.accel(nearer, &[post], &[]).x > a.x);
    }
}

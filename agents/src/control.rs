//! Cascade PI position controller (eqs 23–28): e = Kpx·x + v, u = −Kpv·e − Kiv·∫e dt, with
//! u read as an acceleration in units of g, the avoidance acceleration added (with priority: the
//! tracking term gets what is left of the acceleration limit), saturated to the vehicle's
//! acceleration (by norm, or per axis with `control.accel_limit = "per_axis"`), tilt and thrust
//! limits.

use swarmhunt_shared::GRAVITY;
use swarmhunt_shared::domain::AttitudeCmd;
use swarmhunt_shared::geometry::{Vec3, attitude_for_accel, clamp_norm, v3};
use swarmhunt_shared::scenario::{AccelLimit, ControlCfg, VehicleCfg};

/// Below this avoidance acceleration (m/s²) the integrator runs.
const AVOIDANCE_QUIET_MPS2: f64 = 0.2;
/// How hard (1/s) the governor brakes a drone above its speed cap.
const GOVERNOR_GAIN: f64 = 2.0;

/// The integrating controller of one hunter.
#[derive(Debug, Clone)]
pub struct CascadePi {
    kpx: Vec3,
    kpv: Vec3,
    kiv: Vec3,
    integral_limit: f64,
    integral: Vec3,
    mass_kg: f64,
    max_tilt: f64,
    max_thrust_n: f64,
    max_accel: f64,
    accel_limit: AccelLimit,
    catch_up_mps: f64,
    /// The acceleration (m/s², gravity not included) of the last setpoint: what a learned
    /// policy imitating this controller would have to output (`swarmhunt.env`'s action).
    last_accel: Vec3,
}

impl CascadePi {
    pub fn new(c: &ControlCfg, v: &VehicleCfg) -> Self {
        Self {
            kpx: v3(c.kpx),
            kpv: v3(c.kpv),
            kiv: v3(c.kiv),
            integral_limit: c.integral_limit,
            integral: Vec3::zeros(),
            mass_kg: v.mass_kg,
            max_tilt: v.max_tilt_deg.to_radians(),
            max_thrust_n: v.max_thrust_ratio * v.mass_kg * GRAVITY,
            max_accel: v.max_accel_mps2,
            accel_limit: c.accel_limit,
            catch_up_mps: f64::INFINITY,
            last_accel: Vec3::zeros(),
        }
    }

    /// Caps the speed the tracking may drive the drone to at the reference's speed plus
    /// `catch_up_mps` (the hunter's cruise speed).
    pub fn with_speed_cap(mut self, catch_up_mps: f64) -> Self {
        self.catch_up_mps = catch_up_mps;
        self
    }

    pub fn reset(&mut self) {
        self.integral = Vec3::zeros();
    }

    /// The acceleration the last setpoint was made from (`attitude_for_accel` of it, yaw 0).
    pub fn last_accel(&self) -> Vec3 {
        self.last_accel
    }

    /// The setpoint that drives `position`/`velocity` to `reference` (moving at `reference_velocity`),
    /// plus `extra_accel` (m/s², the avoidance term), over one control period `dt`.
    pub fn next_setpoint(
        &mut self,
        position: Vec3,
        velocity: Vec3,
        reference: Vec3,
        reference_velocity: Vec3,
        extra_accel: Vec3,
        dt: f64,
    ) -> AttitudeCmd {
        self.next_setpoint_shaped(
            position,
            velocity,
            reference,
            reference_velocity,
            extra_accel,
            dt,
            |a| a,
        )
    }

    /// [`Self::next_setpoint`] with the tracking acceleration passed through `shape` before the
    /// avoidance is added (the hunter removes the part that pushes into a nearby obstacle).
    #[allow(clippy::too_many_arguments)]
    pub fn next_setpoint_shaped(
        &mut self,
        position: Vec3,
        velocity: Vec3,
        reference: Vec3,
        reference_velocity: Vec3,
        extra_accel: Vec3,
        dt: f64,
        shape: impl Fn(Vec3) -> Vec3,
    ) -> AttitudeCmd {
        let x = position - reference;
        let v = velocity - reference_velocity;
        let e = self.kpx.component_mul(&x) + v;
        let limit = Vec3::repeat(self.integral_limit);
        // Conditional integration (anti-windup beyond the clamp): while avoidance holds the
        // drone off its reference the error is not the controller's to remove, and integrating
        // it would release as a sprint once the way is clear.
        if extra_accel.norm() < AVOIDANCE_QUIET_MPS2 {
            self.integral = (self.integral + e * dt).inf(&limit).sup(&-limit);
        }
        let u = -self.kpv.component_mul(&e) - self.kiv.component_mul(&self.integral);
        // Avoidance first: it gets the acceleration it asks for, tracking the rest of the
        // budget, so near an obstacle the tracking term can never out-push the repulsion.
        let avoid = clamp_norm(extra_accel, self.max_accel);
        let mut tracking = u * GRAVITY;
        // A speed governor: the tracking never drives the drone faster than the reference moves
        // plus `catch_up_mps`, so a hunter that fell behind does not sprint through clutter.
        let cap = reference_velocity.norm() + self.catch_up_mps;
        let speed = velocity.norm();
        if speed > cap {
            let along = velocity / speed;
            let push = tracking.dot(&along);
            if push > 0.0 {
                tracking -= along * push;
            }
            tracking -= along * ((speed - cap) * GOVERNOR_GAIN);
        }
        let tracking = shape(tracking);
        let accel = match self.accel_limit {
            AccelLimit::Norm => clamp_norm(tracking, self.max_accel - avoid.norm()) + avoid,
            // Each axis within ±a_max, avoidance first on each.
            AccelLimit::PerAxis => {
                let m = self.max_accel;
                let avoid = extra_accel.map(|a| a.max(-m).min(m));
                let room = avoid.map(|a| m - a.abs());
                tracking.zip_map(&room, |t, r| t.max(-r).min(r)) + avoid
            }
        };
        self.last_accel = accel;
        let (roll, pitch, thrust_n) =
            attitude_for_accel(accel, 0.0, self.mass_kg, self.max_tilt, self.max_thrust_n);
        AttitudeCmd {
            roll,
            pitch,
            yaw: 0.0,
            thrust_n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmhunt_shared::geometry::thrust_axis;

    /// Flies the controller against the same first-order attitude lag and point-mass dynamics
    /// as the world (without drag), `seconds` long; returns the position trace per tick.
    fn fly(step: Vec3, seconds: f64) -> Vec<Vec3> {
        let goal = Vec3::new(0.0, 0.0, 5.0) + step;
        fly_after(&ControlCfg::default(), seconds, |_| (goal, Vec3::zeros()))
    }

    /// Flies gains `c` from rest at (0, 0, 5) after a moving reference (`reference(t)`: its
    /// position and velocity), `seconds` long; returns the tracking error per tick.
    fn fly_after(
        c: &ControlCfg,
        seconds: f64,
        reference: impl Fn(f64) -> (Vec3, Vec3),
    ) -> Vec<Vec3> {
        let v = VehicleCfg {
            drag_coeff: 0.0,
            ..Default::default()
        };
        let mut pi = CascadePi::new(c, &v);
        let (dt, h) = (0.1, 0.002);
        let (mut p, mut vel, mut att) = (Vec3::new(0.0, 0.0, 5.0), Vec3::zeros(), Vec3::zeros());
        let mut trace = Vec::new();
        for k in 0..(seconds / dt) as usize {
            let (r, rv) = reference(k as f64 * dt);
            let sp = pi.next_setpoint(p, vel, r, rv, Vec3::zeros(), dt);
            for _ in 0..(dt / h) as usize {
                att += (Vec3::new(sp.roll, sp.pitch, sp.yaw) - att) * (h / v.attitude_tau_s);
                let a = thrust_axis(att.x, att.y, att.z) * (sp.thrust_n / v.mass_kg)
                    - Vec3::new(0.0, 0.0, GRAVITY);
                vel += a * h;
                p += vel * h;
            }
            trace.push(p - reference((k + 1) as f64 * dt).0);
        }
        trace
    }

    /// The paper's gains, eqs 26–28, with a wide anti-windup clamp.
    fn paper() -> ControlCfg {
        ControlCfg {
            kpx: [0.95, 0.95, 1.0],
            kpv: [0.08, 0.08, 0.3],
            kiv: [0.02, 0.02, 0.02],
            integral_limit: 5.0,
            ..ControlCfg::default()
        }
    }

    fn controller(c: &ControlCfg) -> CascadePi {
        CascadePi::new(c, &VehicleCfg::default())
    }

    /// The acceleration (m/s², gravity removed) a command asks of a drone of `VehicleCfg`'s
    /// mass: the inverse of `attitude_for_accel` while no tilt or thrust limit binds.
    fn accel_of(cmd: &AttitudeCmd) -> Vec3 {
        let mass = VehicleCfg::default().mass_kg;
        thrust_axis(cmd.roll, cmd.pitch, cmd.yaw) * (cmd.thrust_n / mass)
            - Vec3::new(0.0, 0.0, GRAVITY)
    }

    fn assert_close(got: Vec3, want: Vec3, what: &str) {
        assert!((got - want).norm() < 1e-9, "{what}: {got:?} != {want:?}");
    }

    /// ∫e dt as the controller holds it: what one more step at zero error (position on the
    /// reference, no relative velocity) asks for is −K_iv·∫e (eq 24), in g.
    fn integral_of(pi: &CascadePi, kiv: [f64; 3]) -> Vec3 {
        let p = Vec3::new(0.0, 0.0, 5.0);
        let a = accel_of(&pi.clone().next_setpoint(
            p,
            Vec3::zeros(),
            p,
            Vec3::zeros(),
            Vec3::zeros(),
            0.1,
        )) / GRAVITY;
        Vec3::new(-a.x / kiv[0], -a.y / kiv[1], -a.z / kiv[2])
    }

    #[test]
    fn eqs_23_24_by_hand_with_the_papers_gains() {
        let mut pi = controller(&paper());
        let (p, vel) = (Vec3::new(1.0, -2.0, 5.5), Vec3::new(0.1, 0.2, -0.1));
        let (r, rv) = (Vec3::new(0.0, 0.0, 5.0), Vec3::new(0.3, 0.0, 0.0));
        // x = (1, −2, 0.5), v = (−0.2, 0.2, −0.1); eq 23: e = Kpx·x + v = (0.75, −1.7, 0.4).
        // One step of 0.1 s: ∫e = (0.075, −0.17, 0.04). Eq 24: u = −Kpv·e − Kiv·∫e
        // = (−0.06 − 0.0015, 0.136 + 0.0034, −0.12 − 0.0008), in g.
        let a = accel_of(&pi.next_setpoint(p, vel, r, rv, Vec3::zeros(), 0.1));
        assert_close(
            a,
            Vec3::new(-0.0615, 0.1394, -0.1208) * GRAVITY,
            "first step",
        );
        // Second step, same error: ∫e doubles, only the integral part changes.
        let a = accel_of(&pi.next_setpoint(p, vel, r, rv, Vec3::zeros(), 0.1));
        assert_close(
            a,
            Vec3::new(-0.063, 0.1428, -0.1216) * GRAVITY,
            "second step",
        );
        assert_close(
            integral_of(&pi, paper().kiv),
            Vec3::new(0.15, -0.34, 0.08),
            "∫e",
        );
        // Reset empties the integrator.
        pi.reset();
        assert_close(integral_of(&pi, paper().kiv), Vec3::zeros(), "after reset");
    }

    #[test]
    fn eq_24_integral_removes_a_constant_disturbance() {
        // A point mass with a constant push of 0.5 m/s² along x and −0.3 m/s² along z, the
        // controller's acceleration applied directly. The proportional terms alone would leave
        // an offset of 0.5 / (g·Kpv·Kpx) ≈ 0.7 m; the integral of eq 24 takes it to zero.
        let mut pi = controller(&ControlCfg::default());
        let disturbance = Vec3::new(0.5, 0.0, -0.3);
        let goal = Vec3::new(0.0, 0.0, 5.0);
        let (mut p, mut v) = (goal, Vec3::zeros());
        let dt = 0.05;
        for _ in 0..(80.0 / dt) as usize {
            let a = accel_of(&pi.next_setpoint(p, v, goal, Vec3::zeros(), Vec3::zeros(), dt));
            v += (a + disturbance) * dt;
            p += v * dt;
        }
        assert!((p - goal).norm() < 0.02, "offset {:?}", p - goal);
        // The integrator holds the disturbance: −Kiv·∫e·g = −disturbance.
        let kiv = ControlCfg::default().kiv;
        let held = integral_of(&pi, kiv);
        let want = Vec3::new(0.5 / (kiv[0] * GRAVITY), 0.0, -0.3 / (kiv[2] * GRAVITY));
        assert!(
            (held - want).norm() < 0.05 * want.norm(),
            "{held:?} vs {want:?}"
        );
    }

    #[test]
    fn the_integral_is_clamped_both_ways() {
        let c = ControlCfg {
            kpx: [1.0; 3],
            integral_limit: 0.1,
            ..paper()
        };
        let mut pi = controller(&c);
        let r = Vec3::new(0.0, 0.0, 5.0);
        // e = (1, −1, 0.05); after 1 s the unclamped ∫e would be e.
        pi.next_setpoint(
            r + Vec3::new(1.0, -1.0, 0.05),
            Vec3::zeros(),
            r,
            Vec3::zeros(),
            Vec3::zeros(),
            1.0,
        );
        assert_close(
            integral_of(&pi, c.kiv),
            Vec3::new(0.1, -0.1, 0.05),
            "clamped",
        );
    }

    #[test]
    fn avoidance_above_the_quiet_level_stops_the_integrator() {
        let r = Vec3::new(0.0, 0.0, 5.0);
        let p = r + Vec3::new(1.0, 0.0, 0.0);
        let kiv = paper().kiv;
        for (extra, integrates) in [(0.1, true), (0.2, false), (0.3, false)] {
            let mut pi = controller(&paper());
            pi.next_setpoint(
                p,
                Vec3::zeros(),
                r,
                Vec3::zeros(),
                Vec3::new(0.0, extra, 0.0),
                0.1,
            );
            let want = if integrates { 0.095 } else { 0.0 };
            assert_close(
                integral_of(&pi, kiv),
                Vec3::new(want, 0.0, 0.0),
                &format!("extra {extra}"),
            );
        }
    }

    #[test]
    fn avoidance_has_the_right_of_way_in_the_acceleration_budget() {
        let c = ControlCfg {
            kiv: [0.0; 3],
            // The arithmetic below is worked with these gains, not the defaults'.
            kpv: [0.24, 0.24, 0.3],
            ..ControlCfg::default()
        };
        let r = Vec3::new(0.0, 0.0, 5.0);
        // Tracking asks for 0.24·9.5·g ≈ 22 m/s² along +y; the budget is 5 m/s².
        let p = r - Vec3::new(0.0, 10.0, 0.0);
        let mut pi = controller(&c);
        let a = pi.next_setpoint(p, Vec3::zeros(), r, Vec3::zeros(), Vec3::x() * 3.0, 0.1);
        assert_close(accel_of(&a), Vec3::new(3.0, 2.0, 0.0), "3 + what is left");
        // Avoidance alone beyond the budget: clamped to it, nothing left for tracking.
        let a = pi.next_setpoint(p, Vec3::zeros(), r, Vec3::zeros(), Vec3::x() * 7.0, 0.1);
        assert_close(accel_of(&a), Vec3::new(5.0, 0.0, 0.0), "all avoidance");
        // The shape acts on the tracking only, before the avoidance is added.
        let a = pi.next_setpoint_shaped(
            r + Vec3::new(0.0, 0.0, 0.5),
            Vec3::zeros(),
            r,
            Vec3::zeros(),
            Vec3::x(),
            0.1,
            |t| Vec3::new(t.x, t.y, 0.5 * t.z),
        );
        assert_close(
            accel_of(&a),
            Vec3::new(1.0, 0.0, -0.5 * 0.3 * 0.5 * GRAVITY),
            "shaped",
        );
    }

    #[test]
    fn per_axis_limit_holds_each_axis_to_a_max_avoidance_first() {
        // The paper profile's a_max (control.accel_limit = per_axis): each axis within ±5 m/s²
        // on its own, the avoidance first on each axis and the tracking in what is left there.
        let c = ControlCfg {
            kiv: [0.0; 3],
            accel_limit: AccelLimit::PerAxis,
            ..ControlCfg::default()
        };
        // A wider tilt than the default 35°, so the attitude can carry (5, −5) m/s² (35.8°).
        let vehicle = VehicleCfg {
            max_tilt_deg: 45.0,
            ..VehicleCfg::default()
        };
        let mut pi = CascadePi::new(&c, &vehicle);
        let r = Vec3::new(0.0, 0.0, 5.0);
        // 10 m off along −x and +y: tracking = −0.24·0.95·(−10, 10, 0)·g ≈ (22, −22, 0) m/s².
        let p = r + Vec3::new(-10.0, 10.0, 0.0);
        let a = pi.next_setpoint(p, Vec3::zeros(), r, Vec3::zeros(), Vec3::zeros(), 0.1);
        // Per axis, not the vector's norm (that would be (3.54, −3.54, 0)).
        assert_close(
            accel_of(&a),
            Vec3::new(5.0, -5.0, 0.0),
            "each axis at a_max",
        );
        // Avoidance (−7, 3, 0): x clamped to −5 and nothing left there for the tracking; y keeps
        // its 3 and the tracking gets the 2 left, against it.
        let extra = Vec3::new(-7.0, 3.0, 0.0);
        let a = pi.next_setpoint(p, Vec3::zeros(), r, Vec3::zeros(), extra, 0.1);
        assert_close(accel_of(&a), Vec3::new(-5.0, 1.0, 0.0), "avoidance first");
        // Vertically: 10 m low asks 0.3·10·g up; avoidance −2 leaves it 3 of the 5.
        let p = r - Vec3::new(0.0, 0.0, 10.0);
        let extra = Vec3::new(0.0, 0.0, -2.0);
        let a = pi.next_setpoint(p, Vec3::zeros(), r, Vec3::zeros(), extra, 0.1);
        assert_close(accel_of(&a), Vec3::new(0.0, 0.0, 1.0), "vertical");
        // The default (norm) limit on the same first request, for contrast.
        let mut norm = CascadePi::new(
            &ControlCfg {
                accel_limit: AccelLimit::Norm,
                ..c
            },
            &vehicle,
        );
        let p = r + Vec3::new(-10.0, 10.0, 0.0);
        let a = norm.next_setpoint(p, Vec3::zeros(), r, Vec3::zeros(), Vec3::zeros(), 0.1);
        let h = 5.0 / 2f64.sqrt();
        assert_close(accel_of(&a), Vec3::new(h, -h, 0.0), "norm");
    }

    #[test]
    fn the_speed_governor_brakes_above_the_cap() {
        let c = ControlCfg {
            kiv: [0.0; 3],
            // The arithmetic below is worked with these gains, not the defaults'.
            kpv: [0.24, 0.24, 0.3],
            ..ControlCfg::default()
        };
        let r = Vec3::new(0.0, 0.0, 5.0);
        let rv = Vec3::new(0.0, 0.5, 0.0);
        // Cap = |rv| + 1 = 1.5 m/s. Flying at 2 m/s along +x, 5 m behind the reference along x
        // and 1 m past it along y: e = (−4.75 + 2, 0.95 − 0.5, 0) = (−2.75, 0.45, 0).
        // Tracking = −0.24·e·g: its push along +x (the velocity) is dropped, and it brakes by
        // (2 − 1.5)·2 = 1 m/s²; its y part is kept.
        let mut pi = controller(&c).with_speed_cap(1.0);
        let p = r + Vec3::new(-5.0, 1.0, 0.0);
        let a = pi.next_setpoint(p, Vec3::x() * 2.0, r, rv, Vec3::zeros(), 0.1);
        assert_close(
            accel_of(&a),
            Vec3::new(-1.0, -0.24 * 0.45 * GRAVITY, 0.0),
            "above the cap",
        );
        // Faster still, 3 m/s: (3 − 1.5)·2 = 3 m/s² of braking.
        let a = pi.next_setpoint(p, Vec3::x() * 3.0, r, rv, Vec3::zeros(), 0.1);
        assert_close(
            accel_of(&a),
            Vec3::new(-3.0, -0.24 * 0.45 * GRAVITY, 0.0),
            "well above the cap",
        );
        // Exactly at the cap: the tracking is left alone.
        let a = pi.next_setpoint(p, Vec3::x() * 1.5, r, rv, Vec3::zeros(), 0.1);
        let want = Vec3::new(0.24 * 3.25, -0.24 * 0.45, 0.0) * GRAVITY;
        assert_close(accel_of(&a), clamp_norm(want, 5.0), "at the cap");
        // Above the cap but the tracking already brakes: only the extra braking is added.
        let p = r + Vec3::new(5.0, 1.0, 0.0);
        let a = pi.next_setpoint(p, Vec3::x() * 2.0, r, rv, Vec3::zeros(), 0.1);
        let tracking = Vec3::new(-0.24 * (4.75 + 2.0), -0.24 * 0.45, 0.0) * GRAVITY;
        assert_close(
            accel_of(&a),
            clamp_norm(tracking - Vec3::x(), 5.0),
            "braking already",
        );
        // Without a cap nothing changes.
        let mut free = controller(&c);
        let a = free.next_setpoint(p, Vec3::x() * 2.0, r, rv, Vec3::zeros(), 0.1);
        assert_close(accel_of(&a), clamp_norm(tracking, 5.0), "no cap");
    }

    #[test]
    fn position_steps_settle_without_overshoot_or_offset() {
        for step in [
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, -3.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0),
            Vec3::new(2.0, 2.0, -1.0),
        ] {
            let trace = fly(step, 30.0);
            let axis = step.normalize();
            // Error along the step direction starts at −|step|; overshoot is its positive excursion.
            let overshoot = trace.iter().map(|e| e.dot(&axis)).fold(f64::MIN, f64::max);
            assert!(
                overshoot <= 0.2 * step.norm(),
                "{step:?}: overshoot {overshoot}"
            );
            let last = trace.last().expect("trace").norm();
            assert!(last < 0.01, "{step:?}: steady-state error {last}");
        }
    }

    /// A vertex that turns (a target circling at 1 m/s on a 1 m radius, 1 m/s² towards the
    /// centre, as an evader swerves): the velocity feedforward does not foresee the turn, and the
    /// default velocity loop trails it by 0.40 m, most of the capture tolerance; the stiffer one
    /// `evader-walkers` flies (Kpv 0.32, its file) by 0.28 m.
    #[test]
    fn a_stiffer_velocity_loop_follows_a_turning_vertex_closer() {
        let circle = |t: f64| {
            let (s, c) = t.sin_cos();
            let centre = Vec3::new(-1.0, 0.0, 5.0);
            (centre + Vec3::new(c, s, 0.0), Vec3::new(-s, c, 0.0))
        };
        let trails = |c: &ControlCfg| {
            let trace = fly_after(c, 40.0, circle);
            trace[200..].iter().map(|e| e.norm()).fold(0.0, f64::max)
        };
        let default = trails(&ControlCfg::default());
        let stiffer = trails(&ControlCfg {
            kpv: [0.32; 3],
            ..ControlCfg::default()
        });
        assert!(
            (0.38..0.42).contains(&default),
            "the default trails by {default:.3} m"
        );
        assert!(stiffer < 0.3, "Kpv 0.32 trails by {stiffer:.3} m");
    }
}

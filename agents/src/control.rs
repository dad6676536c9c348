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
        let v = VehicleCfg {
            drag_coeff: 0.0,
            ..Default::default()
        };
        let mut pi = CascadePi::new(&ControlCfg::default(), &v);
        let (dt, h) = (0.1, 0.002);
        let (mut p, mut vel, mut att) = (Vec3::new(0.0, 0.0, 5.0), Vec3::zeros(), Vec3::zeros());
        let goal = p + step;
        let mut trace = Vec::new();
        for _ in 0..(seconds / dt) as usize {
            let sp = pi.next_setpoint(p, vel, goal, Vec3::zeros(), Vec3::zeros(), dt);
            for _ in 0..(dt / h) as usize {
                att += (Vec3::new(sp.roll, sp.pitch, sp.yaw) - att) * (h / v.attitude_tau_s);
                let a = thrust_axis(att.x, att.y, att.z) * (sp.thrust_n / v.mass_kg)
                    - Vec3::new(0.0, 0.0, GRAVITY);
                vel += a * h;
                p += vel * h;
            }
            trace.push(p - goal);
        }
        trace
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
}

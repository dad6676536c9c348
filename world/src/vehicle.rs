//! Quadrotor translational dynamics with a first-order attitude inner loop (SPEC §4):
//! m·a = R(φ,θ,ψ)·[0,0,T] − m·g·e3 − c·v + m·a_downwash·b3.

use swarmhunt_shared::GRAVITY;
use swarmhunt_shared::geometry::{Vec3, thrust_axis};
use swarmhunt_shared::scenario::VehicleCfg;

pub use swarmhunt_shared::domain::AttitudeCmd;

/// The physical state of one drone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
    pub position: Vec3,
    pub velocity: Vec3,
    /// roll, pitch, yaw (rad)
    pub attitude: Vec3,
    pub thrust_n: f64,
}

impl VehicleState {
    /// At rest at `position`: hovering in the air, idle on the ground.
    pub fn at_rest(position: Vec3, v: &VehicleCfg) -> Self {
        let thrust_n = if position.z > 1e-6 {
            v.mass_kg * GRAVITY
        } else {
            0.0
        };
        Self {
            position,
            velocity: Vec3::zeros(),
            attitude: Vec3::zeros(),
            thrust_n,
        }
    }

    pub fn thrust_axis(&self) -> Vec3 {
        thrust_axis(self.attitude.x, self.attitude.y, self.attitude.z)
    }

    pub fn on_ground(&self) -> bool {
        self.position.z <= 1e-9
    }
}

/// What one physics step reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// Vertical speed (m/s, positive) when the drone touched the ground this step, if it did.
    pub touchdown_speed: Option<f64>,
    /// The thrust axis of the attitude the step ended at: the next step's downwash needs it
    /// again, and its sines and cosines are most of a step's cost.
    pub thrust_axis: Vec3,
}

/// Max thrust (N) of the vehicle.
pub fn max_thrust_n(v: &VehicleCfg) -> f64 {
    v.max_thrust_ratio * v.mass_kg * GRAVITY
}

/// Advances `s` by `dt` under `cmd`, the downwash acceleration `downwash_az` (m/s² along the
/// thrust axis, negative = down) and the air's velocity `wind` (m/s: drag acts on the velocity
/// relative to the air). Semi-implicit Euler; the attitude follows its command through a
/// first-order lag of time constant `attitude_tau_s`, limited to the max tilt.
pub fn step(
    s: &mut VehicleState,
    cmd: &AttitudeCmd,
    downwash_az: f64,
    wind: Vec3,
    dt: f64,
    v: &VehicleCfg,
) -> StepReport {
    let max_tilt = v.max_tilt_deg.to_radians();
    let alpha = (dt / v.attitude_tau_s).min(1.0);
    let target = Vec3::new(
        cmd.roll.clamp(-max_tilt, max_tilt),
        cmd.pitch.clamp(-max_tilt, max_tilt),
        cmd.yaw,
    );
    s.attitude += (target - s.attitude) * alpha;
    s.thrust_n = cmd.thrust_n.clamp(0.0, max_thrust_n(v));

    let axis = s.thrust_axis();
    let accel = axis * (s.thrust_n / v.mass_kg + downwash_az)
        - Vec3::new(0.0, 0.0, GRAVITY)
        - (s.velocity - wind) * (v.drag_coeff / v.mass_kg);
    s.velocity += accel * dt;
    s.position += s.velocity * dt;

    let mut report = StepReport {
        thrust_axis: axis,
        ..StepReport::default()
    };
    if s.position.z < 0.0 {
        let was_airborne = s.position.z - s.velocity.z * dt > 1e-9;
        if was_airborne {
            report.touchdown_speed = Some(-s.velocity.z);
        }
        s.position.z = 0.0;
        // The ground holds the drone: no sinking, no sliding.
        s.velocity = Vec3::zeros();
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_thrust_holds_altitude() {
        let v = VehicleCfg {
            drag_coeff: 0.0,
            ..Default::default()
        };
        let mut s = VehicleState::at_rest(Vec3::new(0.0, 0.0, 5.0), &v);
        let cmd = AttitudeCmd {
            thrust_n: v.mass_kg * GRAVITY,
            ..Default::default()
        };
        for _ in 0..1000 {
            step(&mut s, &cmd, 0.0, Vec3::zeros(), 0.002, &v);
        }
        assert!((s.position.z - 5.0).abs() < 1e-9);
    }

    #[test]
    fn a_drone_left_to_itself_in_a_wind_drifts_up_to_the_winds_speed() {
        let v = VehicleCfg::default();
        let mut s = VehicleState::at_rest(Vec3::new(0.0, 0.0, 5.0), &v);
        let cmd = AttitudeCmd {
            thrust_n: v.mass_kg * GRAVITY,
            ..Default::default()
        };
        let wind = Vec3::new(2.0, -1.0, 0.0);
        // Drag's time constant is m / c = 15 s: after 10 of them the drift is the wind.
        for _ in 0..75_000 {
            step(&mut s, &cmd, 0.0, wind, 0.002, &v);
        }
        assert!((s.velocity - wind).norm() < 1e-3, "{:?}", s.velocity);
        let mut calm = VehicleState::at_rest(Vec3::new(0.0, 0.0, 5.0), &v);
        step(&mut calm, &cmd, 0.0, Vec3::zeros(), 0.002, &v);
        assert_eq!(calm.velocity, Vec3::zeros());
    }

    #[test]
    fn tilt_is_limited_and_lags() {
        let v = VehicleCfg::default();
        let mut s = VehicleState::at_rest(Vec3::new(0.0, 0.0, 5.0), &v);
        let cmd = AttitudeCmd {
            pitch: 1.2,
            thrust_n: v.mass_kg * GRAVITY,
            ..Default::default()
        };
        step(&mut s, &cmd, 0.0, Vec3::zeros(), 0.002, &v);
        assert!(s.attitude.y < 0.05, "lagged: {}", s.attitude.y);
        for _ in 0..500 {
            step(&mut s, &cmd, 0.0, Vec3::zeros(), 0.002, &v);
        }
        assert!(
            (s.attitude.y - v.max_tilt_deg.to_radians()).abs() < 1e-4,
            "{}",
            s.attitude.y
        );
        assert!(s.velocity.x > 0.0);
    }

    #[test]
    fn a_free_fall_lands_hard() {
        let v = VehicleCfg::default();
        let mut s = VehicleState::at_rest(Vec3::new(0.0, 0.0, 2.0), &v);
        let cmd = AttitudeCmd::default();
        let mut touchdown = None;
        for _ in 0..2000 {
            if let Some(speed) = step(&mut s, &cmd, 0.0, Vec3::zeros(), 0.002, &v).touchdown_speed {
                touchdown = Some(speed);
            }
        }
        assert!(touchdown.expect("it lands") > 5.0);
        assert_eq!(s.position.z, 0.0);
    }
}

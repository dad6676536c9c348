//! The world's own position controller: flies the target along its behaviour and a hunter's
//! drone in failsafe. A PD on position with gravity compensation, run once per control period.

use swarmhunt_shared::clutter::{Moving, slide_along};
use swarmhunt_shared::geometry::{Vec3, attitude_for_accel, clamp_norm};
use swarmhunt_shared::scenario::VehicleCfg;

use crate::vehicle::{AttitudeCmd, VehicleState, max_thrust_n};

/// Stiffness (1/s²) and damping (1/s) of the autopilot: about 0.9 rad/s, well damped.
const KP: f64 = 1.2;
const KD: f64 = 2.2;

/// Command that steers `s` towards `p_ref` moving at `v_ref`.
pub fn track(s: &VehicleState, p_ref: Vec3, v_ref: Vec3, v: &VehicleCfg) -> AttitudeCmd {
    let accel = (p_ref - s.position) * KP + (v_ref - s.velocity) * KD;
    attitude(clamp_norm(accel, v.max_accel_mps2), v)
}

/// What the target's autopilot avoids with: the repulsion it asks for, the obstacles it must not
/// push into, within `range_m` of its body.
#[derive(Debug, Clone, Copy)]
pub struct Avoiding<'a> {
    pub accel: Vec3,
    pub obstacles: &'a [Moving],
    pub range_m: f64,
}

/// [`track`] with an avoidance acceleration that has priority over tracking (it gets what it
/// asks for, tracking the rest of the budget), without the part of the tracking that pushes into
/// a nearby obstacle, and at most `max_speed_mps` fast.
pub fn track_avoiding(
    s: &VehicleState,
    p_ref: Vec3,
    v_ref: Vec3,
    avoiding: Avoiding<'_>,
    v: &VehicleCfg,
    max_speed_mps: f64,
) -> AttitudeCmd {
    let mut tracking = (p_ref - s.position) * KP + (v_ref - s.velocity) * KD;
    // Pushed off its path, the drone returns at its own pace, not in a sprint.
    let speed = s.velocity.norm();
    if speed > max_speed_mps {
        tracking -= s.velocity / speed * ((speed - max_speed_mps) * KD);
    }
    let tracking = slide_along(
        tracking,
        s.position,
        s.velocity,
        avoiding.obstacles,
        v.body_radius_m,
        avoiding.range_m,
    );
    let avoid = clamp_norm(avoiding.accel, v.max_accel_mps2);
    let accel = clamp_norm(tracking, v.max_accel_mps2 - avoid.norm()) + avoid;
    attitude(accel, v)
}

fn attitude(accel: Vec3, v: &VehicleCfg) -> AttitudeCmd {
    let (roll, pitch, thrust_n) = attitude_for_accel(
        accel,
        0.0,
        v.mass_kg,
        v.max_tilt_deg.to_radians(),
        max_thrust_n(v),
    );
    AttitudeCmd {
        roll,
        pitch,
        yaw: 0.0,
        thrust_n,
    }
}

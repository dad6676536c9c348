"""From a wanted acceleration to the attitude command the world takes: the same rule as the Rust
hunters' (shared/src/geometry.rs, ``attitude_for_accel``), so a user's planner can think in
accelerations."""

import math

from .scenario import GRAVITY


def attitude_for_accel(accel, limits, yaw=0.0):
    """``(roll, pitch, thrust_n)`` that gives the acceleration ``accel`` (x, y, z in m/s², gravity
    not included), tilted at most ``limits.max_tilt_rad`` and thrusting at most
    ``limits.max_thrust_n``; the vertical part is kept first."""
    ax, ay, az = accel[0], accel[1], accel[2] + GRAVITY
    az = max(az, 0.1 * GRAVITY)
    max_horizontal = az * math.tan(limits.max_tilt_rad)
    horizontal = math.hypot(ax, ay)
    if horizontal > max_horizontal:
        k = max_horizontal / horizontal
        ax, ay = ax * k, ay * k
    sy, cy = math.sin(yaw), math.cos(yaw)
    bx = cy * ax + sy * ay
    by = -sy * ax + cy * ay
    pitch = math.atan2(bx, az)
    roll = math.atan2(-by, math.sqrt(bx * bx + az * az))
    thrust = min(max(limits.mass_kg * math.sqrt(ax * ax + ay * ay + az * az), 0.0), limits.max_thrust_n)
    return roll, pitch, thrust

//! Small geometric helpers on nalgebra vectors.

mod hull;

pub use hull::{hull_faces, inside_convex_hull};
pub use nalgebra::Vector3;

pub type Vec3 = Vector3<f64>;

pub fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

pub fn arr(v: &Vec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Horizontal (xy) distance.
pub fn horizontal_distance(a: &Vec3, b: &Vec3) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

/// `v` scaled down to length `max` if longer.
pub fn clamp_norm(v: Vec3, max: f64) -> Vec3 {
    let n = v.norm();
    if n > max && n > 0.0 { v * (max / n) } else { v }
}

/// Closest point to `p` on the segment `a`–`b`.
pub fn closest_on_segment(p: &Vec3, a: &Vec3, b: &Vec3) -> Vec3 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 <= f64::EPSILON {
        return *a;
    }
    let t = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
    a + ab * t
}

/// Unit thrust axis of a body with roll φ, pitch θ, yaw ψ (ZYX Euler): R(φ,θ,ψ)·e3.
pub fn thrust_axis(roll: f64, pitch: f64, yaw: f64) -> Vec3 {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    // Drones fly at zero yaw as a rule, and sin ±0 = ±0, cos ±0 = 1 exactly: spare the call.
    let (sy, cy) = if yaw == 0.0 {
        (yaw, 1.0)
    } else {
        yaw.sin_cos()
    };
    Vec3::new(cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr)
}

/// A solid obstacle: a vertical cylinder standing on the ground, or a sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Solid {
    /// `center.z` is ignored: the cylinder spans 0..height_m.
    Cylinder {
        center: Vec3,
        radius_m: f64,
        height_m: f64,
    },
    Sphere {
        center: Vec3,
        radius_m: f64,
    },
}

impl Solid {
    /// Distance from `p` to the surface (negative inside) and the outward unit normal there.
    pub fn clearance(&self, p: &Vec3) -> (f64, Vec3) {
        match *self {
            Solid::Sphere { center, radius_m } => {
                let d = p - center;
                let n = d.norm();
                let normal = if n > 1e-12 { d / n } else { Vec3::z() };
                (n - radius_m, normal)
            }
            Solid::Cylinder {
                center,
                radius_m,
                height_m,
            } => {
                let dxy = Vec3::new(p.x - center.x, p.y - center.y, 0.0);
                let rho = dxy.norm();
                let radial = rho - radius_m;
                let above = p.z - height_m;
                let radial_normal = if rho > 1e-12 { dxy / rho } else { Vec3::x() };
                if above <= 0.0 {
                    // Beside the wall, or inside: the nearer of wall and top.
                    if radial >= 0.0 || radial > above {
                        (radial, radial_normal)
                    } else {
                        (above, Vec3::z())
                    }
                } else if radial <= 0.0 {
                    (above, Vec3::z())
                } else {
                    // Above and outside: the nearest point is on the top rim.
                    let v = Vec3::new(radial_normal.x * radial, radial_normal.y * radial, above);
                    let n = v.norm();
                    (n, v / n)
                }
            }
        }
    }
}

/// Roll, pitch and thrust that make a drone at yaw `yaw` produce `accel` (m/s², gravity not
/// included), with the tilt limited to `max_tilt` (the vertical part has priority) and the thrust
/// to `[0, max_thrust_n]`. Shared by the hunters' controller and the world's own autopilots.
pub fn attitude_for_accel(
    accel: Vec3,
    yaw: f64,
    mass_kg: f64,
    max_tilt: f64,
    max_thrust_n: f64,
) -> (f64, f64, f64) {
    let mut a = accel + Vec3::new(0.0, 0.0, crate::GRAVITY);
    a.z = a.z.max(0.1 * crate::GRAVITY);
    let max_horizontal = a.z * max_tilt.tan();
    let horizontal = (a.x * a.x + a.y * a.y).sqrt();
    if horizontal > max_horizontal {
        let k = max_horizontal / horizontal;
        a.x *= k;
        a.y *= k;
    }
    let (sy, cy) = yaw.sin_cos();
    let ax = cy * a.x + sy * a.y;
    let ay = -sy * a.x + cy * a.y;
    let pitch = ax.atan2(a.z);
    let roll = (-ay).atan2((ax * ax + a.z * a.z).sqrt());
    let thrust = (mass_kg * a.norm()).clamp(0.0, max_thrust_n);
    (roll, pitch, thrust)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attitude_reproduces_the_acceleration() {
        let want = Vec3::new(1.0, -0.5, 0.3);
        for yaw in [0.0, 0.7, -2.0] {
            let (roll, pitch, thrust) = attitude_for_accel(want, yaw, 1.5, 0.6, 100.0);
            let got =
                thrust_axis(roll, pitch, yaw) * thrust / 1.5 - Vec3::new(0.0, 0.0, crate::GRAVITY);
            assert!((got - want).norm() < 1e-9, "{got:?}");
        }
        let (roll, pitch, _) = attitude_for_accel(Vec3::new(50.0, 0.0, 0.0), 0.0, 1.5, 0.6, 100.0);
        assert!((roll.abs() - 0.0).abs() < 1e-12 && (pitch - 0.6).abs() < 1e-9);
    }

    #[test]
    fn level_thrust_axis_is_up() {
        assert!((thrust_axis(0.0, 0.0, 1.0) - Vec3::z()).norm() < 1e-12);
        // Positive pitch tilts the thrust towards +x at zero yaw.
        assert!(thrust_axis(0.0, 0.2, 0.0).x > 0.0);
        // Positive roll tilts it towards −y.
        assert!(thrust_axis(0.2, 0.0, 0.0).y < 0.0);
    }
}

//! Small geometric helpers on nalgebra vectors.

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
    let (sy, cy) = yaw.sin_cos();
    Vec3::new(cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr)
}

/// Is `p` inside the convex hull of `points`? For four or more points not all coplanar.
///
/// Hand-written (no maintained 3D hull crate fits a 20-point check): `p` is inside iff it lies
/// on the inner side of every supporting plane through three of the points.
pub fn inside_convex_hull(p: &Vec3, points: &[Vec3]) -> bool {
    let n = points.len();
    if n < 4 {
        return false;
    }
    let eps = 1e-9;
    let mut faces = 0;
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let normal = (points[j] - points[i]).cross(&(points[k] - points[i]));
                let len = normal.norm();
                if len < 1e-9 {
                    continue;
                }
                let normal = normal / len;
                let side = |q: &Vec3| normal.dot(&(q - points[i]));
                let (mut pos, mut neg) = (false, false);
                for q in points {
                    let s = side(q);
                    pos |= s > eps;
                    neg |= s < -eps;
                }
                if pos && neg {
                    continue; // not a supporting plane
                }
                if !pos && !neg {
                    return false; // all coplanar: no interior
                }
                faces += 1;
                let sp = side(p);
                if (pos && sp < -eps) || (neg && sp > eps) {
                    return false;
                }
            }
        }
    }
    faces >= 4
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_tetrahedron() {
        let pts = [
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(1.0, -1.0, -1.0),
            Vec3::new(-1.0, 1.0, -1.0),
            Vec3::new(-1.0, -1.0, 1.0),
        ];
        assert!(inside_convex_hull(&Vec3::zeros(), &pts));
        assert!(!inside_convex_hull(&Vec3::new(2.0, 0.0, 0.0), &pts));
        assert!(!inside_convex_hull(&Vec3::zeros(), &pts[..3]));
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

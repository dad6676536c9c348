//! Vertical cylinders and spheres, static or moving at constant velocity, bouncing off the bounds.

use swarmhunt_shared::geometry::{Solid, Vec3, v3};
use swarmhunt_shared::scenario::{Bounds, CylinderSpec, ObstacleSpec, SphereSpec};

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Standing on the ground; `center.z` is 0.
    Cylinder {
        height_m: f64,
    },
    Sphere,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    pub shape: Shape,
    pub center: Vec3,
    pub radius_m: f64,
    pub velocity: Vec3,
}

impl Obstacle {
    pub fn from_spec(spec: &ObstacleSpec) -> Self {
        match spec {
            ObstacleSpec::Cylinder(CylinderSpec {
                center,
                radius_m,
                height_m,
                velocity,
            }) => Self {
                shape: Shape::Cylinder {
                    height_m: *height_m,
                },
                center: Vec3::new(center[0], center[1], 0.0),
                radius_m: *radius_m,
                // A cylinder stands on the ground: it can only slide horizontally.
                velocity: Vec3::new(velocity[0], velocity[1], 0.0),
            },
            ObstacleSpec::Sphere(SphereSpec {
                center,
                radius_m,
                velocity,
            }) => Self {
                shape: Shape::Sphere,
                center: v3(*center),
                radius_m: *radius_m,
                velocity: v3(*velocity),
            },
        }
    }

    /// Moves for `dt` and bounces (reverses the velocity component) off the bounds.
    pub fn advance(&mut self, dt: f64, bounds: &Bounds) {
        if self.velocity == Vec3::zeros() {
            return;
        }
        self.center += self.velocity * dt;
        let axes = match self.shape {
            Shape::Cylinder { .. } => 2,
            Shape::Sphere => 3,
        };
        for a in 0..axes {
            let lo = bounds.min[a] + self.radius_m;
            let hi = bounds.max[a] - self.radius_m;
            if self.center[a] < lo && self.velocity[a] < 0.0
                || self.center[a] > hi && self.velocity[a] > 0.0
            {
                self.velocity[a] = -self.velocity[a];
                self.center[a] = self.center[a].clamp(lo.min(hi), hi.max(lo));
            }
        }
    }

    pub fn solid(&self) -> Solid {
        match self.shape {
            Shape::Cylinder { height_m } => Solid::Cylinder {
                center: self.center,
                radius_m: self.radius_m,
                height_m,
            },
            Shape::Sphere => Solid::Sphere {
                center: self.center,
                radius_m: self.radius_m,
            },
        }
    }

    /// Distance from `p` to the surface (negative inside) and the outward unit normal there.
    pub fn clearance(&self, p: &Vec3) -> (f64, Vec3) {
        self.solid().clearance(p)
    }

    /// Does a body of radius `body_m` at `p` touch this obstacle: `clearance(p).0 < body_m`,
    /// the referee's test of every drone against every obstacle in every physics step. Most
    /// pairs are far apart, so a lower bound of the clearance settles them first: for a
    /// cylinder the distance to its axis less its radius and the height above its top, for a
    /// sphere the distance along any axis less its radius. A bound past `body_m` by far more
    /// than its rounding (`SLACK`) means the full clearance is past it too.
    pub fn touches(&self, p: &Vec3, body_m: f64) -> bool {
        const SLACK: f64 = 1e-9;
        let beyond = body_m + SLACK;
        let (dx, dy, dz) = (
            p.x - self.center.x,
            p.y - self.center.y,
            p.z - self.center.z,
        );
        let far = match self.shape {
            Shape::Cylinder { height_m } => {
                (dx * dx + dy * dy).sqrt() - self.radius_m > beyond || p.z - height_m > beyond
            }
            Shape::Sphere => dx.abs().max(dy.abs()).max(dz.abs()) - self.radius_m > beyond,
        };
        !far && self.clearance(p).0 < body_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cylinder() -> Obstacle {
        Obstacle::from_spec(&ObstacleSpec::Cylinder(CylinderSpec {
            center: [0.0, 0.0],
            radius_m: 0.5,
            height_m: 4.0,
            velocity: [1.0, 0.0, 0.0],
        }))
    }

    #[test]
    fn cylinder_clearance() {
        let c = cylinder();
        assert!((c.clearance(&Vec3::new(2.0, 0.0, 1.0)).0 - 1.5).abs() < 1e-12);
        assert!((c.clearance(&Vec3::new(0.0, 0.0, 5.0)).0 - 1.0).abs() < 1e-12);
        assert!(c.clearance(&Vec3::new(0.1, 0.0, 1.0)).0 < 0.0);
        let (d, n) = c.clearance(&Vec3::new(1.5, 0.0, 5.0));
        assert!((d - 2f64.sqrt()).abs() < 1e-12 && n.x > 0.0 && n.z > 0.0);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(5000))]
        /// The quick rejects of `touches` never change the answer of the full clearance, for
        /// points anywhere and points within a hair of the body's reach.
        #[test]
        fn touches_is_the_clearance_test(
            (sphere, cx, cy, cz, r, h) in (proptest::bool::ANY, -5.0..5.0f64, -5.0..5.0f64, 0.0..8.0f64, 0.05..2.0f64, 0.5..8.0f64),
            (dir, elev) in (0.0..std::f64::consts::TAU, -1.5..1.5f64),
            off in proptest::prop_oneof![-3.0..6.0f64, -1e-6..1e-6f64],
            body in 0.0..0.5f64,
        ) {
            let o = if sphere {
                Obstacle { shape: Shape::Sphere, center: Vec3::new(cx, cy, cz), radius_m: r, velocity: Vec3::zeros() }
            } else {
                Obstacle { shape: Shape::Cylinder { height_m: h }, center: Vec3::new(cx, cy, 0.0), radius_m: r, velocity: Vec3::zeros() }
            };
            // A point `off` m beyond the body's reach (radius + body) in some direction; for a
            // cylinder beside its wall at a height inside, above or past its top.
            let reach = r + body + off;
            let p = if sphere {
                o.center + Vec3::new(elev.cos() * dir.cos(), elev.cos() * dir.sin(), elev.sin()) * reach
            } else {
                Vec3::new(cx + reach * dir.cos(), cy + reach * dir.sin(), h * (1.0 + elev))
            };
            proptest::prop_assert_eq!(o.touches(&p, body), o.clearance(&p).0 < body);
            let top = Vec3::new(cx + 0.5 * r * dir.cos(), cy, h + body + off);
            proptest::prop_assert_eq!(o.touches(&top, body), o.clearance(&top).0 < body);
        }
    }

    #[test]
    fn moving_obstacles_bounce_inside_the_bounds() {
        let mut c = cylinder();
        let b = Bounds::default();
        for _ in 0..100_000 {
            c.advance(0.002, &b);
            assert!(c.center.x >= b.min[0] && c.center.x <= b.max[0]);
        }
        assert_eq!(c.center.z, 0.0);
    }
}

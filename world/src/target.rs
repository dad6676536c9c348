//! The target's behaviours: where its reference point is at each control period.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::geometry::{Vec3, clamp_norm, v3};
use swarmhunt_shared::scenario::{Behaviour, Bounds, CircleSpec, EvadeSpec, WaypointsSpec};

use crate::obstacles::Obstacle;

/// A reference position and velocity for the autopilot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    pub position: Vec3,
    pub velocity: Vec3,
}

/// The state a behaviour keeps between control periods.
#[derive(Debug, Clone)]
pub struct TargetBrain {
    behaviour: Behaviour,
    start: Vec3,
    memory: Memory,
}

/// What the moving behaviours remember.
#[derive(Debug, Clone)]
struct Memory {
    /// Circle: phase at t = 0. Waypoints: index of the leg and the reference point on it.
    phase0: f64,
    leg: usize,
    point: Vec3,
    /// Evade: the last commanded velocity (smoothed).
    flee: Vec3,
}

impl TargetBrain {
    pub fn new(behaviour: &Behaviour, start: Vec3) -> Self {
        let phase0 = match behaviour {
            Behaviour::Circle(CircleSpec { center, .. }) => {
                (start.y - center[1]).atan2(start.x - center[0])
            }
            _ => 0.0,
        };
        Self {
            behaviour: behaviour.clone(),
            start,
            memory: Memory {
                phase0,
                leg: 0,
                point: start,
                flee: Vec3::zeros(),
            },
        }
    }

    /// The reference for time `t` (s); `dt` is the control period, `me` the target's position,
    /// `hunters` the positions of the drones it may flee.
    #[allow(clippy::too_many_arguments)]
    pub fn reference(
        &mut self,
        t: f64,
        dt: f64,
        me: Vec3,
        hunters: &[Vec3],
        obstacles: &[Obstacle],
        bounds: &Bounds,
        rng: &mut ChaCha8Rng,
    ) -> Reference {
        match &self.behaviour {
            Behaviour::Hover => Reference {
                position: self.start,
                velocity: Vec3::zeros(),
            },
            Behaviour::Circle(c) => self.memory.circle(c, t),
            Behaviour::Waypoints(w) => self.memory.waypoints(w, dt),
            Behaviour::Evade(e) => {
                let away = flee_direction(e, me, hunters, obstacles, bounds);
                self.memory.evade(e, dt, me, away, rng)
            }
        }
    }
}

impl Memory {
    fn circle(&self, spec: &CircleSpec, t: f64) -> Reference {
        let CircleSpec {
            center,
            radius_m,
            speed_mps,
        } = spec;
        let omega = speed_mps / radius_m;
        let phase = self.phase0 + omega * t;
        let c = v3(*center);
        let (s, co) = phase.sin_cos();
        Reference {
            position: c + Vec3::new(radius_m * co, radius_m * s, 0.0),
            velocity: Vec3::new(-speed_mps * s, speed_mps * co, 0.0),
        }
    }

    /// The reference slides along the legs at the given speed; with `loop` the last point leads
    /// back to the first.
    fn waypoints(&mut self, w: &WaypointsSpec, dt: f64) -> Reference {
        let WaypointsSpec {
            points,
            speed_mps,
            looped,
        } = w;
        let mut budget = speed_mps * dt;
        let mut velocity = Vec3::zeros();
        // A loop whose legs are all of zero length (one point, or the same point repeated)
        // would never use up the budget: stop after one lap without progress.
        let mut empty_legs = 0;
        while budget > 1e-12 && empty_legs <= points.len() {
            let Some(goal) = leg_goal(points, self.leg, *looped) else {
                break;
            };
            let to_goal = goal - self.point;
            let d = to_goal.norm();
            if d <= budget {
                empty_legs = if d <= 1e-12 { empty_legs + 1 } else { 0 };
                self.point = goal;
                budget -= d;
                self.leg += 1;
            } else {
                velocity = to_goal / d * *speed_mps;
                self.point += to_goal / d * budget;
                budget = 0.0;
            }
        }
        Reference {
            position: self.point,
            velocity,
        }
    }

    /// Flees along `away` at up to the behaviour's speed, with a little jitter, smoothed.
    fn evade(
        &mut self,
        e: &EvadeSpec,
        dt: f64,
        me: Vec3,
        away: Vec3,
        rng: &mut ChaCha8Rng,
    ) -> Reference {
        let speed = e.speed_mps;
        let jitter = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-0.3..0.3),
        ) * 0.2;
        let wish = if away.norm() > 1e-9 {
            away.normalize() * speed
        } else {
            Vec3::zeros()
        };
        self.flee = self.flee * 0.7 + clamp_norm(wish + jitter * speed, speed) * 0.3;
        Reference {
            position: me + self.flee * dt,
            velocity: self.flee,
        }
    }
}

/// Where an evading target at `me` wants to go (not normalised): away from the hunters within
/// range, and from the bounds within `margin_m` and the obstacles within 1.5 m, ever harder
/// closer in.
fn flee_direction(
    e: &EvadeSpec,
    me: Vec3,
    hunters: &[Vec3],
    obstacles: &[Obstacle],
    bounds: &Bounds,
) -> Vec3 {
    let EvadeSpec {
        range_m, margin_m, ..
    } = e;
    let mut away = Vec3::zeros();
    for h in hunters {
        let d = me - h;
        let n = d.norm();
        if n < *range_m && n > 1e-6 {
            away += d / (n * n);
        }
    }
    let lo = v3(bounds.min);
    let hi = v3(bounds.max);
    let margin = margin_m.max(0.1);
    for axis in 0..3 {
        let low_gap = (me[axis] - lo[axis]).max(0.05);
        let high_gap = (hi[axis] - me[axis]).max(0.05);
        if low_gap < margin {
            away[axis] += (margin - low_gap) / low_gap;
        }
        if high_gap < margin {
            away[axis] -= (margin - high_gap) / high_gap;
        }
    }
    for o in obstacles {
        let (gap, normal) = o.clearance(&me);
        if gap < 1.5 {
            away += normal * (1.0 / gap.max(0.05));
        }
    }
    away
}

fn leg_goal(points: &[[f64; 3]], leg: usize, looped: bool) -> Option<Vec3> {
    if points.is_empty() {
        return None;
    }
    if leg < points.len() {
        Some(v3(points[leg]))
    } else if looped {
        Some(v3(points[leg % points.len()]))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn waypoints_are_visited_in_order_at_the_speed() {
        let b = Behaviour::Waypoints(WaypointsSpec {
            points: vec![[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]],
            speed_mps: 0.5,
            looped: false,
        });
        let mut brain = TargetBrain::new(&b, Vec3::zeros());
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut last = Vec3::zeros();
        for k in 0..100 {
            let r = brain.reference(
                k as f64 * 0.1,
                0.1,
                last,
                &[],
                &[],
                &Bounds::default(),
                &mut rng,
            );
            assert!((r.position - last).norm() <= 0.05 + 1e-9);
            last = r.position;
        }
        assert!((last - Vec3::new(1.0, 1.0, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn a_loop_of_one_point_does_not_hang() {
        let b = Behaviour::Waypoints(WaypointsSpec {
            points: vec![[1.0, 0.0, 0.0]],
            speed_mps: 1.0,
            looped: true,
        });
        let mut brain = TargetBrain::new(&b, Vec3::zeros());
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for k in 0..30 {
            brain.reference(
                k as f64 * 0.1,
                0.1,
                Vec3::zeros(),
                &[],
                &[],
                &Bounds::default(),
                &mut rng,
            );
        }
        let r = brain.reference(
            3.0,
            0.1,
            Vec3::zeros(),
            &[],
            &[],
            &Bounds::default(),
            &mut rng,
        );
        assert_eq!(r.position, Vec3::new(1.0, 0.0, 0.0));
    }

    #[test]
    fn circle_keeps_its_radius() {
        let b = Behaviour::Circle(CircleSpec {
            center: [0.0, 0.0, 5.0],
            radius_m: 2.0,
            speed_mps: 0.1,
        });
        let mut brain = TargetBrain::new(&b, Vec3::new(2.0, 0.0, 5.0));
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let r = brain.reference(
            0.0,
            0.1,
            Vec3::zeros(),
            &[],
            &[],
            &Bounds::default(),
            &mut rng,
        );
        assert!((r.position - Vec3::new(2.0, 0.0, 5.0)).norm() < 1e-12);
        let r = brain.reference(
            30.0,
            0.1,
            Vec3::zeros(),
            &[],
            &[],
            &Bounds::default(),
            &mut rng,
        );
        assert!(((r.position - Vec3::new(0.0, 0.0, 5.0)).norm() - 2.0).abs() < 1e-12);
        assert!((r.velocity.norm() - 0.1).abs() < 1e-12);
    }

    #[test]
    fn evade_runs_from_a_hunter() {
        let b = Behaviour::Evade(EvadeSpec {
            speed_mps: 1.0,
            range_m: 6.0,
            margin_m: 2.0,
        });
        let mut brain = TargetBrain::new(&b, Vec3::new(0.0, 0.0, 5.0));
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut r = None;
        for k in 0..20 {
            r = Some(brain.reference(
                k as f64 * 0.1,
                0.1,
                Vec3::new(0.0, 0.0, 5.0),
                &[Vec3::new(-2.0, 0.0, 5.0)],
                &[],
                &Bounds::default(),
                &mut rng,
            ));
        }
        assert!(r.expect("ran").velocity.x > 0.5);
    }
}

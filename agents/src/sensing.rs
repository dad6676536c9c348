//! The hunter's sensing filters: a predict-and-blend (alpha) filter on its own state and on the
//! target, so noisy onboard measurements (`sensing.noise_m`) do not shake the controller (with
//! `filter_gain = 1` it passes measurements through unchanged); and [`Recall`], which keeps a
//! missed detection (`sensing.dropout`) from looking like an obstacle or a drone that went away.

use swarmhunt_shared::clutter::Moving;
use swarmhunt_shared::domain::{Perception, Sighting};
use swarmhunt_shared::geometry::{Solid, Vec3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub position: Vec3,
    pub velocity: Vec3,
}

/// Alpha filter with constant-velocity prediction.
#[derive(Debug, Clone, Default)]
pub struct AlphaFilter {
    gain: f64,
    estimate: Option<Estimate>,
}

impl AlphaFilter {
    pub fn new(gain: f64) -> Self {
        Self {
            gain: gain.clamp(1e-3, 1.0),
            estimate: None,
        }
    }

    pub fn reset(&mut self) {
        self.estimate = None;
    }

    /// Blends a measurement taken `dt` after the previous one into the estimate.
    pub fn update(&mut self, position: Vec3, velocity: Vec3, dt: f64) -> Estimate {
        let next = match self.estimate {
            None => Estimate { position, velocity },
            Some(e) => {
                let predicted = e.position + e.velocity * dt;
                Estimate {
                    position: predicted + (position - predicted) * self.gain,
                    velocity: e.velocity + (velocity - e.velocity) * self.gain,
                }
            }
        };
        self.estimate = Some(next);
        next
    }
}

/// How long a thing sensed and then missed is still believed, predicted on at its last velocity
/// (s): a few missed detections in a row are bridged, a thing truly gone is forgotten soon.
pub const RECALL_S: f64 = 1.0;

/// What a hunter sensed lately and has not sensed again: each drone (by its id) and each
/// obstacle (by its shape, where its motion took it) it missed is put back into the perception,
/// moved on at constant velocity, for up to [`RECALL_S`]; then the track is stale and dropped.
#[derive(Debug, Clone, Default)]
pub struct Recall {
    /// Ticks a track lives unseen.
    keep_ticks: u64,
    dt: f64,
    drones: Vec<(Sighting, u64)>,
    obstacles: Vec<(Moving, u64)>,
}

impl Recall {
    pub fn new(dt: f64) -> Self {
        Self {
            keep_ticks: (RECALL_S / dt).round() as u64,
            dt,
            ..Self::default()
        }
    }

    /// `seen` with what was missed put back in; remembers what is in it.
    pub fn fill_in(&mut self, mut seen: Perception) -> Perception {
        let dt = self.dt;
        let age_on = |age: u64| age + 1;
        // Drones: by id, the target among them.
        let mut drones: Vec<(Sighting, u64)> = seen.drones.iter().map(|d| (*d, 0)).collect();
        for (d, age) in &self.drones {
            if *age < self.keep_ticks && !seen.drones.iter().any(|s| s.id == d.id) {
                let mut moved = *d;
                moved.track.position += moved.track.velocity * dt;
                drones.push((moved, age_on(*age)));
            }
        }
        // Obstacles: the same shape where a remembered one would be by now.
        let mut obstacles: Vec<(Moving, u64)> = seen.obstacles.iter().map(|o| (*o, 0)).collect();
        for (o, age) in &self.obstacles {
            let moved = Moving::new(o.at(dt), o.velocity);
            let seen_again = seen.obstacles.iter().any(|s| same_obstacle(s, &moved, dt));
            if *age < self.keep_ticks && !seen_again {
                obstacles.push((moved, age_on(*age)));
            }
        }
        for (d, age) in &drones {
            if *age > 0 {
                seen.drones.push(*d);
                if d.kind == swarmhunt_shared::domain::DroneKind::Target && seen.target.is_none() {
                    seen.target = Some(d.track);
                }
            }
        }
        seen.obstacles.extend(
            obstacles
                .iter()
                .filter(|(_, age)| *age > 0)
                .map(|(o, _)| *o),
        );
        (self.drones, self.obstacles) = (drones, obstacles);
        seen
    }
}

/// Is `a` the obstacle `b` is predicted to be: the same shape, about where `b` would be?
fn same_obstacle(a: &Moving, b: &Moving, dt: f64) -> bool {
    let near = 0.25 + (a.velocity.norm() + b.velocity.norm()) * dt;
    match (a.solid, b.solid) {
        (
            Solid::Cylinder {
                center: ca,
                radius_m: ra,
                height_m: ha,
            },
            Solid::Cylinder {
                center: cb,
                radius_m: rb,
                height_m: hb,
            },
        ) => ra == rb && ha == hb && (ca - cb).xy().norm() <= near,
        (
            Solid::Sphere {
                center: ca,
                radius_m: ra,
            },
            Solid::Sphere {
                center: cb,
                radius_m: rb,
            },
        ) => ra == rb && (ca - cb).norm() <= near,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmhunt_shared::domain::{DroneKind, Track};

    #[test]
    fn gain_one_passes_through_and_lower_gain_smooths() {
        let mut pass = AlphaFilter::new(1.0);
        pass.update(Vec3::zeros(), Vec3::zeros(), 0.1);
        let e = pass.update(Vec3::new(1.0, 0.0, 0.0), Vec3::zeros(), 0.1);
        assert_eq!(e.position, Vec3::new(1.0, 0.0, 0.0));
        let mut smooth = AlphaFilter::new(0.3);
        smooth.update(Vec3::zeros(), Vec3::zeros(), 0.1);
        let e = smooth.update(Vec3::new(1.0, 0.0, 0.0), Vec3::zeros(), 0.1);
        assert!((e.position.x - 0.3).abs() < 1e-12);
    }

    fn perception(tick: u64, drones: Vec<Sighting>, obstacles: Vec<Moving>) -> Perception {
        let still = Track {
            position: Vec3::zeros(),
            velocity: Vec3::zeros(),
        };
        Perception {
            tick,
            hunter: 0,
            own: still,
            attitude: Vec3::zeros(),
            thrust_n: 0.0,
            target: drones
                .iter()
                .find(|d| d.kind == DroneKind::Target)
                .map(|d| d.track),
            drones,
            obstacles,
        }
    }

    fn walker(x: f64) -> Moving {
        Moving::new(
            Solid::Cylinder {
                center: Vec3::new(x, 0.0, 0.0),
                radius_m: 0.5,
                height_m: 5.0,
            },
            Vec3::new(1.0, 0.0, 0.0),
        )
    }

    fn target(x: f64) -> Sighting {
        Sighting {
            id: swarmhunt_shared::messages::TARGET_ID,
            kind: DroneKind::Target,
            track: Track {
                position: Vec3::new(x, 2.0, 3.0),
                velocity: Vec3::new(1.0, 0.0, 0.0),
            },
        }
    }

    #[test]
    fn a_missed_target_and_obstacle_are_predicted_through_the_gap_then_forgotten() {
        let dt = 0.1;
        let mut recall = Recall::new(dt);
        let seen = recall.fill_in(perception(0, vec![target(0.0)], vec![walker(0.0)]));
        assert_eq!((seen.drones.len(), seen.obstacles.len()), (1, 1));
        // Missed for three ticks: still there, where its motion took it.
        for k in 1..=3u64 {
            let seen = recall.fill_in(perception(k, vec![], vec![]));
            let x = k as f64 * dt;
            let t = seen.target.expect("the target, predicted");
            assert!((t.position.x - x).abs() < 1e-9, "{t:?}");
            let Solid::Cylinder { center, .. } = seen.obstacles[0].solid else {
                panic!("a cylinder");
            };
            assert!((center.x - x).abs() < 1e-9, "{center:?}");
        }
        // Seen again: once, not twice.
        let seen = recall.fill_in(perception(4, vec![target(0.4)], vec![walker(0.4)]));
        assert_eq!((seen.drones.len(), seen.obstacles.len()), (1, 1));
        // Then gone for good: forgotten after RECALL_S.
        let keep = (RECALL_S / dt).round() as u64;
        let mut last = None;
        for k in 5..5 + keep + 2 {
            let seen = recall.fill_in(perception(k, vec![], vec![]));
            last = Some((
                seen.drones.len(),
                seen.obstacles.len(),
                seen.target.is_some(),
            ));
            if k < 5 + keep {
                assert_eq!(last, Some((1, 1, true)), "tick {k}");
            }
        }
        assert_eq!(last, Some((0, 0, false)), "a stale track is dropped");
    }

    #[test]
    fn another_obstacle_is_not_taken_for_a_missed_one() {
        let mut recall = Recall::new(0.1);
        recall.fill_in(perception(0, vec![], vec![walker(0.0)]));
        // A different cylinder far off is seen; the walker was missed: both are there.
        let seen = recall.fill_in(perception(1, vec![], vec![walker(5.0)]));
        assert_eq!(seen.obstacles.len(), 2);
    }
}

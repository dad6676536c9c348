//! The hunter's sensing filter: a predict-and-blend (alpha) filter on its own state and on the
//! target, so noisy onboard measurements (`sensing.noise_m`) do not shake the controller.
//! With `filter_gain = 1` it passes measurements through unchanged.

use swarmhunt_shared::geometry::Vec3;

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

#[cfg(test)]
mod tests {
    use super::*;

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
}

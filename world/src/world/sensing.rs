//! The hunters' onboard sensing: what hunter i sees of the other drones, the target and the
//! obstacles, within the sensing range and with noise.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::MAX_SENSED_OBSTACLES;
use swarmhunt_shared::geometry::{Vec3, arr};
use swarmhunt_shared::messages::{
    Observation, SensedUav, TARGET_ID, UAV_HUNTER, UAV_TARGET, UAV_UNCONTROLLED,
};

use super::World;

impl World {
    /// Hunter `i`'s onboard view. Draws sensing noise: call for every hunter, in id order,
    /// once per tick, so the noise stream is the same whoever listens.
    pub fn observation(&mut self, i: usize) -> Observation {
        let range = self.cfg.sensing.range_m;
        let noise_p = self.cfg.sensing.noise_m;
        let noise_v = self.cfg.sensing.velocity_noise_mps;
        let n = self.hunters();
        let me = self.uavs[i].state;
        let mut obs = Observation {
            tick: self.tick,
            hunter_id: i as u32,
            position: arr(&(me.position + noise(&mut self.rng, noise_p))),
            velocity: arr(&(me.velocity + noise(&mut self.rng, noise_v))),
            attitude: arr(&me.attitude),
            thrust_n: me.thrust_n,
            ..Observation::default()
        };
        for j in 0..self.uavs.len() {
            if j == i {
                continue;
            }
            let other = self.uavs[j].state;
            let (np, nv) = (noise(&mut self.rng, noise_p), noise(&mut self.rng, noise_v));
            if (other.position - me.position).norm() > range {
                continue;
            }
            let (id, kind) = if j == n {
                obs.target_visible = 1;
                obs.target_position = arr(&(other.position + np));
                obs.target_velocity = arr(&(other.velocity + nv));
                (TARGET_ID, UAV_TARGET)
            } else if self.is_controlled(j) {
                (j as u32, UAV_HUNTER)
            } else {
                (j as u32, UAV_UNCONTROLLED)
            };
            let k = obs.n_uavs as usize;
            obs.uavs[k] = SensedUav {
                id,
                kind,
                position: arr(&(other.position + np)),
                velocity: arr(&(other.velocity + nv)),
            };
            obs.n_uavs += 1;
        }
        // The nearest obstacles first, as many as fit.
        let mut near: Vec<(f64, usize)> = self
            .obstacles
            .iter()
            .enumerate()
            .map(|(k, o)| (o.clearance(&me.position).0, k))
            .filter(|(d, _)| *d <= range)
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (_, k) in near.into_iter().take(MAX_SENSED_OBSTACLES) {
            obs.obstacles[obs.n_obstacles as usize] = self.obstacles[k].to_sensed();
            obs.n_obstacles += 1;
        }
        obs
    }
}

fn noise(rng: &mut ChaCha8Rng, std: f64) -> Vec3 {
    if std <= 0.0 {
        return Vec3::zeros();
    }
    // Sum of uniforms: cheap, bounded, close enough to Gaussian (Irwin–Hall with 4 terms).
    let mut one =
        || (0..4).map(|_| rng.random_range(-1.0..1.0)).sum::<f64>() * (3.0f64 / 4.0).sqrt();
    Vec3::new(one(), one(), one()) * std
}

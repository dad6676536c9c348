//! The hunters' onboard sensing: what hunter i sees of the other drones, the target and the
//! obstacles, within the sensing range and with noise.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::MAX_SENSED_OBSTACLES;
use swarmhunt_shared::clutter::Moving;
use swarmhunt_shared::domain::{DroneKind, Perception, Sighting, Track};
use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::messages::TARGET_ID;

use super::World;

impl World {
    /// Hunter `i`'s onboard view. Draws sensing noise: call for every hunter, in id order,
    /// once per tick, so the noise stream is the same whoever listens.
    pub fn perception(&mut self, i: usize) -> Perception {
        let range = self.cfg.sensing.range_m;
        let noise_p = self.cfg.sensing.noise_m;
        let noise_v = self.cfg.sensing.velocity_noise_mps;
        let n = self.hunters();
        let me = self.uavs[i].state;
        let own = Track {
            position: me.position + noise(&mut self.rng, noise_p),
            velocity: me.velocity + noise(&mut self.rng, noise_v),
        };
        let mut target = None;
        let mut drones = Vec::with_capacity(self.uavs.len() - 1);
        for j in 0..self.uavs.len() {
            if j == i {
                continue;
            }
            let other = self.uavs[j].state;
            let (np, nv) = (noise(&mut self.rng, noise_p), noise(&mut self.rng, noise_v));
            if (other.position - me.position).norm() > range {
                continue;
            }
            let track = Track {
                position: other.position + np,
                velocity: other.velocity + nv,
            };
            let (id, kind) = if j == n {
                target = Some(track);
                (TARGET_ID, DroneKind::Target)
            } else if self.is_controlled(j) {
                (j as u32, DroneKind::Hunter)
            } else {
                (j as u32, DroneKind::Uncontrolled)
            };
            drones.push(Sighting { id, kind, track });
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
        let obstacles = near
            .into_iter()
            .take(MAX_SENSED_OBSTACLES)
            .map(|(_, k)| Moving::new(self.obstacles[k].solid(), self.obstacles[k].velocity))
            .collect();
        Perception {
            tick: self.tick,
            hunter: i as u32,
            own,
            attitude: me.attitude,
            thrust_n: me.thrust_n,
            target,
            drones,
            obstacles,
        }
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

//! The air the drones fly in (`[wind]`): a mean wind and first-order gusts, one value for the
//! whole arena, drawn once per control period from the run's own wind stream.

use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::geometry::{Vec3, v3};
use swarmhunt_shared::scenario::Scenario;
use swarmhunt_shared::seeding::{self, GaussMarkov};

#[derive(Debug)]
pub(super) struct Air {
    mean: Vec3,
    gust: GaussMarkov,
    rng: ChaCha8Rng,
    now: Vec3,
}

impl Air {
    pub fn new(cfg: &Scenario) -> Self {
        let w = &cfg.wind;
        Self {
            mean: v3(w.mean_mps),
            gust: GaussMarkov::new(w.gust_mps, w.gust_tau_s),
            rng: seeding::stream(cfg.seed, seeding::Stream::Wind),
            now: v3(w.mean_mps),
        }
    }

    /// The wind of the next `dt` s.
    pub fn blow(&mut self, dt: f64) {
        self.now = self.mean + v3(self.gust.step(dt, &mut self.rng));
    }

    pub fn now(&self) -> Vec3 {
        self.now
    }
}

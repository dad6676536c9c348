//! The hunters' onboard sensing: what hunter i sees of the other drones, the target and the
//! obstacles, within the sensing range, with noise, missed detections (`sensing.dropout`) and
//! latency (`sensing.delay_s`); and its own state as its estimator has it, with white noise and a
//! wandering bias (`sensing.own_*`).
//!
//! The noise on positions and velocities comes from the world's stream, drawn for every hunter in
//! id order, as it always has; what is missed and the bias come from each hunter's own sensing
//! stream, so one hunter's sensor never shifts another's draws.

use std::collections::VecDeque;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::MAX_SENSED_OBSTACLES;
use swarmhunt_shared::clutter::Moving;
use swarmhunt_shared::domain::{DroneKind, Perception, Sighting, Track};
use swarmhunt_shared::geometry::{Vec3, v3};
use swarmhunt_shared::messages::TARGET_ID;
use swarmhunt_shared::scenario::Scenario;
use swarmhunt_shared::seeding::{self, GaussMarkov, gaussian};

use super::World;

/// What a hunter sensed of the others at one tick, kept as long as the sensing delay.
#[derive(Debug, Clone)]
struct Others {
    tick: u64,
    target: Option<Track>,
    drones: Vec<Sighting>,
    obstacles: Vec<Moving>,
}

/// One hunter's sensor: its own stream, its own estimate's bias, and what it sensed lately.
#[derive(Debug)]
pub(super) struct Sensor {
    rng: ChaCha8Rng,
    dropout: f64,
    delay_ticks: u64,
    bias: GaussMarkov,
    /// The bias of the tick it was last drawn for.
    bias_now: (u64, Vec3),
    /// Oldest first, at most `delay_ticks + 1`.
    recent: VecDeque<Others>,
}

impl Sensor {
    pub fn new(cfg: &Scenario, i: usize) -> Self {
        let s = &cfg.sensing;
        Self {
            rng: seeding::stream(cfg.seed, seeding::Stream::Sensing(i as u32)),
            dropout: s.dropout,
            delay_ticks: s.delay_ticks(cfg.control_dt_s),
            bias: GaussMarkov::new(s.own_bias_m, s.own_bias_tau_s),
            bias_now: (u64::MAX, Vec3::zeros()),
            recent: VecDeque::new(),
        }
    }

    /// Is this detection missed?
    fn misses(&mut self) -> bool {
        self.dropout > 0.0 && self.rng.random_range(0.0..1.0) < self.dropout
    }

    /// The own estimate's bias at `tick` (drawn once per tick).
    fn bias(&mut self, tick: u64, dt: f64) -> Vec3 {
        if self.bias_now.0 != tick {
            self.bias_now = (tick, v3(self.bias.step(dt, &mut self.rng)));
        }
        self.bias_now.1
    }

    /// Keeps what was sensed at `now.tick` and returns what the hunter has at that tick: what
    /// was sensed `delay_ticks` earlier (or the oldest kept, at the start of a run).
    fn delayed(&mut self, now: Others) -> Others {
        if self.recent.back().is_some_and(|o| o.tick == now.tick) {
            self.recent.pop_back();
        }
        self.recent.push_back(now);
        while self.recent.len() as u64 > self.delay_ticks + 1 {
            self.recent.pop_front();
        }
        self.recent.front().cloned().expect("just pushed")
    }
}

impl World {
    /// Hunter `i`'s onboard view. Draws sensing noise: call for every hunter, in id order,
    /// once per tick, so the noise stream is the same whoever listens.
    pub fn perception(&mut self, i: usize) -> Perception {
        let s = &self.cfg.sensing;
        let range = s.range_m;
        let (noise_p, noise_v) = (s.noise_m, s.velocity_noise_mps);
        let (own_p, own_v) = (s.own_noise_m(), s.own_velocity_noise_mps());
        let n = self.hunters();
        let me = self.uavs[i].state;
        let bias = self.sensors[i].bias(self.tick, self.cfg.control_dt_s);
        let own = Track {
            position: me.position + noise(&mut self.rng, own_p) + bias,
            velocity: me.velocity + noise(&mut self.rng, own_v),
        };
        let mut target = None;
        let mut drones = Vec::with_capacity(self.uavs.len() - 1);
        for j in 0..self.uavs.len() {
            if j == i {
                continue;
            }
            let other = self.uavs[j].state;
            let (np, nv) = (noise(&mut self.rng, noise_p), noise(&mut self.rng, noise_v));
            if (other.position - me.position).norm() > range || self.sensors[i].misses() {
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
        near.retain(|_| !self.sensors[i].misses());
        let obstacles = near
            .into_iter()
            .take(MAX_SENSED_OBSTACLES)
            .map(|(_, k)| Moving::new(self.obstacles[k].solid(), self.obstacles[k].velocity))
            .collect();
        let others = self.sensors[i].delayed(Others {
            tick: self.tick,
            target,
            drones,
            obstacles,
        });
        Perception {
            tick: self.tick,
            hunter: i as u32,
            own,
            attitude: me.attitude,
            thrust_n: me.thrust_n,
            target: others.target,
            drones: others.drones,
            obstacles: others.obstacles,
        }
    }
}

fn noise(rng: &mut ChaCha8Rng, std: f64) -> Vec3 {
    if std <= 0.0 {
        return Vec3::zeros();
    }
    Vec3::new(gaussian(rng), gaussian(rng), gaussian(rng)) * std
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmhunt_shared::scenario;

    /// Two hunters face to face, the target and three cylinders in range; `extra` sets keys.
    fn centre(s: &swarmhunt_shared::geometry::Solid) -> Vec3 {
        match *s {
            swarmhunt_shared::geometry::Solid::Cylinder { center, .. }
            | swarmhunt_shared::geometry::Solid::Sphere { center, .. } => center,
        }
    }

    fn world(extra: &str) -> World {
        let cfg = scenario::parse(
            &format!(
                r#"
                name = "sensing"
                [[hunters]]
                start = [0.0, 0.0, 2.0]
                [[hunters]]
                start = [2.0, 0.0, 2.0]
                [target]
                start = [0.0, 3.0, 2.0]
                behaviour = {{ kind = "hover" }}
                [[obstacles]]
                kind = "cylinder"
                center = [-3.0, -3.0]
                radius_m = 0.5
                height_m = 4.0
                velocity = [0.5, 0.0, 0.0]
                [[obstacles]]
                kind = "cylinder"
                center = [3.0, -3.0]
                radius_m = 0.5
                height_m = 4.0
                [[obstacles]]
                kind = "sphere"
                center = [0.0, -4.0, 3.0]
                radius_m = 0.5
                {extra}
                "#
            ),
            "test",
        )
        .expect("scenario");
        World::new(&cfg)
    }

    #[test]
    fn without_uncertainty_a_hunter_sees_everything_as_it_is() {
        let mut w = world("");
        let p = w.perception(0);
        assert_eq!(p.own.position, w.uavs()[0].state.position);
        assert_eq!(
            p.target.map(|t| t.position),
            Some(w.target().state.position)
        );
        assert_eq!(p.drones.len(), 2);
        assert_eq!(p.obstacles.len(), 3);
    }

    #[test]
    fn a_dropout_misses_about_its_share_of_every_kind_of_object() {
        let mut w = world("[sensing]\ndropout = 0.25");
        let (mut seen, mut could, mut target_missed) = (0usize, 0usize, 0usize);
        // 20 s: the walker stays in range.
        for _ in 0..200 {
            let p = w.perception(0);
            w.perception(1);
            seen += p.drones.len() + p.obstacles.len();
            could += 2 + 3;
            target_missed += usize::from(p.target.is_none());
            w.advance(&[None, None]);
        }
        let missed = 1.0 - seen as f64 / could as f64;
        assert!((missed - 0.25).abs() < 0.045, "missed {missed}");
        assert!((30..=70).contains(&target_missed), "{target_missed}");
    }

    #[test]
    fn a_delayed_sensor_sees_the_others_as_they_were_and_itself_as_it_is() {
        let mut w = world("[sensing]\ndelay_s = 0.3");
        let mut history = Vec::new();
        for _ in 0..10 {
            let walker = centre(&w.obstacles()[0].solid());
            history.push((w.tick(), walker));
            let p = w.perception(0);
            w.perception(1);
            let seen = p
                .obstacles
                .iter()
                .find(|o| o.is_moving())
                .expect("the walker");
            let three_ago = history[history.len().saturating_sub(4)].1;
            assert_eq!(centre(&seen.solid), three_ago, "tick {}", w.tick());
            assert_eq!(p.own.position, w.uavs()[0].state.position);
            w.advance(&[None, None]);
        }
    }

    #[test]
    fn an_own_bias_wanders_slowly_and_is_the_same_for_one_seed() {
        let run = || {
            let mut w = world("[sensing]\nown_bias_m = 0.5\nown_bias_tau_s = 20.0");
            let mut errors = Vec::new();
            for _ in 0..50 {
                let p = w.perception(0);
                errors.push(p.own.position - w.uavs()[0].state.position);
                w.perception(1);
                w.advance(&[None, None]);
            }
            errors
        };
        let errors = run();
        assert_eq!(errors, run(), "one seed, one bias");
        assert!(errors.iter().any(|e| e.norm() > 0.05), "{errors:?}");
        // Slow: from one tick to the next it moves far less than its size.
        let steps: f64 = errors.windows(2).map(|w| (w[1] - w[0]).norm()).sum::<f64>() / 49.0;
        let size: f64 = errors.iter().map(|e| e.norm()).sum::<f64>() / 50.0;
        assert!(steps < size / 5.0, "steps {steps} against size {size}");
        // The other hunter's sensor is not touched by this one's.
        let mut a = world("[sensing]\nown_bias_m = 0.5\ndropout = 0.3");
        let mut b = world("[sensing]\nown_bias_m = 0.5\ndropout = 0.3");
        let (pa, pb) = (a.perception(0), b.perception(0));
        let (qa, qb) = (a.perception(1), b.perception(1));
        assert_eq!(
            (pa.own.position, pa.drones.len()),
            (pb.own.position, pb.drones.len())
        );
        assert_eq!(
            (qa.own.position, qa.obstacles.len()),
            (qb.own.position, qb.obstacles.len())
        );
    }
}

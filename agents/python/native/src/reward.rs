//! The reward shaping and the end of an episode, judged on the world's ground truth (a reward
//! is a training signal, not an observation): progress to the assigned vertex, the capture,
//! crashes and downwash exposure, each with a weight the caller sets.

use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::runfolder::UavStatus;

use crate::engine::Engine;

/// What each part of the reward is worth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// Per metre the hunter came closer to its vertex (target + its offset) this tick.
    pub progress: f64,
    /// To every hunter, once, on the tick the capture is declared.
    pub capture: f64,
    /// To a hunter, once, on the tick its drone crashes (a collision with anything).
    pub crash: f64,
    /// Per (m/s²)·s of downwash the hunter felt (|downwash acceleration| × dt).
    pub downwash: f64,
    /// Per tick, to every hunter still flying: the price of time.
    pub time: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            progress: 1.0,
            capture: 10.0,
            crash: -10.0,
            downwash: -0.1,
            time: -0.01,
        }
    }
}

impl Weights {
    /// The defaults with `pairs` laid over them; an unknown name is an error naming the known.
    pub fn from_pairs(pairs: &[(String, f64)]) -> Result<Self, String> {
        let mut w = Self::default();
        for (name, value) in pairs {
            let slot = match name.as_str() {
                "progress" => &mut w.progress,
                "capture" => &mut w.capture,
                "crash" => &mut w.crash,
                "downwash" => &mut w.downwash,
                "time" => &mut w.time,
                _ => {
                    return Err(format!(
                        "reward: unknown weight {name:?} (progress, capture, crash, downwash, time)"
                    ));
                }
            };
            if !value.is_finite() {
                return Err(format!("reward.{name}: not finite: {value}"));
            }
            *slot = *value;
        }
        Ok(w)
    }
}

/// Each hunter's distance to its vertex before a step (None: no vertex yet), and who had
/// crashed, and whether the target was captured.
#[derive(Debug, Clone)]
pub struct Before {
    distance: Vec<Option<f64>>,
    offsets: Vec<Option<Vec3>>,
    crashed: Vec<bool>,
    captured: bool,
}

#[derive(Debug)]
pub struct Referee {
    weights: Weights,
    stop_at_capture: bool,
}

impl Referee {
    pub fn new(weights: Weights, stop_at_capture: bool) -> Self {
        Self {
            weights,
            stop_at_capture,
        }
    }

    pub fn weights(&self) -> Weights {
        self.weights
    }

    pub fn stops(&self) -> bool {
        self.stop_at_capture
    }

    fn positions(engine: &Engine) -> (Vec<Vec3>, Vec3) {
        let w = engine.world();
        let n = engine.hunters();
        let p = w.uavs()[..n].iter().map(|u| u.state.position).collect();
        (p, w.target().state.position)
    }

    pub fn before(&self, engine: &Engine) -> Before {
        let n = engine.hunters();
        let offsets: Vec<Option<Vec3>> = (0..n)
            .map(|i| {
                engine
                    .orders()
                    .and_then(|o| o.slot(i))
                    .filter(|s| s.live)
                    .map(|s| s.offset)
            })
            .collect();
        let (p, t) = Self::positions(engine);
        Before {
            distance: (0..n)
                .map(|i| offsets[i].map(|o| (p[i] - (t + o)).norm()))
                .collect(),
            offsets,
            crashed: (0..n)
                .map(|i| engine.status(i) == UavStatus::Crashed)
                .collect(),
            captured: engine.world().captured(),
        }
    }

    /// The rewards of the step just taken, and who is terminated after it (its drone no longer
    /// flies, or the target is captured with `stop_at_capture`).
    pub fn after(&self, engine: &Engine, b: &Before) -> (Vec<f64>, Vec<bool>) {
        let n = engine.hunters();
        let w = &self.weights;
        let (p, t) = Self::positions(engine);
        let dt = engine.scenario().control_dt_s;
        let captured = engine.world().captured();
        let mut rewards = vec![0.0; n];
        let mut terminated = vec![false; n];
        for i in 0..n {
            let status = engine.status(i);
            let mut r = w.time;
            if let (Some(d0), Some(o)) = (b.distance[i], b.offsets[i]) {
                r += w.progress * (d0 - (p[i] - (t + o)).norm());
            }
            if captured && !b.captured {
                r += w.capture;
            }
            if status == UavStatus::Crashed && !b.crashed[i] {
                r += w.crash;
            }
            r += w.downwash * engine.world().uavs()[i].downwash_az.abs() * dt;
            rewards[i] = r;
            // A killed hunter's agent is out (its drone is the failsafe's); a respawned one is
            // back in while the world hands its drone back to it.
            let out = engine.gone(i) || (status != UavStatus::Alive && !engine.rejoining(i));
            terminated[i] = out || (captured && self.stop_at_capture);
        }
        (rewards, terminated)
    }
}

//! The distributed fixed-time observer of the leader–follower baseline (§7.1): followers that
//! cannot see the target estimate its state from what their neighbours estimate.
//!
//! The communication graph is directed and acyclic: the leader (the lowest live id) is pinned
//! to the target it knows; every follower listens to the live hunters with lower ids. On the
//! consensus error `e_i = Σ_j (x̂_i − x̂_j)` each follower runs
//! `dx̂_i/dt = −k1·sig^α(e_i) − k2·sig^β(e_i)` (per axis, `sig^a(x) = |x|^a·sign(x)`,
//! 0 < α < 1 < β), which brings `e_i` to zero within
//! `T = 1/(k1(1−α)) + 1/(k2(β−1))` s whatever its start (Polyakov's fixed-time bound; d ≥ 1
//! neighbours only shorten it). Down a graph of depth D the whole network agrees within
//! `D·(T + dt)`: each level settles once the one above has, a tick later (the V2V delay).
//!
//! Hand-written: no crate offers consensus observers; it is a few lines of arithmetic.

use swarmhunt_shared::domain::Track;
use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::scenario::LeaderFollowerCfg;

/// Sub-steps per control period: the β term is stiff for large errors, and an explicit step
/// that stops at zero never overshoots.
const SUBSTEPS: usize = 20;

/// One hunter's estimate of the target, and how it corrects it.
#[derive(Debug, Clone)]
pub struct FixedTimeObserver {
    k1: f64,
    k2: f64,
    alpha: f64,
    beta: f64,
    estimate: Track,
}

impl FixedTimeObserver {
    /// Starts from `prior`: a follower that knows nothing guesses where it is itself, at rest.
    pub fn new(cfg: &LeaderFollowerCfg, prior: Track) -> Self {
        Self {
            k1: cfg.observer_k1,
            k2: cfg.observer_k2,
            alpha: cfg.observer_alpha,
            beta: cfg.observer_beta,
            estimate: prior,
        }
    }

    pub fn estimate(&self) -> Track {
        self.estimate
    }

    /// The leader's estimate is what it knows of the target.
    pub fn pin(&mut self, target: Track) {
        self.estimate = target;
    }

    /// Within this long (s) one follower's consensus error reaches zero, from any start.
    pub fn settling_bound_s(&self) -> f64 {
        1.0 / (self.k1 * (1.0 - self.alpha)) + 1.0 / (self.k2 * (self.beta - 1.0))
    }

    /// One control period `dt` of a follower: the estimate moves on at its own velocity, then
    /// converges on `neighbours`' estimates (already moved on to now). With none it only
    /// predicts.
    pub fn follow(&mut self, neighbours: &[Track], dt: f64) {
        let mut x = self.estimate;
        x.position += x.velocity * dt;
        if !neighbours.is_empty() {
            let d = neighbours.len() as f64;
            let mean = |f: fn(&Track) -> Vec3| neighbours.iter().map(f).sum::<Vec3>() / d;
            x.position = self.converge(x.position, mean(|t| t.position), d, dt);
            x.velocity = self.converge(x.velocity, mean(|t| t.velocity), d, dt);
        }
        self.estimate = x;
    }

    /// `x` after `dt` of `ẋ = −k1·sig^α(d(x−m)) − k2·sig^β(d(x−m))` per axis, `m` held.
    fn converge(&self, x: Vec3, m: Vec3, d: f64, dt: f64) -> Vec3 {
        let h = dt / SUBSTEPS as f64;
        x.zip_map(&m, |mut xi, mi| {
            for _ in 0..SUBSTEPS {
                let e = d * (xi - mi);
                let rate = self.k1 * e.abs().powf(self.alpha) + self.k2 * e.abs().powf(self.beta);
                // Never past the neighbours' mean: the continuous solution stops there.
                let step = (rate * h).min((xi - mi).abs());
                xi -= step * e.signum();
            }
            xi
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(p: Vec3) -> Track {
        Track {
            position: p,
            velocity: Vec3::zeros(),
        }
    }

    /// Runs a leader pinned to a static target and `followers` followers in the id-ordered graph
    /// from priors `spread` away, and returns the seconds until every estimate is within `tol`
    /// of the target (None if not within `limit_s`).
    fn settle_time(followers: usize, spread: f64, tol: f64, limit_s: f64) -> Option<f64> {
        let cfg = LeaderFollowerCfg::default();
        let dt = 0.1;
        let target = at(Vec3::new(0.0, 0.0, 8.0));
        let mut obs: Vec<FixedTimeObserver> = (0..followers)
            .map(|i| {
                let prior = Vec3::new(spread * (i as f64 + 1.0), -spread, 0.5 * spread);
                FixedTimeObserver::new(&cfg, at(prior))
            })
            .collect();
        // What each published last tick (the V2V delay): the leader's pinned estimate first.
        let mut published: Vec<Track> = std::iter::once(target)
            .chain(obs.iter().map(|o| o.estimate()))
            .collect();
        for k in 1..=(limit_s / dt).round() as usize {
            for (i, o) in obs.iter_mut().enumerate() {
                o.follow(&published[..=i], dt);
            }
            published = std::iter::once(target)
                .chain(obs.iter().map(|o| o.estimate()))
                .collect();
            let worst = published
                .iter()
                .map(|t| (t.position - target.position).norm() + t.velocity.norm())
                .fold(0.0, f64::max);
            if worst <= tol {
                return Some(k as f64 * dt);
            }
        }
        None
    }

    #[test]
    fn the_settling_bound_is_polyakovs() {
        let o = FixedTimeObserver::new(&LeaderFollowerCfg::default(), at(Vec3::zeros()));
        // 1/(2·0.5) + 1/(2·0.5)
        assert!((o.settling_bound_s() - 2.0).abs() < 1e-12);
    }

    /// Fixed time: from 1 m and from 1 km away alike, three followers agree with the leader on
    /// a static target within the network bound D·(T + dt).
    #[test]
    fn followers_converge_to_a_static_target_within_the_bound() {
        let o = FixedTimeObserver::new(&LeaderFollowerCfg::default(), at(Vec3::zeros()));
        let bound = 3.0 * (o.settling_bound_s() + 0.1);
        for spread in [1.0, 1000.0] {
            let t = settle_time(3, spread, 1e-6, bound);
            assert!(
                t.is_some(),
                "not converged within {bound} s from {spread} m"
            );
        }
    }

    /// A moving target: the estimate moves with its velocity between corrections.
    #[test]
    fn a_follower_tracks_a_moving_leader() {
        let cfg = LeaderFollowerCfg::default();
        let mut o = FixedTimeObserver::new(&cfg, at(Vec3::zeros()));
        let v = Vec3::new(0.5, 0.0, 0.0);
        let dt = 0.1;
        for k in 0..100 {
            let leader = Track {
                position: Vec3::new(2.0, 1.0, 5.0) + v * (k as f64 * dt),
                velocity: v,
            };
            o.follow(&[leader], dt);
        }
        let e = o.estimate();
        let truth = Vec3::new(2.0, 1.0, 5.0) + v * (99.0 * dt);
        assert!((e.velocity - v).norm() < 1e-6, "{:?}", e.velocity);
        assert!((e.position - truth).norm() < 1e-6, "{:?}", e.position);
    }
}

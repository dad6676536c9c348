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

/// The hunter's estimate of its own state. With an exact own state (no own noise) the alpha
/// filter above, as always; with a noisy one (`sensing.own_noise_m`, `own_velocity_noise_mps`) a
/// Kalman filter that knows the noise and predicts with the acceleration its attitude and thrust
/// give, as a drone's autopilot fuses its IMU with GNSS or odometry.
#[derive(Debug, Clone)]
pub enum OwnEstimator {
    Alpha(AlphaFilter),
    Kalman(OwnKalman),
}

impl OwnEstimator {
    pub fn new(cfg: &swarmhunt_shared::Scenario) -> Self {
        let s = &cfg.sensing;
        let (p, v) = (s.own_noise_m(), s.own_velocity_noise_mps());
        if p > 0.0 || v > 0.0 {
            OwnEstimator::Kalman(OwnKalman::new(p, v, &cfg.vehicle))
        } else {
            OwnEstimator::Alpha(AlphaFilter::new(s.filter_gain))
        }
    }

    /// The estimate after this tick's measurement (`seen`'s own state, attitude and thrust),
    /// `dt` after the last.
    pub fn update(&mut self, seen: &Perception, dt: f64) -> Estimate {
        match self {
            OwnEstimator::Alpha(a) => a.update(seen.own.position, seen.own.velocity, dt),
            OwnEstimator::Kalman(k) => k.update(seen, dt),
        }
    }
}

/// Unmodelled acceleration the own-state filter allows for (m/s², per axis): the attitude's lag
/// within a period, downwash, wind.
const OWN_PROCESS_ACCEL_MPS2: f64 = 4.0;

/// A constant-acceleration Kalman filter per axis on (position, velocity): it predicts with the
/// mean of the accelerations the attitude and thrust of the last two measurements give (less
/// drag on the estimated velocity), then takes in the measured position and velocity, each with
/// its known noise.
#[derive(Debug, Clone)]
pub struct OwnKalman {
    noise: MeasurementNoise,
    mass_kg: f64,
    drag_coeff: f64,
    state: Option<OwnTrack>,
}

/// The own-state filter's belief after a measurement.
#[derive(Debug, Clone, Copy)]
struct OwnTrack {
    /// Per axis: position, velocity, and their covariance [pp, pv, vv].
    position: [f64; 3],
    velocity: [f64; 3],
    covariance: [[f64; 3]; 3],
    /// The acceleration at the measurement.
    accel: Vec3,
}

impl OwnKalman {
    pub fn new(
        position_noise_m: f64,
        velocity_noise_mps: f64,
        v: &swarmhunt_shared::scenario::VehicleCfg,
    ) -> Self {
        Self {
            noise: MeasurementNoise::new(
                position_noise_m,
                velocity_noise_mps,
                OWN_PROCESS_ACCEL_MPS2,
            ),
            mass_kg: v.mass_kg,
            drag_coeff: v.drag_coeff,
            state: None,
        }
    }

    /// The acceleration the attitude and thrust of `seen` give at velocity `v`.
    fn accel(&self, seen: &Perception, v: Vec3) -> Vec3 {
        let a = seen.attitude;
        swarmhunt_shared::geometry::thrust_axis(a.x, a.y, a.z) * (seen.thrust_n / self.mass_kg)
            - Vec3::new(0.0, 0.0, swarmhunt_shared::GRAVITY)
            - v * (self.drag_coeff / self.mass_kg)
    }

    pub fn update(&mut self, seen: &Perception, dt: f64) -> Estimate {
        let (zp, zv) = (seen.own.position, seen.own.velocity);
        let Some(OwnTrack {
            position: mut p,
            velocity: mut v,
            covariance: mut cov,
            accel: last_accel,
        }) = self.state
        else {
            self.state = Some(OwnTrack {
                position: [zp.x, zp.y, zp.z],
                velocity: [zv.x, zv.y, zv.z],
                covariance: [self.noise.first_covariance(); 3],
                accel: self.accel(seen, zv),
            });
            return Estimate {
                position: zp,
                velocity: zv,
            };
        };
        let accel_now = self.accel(seen, Vec3::new(v[0], v[1], v[2]));
        let a = (last_accel + accel_now) * 0.5;
        for i in 0..3 {
            self.noise
                .step(&mut p[i], &mut v[i], &mut cov[i], a[i], zp[i], zv[i], dt);
        }
        self.state = Some(OwnTrack {
            position: p,
            velocity: v,
            covariance: cov,
            accel: accel_now,
        });
        Estimate {
            position: Vec3::new(p[0], p[1], p[2]),
            velocity: Vec3::new(v[0], v[1], v[2]),
        }
    }
}

/// What a Kalman filter on (position, velocity) knows of its measurements and of the motion it
/// does not model: the own-state filter's and the target tracker's.
#[derive(Debug, Clone, Copy)]
struct MeasurementNoise {
    position_var: f64,
    velocity_var: f64,
    /// The white acceleration the filter allows for (m/s², per axis).
    process_accel_mps2: f64,
}

impl MeasurementNoise {
    /// Noise of these standard deviations (m, m/s), `process_accel_mps2` unmodelled.
    fn new(position_noise_m: f64, velocity_noise_mps: f64, process_accel_mps2: f64) -> Self {
        // An exact measurement is taken as one good to a millimetre: a vanishing variance
        // would make the filter's arithmetic ill-conditioned.
        let var = |s: f64| (s * s).max(1e-6);
        Self {
            position_var: var(position_noise_m),
            velocity_var: var(velocity_noise_mps),
            process_accel_mps2,
        }
    }

    /// The covariance [pp, pv, vv] of an axis after its first measurement: that measurement's.
    fn first_covariance(&self) -> [f64; 3] {
        [self.position_var, 0.0, self.velocity_var]
    }

    /// One period on one axis: predict (position `p`, velocity `v` and their covariance
    /// [pp, pv, vv]) over `dt` with the known acceleration `a`, then take in the measured
    /// position `zp`, then the measured velocity `zv`.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &self,
        p: &mut f64,
        v: &mut f64,
        cov: &mut [f64; 3],
        a: f64,
        zp: f64,
        zv: f64,
        dt: f64,
    ) {
        let q = self.process_accel_mps2 * self.process_accel_mps2;
        *p += *v * dt + 0.5 * a * dt * dt;
        *v += a * dt;
        let [pp, pv, vv] = *cov;
        let (pp, pv, vv) = (
            pp + 2.0 * dt * pv + dt * dt * vv + q * dt.powi(4) / 4.0,
            pv + dt * vv + q * dt.powi(3) / 2.0,
            vv + q * dt * dt,
        );
        let s = pp + self.position_var;
        let (kp, kv) = (pp / s, pv / s);
        let y = zp - *p;
        *p += kp * y;
        *v += kv * y;
        let (pp, pv, vv) = ((1.0 - kp) * pp, (1.0 - kp) * pv, vv - kv * pv);
        let s = vv + self.velocity_var;
        let (kp, kv) = (pv / s, vv / s);
        let y = zv - *v;
        *p += kp * y;
        *v += kv * y;
        *cov = [pp - kp * pv, (1.0 - kv) * pv, (1.0 - kv) * vv];
    }
}

/// The acceleration the target tracker allows for (m/s², per axis): an evader turning every
/// second or two at about a metre per second changes its velocity by about that much a second.
pub const TARGET_PROCESS_ACCEL_MPS2: f64 = 1.0;

/// The hunter's estimate of the target. With exact sensing the alpha filter, as always; with noisy
/// sensing (`sensing.noise_m`, `velocity_noise_mps`) a constant-velocity Kalman filter that knows
/// the noise: the alpha filter's fixed gain either passes most of the noise on to the formation's
/// goals or, set lower, lags a turning evader (issue 29: `evader-walkers` held-out seeds 94 % with
/// the alpha filter, 97 % with this one; docs/guide/10-uncertainty.md).
#[derive(Debug, Clone)]
pub struct TrackEstimator(Tracking);

#[derive(Debug, Clone)]
enum Tracking {
    Alpha(AlphaFilter),
    Kalman {
        noise: MeasurementNoise,
        /// The estimate and, per axis, its covariance [pp, pv, vv].
        state: Option<(Estimate, [[f64; 3]; 3])>,
    },
}

impl TrackEstimator {
    /// The estimator for `sensing`, allowing for `process_accel_mps2` of unmodelled acceleration.
    pub fn new(sensing: &swarmhunt_shared::scenario::SensingCfg, process_accel_mps2: f64) -> Self {
        let (p, v) = (sensing.noise_m, sensing.velocity_noise_mps);
        TrackEstimator(if p > 0.0 || v > 0.0 {
            Tracking::Kalman {
                noise: MeasurementNoise::new(p, v, process_accel_mps2),
                state: None,
            }
        } else {
            Tracking::Alpha(AlphaFilter::new(sensing.filter_gain))
        })
    }

    /// Takes in a measurement made `dt` after the previous one.
    pub fn update(&mut self, position: Vec3, velocity: Vec3, dt: f64) -> Estimate {
        match &mut self.0 {
            Tracking::Alpha(a) => a.update(position, velocity, dt),
            Tracking::Kalman { noise, state } => {
                let Some((e, cov)) = state else {
                    let e = Estimate { position, velocity };
                    *state = Some((e, [noise.first_covariance(); 3]));
                    return e;
                };
                for i in 0..3 {
                    noise.step(
                        &mut e.position[i],
                        &mut e.velocity[i],
                        &mut cov[i],
                        0.0,
                        position[i],
                        velocity[i],
                        dt,
                    );
                }
                *e
            }
        }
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

    /// Root-mean-square position and velocity errors of `track` against a target that circles at
    /// 1 m/s with 1 m/s² inward, sensed every 0.1 s with 0.08 m and 0.08 m/s of seeded noise.
    fn errors_on_a_turning_target(mut track: impl FnMut(Vec3, Vec3) -> Estimate) -> (f64, f64) {
        use rand_chacha::rand_core::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let mut noise = |std: f64| {
            let mut g = || swarmhunt_shared::seeding::gaussian(&mut rng);
            Vec3::new(g(), g(), g()) * std
        };
        let (mut p2, mut v2, mut n) = (0.0, 0.0, 0);
        for k in 0..600 {
            let a = 0.1 * f64::from(k);
            let (position, velocity) = (
                Vec3::new(a.cos(), a.sin(), 5.0),
                Vec3::new(-a.sin(), a.cos(), 0.0),
            );
            let e = track(position + noise(0.08), velocity + noise(0.08));
            if k >= 50 {
                p2 += (e.position - position).norm_squared();
                v2 += (e.velocity - velocity).norm_squared();
                n += 1;
            }
        }
        ((p2 / f64::from(n)).sqrt(), (v2 / f64::from(n)).sqrt())
    }

    fn noisy_sensing(noise: f64) -> swarmhunt_shared::scenario::SensingCfg {
        swarmhunt_shared::scenario::SensingCfg {
            noise_m: noise,
            velocity_noise_mps: noise,
            ..Default::default()
        }
    }

    #[test]
    fn the_target_tracker_follows_a_turning_target_closer_than_the_alpha_filter() {
        let sensing = noisy_sensing(0.08);
        let mut alpha = AlphaFilter::new(sensing.filter_gain);
        let (alpha_p, alpha_v) = errors_on_a_turning_target(|p, v| alpha.update(p, v, 0.1));
        let mut kalman = TrackEstimator::new(&sensing, TARGET_PROCESS_ACCEL_MPS2);
        let (kalman_p, kalman_v) = errors_on_a_turning_target(|p, v| kalman.update(p, v, 0.1));
        // Half the position error (0.041 m against 0.089 m); the velocity's is no worse (0.105
        // against 0.106 m/s): the turn leaves it nothing to gain there.
        assert!(
            kalman_p < 0.6 * alpha_p && kalman_v <= alpha_v,
            "Kalman {kalman_p:.3} m, {kalman_v:.3} m/s; alpha {alpha_p:.3} m, {alpha_v:.3} m/s"
        );
    }

    #[test]
    fn with_exact_sensing_the_target_tracker_is_the_alpha_filter() {
        let sensing = noisy_sensing(0.0);
        let mut alpha = AlphaFilter::new(sensing.filter_gain);
        let mut tracker = TrackEstimator::new(&sensing, TARGET_PROCESS_ACCEL_MPS2);
        for k in 0..20 {
            let p = Vec3::new(f64::from(k).sin(), 0.3 * f64::from(k), 2.0);
            let v = Vec3::new(f64::from(k).cos(), 0.3, 0.0);
            assert_eq!(tracker.update(p, v, 0.1), alpha.update(p, v, 0.1));
        }
    }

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

    /// A drone flying a weave (its attitude and thrust as the world reports them), its own state
    /// measured with `noise` m and m/s: the Kalman filter's error against the truth, and the
    /// measurement's (RMS, m).
    fn own_estimate_errors(noise: f64) -> (f64, f64) {
        use rand::SeedableRng;
        let v = swarmhunt_shared::scenario::VehicleCfg::default();
        let mut kf = OwnKalman::new(noise, noise, &v);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let (dt, sub) = (0.1, 50);
        let (mut p, mut vel) = (Vec3::new(0.0, 0.0, 5.0), Vec3::zeros());
        let (mut err, mut meas) = (0.0, 0.0);
        let steps = 600;
        for k in 0..steps {
            let t = k as f64 * dt;
            let roll = 0.3 * (0.7 * t).sin();
            let pitch = 0.25 * (0.45 * t).cos();
            let axis = swarmhunt_shared::geometry::thrust_axis(roll, pitch, 0.0);
            let thrust = v.mass_kg * swarmhunt_shared::GRAVITY / axis.z;
            let noisy = |rng: &mut rand_chacha::ChaCha8Rng| {
                Vec3::new(
                    swarmhunt_shared::seeding::gaussian(rng),
                    swarmhunt_shared::seeding::gaussian(rng),
                    swarmhunt_shared::seeding::gaussian(rng),
                ) * noise
            };
            let seen = Perception {
                tick: k,
                hunter: 0,
                own: Track {
                    position: p + noisy(&mut rng),
                    velocity: vel + noisy(&mut rng),
                },
                attitude: Vec3::new(roll, pitch, 0.0),
                thrust_n: thrust,
                target: None,
                drones: Vec::new(),
                obstacles: Vec::new(),
            };
            let e = kf.update(&seen, dt);
            if k > 20 {
                err += (e.position - p).norm_squared();
                meas += (seen.own.position - p).norm_squared();
            }
            for _ in 0..sub {
                let a = axis * (thrust / v.mass_kg)
                    - Vec3::new(0.0, 0.0, swarmhunt_shared::GRAVITY)
                    - vel * (v.drag_coeff / v.mass_kg);
                let h = dt / sub as f64;
                vel += a * h;
                p += vel * h;
            }
        }
        let n = (steps - 21) as f64;
        ((err / n).sqrt(), (meas / n).sqrt())
    }

    #[test]
    fn the_own_state_filter_knows_the_noise_and_beats_the_measurement() {
        let (kf, measured) = own_estimate_errors(0.08);
        assert!(
            kf < 0.5 * measured,
            "filtered {kf} m against measured {measured} m"
        );
        // Exact measurements go through (nearly) as they are.
        let (kf, measured) = own_estimate_errors(0.0);
        assert!(kf < 0.005 && measured == 0.0, "{kf}");
    }
}

//! The sections of the world's models: `[downwash]`, `[sensing]`, `[links]`, `[wind]`,
//! `[vehicle]` and `[failsafe]`.
//!
//! Every source of uncertainty (sensing noise, missed detections, latency, an own-state
//! estimate's error, lossy and late links, wind) is off by default: the paper's world is ideal.
//! A key left at its default is not written into a resolved scenario, so files from before these
//! keys resolve to the same text.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DownwashModel {
    /// Turbulent round jet with lift loss (SPEC §4).
    #[default]
    Jet,
    /// Gaussian with inverse-square amplitude, 1.53 kg calibration.
    Empirical,
    Off,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DownwashCfg {
    pub model: DownwashModel,
    /// A hunter is "exposed" while the downwash on it exceeds this (m/s²).
    pub tolerance_mps2: f64,
}

impl Default for DownwashCfg {
    fn default() -> Self {
        Self {
            model: DownwashModel::Jet,
            tolerance_mps2: 1.0,
        }
    }
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensingCfg {
    /// Obstacles, UAVs and the target closer than this are sensed (m).
    pub range_m: f64,
    /// Standard deviation of the position noise on every sensed position (m).
    pub noise_m: f64,
    /// Standard deviation of the velocity noise (m/s).
    pub velocity_noise_mps: f64,
    /// Weight of a new measurement in the hunter's filter (1 = no filtering).
    pub filter_gain: f64,
    /// Probability that an object in range (another drone, the target, an obstacle) is missing
    /// from one observation: a missed detection, drawn anew every control period.
    #[serde(skip_serializing_if = "is_zero")]
    pub dropout: f64,
    /// How old what a hunter senses of the others is when it has it (s, rounded to whole
    /// control periods): detection and processing latency. Its own state is not delayed. The
    /// hunter knows its sensor's latency and predicts what it senses forward by it.
    #[serde(skip_serializing_if = "is_zero")]
    pub delay_s: f64,
    /// Noise on the hunter's own position estimate (m), as GNSS, UWB or visual–inertial
    /// odometry give it; unset: `noise_m`, as before this key existed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub own_noise_m: Option<f64>,
    /// Noise on its own velocity estimate (m/s); unset: `velocity_noise_mps`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub own_velocity_noise_mps: Option<f64>,
    /// A slowly wandering bias on the own position estimate (m, the standard deviation of each
    /// axis): a first-order Gauss–Markov process, as GNSS multipath or odometry drift behave.
    #[serde(skip_serializing_if = "is_zero")]
    pub own_bias_m: f64,
    /// The bias's correlation time (s).
    #[serde(skip_serializing_if = "SensingCfg::is_default_bias_tau")]
    pub own_bias_tau_s: f64,
}

impl SensingCfg {
    const DEFAULT_BIAS_TAU_S: f64 = 30.0;

    fn is_default_bias_tau(v: &f64) -> bool {
        *v == Self::DEFAULT_BIAS_TAU_S
    }

    /// The own position estimate's white noise (m).
    pub fn own_noise_m(&self) -> f64 {
        self.own_noise_m.unwrap_or(self.noise_m)
    }

    /// The own velocity estimate's white noise (m/s).
    pub fn own_velocity_noise_mps(&self) -> f64 {
        self.own_velocity_noise_mps
            .unwrap_or(self.velocity_noise_mps)
    }

    /// The sensing delay in whole control periods of `dt` s.
    pub fn delay_ticks(&self, dt: f64) -> u64 {
        (self.delay_s / dt).round() as u64
    }
}

impl Default for SensingCfg {
    fn default() -> Self {
        Self {
            range_m: 8.0,
            noise_m: 0.0,
            velocity_noise_mps: 0.0,
            filter_gain: 0.6,
            dropout: 0.0,
            delay_s: 0.0,
            own_noise_m: None,
            own_velocity_noise_mps: None,
            own_bias_m: 0.0,
            own_bias_tau_s: Self::DEFAULT_BIAS_TAU_S,
        }
    }
}

/// The radio between the drones: what it loses and how late it is. Applied where a message is
/// received, as a function of the receiver, the sender and the tick alone, so the same message
/// is lost in process and over any transport.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinksCfg {
    /// Probability that one hunter's state broadcast does not reach one other hunter.
    pub state_loss: f64,
    /// A state that arrives is late by up to this (s): a whole number of control periods from 0
    /// to it, drawn uniformly per message and receiver.
    pub state_delay_s: f64,
    /// Probability that one assignment of the coordinator does not reach one hunter.
    pub assign_loss: f64,
    /// An assignment that arrives is late by up to this (s), as states are.
    pub assign_delay_s: f64,
}

impl LinksCfg {
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// The air the drones fly in: a mean wind and gusts, acting on every drone (the target too)
/// through the drag model, on its velocity relative to the air. The same everywhere in the
/// arena at one moment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindCfg {
    /// The mean wind (m/s, world frame).
    pub mean_mps: [f64; 3],
    /// Gusts: the standard deviation of each component of a first-order Gauss–Markov
    /// (Ornstein–Uhlenbeck) gust added to the mean (m/s), a simple stand-in for the Dryden
    /// turbulence model's forming filters.
    pub gust_mps: f64,
    /// The gusts' correlation time (s).
    pub gust_tau_s: f64,
}

impl Default for WindCfg {
    fn default() -> Self {
        Self {
            mean_mps: [0.0; 3],
            gust_mps: 0.0,
            gust_tau_s: 3.0,
        }
    }
}

impl WindCfg {
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Does the air move at all?
    pub fn is_calm(&self) -> bool {
        self.mean_mps == [0.0; 3] && self.gust_mps == 0.0
    }
}

/// The default vehicle is a 450 mm class quadrotor (SPEC §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleCfg {
    pub mass_kg: f64,
    pub rotors: u32,
    pub rotor_radius_m: f64,
    /// Motor-to-motor distance, the length scale l of the jet model (m).
    pub motor_distance_m: f64,
    pub body_radius_m: f64,
    /// Maximum thrust as a multiple of the weight.
    pub max_thrust_ratio: f64,
    pub max_tilt_deg: f64,
    /// Time constant of the attitude inner loop (s).
    pub attitude_tau_s: f64,
    pub max_speed_mps: f64,
    pub max_accel_mps2: f64,
    /// Linear drag coefficient (N·s/m).
    pub drag_coeff: f64,
}

impl Default for VehicleCfg {
    fn default() -> Self {
        Self {
            mass_kg: 1.5,
            rotors: 4,
            rotor_radius_m: 0.127,
            motor_distance_m: 0.32,
            body_radius_m: 0.25,
            max_thrust_ratio: 2.0,
            max_tilt_deg: 35.0,
            attitude_tau_s: 0.1,
            max_speed_mps: 5.0,
            max_accel_mps2: 5.0,
            drag_coeff: 0.1,
        }
    }
}

/// What the world does with a drone whose controller has gone silent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FailsafeCfg {
    /// Control periods without a command before the drone is taken over.
    pub silent_ticks: u32,
    /// Hover this long (s), then descend.
    pub hover_s: f64,
    pub descend_mps: f64,
}

impl Default for FailsafeCfg {
    fn default() -> Self {
        Self {
            silent_ticks: 3,
            hover_s: 2.0,
            descend_mps: 0.5,
        }
    }
}

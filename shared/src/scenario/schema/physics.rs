//! The sections of the world's models: `[downwash]`, `[sensing]`, `[vehicle]` and
//! `[failsafe]`.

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
}

impl Default for SensingCfg {
    fn default() -> Self {
        Self {
            range_m: 8.0,
            noise_m: 0.0,
            velocity_noise_mps: 0.0,
            filter_gain: 0.6,
        }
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

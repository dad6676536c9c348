//! `[leader_follower]`: the gains of the paper's §7.1 baseline (Song & Peng), flown with
//! `planner.kind = "leader_follower"`. The paper gives none of them; these fly `fig21` to capture
//! at the comparison's limits (v_max = a_max = 5) without touching the cylinder.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LeaderFollowerCfg {
    /// Fixed-time observer ẋ̂ = −k1·sig^α(e) − k2·sig^β(e) on the consensus error e: its gains
    /// and exponents (0 < α < 1 < β). One follower converges within
    /// 1/(k1(1−α)) + 1/(k2(β−1)) s of any initial error: 2 s with these.
    pub observer_k1: f64,
    pub observer_k2: f64,
    pub observer_alpha: f64,
    pub observer_beta: f64,
    /// Sliding surface s = ė + λ·e (1/s).
    pub smc_lambda: f64,
    /// Switching gain of the reaching law (m/s²).
    pub smc_gain: f64,
    /// Boundary layer of sat(s/Φ) (m/s): a sign function would chatter at the control period.
    pub smc_boundary_mps: f64,
    /// Repulsive potential U = ½η(1/ρ − 1/ρ0)² for a body-to-surface gap ρ < ρ0, whose
    /// gradient is a velocity added to the controller's reference: η (m³/s).
    pub apf_eta: f64,
    /// ρ0 (m): beyond this gap an obstacle or another drone does not repel.
    pub apf_range_m: f64,
}

impl Default for LeaderFollowerCfg {
    fn default() -> Self {
        Self {
            observer_k1: 2.0,
            observer_k2: 2.0,
            observer_alpha: 0.5,
            observer_beta: 1.5,
            smc_lambda: 0.5,
            smc_gain: 5.0,
            smc_boundary_mps: 1.0,
            apf_eta: 1.0,
            apf_range_m: 2.0,
        }
    }
}

impl LeaderFollowerCfg {
    /// Left out of a resolved scenario that does not change it.
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The first broken rule, as (key, reason). Numbers are finite here: loading refuses any
    /// that is not.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for (key, v) in [
            ("leader_follower.observer_k1", self.observer_k1),
            ("leader_follower.observer_k2", self.observer_k2),
            ("leader_follower.smc_lambda", self.smc_lambda),
            ("leader_follower.smc_gain", self.smc_gain),
            ("leader_follower.smc_boundary_mps", self.smc_boundary_mps),
            ("leader_follower.apf_range_m", self.apf_range_m),
        ] {
            if v <= 0.0 {
                return Err((key, format!("must be > 0, got {v:?}")));
            }
        }
        if self.apf_eta < 0.0 {
            return Err((
                "leader_follower.apf_eta",
                format!("must be >= 0, got {:?}", self.apf_eta),
            ));
        }
        if !(self.observer_alpha > 0.0 && self.observer_alpha < 1.0) {
            return Err((
                "leader_follower.observer_alpha",
                format!(
                    "must be within (0, 1) for fixed-time convergence, got {:?}",
                    self.observer_alpha
                ),
            ));
        }
        if self.observer_beta <= 1.0 {
            return Err((
                "leader_follower.observer_beta",
                format!(
                    "must be > 1 for fixed-time convergence, got {:?}",
                    self.observer_beta
                ),
            ));
        }
        Ok(())
    }
}

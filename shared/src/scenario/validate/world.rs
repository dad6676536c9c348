//! The world's side: `[downwash]`, `[sensing]` (range, noise, filter, dropout, delay and
//! own-state error), `[links]`, `[wind]` and `[failsafe]`.

use crate::scenario::{MAX_DELAY_S, Scenario};

use super::{Check, Checked};

impl Check<'_> {
    /// `[downwash]`, `[sensing]` and `[failsafe]`: the world's side.
    pub(super) fn world_model(&self, s: &Scenario) -> Checked {
        self.positive("downwash.tolerance_mps2", s.downwash.tolerance_mps2)?;
        self.positive("sensing.range_m", s.sensing.range_m)?;
        self.non_negative("sensing.noise_m", s.sensing.noise_m)?;
        self.non_negative("sensing.velocity_noise_mps", s.sensing.velocity_noise_mps)?;
        if !(s.sensing.filter_gain > 0.0 && s.sensing.filter_gain <= 1.0) {
            return self.fail("sensing.filter_gain", "must be within (0, 1]");
        }
        self.uncertainty(s)?;
        if s.failsafe.silent_ticks == 0 {
            return self.fail("failsafe.silent_ticks", "must be at least 1");
        }
        self.non_negative("failsafe.hover_s", s.failsafe.hover_s)?;
        self.positive("failsafe.descend_mps", s.failsafe.descend_mps)
    }

    /// `[sensing]`'s dropout, delay and own-state error, `[links]` and `[wind]`: probabilities
    /// within [0, 1], delays and spreads not negative, and no delay beyond
    /// [`MAX_DELAY_S`] (what is delayed is kept that long).
    fn uncertainty(&self, s: &Scenario) -> Checked {
        let (sensing, links, wind) = (&s.sensing, &s.links, &s.wind);
        self.unit("sensing.dropout", sensing.dropout)?;
        for (key, v) in [
            ("sensing.own_noise_m", sensing.own_noise_m),
            (
                "sensing.own_velocity_noise_mps",
                sensing.own_velocity_noise_mps,
            ),
        ] {
            if let Some(v) = v {
                self.non_negative(key, v)?;
            }
        }
        self.non_negative("sensing.own_bias_m", sensing.own_bias_m)?;
        self.positive("sensing.own_bias_tau_s", sensing.own_bias_tau_s)?;
        self.unit("links.state_loss", links.state_loss)?;
        self.unit("links.assign_loss", links.assign_loss)?;
        for (key, v) in [
            ("sensing.delay_s", sensing.delay_s),
            ("links.state_delay_s", links.state_delay_s),
            ("links.assign_delay_s", links.assign_delay_s),
        ] {
            self.non_negative(key, v)?;
            self.at_most(key, v, MAX_DELAY_S, " s")?;
        }
        self.non_negative("wind.gust_mps", wind.gust_mps)?;
        self.positive("wind.gust_tau_s", wind.gust_tau_s)
    }
}

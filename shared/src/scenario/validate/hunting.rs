//! How the hunters hunt: `[formation]`, `[planner]`, `[avoidance]` and `[control]`.

use crate::scenario::{
    AvoidanceCfg, ControlCfg, FormationCfg, MAX_HORIZON_S, MAX_PLAN_COST, PlannerCfg,
};

use super::{Check, Checked};

impl Check<'_> {
    pub(super) fn formation(&self, f: &FormationCfg) -> Checked {
        self.positive("formation.radius_m", f.radius_m)?;
        self.positive("formation.gate_range_m", f.gate_range_m)?;
        self.positive("formation.capture_tolerance_m", f.capture_tolerance_m)?;
        self.non_negative("formation.hold_s", f.hold_s)?;
        self.non_negative("formation.ground_margin_m", f.ground_margin_m)?;
        if f.gate_range_m <= f.radius_m {
            return self.fail("formation.gate_range_m", "must exceed formation.radius_m");
        }
        Ok(())
    }

    pub(super) fn planner(&self, p: &PlannerCfg) -> Checked {
        for (key, n) in [
            ("planner.particles", p.particles),
            ("planner.iterations", p.iterations),
            ("planner.n_inter", p.n_inter),
            ("planner.segments", p.segments),
        ] {
            if n == 0 {
                return self.fail(key, "must be at least 1");
            }
        }
        for (key, n, max) in [
            ("planner.particles", p.particles, 1000),
            ("planner.iterations", p.iterations, 1000),
            ("planner.n_inter", p.n_inter, 32),
            ("planner.segments", p.segments, 1000),
        ] {
            if n > max {
                return self.fail(key, format!("at most {max}, got {n}"));
            }
        }
        let cost = p.particles * p.iterations * p.segments;
        if cost > MAX_PLAN_COST {
            return self.fail(
                "planner",
                format!(
                    "planner.particles × planner.iterations × planner.segments must be at most \
                     {MAX_PLAN_COST} (every hunter plans every control period), got {} × {} × {} = {cost}",
                    p.particles, p.iterations, p.segments
                ),
            );
        }
        self.unit("planner.inertia", p.inertia)?;
        self.unit("planner.inertia_start", p.inertia_start)?;
        self.unit("planner.inertia_end", p.inertia_end)?;
        self.non_negative("planner.c1", p.c1)?;
        self.non_negative("planner.c2", p.c2)?;
        self.non_negative("planner.beta", p.beta)?;
        self.non_negative("planner.margin_m", p.margin_m)?;
        self.non_negative("planner.obstacle_horizon_s", p.obstacle_horizon_s)?;
        self.at_most(
            "planner.obstacle_horizon_s",
            p.obstacle_horizon_s,
            MAX_HORIZON_S,
            " s",
        )?;
        self.positive("planner.replan_shift_m", p.replan_shift_m)?;
        self.positive("planner.cruise_speed_mps", p.cruise_speed_mps)?;
        self.positive("planner.lookahead_s", p.lookahead_s)
    }

    pub(super) fn avoidance(&self, a: &AvoidanceCfg) -> Checked {
        self.positive("avoidance.r_sens_m", a.r_sens_m)?;
        self.positive("avoidance.h_sens_m", a.h_sens_m)?;
        self.non_negative("avoidance.a1", a.a1)?;
        self.non_negative("avoidance.a2", a.a2)?;
        if !(0.0..1.0).contains(&a.r_bet) {
            return self.fail("avoidance.r_bet", "must be within [0, 1)");
        }
        if !(0.0..1.0).contains(&a.h_bet) {
            return self.fail("avoidance.h_bet", "must be within [0, 1)");
        }
        self.positive("avoidance.epsilon", a.epsilon)?;
        self.non_negative("avoidance.obstacle_gain", a.obstacle_gain)?;
        self.positive("avoidance.obstacle_range_m", a.obstacle_range_m)?;
        self.positive("avoidance.max_accel_mps2", a.max_accel_mps2)?;
        self.positive("avoidance.dodge_margin_m", a.dodge_margin_m)?;
        self.positive("avoidance.dodge_horizon_s", a.dodge_horizon_s)?;
        self.at_most(
            "avoidance.dodge_horizon_s",
            a.dodge_horizon_s,
            MAX_HORIZON_S,
            " s",
        )
    }

    pub(super) fn control(&self, c: &ControlCfg) -> Checked {
        for (i, gains) in [
            ("control.kpx", c.kpx),
            ("control.kpv", c.kpv),
            ("control.kiv", c.kiv),
        ] {
            if let Some(ax) = gains.iter().position(|g| *g < 0.0) {
                return self.fail(format!("{i}[{ax}]"), "gains must be >= 0");
            }
        }
        self.positive("control.integral_limit", c.integral_limit)
    }
}

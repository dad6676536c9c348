//! The rules of SPEC §8 that serde cannot express. Each failure names the key.

use crate::AgentId;

use super::{
    AvoidanceCfg, Behaviour, CircleSpec, ControlCfg, CylinderSpec, EvadeSpec, FormationCfg,
    MAX_DELAY_S, MAX_DURATION_S, MAX_HORIZON_S, MAX_HUNTERS, MAX_OBSTACLES, MAX_PHYSICS_STEPS,
    MAX_PLAN_COST, ObstacleSpec, PlannerCfg, Scenario, ScenarioError, SphereSpec, VehicleCfg,
    WaypointsSpec,
};

/// Checks a parsed scenario; the first broken rule is returned.
pub fn validate(s: &Scenario, file: &str) -> Result<(), ScenarioError> {
    let c = Check { file };
    if s.name.trim().is_empty() {
        return c.fail("name", "must not be empty");
    }
    c.timing(s)?;
    c.bounds(s)?;
    c.hunters(s)?;
    c.vehicle(&s.vehicle)?;
    c.starts(s)?;
    c.behaviour(s, &s.target.behaviour, "target.behaviour")?;
    c.obstacles(&s.obstacles)?;
    c.formation(&s.formation)?;
    c.planner(&s.planner)?;
    if let Err((key, reason)) = s.leader_follower.check() {
        return c.fail(key, reason);
    }
    c.avoidance(&s.avoidance)?;
    c.control(&s.control)?;
    c.world_model(s)?;
    c.faults(s)
}

/// Checks one behaviour of the target at `key` (a candidate of `randomise.target_behaviours`).
pub(super) fn behaviour(s: &Scenario, b: &Behaviour, key: &str, file: &str) -> Checked {
    Check { file }.behaviour(s, b, key)
}

/// The rules, one section of the file each, reporting against `file`.
struct Check<'a> {
    file: &'a str,
}

type Checked = Result<(), ScenarioError>;

impl Check<'_> {
    fn fail(&self, key: impl Into<String>, reason: impl Into<String>) -> Checked {
        Err(ScenarioError::new(self.file, key, reason))
    }

    fn positive(&self, key: &str, v: f64) -> Checked {
        if v > 0.0 {
            Ok(())
        } else {
            self.fail(key, format!("must be > 0, got {v:?}"))
        }
    }

    fn non_negative(&self, key: &str, v: f64) -> Checked {
        if v >= 0.0 {
            Ok(())
        } else {
            self.fail(key, format!("must be >= 0, got {v:?}"))
        }
    }

    /// `v` at most `max`: the limits against settings that would make a run endless.
    fn at_most(&self, key: &str, v: f64, max: f64, unit: &str) -> Checked {
        if v <= max {
            Ok(())
        } else {
            self.fail(key, format!("at most {max}{unit}, got {v:?}"))
        }
    }

    /// `p` (the value at `key`) inside the bounds, which the reason names.
    fn inside(&self, s: &Scenario, key: &str, p: &[f64; 3]) -> Checked {
        if inside(s, p) {
            Ok(())
        } else {
            self.fail(
                key,
                format!(
                    "{p:?} is outside the bounds (bounds.min = {:?}, bounds.max = {:?})",
                    s.bounds.min, s.bounds.max
                ),
            )
        }
    }

    fn unit(&self, key: &str, v: f64) -> Checked {
        if (0.0..=1.0).contains(&v) {
            Ok(())
        } else {
            self.fail(key, format!("must be within [0, 1], got {v:?}"))
        }
    }

    /// `duration_s`, `control_dt_s`, `physics_dt_s`.
    fn timing(&self, s: &Scenario) -> Checked {
        self.positive("duration_s", s.duration_s)?;
        self.positive("control_dt_s", s.control_dt_s)?;
        if s.control_dt_s > 10.0 {
            return self.fail(
                "control_dt_s",
                format!("at most 10 s, got {}", s.control_dt_s),
            );
        }
        self.positive("physics_dt_s", s.physics_dt_s)?;
        let ratio = s.control_dt_s / s.physics_dt_s;
        // The substep count is a u32 (`Scenario::physics_substeps`): bound it well below saturation.
        if ratio > 1_000_000.0 {
            return self.fail(
                "physics_dt_s",
                format!(
                    "more than a million physics steps per control period \
                     (control_dt_s / physics_dt_s = {ratio:.0})"
                ),
            );
        }
        if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-6 {
            return self.fail(
                "physics_dt_s",
                format!(
                    "must divide control_dt_s = {} evenly, got {}",
                    s.control_dt_s, s.physics_dt_s
                ),
            );
        }
        let periods = s.duration_s / s.control_dt_s;
        if periods > 10_000_000.0 {
            return self.fail(
                "duration_s",
                format!(
                    "more than 10 million control periods (duration_s / control_dt_s = {periods:.0})"
                ),
            );
        }
        self.at_most(
            "duration_s",
            s.duration_s,
            MAX_DURATION_S,
            " s (a simulated day)",
        )?;
        let steps = s.duration_s / s.physics_dt_s;
        if steps > MAX_PHYSICS_STEPS {
            return self.fail(
                "physics_dt_s",
                format!(
                    "more than {MAX_PHYSICS_STEPS:.0} physics steps in the run \
                     (duration_s / physics_dt_s = {steps:.0}): use a longer physics_dt_s or a shorter duration_s"
                ),
            );
        }
        Ok(())
    }

    fn bounds(&self, s: &Scenario) -> Checked {
        for axis in 0..3 {
            if s.bounds.min[axis] >= s.bounds.max[axis] {
                return self.fail(
                    format!("bounds.max[{axis}]"),
                    "must be greater than bounds.min",
                );
            }
        }
        Ok(())
    }

    /// How many hunters, and their `compute_delay_ms`.
    fn hunters(&self, s: &Scenario) -> Checked {
        if s.hunters.is_empty() {
            return self.fail("hunters", "at least one hunter is needed");
        }
        if s.hunters.len() > MAX_HUNTERS {
            return self.fail(
                "hunters",
                format!("at most {MAX_HUNTERS} hunters, got {}", s.hunters.len()),
            );
        }
        for (i, h) in s.hunters.iter().enumerate() {
            if !(0.0..=10_000.0).contains(&h.compute_delay_ms) {
                return self.fail(
                    format!("hunters[{i}].compute_delay_ms"),
                    "must be within 0..10000 ms",
                );
            }
        }
        Ok(())
    }

    fn vehicle(&self, v: &VehicleCfg) -> Checked {
        self.positive("vehicle.mass_kg", v.mass_kg)?;
        if v.rotors == 0 {
            return self.fail("vehicle.rotors", "must be > 0");
        }
        self.positive("vehicle.rotor_radius_m", v.rotor_radius_m)?;
        self.positive("vehicle.motor_distance_m", v.motor_distance_m)?;
        self.positive("vehicle.body_radius_m", v.body_radius_m)?;
        if v.max_thrust_ratio <= 1.0 {
            return self.fail(
                "vehicle.max_thrust_ratio",
                "must exceed 1 (the drone must lift itself)",
            );
        }
        if !(v.max_tilt_deg > 0.0 && v.max_tilt_deg < 90.0) {
            return self.fail("vehicle.max_tilt_deg", "must be within (0, 90)");
        }
        self.positive("vehicle.attitude_tau_s", v.attitude_tau_s)?;
        self.positive("vehicle.max_speed_mps", v.max_speed_mps)?;
        self.positive("vehicle.max_accel_mps2", v.max_accel_mps2)?;
        self.non_negative("vehicle.drag_coeff", v.drag_coeff)
    }

    /// Every start inside the bounds, outside every obstacle, and two body radii from every
    /// other start.
    fn starts(&self, s: &Scenario) -> Checked {
        let body = s.vehicle.body_radius_m;
        let mut starts: Vec<(String, [f64; 3])> = s
            .hunters
            .iter()
            .enumerate()
            .map(|(i, h)| (format!("hunters[{i}].start"), h.start))
            .collect();
        starts.push(("target.start".into(), s.target.start));
        for (key, p) in &starts {
            self.inside(s, key, p)?;
            for (k, o) in s.obstacles.iter().enumerate() {
                if obstacle_contains(o, p, body) {
                    return self.fail(
                        key.clone(),
                        format!(
                            "{p:?} is inside obstacles[{k}] (grown by vehicle.body_radius_m = {body:?} m)"
                        ),
                    );
                }
            }
        }
        for (i, (ka, a)) in starts.iter().enumerate() {
            for (kb, b) in &starts[i + 1..] {
                let d =
                    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
                if d < 2.0 * body {
                    return self.fail(
                        kb.clone(),
                        format!(
                            "closer than two body radii (2 × vehicle.body_radius_m = {:?} m) to {}: {d:.3} m",
                            2.0 * body,
                            ka.trim_end_matches(".start")
                        ),
                    );
                }
            }
        }
        Ok(())
    }

    /// A behaviour of the target, at `key` (`target.behaviour`, or a candidate of
    /// `randomise.target_behaviours`).
    pub(super) fn behaviour(&self, s: &Scenario, b: &Behaviour, key: &str) -> Checked {
        let k = |f: &str| format!("{key}.{f}");
        match b {
            Behaviour::Hover => {}
            Behaviour::Circle(CircleSpec {
                center,
                radius_m,
                speed_mps,
            }) => {
                self.positive(&k("radius_m"), *radius_m)?;
                self.positive(&k("speed_mps"), *speed_mps)?;
                self.inside(s, &k("center"), center)?;
            }
            Behaviour::Waypoints(WaypointsSpec {
                points, speed_mps, ..
            }) => {
                self.positive(&k("speed_mps"), *speed_mps)?;
                if points.is_empty() {
                    return self.fail(k("points"), "needs at least one point");
                }
                for (i, p) in points.iter().enumerate() {
                    self.inside(s, &k(&format!("points[{i}]")), p)?;
                }
            }
            Behaviour::Evade(EvadeSpec {
                speed_mps,
                range_m,
                margin_m,
            }) => {
                self.positive(&k("speed_mps"), *speed_mps)?;
                self.positive(&k("range_m"), *range_m)?;
                self.non_negative(&k("margin_m"), *margin_m)?;
            }
        }
        Ok(())
    }

    /// Every obstacle's size.
    fn obstacles(&self, obstacles: &[ObstacleSpec]) -> Checked {
        if obstacles.len() > MAX_OBSTACLES {
            return self.fail(
                "obstacles",
                format!(
                    "at most {MAX_OBSTACLES} obstacles (with random_obstacles), got {}",
                    obstacles.len()
                ),
            );
        }
        for (k, o) in obstacles.iter().enumerate() {
            match o {
                ObstacleSpec::Cylinder(CylinderSpec {
                    radius_m, height_m, ..
                }) => {
                    self.positive(&format!("obstacles[{k}].radius_m"), *radius_m)?;
                    self.positive(&format!("obstacles[{k}].height_m"), *height_m)?;
                }
                ObstacleSpec::Sphere(SphereSpec { radius_m, .. }) => {
                    self.positive(&format!("obstacles[{k}].radius_m"), *radius_m)?;
                }
            }
        }
        Ok(())
    }

    fn formation(&self, f: &FormationCfg) -> Checked {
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

    fn planner(&self, p: &PlannerCfg) -> Checked {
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
        self.positive("planner.cruise_speed_mps", p.cruise_speed_mps)?;
        self.positive("planner.lookahead_s", p.lookahead_s)
    }

    fn avoidance(&self, a: &AvoidanceCfg) -> Checked {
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

    fn control(&self, c: &ControlCfg) -> Checked {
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

    /// `[downwash]`, `[sensing]` and `[failsafe]`: the world's side.
    fn world_model(&self, s: &Scenario) -> Checked {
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

    /// Every fault: a known agent, a time within the run, a positive respawn delay.
    fn faults(&self, s: &Scenario) -> Checked {
        for (k, fault) in s.faults.iter().enumerate() {
            let key = |f: &str| format!("faults[{k}].{f}");
            if AgentId::in_swarm(&fault.agent, s.hunters.len()).is_none() {
                return self.fail(
                    key("agent"),
                    format!(
                        "'{}' is not world, coordinator or hunter-0..hunter-{}",
                        fault.agent,
                        s.hunters.len() - 1
                    ),
                );
            }
            // After the start (the agents must be up) and before the last tick.
            if !(fault.at_s > 0.0 && fault.at_s < s.duration_s) {
                return self.fail(
                    key("at_s"),
                    format!("must be within (0, duration_s = {})", s.duration_s),
                );
            }
            if let Some(r) = fault.respawn_after_s {
                self.positive(&key("respawn_after_s"), r)?;
            }
        }
        Ok(())
    }
}

/// Is `p` inside the scenario's bounds (on them counts)?
fn inside(s: &Scenario, p: &[f64; 3]) -> bool {
    (0..3).all(|a| p[a] >= s.bounds.min[a] && p[a] <= s.bounds.max[a])
}

fn obstacle_contains(o: &ObstacleSpec, p: &[f64; 3], body_radius: f64) -> bool {
    match o {
        ObstacleSpec::Cylinder(CylinderSpec {
            center,
            radius_m,
            height_m,
            ..
        }) => {
            (p[0] - center[0]).hypot(p[1] - center[1]) < radius_m + body_radius
                && p[2] < height_m + body_radius
        }
        ObstacleSpec::Sphere(SphereSpec {
            center, radius_m, ..
        }) => {
            let d = ((p[0] - center[0]).powi(2)
                + (p[1] - center[1]).powi(2)
                + (p[2] - center[2]).powi(2))
            .sqrt();
            d < radius_m + body_radius
        }
    }
}

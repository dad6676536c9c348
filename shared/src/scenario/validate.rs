//! The rules of SPEC §8 that serde cannot express. Each failure names the key.

use super::{
    Behaviour, CircleSpec, CylinderSpec, EvadeSpec, MAX_HUNTERS, ObstacleSpec, Scenario,
    ScenarioError, SphereSpec, WaypointsSpec,
};

/// Checks a parsed scenario; the first broken rule is returned.
pub fn validate(s: &Scenario, file: &str) -> Result<(), ScenarioError> {
    let err = |key: String, reason: String| Err(ScenarioError::new(file, key, reason));
    let positive = |key: &str, v: f64| -> Result<(), ScenarioError> {
        if v > 0.0 {
            Ok(())
        } else {
            Err(ScenarioError::new(
                file,
                key,
                format!("must be > 0, got {v}"),
            ))
        }
    };
    let non_negative = |key: &str, v: f64| -> Result<(), ScenarioError> {
        if v >= 0.0 {
            Ok(())
        } else {
            Err(ScenarioError::new(
                file,
                key,
                format!("must be >= 0, got {v}"),
            ))
        }
    };
    let unit = |key: &str, v: f64| -> Result<(), ScenarioError> {
        if (0.0..=1.0).contains(&v) {
            Ok(())
        } else {
            Err(ScenarioError::new(
                file,
                key,
                format!("must be within [0, 1], got {v}"),
            ))
        }
    };

    if s.name.trim().is_empty() {
        return err("name".into(), "must not be empty".into());
    }
    positive("duration_s", s.duration_s)?;
    positive("control_dt_s", s.control_dt_s)?;
    if s.control_dt_s > 10.0 {
        return err(
            "control_dt_s".into(),
            format!("at most 10 s, got {}", s.control_dt_s),
        );
    }
    positive("physics_dt_s", s.physics_dt_s)?;
    let ratio = s.control_dt_s / s.physics_dt_s;
    // The substep count is a u32 (`Scenario::physics_substeps`): bound it well below saturation.
    if ratio > 1_000_000.0 {
        return err(
            "physics_dt_s".into(),
            format!("more than a million physics steps per control period ({ratio:.0})"),
        );
    }
    if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-6 {
        return err(
            "physics_dt_s".into(),
            format!(
                "must divide control_dt_s = {} evenly, got {}",
                s.control_dt_s, s.physics_dt_s
            ),
        );
    }
    if s.duration_s / s.control_dt_s > 10_000_000.0 {
        return err(
            "duration_s".into(),
            "more than 10 million control periods".into(),
        );
    }
    for axis in 0..3 {
        if s.bounds.min[axis] >= s.bounds.max[axis] {
            return err(
                format!("bounds.max[{axis}]"),
                "must be greater than bounds.min".into(),
            );
        }
    }

    if s.hunters.is_empty() {
        return err("hunters".into(), "at least one hunter is needed".into());
    }
    if s.hunters.len() > MAX_HUNTERS {
        return err(
            "hunters".into(),
            format!("at most {MAX_HUNTERS} hunters, got {}", s.hunters.len()),
        );
    }

    for (i, h) in s.hunters.iter().enumerate() {
        if !(0.0..=10_000.0).contains(&h.compute_delay_ms) {
            return err(
                format!("hunters[{i}].compute_delay_ms"),
                "must be within 0..10000 ms".into(),
            );
        }
    }
    let v = &s.vehicle;
    positive("vehicle.mass_kg", v.mass_kg)?;
    if v.rotors == 0 {
        return err("vehicle.rotors".into(), "must be > 0".into());
    }
    positive("vehicle.rotor_radius_m", v.rotor_radius_m)?;
    positive("vehicle.motor_distance_m", v.motor_distance_m)?;
    positive("vehicle.body_radius_m", v.body_radius_m)?;
    if v.max_thrust_ratio <= 1.0 {
        return err(
            "vehicle.max_thrust_ratio".into(),
            "must exceed 1 (the drone must lift itself)".into(),
        );
    }
    if !(v.max_tilt_deg > 0.0 && v.max_tilt_deg < 90.0) {
        return err(
            "vehicle.max_tilt_deg".into(),
            "must be within (0, 90)".into(),
        );
    }
    positive("vehicle.attitude_tau_s", v.attitude_tau_s)?;
    positive("vehicle.max_speed_mps", v.max_speed_mps)?;
    positive("vehicle.max_accel_mps2", v.max_accel_mps2)?;
    non_negative("vehicle.drag_coeff", v.drag_coeff)?;

    let inside = |p: &[f64; 3]| (0..3).all(|a| p[a] >= s.bounds.min[a] && p[a] <= s.bounds.max[a]);
    let mut starts: Vec<(String, [f64; 3])> = s
        .hunters
        .iter()
        .enumerate()
        .map(|(i, h)| (format!("hunters[{i}].start"), h.start))
        .collect();
    starts.push(("target.start".into(), s.target.start));
    for (key, p) in &starts {
        if !inside(p) {
            return err(key.clone(), format!("{p:?} is outside the bounds"));
        }
        for (k, o) in s.obstacles.iter().enumerate() {
            if obstacle_contains(o, p, v.body_radius_m) {
                return err(key.clone(), format!("{p:?} is inside obstacles[{k}]"));
            }
        }
    }
    for (i, (ka, a)) in starts.iter().enumerate() {
        for (kb, b) in &starts[i + 1..] {
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            if d < 2.0 * v.body_radius_m {
                return err(
                    kb.clone(),
                    format!(
                        "closer than two body radii ({d:.3} m) to {}",
                        ka.trim_end_matches(".start")
                    ),
                );
            }
        }
    }

    match &s.target.behaviour {
        Behaviour::Hover => {}
        Behaviour::Circle(CircleSpec {
            center,
            radius_m,
            speed_mps,
        }) => {
            positive("target.behaviour.radius_m", *radius_m)?;
            positive("target.behaviour.speed_mps", *speed_mps)?;
            if !inside(center) {
                return err(
                    "target.behaviour.center".into(),
                    "is outside the bounds".into(),
                );
            }
        }
        Behaviour::Waypoints(WaypointsSpec {
            points, speed_mps, ..
        }) => {
            positive("target.behaviour.speed_mps", *speed_mps)?;
            if points.is_empty() {
                return err(
                    "target.behaviour.points".into(),
                    "needs at least one point".into(),
                );
            }
            if let Some(i) = points.iter().position(|p| !inside(p)) {
                return err(
                    format!("target.behaviour.points[{i}]"),
                    "is outside the bounds".into(),
                );
            }
        }
        Behaviour::Evade(EvadeSpec {
            speed_mps,
            range_m,
            margin_m,
        }) => {
            positive("target.behaviour.speed_mps", *speed_mps)?;
            positive("target.behaviour.range_m", *range_m)?;
            non_negative("target.behaviour.margin_m", *margin_m)?;
        }
    }

    for (k, o) in s.obstacles.iter().enumerate() {
        match o {
            ObstacleSpec::Cylinder(CylinderSpec {
                radius_m, height_m, ..
            }) => {
                positive(&format!("obstacles[{k}].radius_m"), *radius_m)?;
                positive(&format!("obstacles[{k}].height_m"), *height_m)?;
            }
            ObstacleSpec::Sphere(SphereSpec { radius_m, .. }) => {
                positive(&format!("obstacles[{k}].radius_m"), *radius_m)?;
            }
        }
    }

    let f = &s.formation;
    positive("formation.radius_m", f.radius_m)?;
    positive("formation.gate_range_m", f.gate_range_m)?;
    positive("formation.capture_tolerance_m", f.capture_tolerance_m)?;
    non_negative("formation.hold_s", f.hold_s)?;
    non_negative("formation.ground_margin_m", f.ground_margin_m)?;
    if f.gate_range_m <= f.radius_m {
        return err(
            "formation.gate_range_m".into(),
            "must exceed formation.radius_m".into(),
        );
    }

    let p = &s.planner;
    for (key, n) in [
        ("planner.particles", p.particles),
        ("planner.iterations", p.iterations),
        ("planner.n_inter", p.n_inter),
        ("planner.segments", p.segments),
    ] {
        if n == 0 {
            return err(key.into(), "must be at least 1".into());
        }
    }
    if p.particles > 1000 || p.iterations > 1000 || p.n_inter > 32 || p.segments > 1000 {
        return err(
            "planner".into(),
            "particles, iterations, segments ≤ 1000 and n_inter ≤ 32".into(),
        );
    }
    unit("planner.inertia", p.inertia)?;
    unit("planner.inertia_start", p.inertia_start)?;
    unit("planner.inertia_end", p.inertia_end)?;
    non_negative("planner.c1", p.c1)?;
    non_negative("planner.c2", p.c2)?;
    non_negative("planner.beta", p.beta)?;
    non_negative("planner.margin_m", p.margin_m)?;
    non_negative("planner.obstacle_horizon_s", p.obstacle_horizon_s)?;
    if p.obstacle_horizon_s > 60.0 {
        return err(
            "planner.obstacle_horizon_s".into(),
            format!("at most 60 s, got {}", p.obstacle_horizon_s),
        );
    }
    positive("planner.cruise_speed_mps", p.cruise_speed_mps)?;
    positive("planner.lookahead_s", p.lookahead_s)?;

    let a = &s.avoidance;
    positive("avoidance.r_sens_m", a.r_sens_m)?;
    positive("avoidance.h_sens_m", a.h_sens_m)?;
    non_negative("avoidance.a1", a.a1)?;
    non_negative("avoidance.a2", a.a2)?;
    if !(0.0..1.0).contains(&a.r_bet) {
        return err("avoidance.r_bet".into(), "must be within [0, 1)".into());
    }
    if !(0.0..1.0).contains(&a.h_bet) {
        return err("avoidance.h_bet".into(), "must be within [0, 1)".into());
    }
    positive("avoidance.epsilon", a.epsilon)?;
    non_negative("avoidance.obstacle_gain", a.obstacle_gain)?;
    positive("avoidance.obstacle_range_m", a.obstacle_range_m)?;
    positive("avoidance.max_accel_mps2", a.max_accel_mps2)?;

    for (i, gains) in [
        ("control.kpx", s.control.kpx),
        ("control.kpv", s.control.kpv),
        ("control.kiv", s.control.kiv),
    ] {
        if let Some(ax) = gains.iter().position(|g| *g < 0.0) {
            return err(format!("{i}[{ax}]"), "gains must be >= 0".into());
        }
    }
    positive("control.integral_limit", s.control.integral_limit)?;
    positive("downwash.tolerance_mps2", s.downwash.tolerance_mps2)?;
    positive("sensing.range_m", s.sensing.range_m)?;
    non_negative("sensing.noise_m", s.sensing.noise_m)?;
    non_negative("sensing.velocity_noise_mps", s.sensing.velocity_noise_mps)?;
    if !(s.sensing.filter_gain > 0.0 && s.sensing.filter_gain <= 1.0) {
        return err("sensing.filter_gain".into(), "must be within (0, 1]".into());
    }
    if s.failsafe.silent_ticks == 0 {
        return err("failsafe.silent_ticks".into(), "must be at least 1".into());
    }
    non_negative("failsafe.hover_s", s.failsafe.hover_s)?;
    positive("failsafe.descend_mps", s.failsafe.descend_mps)?;

    for (k, fault) in s.faults.iter().enumerate() {
        let key = |f: &str| format!("faults[{k}].{f}");
        if !is_agent_name(&fault.agent, s.hunters.len()) {
            return err(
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
            return err(
                key("at_s"),
                format!("must be within (0, duration_s = {})", s.duration_s),
            );
        }
        if let Some(r) = fault.respawn_after_s {
            positive(&key("respawn_after_s"), r)?;
        }
    }
    Ok(())
}

/// `world`, `coordinator` or `hunter-<i>` with i below the hunter count.
pub fn is_agent_name(name: &str, hunters: usize) -> bool {
    match name {
        "world" | "coordinator" => true,
        _ => name
            .strip_prefix("hunter-")
            .and_then(|i| i.parse::<usize>().ok())
            // Only the canonical spelling: `usize::from_str` also takes "01" and "+1".
            .is_some_and(|i| i < hunters && name == format!("hunter-{i}")),
    }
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

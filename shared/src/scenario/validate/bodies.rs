//! What is there at the start: how many hunters and their delay, the vehicle they fly, where
//! each starts, the target's behaviour, and the obstacles.

use crate::scenario::{
    Behaviour, CircleSpec, CylinderSpec, EvadeSpec, MAX_HUNTERS, MAX_OBSTACLES, ObstacleSpec,
    Scenario, SphereSpec, VehicleCfg, WaypointsSpec,
};

use super::{Check, Checked};

impl Check<'_> {
    /// How many hunters, and their `compute_delay_ms` and `input_delay_ms`.
    pub(super) fn hunters(&self, s: &Scenario) -> Checked {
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
            for (key, ms) in [
                ("compute_delay_ms", h.compute_delay_ms),
                ("input_delay_ms", h.input_delay_ms),
            ] {
                if !(0.0..=10_000.0).contains(&ms) {
                    return self.fail(format!("hunters[{i}].{key}"), "must be within 0..10000 ms");
                }
            }
        }
        Ok(())
    }

    pub(super) fn vehicle(&self, v: &VehicleCfg) -> Checked {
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
    pub(super) fn starts(&self, s: &Scenario) -> Checked {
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
    pub(super) fn obstacles(&self, obstacles: &[ObstacleSpec]) -> Checked {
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

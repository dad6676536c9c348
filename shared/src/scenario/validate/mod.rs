//! The rules of SPEC §8 that serde cannot express. Each failure names the key.
//!
//! [`validate`] runs the rules section by section; they live by section too:
//! - `run`: the run's clock (`duration_s`, `control_dt_s`, `physics_dt_s`), `[bounds]` and
//!   `[[faults]]`;
//! - `bodies`: what is there at the start: `[[hunters]]`, `[vehicle]`, every start,
//!   `[target]`'s behaviour and `[[obstacles]]`;
//! - `hunting`: how the hunters hunt: `[formation]`, `[planner]`, `[avoidance]`, `[control]`;
//! - `world`: the world's side: `[downwash]`, `[sensing]`, `[links]`, `[wind]`, `[failsafe]`.

mod bodies;
mod hunting;
mod run;
mod world;

use super::{Behaviour, Scenario, ScenarioError};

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
    c.faults(s)?;
    c.agents(s)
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
}

/// Is `p` inside the scenario's bounds (on them counts)?
fn inside(s: &Scenario, p: &[f64; 3]) -> bool {
    (0..3).all(|a| p[a] >= s.bounds.min[a] && p[a] <= s.bounds.max[a])
}

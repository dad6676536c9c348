//! The run's clock (`duration_s`, `control_dt_s`, `physics_dt_s`), its `[bounds]`, and its
//! `[[faults]]`: the frame every other section is checked in.

use crate::AgentId;
use crate::scenario::{MAX_DURATION_S, MAX_PHYSICS_STEPS, Scenario};

use super::{Check, Checked};

impl Check<'_> {
    /// `duration_s`, `control_dt_s`, `physics_dt_s`.
    pub(super) fn timing(&self, s: &Scenario) -> Checked {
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

    pub(super) fn bounds(&self, s: &Scenario) -> Checked {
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

    /// Every fault: a known agent, a time within the run, a positive respawn delay.
    pub(super) fn faults(&self, s: &Scenario) -> Checked {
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

    /// `[agents]`: each a coordinator or a hunter of the team, with a command that splits into
    /// words. Whether the program is there is the launcher's check: it depends on the machine.
    pub(super) fn agents(&self, s: &Scenario) -> Checked {
        for (agent, command) in &s.agents {
            let key = format!("agents.{agent}");
            match agent {
                AgentId::World => {
                    return self.fail(
                        key,
                        "the world is the simulator, not an agent: only the coordinator and \
                         the hunters can be processes of your own",
                    );
                }
                AgentId::Hunter(i) if *i >= s.hunters.len() => {
                    return self.fail(
                        key,
                        format!(
                            "the scenario has {} hunters (hunter-0..hunter-{})",
                            s.hunters.len(),
                            s.hunters.len() - 1
                        ),
                    );
                }
                _ => {}
            }
            if let Err(reason) = crate::scenario::command_words(command) {
                return self.fail(key, reason);
            }
        }
        Ok(())
    }
}

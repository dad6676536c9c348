//! Validation of what arrives from another process: every receiver judges a message against
//! the [`Window`] it accepts before anything uses it.

use super::{
    Assignment, Command, HunterState, OBSTACLE_CYLINDER, OBSTACLE_SPHERE, Observation, RUN_HOLDING,
    TARGET_ID, TargetMsg, TickMsg, UAV_UNCONTROLLED, V3,
};

/// Why a received message was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Reject {
    #[error("non-finite number")]
    NonFinite,
    #[error("id out of range")]
    BadId,
    #[error("tick from the past or the future")]
    BadTick,
    #[error("count beyond capacity")]
    BadCount,
    #[error("value out of range")]
    OutOfRange,
}

fn finite(vs: &[f64]) -> Result<(), Reject> {
    if vs.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Reject::NonFinite)
    }
}

fn finite3(vs: &[V3]) -> Result<(), Reject> {
    if vs.iter().flatten().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Reject::NonFinite)
    }
}

/// What a receiver knows to judge a message: the hunter count and the tick window it accepts.
#[derive(Debug, Clone, Copy)]
pub struct Window {
    pub hunters: u32,
    /// Lowest acceptable tick (older messages are stale).
    pub min_tick: u64,
    /// Highest acceptable tick (later ones cannot exist yet).
    pub max_tick: u64,
}

impl Window {
    /// Exactly tick `k` of a team of `hunters`: what a message of the tick in progress must be.
    pub fn exact(hunters: u32, k: u64) -> Self {
        Self {
            hunters,
            min_tick: k,
            max_tick: k,
        }
    }

    fn tick(&self, t: u64) -> Result<(), Reject> {
        if t >= self.min_tick && t <= self.max_tick {
            Ok(())
        } else {
            Err(Reject::BadTick)
        }
    }
    fn hunter(&self, id: u32) -> Result<(), Reject> {
        if id < self.hunters {
            Ok(())
        } else {
            Err(Reject::BadId)
        }
    }
}

/// Checks a message received from another process before anything uses it.
pub trait Validate {
    fn validate(&self, window: &Window) -> Result<(), Reject>;
}

impl Validate for TickMsg {
    fn validate(&self, e: &Window) -> Result<(), Reject> {
        finite(&[self.sim_time_s])?;
        if self.run_state > RUN_HOLDING {
            return Err(Reject::OutOfRange);
        }
        // A lost bit names a hunter: none may lie beyond the team.
        if self.lost.checked_shr(e.hunters).unwrap_or(0) != 0 {
            return Err(Reject::BadId);
        }
        e.tick(self.tick)
    }
}

impl Validate for Observation {
    fn validate(&self, e: &Window) -> Result<(), Reject> {
        e.hunter(self.hunter_id)?;
        e.tick(self.tick)?;
        finite(&[self.thrust_n])?;
        finite3(&[
            self.position,
            self.velocity,
            self.attitude,
            self.target_position,
            self.target_velocity,
        ])?;
        if self.n_uavs as usize > self.uavs.len()
            || self.n_obstacles as usize > self.obstacles.len()
        {
            return Err(Reject::BadCount);
        }
        if self.target_visible > 1 {
            return Err(Reject::OutOfRange);
        }
        for u in self.uavs() {
            finite3(&[u.position, u.velocity])?;
            if u.kind > UAV_UNCONTROLLED || (u.id != TARGET_ID && u.id >= e.hunters) {
                return Err(Reject::BadId);
            }
        }
        for o in self.obstacles() {
            finite3(&[o.center, o.velocity])?;
            finite(&[o.radius_m, o.height_m])?;
            let flat_cylinder = o.kind == OBSTACLE_CYLINDER && o.height_m <= 0.0;
            if o.kind > OBSTACLE_SPHERE || o.radius_m <= 0.0 || flat_cylinder {
                return Err(Reject::OutOfRange);
            }
        }
        Ok(())
    }
}

impl Validate for TargetMsg {
    fn validate(&self, e: &Window) -> Result<(), Reject> {
        finite3(&[self.position, self.velocity])?;
        e.tick(self.tick)
    }
}

impl Validate for HunterState {
    fn validate(&self, e: &Window) -> Result<(), Reject> {
        e.hunter(self.id)?;
        finite3(&[
            self.position,
            self.velocity,
            self.next_waypoint,
            self.estimate_position,
            self.estimate_velocity,
        ])?;
        if self.estimate_valid > 1 {
            return Err(Reject::OutOfRange);
        }
        e.tick(self.tick)
    }
}

impl Validate for Command {
    fn validate(&self, e: &Window) -> Result<(), Reject> {
        e.hunter(self.id)?;
        finite(&[self.roll, self.pitch, self.yaw, self.thrust_n])?;
        // Stage times beyond an hour are nonsense (and would overflow sums).
        if self.thrust_n < 0.0 || self.stage_ns.iter().any(|ns| *ns > 3_600_000_000_000) {
            return Err(Reject::OutOfRange);
        }
        e.tick(self.tick)
    }
}

impl Validate for Assignment {
    fn validate(&self, e: &Window) -> Result<(), Reject> {
        e.tick(self.tick)?;
        if self.n_hunters != e.hunters {
            return Err(Reject::BadCount);
        }
        finite3(&[self.target_position, self.target_velocity])?;
        finite3(&self.offsets[..e.hunters as usize])?;
        let flags = [self.go, self.valid, self.target_valid];
        if self.live.iter().chain(&self.hold).any(|f| *f > 1) || flags.iter().any(|f| *f > 1) {
            return Err(Reject::OutOfRange);
        }
        Ok(())
    }
}

//! The launcher's view of a run: it watches the ticks go by (progress, timed faults).

use std::time::Duration;

use super::port::Rx;
use super::{Member, RunIpc, Way};
use crate::messages::TickMsg;
use crate::transport::{self, TransportError};

/// The launcher's view of a run.
#[derive(Debug)]
pub struct TickMonitor {
    tick: Rx<TickMsg>,
    _member: Member,
}

impl TickMonitor {
    pub fn open(run: &RunIpc, way: &Way) -> Result<Self, TransportError> {
        let member = Member::join(run, way, "launcher")?;
        Ok(Self {
            tick: member.services(run).tick()?.rx()?,
            _member: member,
        })
    }

    /// Sleeps up to `timeout` for a tick; the newest one seen, if any.
    pub fn wait_tick(&self, timeout: Duration) -> transport::Result<Option<TickMsg>> {
        self.tick.wait(timeout)
    }
}

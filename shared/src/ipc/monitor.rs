//! The launcher's view of a run: it watches the ticks go by (progress, timed faults).

use std::time::Duration;

use iceoryx2::prelude::*;

use super::RunIpc;
use super::port::Rx;
use super::services::Services;
use crate::messages::TickMsg;
use crate::transport::{self, TransportError};

/// The launcher's view of a run.
#[derive(Debug)]
pub struct TickMonitor {
    tick: Rx<TickMsg>,
    _node: Node<ipc::Service>,
}

impl TickMonitor {
    pub fn open(run: &RunIpc) -> Result<Self, TransportError> {
        let node = run.node("launcher")?;
        Ok(Self {
            tick: Services::new(run, &node).tick()?.rx()?,
            _node: node,
        })
    }

    /// Sleeps up to `timeout` for a tick; the newest one seen, if any.
    pub fn wait_tick(&self, timeout: Duration) -> transport::Result<Option<TickMsg>> {
        self.tick.wait(timeout)
    }
}

//! A test tool: a diagnostic endpoint that can write anything on the topics of a live run.
//!
//! It takes the spare writer slot every single-writer topic keeps, and sends its messages as
//! they are (no send stamp), so a test can play a rogue process — a wrong id, a NaN, a tick from
//! the past — and check that the run drops and counts it. Not used by any process of a run.

use std::time::Duration;

use iceoryx2::prelude::*;

use super::RunIpc;
use super::port::{Rx, Tx, Wake};
use super::services::Services;
use crate::messages::{Assignment, Command, HunterState, TickMsg};
use crate::transport::{self, TransportError};

/// A rogue writer on a run's topics.
#[derive(Debug)]
pub struct Probe {
    tick: Rx<TickMsg>,
    cmds: Vec<Tx<Command>>,
    states: Vec<Tx<HunterState>>,
    assign: Tx<Assignment>,
    inbox: Option<Wake>,
    _node: Node<ipc::Service>,
}

impl Probe {
    /// Joins `run` as a node called `name`.
    pub fn open(run: &RunIpc, name: &str) -> Result<Self, TransportError> {
        let node = run.node(name)?;
        let open = Services::new(run, &node);
        let hunters = 0..run.hunters;
        Ok(Self {
            tick: open.tick()?.rx()?,
            assign: open.assign()?.tx()?,
            inbox: open.inbox()?.notifier()?.wake(EventId::default()),
            cmds: hunters
                .clone()
                .map(|i| open.cmd(i)?.tx())
                .collect::<Result<_, _>>()?,
            states: hunters
                .map(|i| open.state(i)?.tx())
                .collect::<Result<_, _>>()?,
            _node: node,
        })
    }

    /// Sleeps up to `timeout` for a tick; the newest one seen, if any.
    pub fn wait_tick(&self, timeout: Duration) -> transport::Result<Option<TickMsg>> {
        self.tick.wait(timeout)
    }

    /// Publishes `m` on hunter `topic`'s command topic, whatever its id, and wakes the world;
    /// returns the readers reached.
    pub fn command(&self, topic: usize, m: Command) -> transport::Result<usize> {
        let reached = topic_of(&self.cmds, "hunter/cmd", topic)?.send_as_is(m)?;
        if let Some(w) = &self.inbox {
            let _ = w.notify();
        }
        Ok(reached)
    }

    /// Publishes `m` on hunter `topic`'s state topic, whatever its id.
    pub fn state(&self, topic: usize, m: HunterState) -> transport::Result<usize> {
        topic_of(&self.states, "hunter/state", topic)?.send_as_is(m)
    }

    /// Publishes `m` on `coord/assign`.
    pub fn assignment(&self, m: Assignment) -> transport::Result<usize> {
        self.assign.send_as_is(m)
    }
}

fn topic_of<'a, T: super::port::Payload>(
    txs: &'a [Tx<T>],
    service: &'static str,
    index: usize,
) -> transport::Result<&'a Tx<T>> {
    txs.get(index)
        .ok_or(TransportError::NoTopic { service, index })
}

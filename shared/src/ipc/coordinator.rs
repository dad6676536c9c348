//! The coordinator's end of a run: it sleeps on the tick, reads the target and every hunter's
//! state, and writes the assignment (which wakes the world), stamped with its compute time.

use std::time::Duration;

use super::port::{Rx, Tx};
use super::{Member, NodeStates, RunIpc, TickSource, Way};
use crate::clock::monotonic_ns;
use crate::messages::{Assignment, Hello, HunterState, InboxEvent, Role, TargetMsg, TickMsg};
use crate::transport::{self, CoordinatorPort, TransportError};

/// The coordinator's end.
#[derive(Debug)]
pub struct CoordinatorEndpoint {
    tick: Rx<TickMsg>,
    target: Rx<TargetMsg>,
    states: Vec<Rx<HunterState>>,
    assign: Tx<Assignment>,
    hello: Tx<Hello>,
    /// States whose id did not match their topic (dropped).
    rejected: u64,
    /// When the tick in progress arrived (CLOCK_MONOTONIC ns).
    tick_recv_ns: u64,
    run: RunIpc,
    member: Member,
}

impl CoordinatorEndpoint {
    pub fn open(run: &RunIpc, way: &Way) -> Result<Self, TransportError> {
        let member = Member::join(run, way, "coordinator")?;
        let open = member.services(run);
        let inbox = open.inbox()?.notifier()?;
        Ok(Self {
            tick: open.tick()?.rx()?,
            target: open.target()?.rx()?,
            assign: open
                .assign()?
                .tx_waking(inbox.wake(InboxEvent::Assignment))?,
            hello: open.hello()?.tx_waking(inbox.wake(InboxEvent::Hello))?,
            states: (0..run.hunters)
                .map(|j| open.state(j)?.rx())
                .collect::<Result<_, _>>()?,
            rejected: 0,
            tick_recv_ns: 0,
            run: run.clone(),
            member,
        })
    }

    /// Hunter states dropped because their id was not their topic's, and frames refused.
    pub fn rejected(&self) -> u64 {
        self.rejected + self.member.rejected_frames()
    }
}

impl TickSource for CoordinatorEndpoint {
    fn wait_tick(&mut self, timeout: Duration) -> transport::Result<Option<TickMsg>> {
        let t = self.tick.wait(timeout)?;
        if t.is_some() {
            self.tick_recv_ns = monotonic_ns();
        }
        Ok(t)
    }

    fn say_hello(&self) -> transport::Result<()> {
        self.hello.send(Hello::new(Role::Coordinator, 0))
    }

    fn nodes(&self) -> transport::Result<NodeStates> {
        self.member.nodes(&self.run)
    }
}

impl CoordinatorPort for CoordinatorEndpoint {
    fn receive_target(&mut self) -> transport::Result<Option<TargetMsg>> {
        self.target.newest()
    }
    fn receive_states(&mut self, out: &mut Vec<HunterState>) -> transport::Result<()> {
        for (j, s) in self.states.iter().enumerate() {
            self.rejected += s.drain_addressed(out, |m| m.id as usize == j)?;
        }
        Ok(())
    }
    fn publish_assignment(&mut self, m: &Assignment) -> transport::Result<()> {
        self.assign.send(Assignment {
            compute_ns: monotonic_ns().saturating_sub(self.tick_recv_ns),
            ..*m
        })
    }
}

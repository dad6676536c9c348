//! The world's end of a run: it writes the tick, the observations and the target, reads the
//! commands, the assignment and the hellos, and sleeps on `world/inbox` until an agent wakes it.

use std::time::{Duration, Instant};

use super::port::{Rx, Tx, Waiter, spin, spin_for};
use super::{Member, NodeStates, RunIpc, Way};
use crate::clock::monotonic_ns;
use crate::messages::{Assignment, Command, Hello, Observation, TargetMsg, TickMsg};
use crate::transport::{self, TransportError, WorldPort};

/// The world's end of a run.
#[derive(Debug)]
pub struct WorldEndpoint {
    tick: Tx<TickMsg>,
    target: Tx<TargetMsg>,
    obs: Vec<Tx<Observation>>,
    cmds: Vec<Rx<Command>>,
    assign: Rx<Assignment>,
    hello: Rx<Hello>,
    inbox: Waiter,
    /// Commands whose id did not match their topic (dropped).
    rejected: u64,
    run: RunIpc,
    member: Member,
}

impl WorldEndpoint {
    pub fn open(run: &RunIpc, way: &Way) -> Result<Self, TransportError> {
        let member = Member::join(run, way, "world")?;
        let open = member.services(run);
        let hunters = 0..run.hunters;
        Ok(Self {
            tick: open.tick()?.tx()?,
            target: open.target()?.tx()?,
            assign: open.assign()?.rx()?,
            hello: open.hello()?.rx()?,
            inbox: open.inbox()?.waiter()?,
            obs: hunters
                .clone()
                .map(|i| open.obs(i)?.tx())
                .collect::<Result<_, _>>()?,
            cmds: hunters
                .map(|i| open.cmd(i)?.rx())
                .collect::<Result<_, _>>()?,
            rejected: 0,
            run: run.clone(),
            member,
        })
    }

    /// Delivers the tick in progress (and hunter `hunter`'s observation) to agents that
    /// subscribed after it was published — a restarted agent — and wakes them.
    pub fn reconnect(&self, hunter: Option<usize>) -> transport::Result<()> {
        let reader = hunter.map_or(crate::AgentId::Coordinator, crate::AgentId::Hunter);
        let reader = reader.to_string();
        // The observation first: a hunter takes it in on the wake-up of the tick.
        if let Some(p) = hunter.and_then(|i| self.obs.get(i)) {
            p.update_connections(&reader)?;
        }
        self.tick.update_connections(&reader)?;
        self.tick.wake()
    }

    /// Who is alive in the run.
    pub fn nodes(&self) -> transport::Result<NodeStates> {
        self.member.nodes(&self.run)
    }

    /// Hellos received since the last call.
    pub fn receive_hellos(&mut self, out: &mut Vec<Hello>) -> transport::Result<()> {
        self.hello.drain(out)
    }

    /// Sleeps until an agent wakes the inbox or `timeout` passes; drains the wake-ups. With the
    /// low-latency wait on, it first looks at the topics behind the inbox for a while.
    pub fn wait_inbox(&self, timeout: Duration) -> transport::Result<()> {
        if spin_for(spin().min(timeout), || self.anything_in()) {
            return self.inbox.drain();
        }
        self.inbox.sleep(timeout)
    }

    /// Has a command, an assignment or a hello come?
    fn anything_in(&self) -> bool {
        self.cmds.iter().any(Rx::has_samples)
            || self.assign.has_samples()
            || self.hello.has_samples()
    }

    /// Sleeps until an agent wakes the inbox or `deadline` comes, on time (a timer beside the
    /// inbox, not a timeout); drains the wake-ups. What paces real time.
    pub fn wait_inbox_until(&self, deadline: Instant) -> transport::Result<()> {
        self.inbox.sleep_until(deadline)
    }

    /// Commands dropped because their id was not their topic's, and frames refused.
    pub fn rejected(&self) -> u64 {
        self.rejected + self.member.rejected_frames()
    }
}

impl WorldPort for WorldEndpoint {
    fn publish_tick(&mut self, m: &TickMsg) -> transport::Result<()> {
        self.tick.send(*m)
    }
    fn publish_observation(&mut self, m: &Observation) -> transport::Result<()> {
        let p = self
            .obs
            .get(m.hunter_id as usize)
            .ok_or(TransportError::NoTopic {
                service: "world/obs",
                index: m.hunter_id as usize,
            })?;
        p.send(*m)
    }
    fn publish_target(&mut self, m: &TargetMsg) -> transport::Result<()> {
        self.target.send(*m)
    }
    fn receive_commands(&mut self, out: &mut Vec<Command>) -> transport::Result<()> {
        for (i, c) in self.cmds.iter().enumerate() {
            let before = out.len();
            self.rejected += c.drain_addressed(out, |m| m.id as usize == i)?;
            let now = monotonic_ns();
            out[before..].iter_mut().for_each(|m| m.recv_ns = now);
        }
        Ok(())
    }
    fn receive_assignments(&mut self, out: &mut Vec<Assignment>) -> transport::Result<()> {
        let before = out.len();
        self.assign.drain(out)?;
        let now = monotonic_ns();
        out[before..].iter_mut().for_each(|m| m.recv_ns = now);
        Ok(())
    }
}

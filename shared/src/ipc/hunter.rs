//! Hunter i's end of a run: it sleeps on the tick, reads its observation, its neighbours'
//! states and the assignment, and writes its state and its command (which wakes the world).
//!
//! The command carries what this hunter saw of its inputs (the world records it): the one-way
//! latencies of the tick and the observation, taken when the tick woke it (the world publishes
//! the observation before the tick, so both are there on that wake-up, however long the hunter
//! then waits before it reads them), and the age of the assignment it flies when it reads it.

use std::time::Duration;

use super::port::{Rx, Tx};
use super::{Member, NodeStates, RunIpc, TickSource, Way};
use crate::clock::monotonic_ns;
use crate::messages::{Assignment, Command, Hello, HunterState, InboxEvent, Observation};
use crate::messages::{Role, TickMsg};
use crate::transport::{self, HunterPort, TransportError};

/// Hunter i's end.
#[derive(Debug)]
pub struct HunterEndpoint {
    id: usize,
    tick: Rx<TickMsg>,
    obs: Rx<Observation>,
    states_in: Vec<(usize, Rx<HunterState>)>,
    state_out: Tx<HunterState>,
    cmd: Tx<Command>,
    assign: Rx<Assignment>,
    hello: Tx<Hello>,
    /// States whose id did not match their topic (dropped).
    rejected: u64,
    /// One-way latencies of the newest tick and observation (ns), reported in the next command.
    tick_delivery_ns: u64,
    obs_delivery_ns: u64,
    /// The age of the orders the hunter flies, when it read them (ns), for the next command.
    assign_age_ns: u64,
    /// The newest tick that woke the hunter: the one it computes.
    tick_now: u64,
    /// Its observation, taken in on the wake-up of the tick, until the hunter reads it.
    obs_held: Option<Observation>,
    /// The newest assignments taken in, oldest first: (tick, send time).
    assignments_seen: Vec<(u64, u64)>,
    run: RunIpc,
    member: Member,
}

impl HunterEndpoint {
    pub fn open(run: &RunIpc, way: &Way, id: usize) -> Result<Self, TransportError> {
        let member = Member::join(run, way, &crate::AgentId::Hunter(id).to_string())?;
        let open = member.services(run);
        let inbox = open.inbox()?.notifier()?;
        let mut states_in = Vec::with_capacity(run.hunters);
        let mut state_out = None;
        for j in 0..run.hunters {
            let s = open.state(j)?;
            if j == id {
                state_out = Some(s.tx()?);
            } else {
                states_in.push((j, s.rx()?));
            }
        }
        let state_out = state_out.ok_or(TransportError::NoTopic {
            service: "hunter/state",
            index: id,
        })?;
        Ok(Self {
            id,
            tick: open.tick()?.rx()?,
            obs: open.obs(id)?.rx()?,
            states_in,
            state_out,
            cmd: open.cmd(id)?.tx_waking(inbox.wake(InboxEvent::Command))?,
            assign: open.assign()?.rx()?,
            hello: open.hello()?.tx_waking(inbox.wake(InboxEvent::Hello))?,
            rejected: 0,
            tick_delivery_ns: 0,
            obs_delivery_ns: 0,
            assign_age_ns: 0,
            tick_now: 0,
            obs_held: None,
            assignments_seen: Vec::new(),
            run: run.clone(),
            member,
        })
    }

    /// Neighbour states dropped because their id was not their topic's, and frames refused.
    pub fn rejected(&self) -> u64 {
        self.rejected + self.member.rejected_frames()
    }

    /// Takes in the newest observation waiting, if any, and when it was delivered: now.
    fn take_observation(&mut self) -> transport::Result<()> {
        if let Some(o) = self.obs.newest()? {
            self.obs_delivery_ns = one_way(o.t_send_ns);
            self.obs_held = Some(o);
        }
        Ok(())
    }
}

/// How many assignments a hunter remembers the send times of: the orders it flies are of the
/// tick before the one it computes, or older.
const ASSIGNMENTS_SEEN: usize = 4;

/// `now − sent` on the shared clock, 0 when the stamp is missing or implausible.
fn one_way(sent_ns: u64) -> u64 {
    let now = monotonic_ns();
    if sent_ns > 0 && now >= sent_ns && now - sent_ns < 60_000_000_000 {
        now - sent_ns
    } else {
        0
    }
}

impl TickSource for HunterEndpoint {
    fn wait_tick(&mut self, timeout: Duration) -> transport::Result<Option<TickMsg>> {
        let t = self.tick.wait(timeout)?;
        if let Some(t) = &t {
            self.tick_delivery_ns = one_way(t.t_send_ns);
            self.tick_now = t.tick;
            // Delivered on this wake-up too (published before the tick).
            self.take_observation()?;
        }
        Ok(t)
    }

    fn say_hello(&self) -> transport::Result<()> {
        self.hello.send(Hello::new(Role::Hunter, self.id as u32))
    }

    fn nodes(&self) -> transport::Result<NodeStates> {
        self.member.nodes(&self.run)
    }
}

impl HunterPort for HunterEndpoint {
    fn receive_observation(&mut self) -> transport::Result<Option<Observation>> {
        // Anything newer than what the tick's wake-up took in (none, as a rule).
        self.take_observation()?;
        Ok(self.obs_held.take())
    }
    fn receive_states(&mut self, out: &mut Vec<HunterState>) -> transport::Result<()> {
        for (j, s) in &self.states_in {
            self.rejected += s.drain_addressed(out, |m| m.id as usize == *j)?;
        }
        Ok(())
    }
    fn receive_assignments(&mut self, out: &mut Vec<Assignment>) -> transport::Result<()> {
        let before = out.len();
        self.assign.drain(out)?;
        for a in &out[before..] {
            if self.assignments_seen.len() == ASSIGNMENTS_SEEN {
                self.assignments_seen.remove(0);
            }
            self.assignments_seen.push((a.tick, a.t_send_ns));
        }
        // The orders flown at tick k are the newest of a tick before k: how old they are now.
        // Not a delivery: the hunter sleeps on the tick, not on the assignment, which waits in
        // its queue until the next tick (the world, woken by it, measures its delivery).
        let flown = self.assignments_seen.iter().rev();
        let flown = flown
            .filter(|(tick, _)| *tick < self.tick_now)
            .max_by_key(|(t, _)| *t);
        self.assign_age_ns = flown.map_or(0, |(_, sent)| one_way(*sent));
        Ok(())
    }
    fn publish_state(&mut self, m: &HunterState) -> transport::Result<()> {
        self.state_out.send(*m)
    }
    fn publish_command(&mut self, m: &Command) -> transport::Result<()> {
        self.cmd.send(Command {
            pid: std::process::id(),
            tick_delivery_ns: self.tick_delivery_ns,
            obs_delivery_ns: self.obs_delivery_ns,
            assign_delivery_ns: std::mem::take(&mut self.assign_age_ns),
            ..*m
        })
    }
}

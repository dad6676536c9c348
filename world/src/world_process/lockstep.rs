//! One lockstep tick: the hold for the planned faults due before it, the tick published, every
//! command and the assignment waited for until the deadline, the silent given up, the physics
//! stepped.

use std::time::{Duration, Instant};

use swarmhunt_shared::AgentId;
use swarmhunt_shared::latency::hop;
use swarmhunt_shared::messages::{Command, RUN_HOLDING, RUN_RUNNING, TickMsg};
use swarmhunt_shared::runfolder::{RunEvent, UavStatus};
use swarmhunt_shared::transport::WorldPort;

use super::{PLANNED_FAULT_WAIT, SWEEP_AFTER, WorldProcess, count_miss};
use crate::liveness::{await_death, await_hello, lose, sweep, welcome_back};
use crate::task::record_tick_latency;

impl WorldProcess {
    /// Lockstep: publish tick k, wait for every command and the assignment of k (or the
    /// deadline), integrate.
    ///
    /// A tick that Ctrl-C (SIGINT/SIGTERM) cuts short is not flown: nobody missed it, and
    /// the run ends where it was.
    pub(super) fn lockstep_tick(&mut self) -> anyhow::Result<()> {
        self.hold_for_planned_faults()?;
        if self.stop.stopped() {
            return Ok(());
        }
        self.task.begin_tick(&mut self.ep, RUN_RUNNING)?;
        let published = Instant::now();
        let rtt = self.collect_tick(published)?;
        if self.stop.stopped() {
            return Ok(());
        }
        if let Some(rtt) = rtt {
            self.record_round_trip(rtt);
        }
        self.give_up_on_the_silent()?;
        let cmds: Vec<Command> = self.task.pending().iter().flatten().copied().collect();
        record_tick_latency(&mut self.book, &cmds, self.task.assignment());
        self.rec.events(self.task.end_tick())?;
        Ok(())
    }

    /// Lockstep: an agent that missed `failsafe.silent_ticks` deadlines in a row is alive but
    /// silent (stopped, hung, starved): it is treated as lost — a hunter's drone to the
    /// failsafe and a re-formation; for the coordinator, the hunters keep their last
    /// assignment — and no longer waited for, until it sends again, as a paused process does
    /// when it goes on.
    fn give_up_on_the_silent(&mut self) -> anyhow::Result<()> {
        let (late_hunters, late_assignment) = self.task.missing();
        for i in 0..self.missed_in_a_row.len() {
            let missed = late_hunters.contains(&i);
            if count_miss(&mut self.missed_in_a_row[i], missed, self.silent_after) {
                lose(&mut self.task, AgentId::Hunter(i), "silent", &mut self.rec)?;
            }
        }
        let count = &mut self.coordinator_missed_in_a_row;
        if count_miss(count, late_assignment, self.silent_after) {
            lose(
                &mut self.task,
                AgentId::Coordinator,
                "silent",
                &mut self.rec,
            )?;
        }
        Ok(())
    }

    /// A planned kill or respawn before this tick: announce a hold (the launcher kills and
    /// restarts on it), wait until the victim is dead and, for a respawn or the coordinator,
    /// until the new process is up, then go on. Between two ticks every agent is idle, so the
    /// fault lands at its simulated time, on the same inputs in every run: a victim never
    /// half-computes the tick it dies in, and a restarted coordinator is waited for from its
    /// first tick.
    fn hold_for_planned_faults(&mut self) -> anyhow::Result<()> {
        let world = self.task.world();
        let tick = world.tick();
        if !self.faults.any_due(tick) {
            return Ok(());
        }
        self.ep.publish_tick(&TickMsg {
            tick,
            sim_time_s: world.time_s(),
            run_state: RUN_HOLDING,
            ..TickMsg::default()
        })?;
        for kill in self.faults.due(tick) {
            let victim = kill.agent;
            // The plan is the one truth, whatever either side saw before: the launcher kills
            // the victim if its process runs (alive, if given up as silent) and brings it back
            // at the respawn's tick in any case. A victim dead already is dead at once here.
            await_death(victim, &self.ep, (PLANNED_FAULT_WAIT, &self.stop))?;
            lose(&mut self.task, victim, "planned kill", &mut self.rec)?;
            if victim == AgentId::Coordinator {
                // The launcher restarts it at once: hold until it is up, and wait for it.
                let (ep, task) = (&mut self.ep, &mut self.task);
                let limit = PLANNED_FAULT_WAIT;
                let until = (limit, &self.stop);
                if await_hello(ep, task, &mut self.procs, &mut self.rec, victim, until)? {
                    self.task.mark_coordinator_found();
                } else {
                    self.no_hello(victim, limit)?;
                }
            }
        }
        for back in self.faults.respawns_due(tick) {
            // A drone that crashed while its hunter was dead is not flown again: the launcher
            // does not restart that hunter (it reads the same crash in events.jsonl, written
            // before this tick was published), so there is no hello to wait for.
            if let AgentId::Hunter(i) = back
                && self.task.world().uavs()[i].status == UavStatus::Crashed
            {
                continue;
            }
            // Back already (a respawn of an earlier kill, or of a death before this one's
            // kill): there is no new hello to wait for.
            if let AgentId::Hunter(i) = back
                && !self.task.is_lost(i)
            {
                continue;
            }
            let (ep, task) = (&mut self.ep, &mut self.task);
            let limit = PLANNED_FAULT_WAIT;
            let until = (limit, &self.stop);
            if !await_hello(ep, task, &mut self.procs, &mut self.rec, back, until)? {
                self.no_hello(back, limit)?;
            }
        }
        Ok(())
    }

    /// An agent due back did not say hello in time: the tick goes on without it, on record.
    fn no_hello(&mut self, agent: AgentId, waited: Duration) -> anyhow::Result<()> {
        if self.stop.stopped() {
            // Cut short by Ctrl-C: nothing timed out.
            return Ok(());
        }
        tracing::warn!(%agent, "no hello from a restarted agent; the run goes on without it");
        let t = self.task.world().time_s();
        let timeout = RunEvent::HelloTimeout {
            agent: agent.to_string(),
            waited_s: waited.as_secs_f64(),
        };
        self.rec.event(timeout.at(t))?;
        Ok(())
    }

    /// Takes in the messages of the tick until they are all in — returns the round trip (ns)
    /// — or the deadline passes (a miss), or Ctrl-C comes (not a miss). Whoever is late is checked on every `SWEEP_AFTER`.
    fn collect_tick(&mut self, published: Instant) -> anyhow::Result<Option<u64>> {
        let mut last_sweep = published;
        loop {
            self.task.collect(&mut self.ep)?;
            welcome_back(&mut self.ep, &mut self.task, &mut self.procs, &mut self.rec)?;
            if self.task.complete() {
                return Ok(Some(published.elapsed().as_nanos() as u64));
            }
            let waited = published.elapsed();
            // Something is late: is its process still there?
            if waited >= SWEEP_AFTER && last_sweep.elapsed() >= SWEEP_AFTER {
                let (hunters, assignment) = self.task.missing();
                sweep(&self.ep, &mut self.task, &mut self.rec, hunters, assignment)?;
                last_sweep = Instant::now();
                continue;
            }
            if self.stop.stopped() {
                return Ok(None);
            }
            if waited >= self.deadline {
                self.deadline_misses += 1;
                let missing: Vec<String> = self
                    .task
                    .missing()
                    .0
                    .into_iter()
                    .map(|i| swarmhunt_shared::AgentId::Hunter(i).to_string())
                    .collect();
                let t = self.task.world().time_s();
                self.rec.event(RunEvent::DeadlineMiss { missing }.at(t))?;
                return Ok(None);
            }
            self.ep
                .wait_inbox((self.deadline - waited).min(SWEEP_AFTER))?;
        }
    }

    /// The tick's round trip, and what of it was not the slowest hunter's own compute.
    fn record_round_trip(&mut self, rtt: u64) {
        self.round_trip.record_ns(rtt);
        self.book.record(hop::TICK_ROUND_TRIP, "world", rtt);
        let slowest = self
            .task
            .pending()
            .iter()
            .flatten()
            .map(Command::compute_ns)
            .max();
        let overhead = rtt.saturating_sub(slowest.unwrap_or(0));
        self.book.record(hop::TICK_OVERHEAD, "world", overhead);
    }
}

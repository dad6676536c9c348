//! The world as a task on a transport ("task" is copper's word for an adapter; "node" is left to
//! iceoryx2): publish tick k (tick, observations, target), collect the commands and the
//! assignment of k (validated: a bad one is dropped and counted), integrate.

use swarmhunt_shared::AgentId;
use swarmhunt_shared::domain::AttitudeCmd;
use swarmhunt_shared::messages::{Assignment, Command, TickMsg, Validate, Window};
use swarmhunt_shared::runfolder::Event;
use swarmhunt_shared::scenario::Scenario;
use swarmhunt_shared::transport::{self, WorldPort};

use crate::World;

#[derive(Debug)]
pub struct WorldTask {
    world: World,
    hunters: u32,
    pending: Vec<Option<Command>>,
    assignment: Option<Assignment>,
    /// Messages dropped by validation (wrong tick, id, non-finite numbers...).
    pub rejected: u64,
    /// Hunters whose process is known to be gone (until they send again).
    lost: Vec<bool>,
    /// The tick at which each lost hunter was found gone: its own late messages up to that tick
    /// are not signs of life.
    lost_at: Vec<u64>,
    coordinator_lost: bool,
    /// How many times each agent was found gone (hunters by id, then the coordinator): a hello
    /// tells from it whether its predecessor's death was already recorded.
    losses: Vec<u32>,
    /// The processes each hunter was flown by and is no longer (a successor said hello), the
    /// newest few: what they still had queued is not applied.
    replaced: Vec<Vec<u32>>,
    scratch_cmds: Vec<Command>,
    scratch_assign: Vec<Assignment>,
}

/// How many replaced processes of one hunter are remembered: more than a crash loop leaves
/// queued at once.
const REPLACED_KEPT: usize = 8;

impl WorldTask {
    pub fn new(cfg: &Scenario) -> Self {
        let n = cfg.hunters.len();
        Self {
            world: World::new(cfg),
            hunters: n as u32,
            pending: vec![None; n],
            assignment: None,
            rejected: 0,
            lost: vec![false; n],
            lost_at: vec![0; n],
            coordinator_lost: false,
            losses: vec![0; n + 1],
            replaced: vec![Vec::new(); n],
            scratch_cmds: Vec::new(),
            scratch_assign: Vec::new(),
        }
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// Publishes tick k: the tick itself, every hunter's observation (in id order, so the
    /// sensing-noise stream is fixed) and the target for the coordinator.
    pub fn begin_tick(
        &mut self,
        port: &mut dyn WorldPort,
        run_state: u32,
    ) -> transport::Result<TickMsg> {
        let lost = self
            .lost
            .iter()
            .enumerate()
            .filter(|(_, l)| **l)
            .fold(0u64, |m, (i, _)| m | (1 << i));
        let tick = TickMsg {
            tick: self.world.tick(),
            sim_time_s: self.world.time_s(),
            run_state,
            lost,
            ..TickMsg::default()
        };
        for i in 0..self.hunters as usize {
            let obs = self.world.perception(i).to_wire();
            port.publish_observation(&obs)?;
        }
        let target = self.world.target_track().to_target_msg(self.world.tick());
        port.publish_target(&target)?;
        port.publish_tick(&tick)?;
        Ok(tick)
    }

    /// Takes in the commands and assignments that have arrived for the current tick.
    pub fn collect(&mut self, port: &mut dyn WorldPort) -> transport::Result<()> {
        let k = self.world.tick();
        let exact = Window::exact(self.hunters, k);
        let mut cmds = std::mem::take(&mut self.scratch_cmds);
        cmds.clear();
        port.receive_commands(&mut cmds)?;
        for c in cmds.drain(..) {
            if c.validate(&exact).is_err() {
                self.rejected += 1;
                continue;
            }
            let i = c.id as usize;
            if self.lost[i] && c.tick <= self.lost_at[i] || self.sent_by_a_replaced_process(&c) {
                continue; // sent by the process that died, before it died
            }
            // Heard from again: expected again (a respawned hunter).
            self.lost[i] = false;
            let slot = &mut self.pending[i];
            if slot.is_none() {
                *slot = Some(c);
            }
        }
        self.scratch_cmds = cmds;
        self.scratch_assign.clear();
        port.receive_assignments(&mut self.scratch_assign)?;
        for a in self.scratch_assign.drain(..) {
            if a.validate(&exact).is_err() {
                self.rejected += 1;
                continue;
            }
            if self.assignment.is_none_or(|x| x.tick != k) {
                self.assignment = Some(a);
            }
            self.coordinator_lost = false;
        }
        Ok(())
    }

    /// Has every hunter not known to be lost sent its command for this tick, and the
    /// coordinator (unless lost) its assignment?
    pub fn complete(&self) -> bool {
        let k = self.world.tick();
        let cmds = self
            .lost
            .iter()
            .zip(&self.pending)
            .all(|(lost, got)| *lost || got.is_some());
        cmds && (self.coordinator_lost || self.assignment.is_some_and(|a| a.tick == k))
    }

    /// Hunters whose command for this tick is still missing (and are not known lost), and
    /// whether the coordinator's assignment is.
    pub fn missing(&self) -> (Vec<usize>, bool) {
        let k = self.world.tick();
        let hunters = (0..self.hunters as usize)
            .filter(|&i| !self.lost[i] && self.pending[i].is_none())
            .collect();
        let assignment = !self.coordinator_lost && self.assignment.is_none_or(|a| a.tick != k);
        (hunters, assignment)
    }

    /// Real time: hunters flown by their process that sent nothing during the last period.
    pub fn silent_hunters(&self) -> Vec<usize> {
        let k = self.world.tick();
        (0..self.hunters as usize)
            .filter(|&i| {
                !self.lost[i]
                    && self.world.is_controlled(i)
                    && self.world.uavs()[i].last_cmd_tick.is_none_or(|t| t + 1 < k)
            })
            .collect()
    }

    /// Hunter `i`'s process is gone: stop waiting for it and hand its drone to the failsafe.
    pub fn mark_lost(&mut self, i: usize) {
        if let Some(l) = self.lost.get_mut(i) {
            *l = true;
            self.lost_at[i] = self.world.tick();
            self.losses[i] += 1;
            // Whatever it sent for this tick before it died is not applied.
            self.pending[i] = None;
            self.world.engage_failsafe(i, "process gone");
        }
    }

    /// A restarted hunter's process is up: expect its commands again (from the next tick it
    /// computes; what its predecessor sent up to its death stays ignored).
    pub fn mark_found(&mut self, i: usize) {
        if let Some(l) = self.lost.get_mut(i) {
            *l = false;
        }
    }

    /// Hunter `i`'s process `pid` is replaced: another process said hello as hunter `i`.
    /// Whatever `pid` still had queued is not applied, even when the hunter is lost and found
    /// again within one look at the inbox.
    pub fn process_replaced(&mut self, i: usize, pid: u32) {
        let Some(gone) = self.replaced.get_mut(i) else {
            return;
        };
        if !gone.contains(&pid) {
            if gone.len() == REPLACED_KEPT {
                gone.remove(0);
            }
            gone.push(pid);
        }
    }

    /// Was `c` sent by a process that its hunter's successor has replaced?
    fn sent_by_a_replaced_process(&self, c: &Command) -> bool {
        self.replaced
            .get(c.id as usize)
            .is_some_and(|gone| gone.contains(&c.pid))
    }

    pub fn is_lost(&self, i: usize) -> bool {
        self.lost.get(i).copied().unwrap_or(false)
    }

    /// The coordinator's process is gone: stop waiting for assignments until it is back.
    pub fn mark_coordinator_lost(&mut self) {
        self.coordinator_lost = true;
        if let Some(n) = self.losses.last_mut() {
            *n += 1;
        }
    }

    /// How many times `agent` was found gone so far (the world: never).
    pub fn losses(&self, agent: AgentId) -> u32 {
        let slot = match agent {
            AgentId::Hunter(i) if i + 1 < self.losses.len() => i,
            AgentId::Coordinator => self.losses.len() - 1,
            _ => return 0,
        };
        self.losses[slot]
    }

    /// A restarted coordinator is up: wait for its assignments again, from this tick on.
    pub fn mark_coordinator_found(&mut self) {
        self.coordinator_lost = false;
    }

    pub fn coordinator_lost(&self) -> bool {
        self.coordinator_lost
    }

    /// The coordinator's assignment for this tick, if it is in.
    pub fn assignment(&self) -> Option<&Assignment> {
        self.assignment
            .as_ref()
            .filter(|a| a.tick == self.world.tick())
    }

    /// Has a valid assignment of tick `tick` or later come in?
    pub fn heard_assignment_since(&self, tick: u64) -> bool {
        self.assignment.is_some_and(|a| a.tick >= tick)
    }

    /// The commands received so far this tick, by hunter.
    pub fn pending(&self) -> &[Option<Command>] {
        &self.pending
    }

    /// Real time: starts the period with the commands that are in (zero-order hold for the rest).
    pub fn begin_period_realtime(&mut self) {
        self.hand_over_orders();
        let cmds = self.take_pending();
        self.world.begin_period(&cmds);
    }

    /// The newest orders to the world. A restarting coordinator's placeholder (valid = 0) says
    /// nothing about the formation.
    fn hand_over_orders(&mut self) {
        if let Some(o) = self.assignment.and_then(|a| a.orders()) {
            self.world.set_orders(o);
        }
    }

    /// The commands of this tick, by hunter, leaving none pending.
    fn take_pending(&mut self) -> Vec<Option<AttitudeCmd>> {
        let pending = std::mem::replace(&mut self.pending, vec![None; self.hunters as usize]);
        pending.iter().map(|c| c.map(|c| c.attitude())).collect()
    }

    /// Real time: takes in what has arrived and applies each new command from the next physics
    /// step on. Commands of the previous tick are still accepted (they are late, not wrong).
    pub fn collect_realtime(
        &mut self,
        port: &mut dyn WorldPort,
    ) -> transport::Result<Vec<Command>> {
        let k = self.world.tick();
        let window = Window {
            hunters: self.hunters,
            min_tick: k.saturating_sub(1),
            max_tick: k,
        };
        self.scratch_cmds.clear();
        port.receive_commands(&mut self.scratch_cmds)?;
        let mut applied = Vec::new();
        for c in std::mem::take(&mut self.scratch_cmds) {
            if c.validate(&window).is_err() {
                self.rejected += 1;
                continue;
            }
            let i = c.id as usize;
            if self.lost[i] && c.tick <= self.lost_at[i] || self.sent_by_a_replaced_process(&c) {
                continue;
            }
            self.world.apply_late_command(i, &c.attitude());
            self.lost[i] = false;
            applied.push(c);
        }
        self.scratch_assign.clear();
        port.receive_assignments(&mut self.scratch_assign)?;
        for a in self.scratch_assign.drain(..) {
            if a.validate(&window).is_err() {
                self.rejected += 1;
            } else {
                if let Some(o) = a.orders() {
                    self.world.set_orders(o);
                }
                self.assignment = Some(a);
                self.coordinator_lost = false;
            }
        }
        Ok(applied)
    }

    /// Real time: physics step `s` of the period.
    pub fn substep(&mut self, s: u32) {
        self.world.substep(s);
    }

    /// Real time: ends the period; returns the world's events.
    pub fn end_period_realtime(&mut self) -> Vec<Event> {
        self.world.end_period();
        self.world.take_events()
    }

    /// Integrates to the next tick with what has arrived; returns the world's events.
    pub fn end_tick(&mut self) -> Vec<Event> {
        self.hand_over_orders();
        let cmds = self.take_pending();
        self.world.advance(&cmds);
        self.world.take_events()
    }
}

/// Records what one tick's messages say about latency: per hunter the deliveries it saw, the age
/// of the orders it flew and its stage times, the command's own delivery, and the coordinator's
/// compute and delivery.
pub fn record_tick_latency(
    book: &mut swarmhunt_shared::latency::LatencyBook,
    commands: &[Command],
    assignment: Option<&Assignment>,
) {
    use swarmhunt_shared::latency::hop;
    for c in commands {
        let name = swarmhunt_shared::AgentId::Hunter(c.id as usize).to_string();
        book.record_between(hop::COMMAND_DELIVERY, &name, c.t_send_ns, c.recv_ns);
        for (stage, ns) in hop::STAGES.iter().zip(c.stage_ns) {
            book.record(stage, &name, ns);
        }
        book.record(hop::HUNTER_COMPUTE, &name, c.compute_ns());
        for (h, ns) in [
            (hop::TICK_DELIVERY, c.tick_delivery_ns),
            (hop::OBS_DELIVERY, c.obs_delivery_ns),
            (hop::ASSIGNMENT_AGE, c.assign_delivery_ns),
        ] {
            if ns > 0 {
                book.record(h, &name, ns);
            }
        }
    }
    if let Some(a) = assignment {
        book.record_between(hop::ASSIGNMENT_DELIVERY, "world", a.t_send_ns, a.recv_ns);
        if a.compute_ns > 0 {
            book.record(hop::COORDINATOR_COMPUTE, "coordinator", a.compute_ns);
        }
    }
}

//! The world as a node on a transport: publish tick k (tick, observations, target), collect the
//! commands and the assignment of k (validated: a bad one is dropped and counted), integrate.

use swarmhunt_shared::messages::{Assignment, Command, Expect, RUN_RUNNING, TickMsg, Validate};
use swarmhunt_shared::runfolder::Event;
use swarmhunt_shared::scenario::Scenario;
use swarmhunt_shared::transport::{self, WorldPort};

use crate::World;

#[derive(Debug)]
pub struct WorldNode {
    world: World,
    hunters: u32,
    pending: Vec<Option<Command>>,
    assignment: Option<Assignment>,
    /// Messages dropped by validation (wrong tick, id, non-finite numbers...).
    pub rejected: u64,
    scratch_cmds: Vec<Command>,
    scratch_assign: Vec<Assignment>,
}

impl WorldNode {
    pub fn new(cfg: &Scenario) -> Self {
        let n = cfg.hunters.len();
        Self {
            world: World::new(cfg),
            hunters: n as u32,
            pending: vec![None; n],
            assignment: None,
            rejected: 0,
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
        let tick = TickMsg {
            tick: self.world.tick(),
            sim_time_s: self.world.time_s(),
            run_state,
            ..TickMsg::default()
        };
        for i in 0..self.hunters as usize {
            let obs = self.world.observation(i);
            port.publish_observation(&obs)?;
        }
        port.publish_target(&self.world.target_msg())?;
        port.publish_tick(&tick)?;
        Ok(tick)
    }

    /// Takes in the commands and assignments that have arrived for the current tick.
    pub fn collect(&mut self, port: &mut dyn WorldPort) -> transport::Result<()> {
        let k = self.world.tick();
        let exact = Expect {
            hunters: self.hunters,
            min_tick: k,
            max_tick: k,
        };
        self.scratch_cmds.clear();
        port.receive_commands(&mut self.scratch_cmds)?;
        for c in self.scratch_cmds.drain(..) {
            if c.validate(&exact).is_err() {
                self.rejected += 1;
                continue;
            }
            let slot = &mut self.pending[c.id as usize];
            if slot.is_none() {
                *slot = Some(c);
            }
        }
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
        }
        Ok(())
    }

    /// Has every hunter in `expected` sent its command for this tick, and the coordinator its
    /// assignment (when `need_assignment`)?
    pub fn complete(&self, expected: &[bool], need_assignment: bool) -> bool {
        let k = self.world.tick();
        let cmds = expected
            .iter()
            .zip(&self.pending)
            .all(|(want, got)| !want || got.is_some());
        cmds && (!need_assignment || self.assignment.is_some_and(|a| a.tick == k))
    }

    /// The commands received so far this tick, by hunter.
    pub fn pending(&self) -> &[Option<Command>] {
        &self.pending
    }

    /// Real time: starts the period with the commands that are in (zero-order hold for the rest).
    pub fn begin_period_realtime(&mut self) {
        if let Some(a) = self.assignment {
            self.world.set_assignment(&a);
        }
        let cmds = std::mem::replace(&mut self.pending, vec![None; self.hunters as usize]);
        self.world.begin_period(&cmds);
    }

    /// Real time: takes in what has arrived and applies each new command from the next physics
    /// step on. Commands of the previous tick are still accepted (they are late, not wrong).
    pub fn collect_realtime(&mut self, port: &mut dyn WorldPort) -> transport::Result<usize> {
        let k = self.world.tick();
        let window = Expect {
            hunters: self.hunters,
            min_tick: k.saturating_sub(1),
            max_tick: k,
        };
        self.scratch_cmds.clear();
        port.receive_commands(&mut self.scratch_cmds)?;
        let mut applied = 0;
        for c in std::mem::take(&mut self.scratch_cmds) {
            if c.validate(&window).is_err() {
                self.rejected += 1;
                continue;
            }
            self.world.apply_late_command(&c);
            applied += 1;
        }
        self.scratch_assign.clear();
        port.receive_assignments(&mut self.scratch_assign)?;
        for a in self.scratch_assign.drain(..) {
            if a.validate(&window).is_err() {
                self.rejected += 1;
            } else {
                self.world.set_assignment(&a);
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
        if let Some(a) = self.assignment {
            self.world.set_assignment(&a);
        }
        let cmds = std::mem::replace(&mut self.pending, vec![None; self.hunters as usize]);
        self.world.advance(&cmds);
        self.world.take_events()
    }
}

/// The tick's run state while running.
pub const RUNNING: u32 = RUN_RUNNING;

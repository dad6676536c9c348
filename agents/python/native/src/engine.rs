//! The in-process engine of `swarmhunt run --transport inproc` (launch/src/engine.rs), cut at
//! the one point where a learned policy decides: each tick is opened (the world publishes, every
//! built-in hunter and the coordinator compute) and closed (the commands go in, the world
//! integrates) by separate calls. The order of the calls within a tick is `run_inproc`'s, so the
//! built-in hunters' commands flown back give its trajectory to the bit (the env's test).

use swarmhunt_agents::coordinator::CoordinatorTask;
use swarmhunt_agents::hunter::{HunterTask, Published};
use swarmhunt_agents::timing::NoTimer;
use swarmhunt_shared::AgentId;
use swarmhunt_shared::GRAVITY;
use swarmhunt_shared::Scenario;
use swarmhunt_shared::domain::{AttitudeCmd, Orders, Perception};
use swarmhunt_shared::geometry::{Vec3, attitude_for_accel};
use swarmhunt_shared::messages::{
    Assignment, Command, HunterState, Observation, RUN_RUNNING, TickMsg, Window,
};
use swarmhunt_shared::runfolder::{self, UavStatus};
use swarmhunt_shared::scenario::FaultPlan;
use swarmhunt_shared::transport::{self, CoordinatorPort, HunterPort, InProcBus};
use swarmhunt_world::task::WorldTask;

/// What can go wrong driving the engine: each names what is wrong, for a Python `ValueError`.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    #[error("{0}")]
    Scenario(#[from] swarmhunt_shared::scenario::ScenarioError),
    #[error("actions: {0}")]
    Actions(String),
    #[error("the episode is over (tick {0}): call reset()")]
    Over(u64),
    #[error("transport: {0}")]
    Transport(#[from] transport::TransportError),
}

/// Hunter i's ports with the command kept back: the built-in hunter computes as it would in a
/// run (it takes in its observation, the states and orders, and publishes its state), but its
/// command is only a candidate until the action of the tick is known. Its observation is kept
/// too: the env's observation is made of the same message.
struct Tap<'a, P: HunterPort> {
    port: P,
    observation: &'a mut Option<Observation>,
    command: &'a mut Option<Command>,
    /// For a hunter flown as a Python process would fly it: the epoch of the orders it flies
    /// by. Its state then says what `swarmhunt.Hunter` says (see [`door_state`]).
    door: Option<u64>,
}

/// What the Python base class `swarmhunt.Hunter` publishes of itself (hunter.py, `_publish`):
/// its sensed position and velocity, its position as its waypoint, no target estimate; the
/// built-in hunter's tick and heartbeat (one a tick, as the base class counts).
pub fn door_state(state: &HunterState, seen: &Observation, epoch: u64) -> HunterState {
    HunterState {
        epoch: (epoch & 0xFFFF_FFFF) as u32,
        position: seen.position,
        velocity: seen.velocity,
        next_waypoint: seen.position,
        estimate_valid: 0,
        estimate_position: [0.0; 3],
        estimate_velocity: [0.0; 3],
        ..*state
    }
}

impl<P: HunterPort> HunterPort for Tap<'_, P> {
    fn receive_observation(&mut self) -> transport::Result<Option<Observation>> {
        let o = self.port.receive_observation()?;
        *self.observation = o;
        Ok(o)
    }
    fn receive_states(&mut self, out: &mut Vec<HunterState>) -> transport::Result<()> {
        self.port.receive_states(out)
    }
    fn receive_assignments(&mut self, out: &mut Vec<Assignment>) -> transport::Result<()> {
        self.port.receive_assignments(out)
    }
    fn publish_state(&mut self, m: &HunterState) -> transport::Result<()> {
        match (self.door, self.observation.as_ref()) {
            (Some(epoch), Some(seen)) => self.port.publish_state(&door_state(m, seen, epoch)),
            _ => self.port.publish_state(m),
        }
    }
    fn publish_command(&mut self, m: &Command) -> transport::Result<()> {
        *self.command = Some(*m);
        Ok(())
    }
}

/// The vehicle limits an action is turned into a command with: the cascade PI's last stage.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    pub mass_kg: f64,
    pub max_tilt_rad: f64,
    pub max_thrust_n: f64,
    pub max_accel_mps2: f64,
}

impl Limits {
    pub fn of(cfg: &Scenario) -> Self {
        let v = &cfg.vehicle;
        // As `CascadePi::new` computes them, so an expert action gives its command to the bit.
        Self {
            mass_kg: v.mass_kg,
            max_tilt_rad: v.max_tilt_deg.to_radians(),
            max_thrust_n: v.max_thrust_ratio * v.mass_kg * GRAVITY,
            max_accel_mps2: v.max_accel_mps2,
        }
    }

    /// The attitude command that gives acceleration `a` (m/s², world frame, gravity not
    /// included), yaw 0: exactly how the built-in hunters' cascade PI ends.
    pub fn command(&self, a: Vec3) -> AttitudeCmd {
        let (roll, pitch, thrust_n) =
            attitude_for_accel(a, 0.0, self.mass_kg, self.max_tilt_rad, self.max_thrust_n);
        AttitudeCmd {
            roll,
            pitch,
            yaw: 0.0,
            thrust_n,
        }
    }

    /// [`Limits::command`] cut to the limits as `swarmhunt.Hunter` cuts every command it sends
    /// (hunter.py, `_limited`): a rounding past the tilt limit is cut there too.
    pub fn door_command(&self, a: Vec3) -> AttitudeCmd {
        let c = self.command(a);
        let tilt = self.max_tilt_rad;
        AttitudeCmd {
            roll: c.roll.max(-tilt).min(tilt),
            pitch: c.pitch.max(-tilt).min(tilt),
            yaw: c.yaw,
            thrust_n: c.thrust_n.max(0.0).min(self.max_thrust_n),
        }
    }
}

/// One hunter's view of the tick in progress: what its process would have been handed.
#[derive(Debug, Clone)]
pub struct View {
    pub seen: Option<Perception>,
    /// The built-in hunter's decision for this tick, if it computed one.
    pub expert: Option<Published>,
    expert_command: Option<Command>,
}

/// One episode of one scenario, stepped a control period at a time.
#[derive(Debug)]
pub struct Engine {
    cfg: Scenario,
    limits: Limits,
    bus: InProcBus,
    world: WorldTask,
    hunters: Vec<HunterTask>,
    coordinator: CoordinatorTask,
    ticks: u64,
    tick: TickMsg,
    views: Vec<View>,
    /// The newest orders of a tick before the one in progress (what a hunter flies by).
    orders: Option<Orders>,
    /// trajectory.csv as `swarmhunt run` would write it, when recording.
    trajectory: Option<String>,
    /// The hunters flown as a Python process flies them: state and command as the base class
    /// `swarmhunt.Hunter` makes them.
    door: Vec<bool>,
    /// The hunters whose process is gone (killed, not respawned yet): no built-in hunter is
    /// computed for them and no command sent, so the world flies their drone as it flies a
    /// lost hunter's (its failsafe).
    gone: Vec<bool>,
    /// The faults still to come, in tick order: `(tick, agent, respawn)`, a respawn being the
    /// hunter coming back (as a lockstep world holds the tick for the new process).
    faults: Vec<Fault>,
    /// The tick each hunter was last respawned at.
    respawned: Vec<Option<u64>>,
    open: bool,
}

/// One kill or respawn of the fault plan, at the start of tick `tick`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Fault {
    tick: u64,
    agent: AgentId,
    respawn: bool,
}

/// The scenario's `[[faults]]` as the lockstep world reads them ([`FaultPlan`]): at a tick,
/// first its kills, then its respawns.
fn plan(cfg: &Scenario) -> Vec<Fault> {
    let mut p = FaultPlan::new(cfg);
    let mut out = Vec::new();
    for k in p.due(u64::MAX) {
        out.push(Fault {
            tick: k.at_tick,
            agent: k.agent,
            respawn: false,
        });
        if let Some(r) = k.respawn_tick {
            out.push(Fault {
                tick: r,
                agent: k.agent,
                respawn: true,
            });
        }
    }
    // Stable: kills before respawns at one tick, each in plan order.
    out.sort_by_key(|f| (f.tick, f.respawn));
    out
}

impl Engine {
    /// A new episode of `cfg` (already loaded with its seed), its tick 0 opened.
    pub fn new(cfg: Scenario, record: bool, door: &[usize]) -> Result<Self, EngineError> {
        let n = cfg.hunters.len();
        if let Some(f) = cfg
            .faults
            .iter()
            .find(|f| AgentId::in_swarm(&f.agent, n) == Some(AgentId::World))
        {
            return Err(EngineError::Actions(format!(
                "faults: a kill of {} at {} s ends a run (the world exits 1); the environment \
                 emulates kills of hunters and of the coordinator",
                f.agent, f.at_s
            )));
        }
        if let Some(i) = door.iter().find(|&&i| i >= n) {
            return Err(EngineError::Actions(format!(
                "python_agents: hunter-{i}, the team has {n} hunters"
            )));
        }
        let mut engine = Self {
            limits: Limits::of(&cfg),
            bus: InProcBus::new(n),
            world: WorldTask::new(&cfg),
            hunters: (0..n as u32).map(|i| HunterTask::new(&cfg, i)).collect(),
            coordinator: CoordinatorTask::new(&cfg),
            ticks: cfg.ticks(),
            tick: TickMsg::default(),
            views: Vec::new(),
            orders: None,
            trajectory: record.then(|| format!("{}\n", runfolder::TRAJECTORY_HEADER)),
            open: false,
            door: (0..n).map(|i| door.contains(&i)).collect(),
            gone: vec![false; n],
            faults: plan(&cfg),
            respawned: vec![None; n],
            cfg,
        };
        engine.open_tick()?;
        Ok(engine)
    }

    pub fn scenario(&self) -> &Scenario {
        &self.cfg
    }

    pub fn limits(&self) -> Limits {
        self.limits
    }

    pub fn hunters(&self) -> usize {
        self.hunters.len()
    }

    /// The tick in progress (the next to be closed), or `ticks` once the episode is over.
    pub fn tick(&self) -> u64 {
        self.world.world().tick()
    }

    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    pub fn over(&self) -> bool {
        !self.open
    }

    pub fn world(&self) -> &swarmhunt_world::World {
        self.world.world()
    }

    pub fn views(&self) -> &[View] {
        &self.views
    }

    /// The orders hunters fly by in the tick in progress (the coordinator's of an earlier tick).
    pub fn orders(&self) -> Option<&Orders> {
        self.orders.as_ref()
    }

    pub fn status(&self, i: usize) -> UavStatus {
        self.world.world().uavs()[i].status
    }

    pub fn trajectory_csv(&self) -> Option<&str> {
        self.trajectory.as_deref()
    }

    fn record_rows(&mut self) {
        if let Some(csv) = self.trajectory.as_mut() {
            for r in &self.world.world().records().trajectory {
                runfolder::format_row(r, csv);
            }
        }
    }

    /// `run_inproc`'s tick up to the commands: rows, the world's tick, every built-in hunter in
    /// id order, the coordinator.
    fn open_tick(&mut self) -> Result<(), EngineError> {
        self.record_rows();
        self.apply_faults()?;
        self.tick = self.world.begin_tick(&mut self.bus.world(), RUN_RUNNING)?;
        let window = Window::exact(self.hunters.len() as u32, self.tick.tick);
        self.views.clear();
        for h in &mut self.hunters {
            let i = h.id() as usize;
            if self.gone[i] {
                // No process reads its inbox: what was sent to it is not there for its
                // successor (a respawned process starts with nothing queued).
                let (mut states, mut assignments) = (Vec::new(), Vec::new());
                let mut port = self.bus.hunter(i);
                port.receive_states(&mut states)?;
                port.receive_assignments(&mut assignments)?;
                self.views.push(View {
                    seen: None,
                    expert: None,
                    expert_command: None,
                });
                continue;
            }
            let (mut observation, mut command) = (None, None);
            let mut tap = Tap {
                port: self.bus.hunter(i),
                observation: &mut observation,
                command: &mut command,
                door: self.door[i].then(|| self.orders.as_ref().map_or(0, |o| o.epoch)),
            };
            let expert = h.on_tick(&self.tick, &mut tap, &mut NoTimer)?;
            self.views.push(View {
                seen: observation.and_then(|o| o.parse(&window, i as u32).ok()),
                expert,
                expert_command: command,
            });
        }
        // The coordinator process looks at the node state of a hunter whose state of the last
        // tick is missing: a killed hunter's node is gone (a respawned one's is up again, but
        // it stays known dead until its first state comes in). Only with a hunter killed, so
        // a run without faults is `run_inproc`'s call for call.
        if self.gone.iter().any(|g| *g) {
            let stale = self
                .coordinator
                .stale_hunters(self.tick.tick, &mut self.bus.coordinator())?;
            for i in stale {
                if self.gone[i] {
                    self.coordinator.set_node_dead(i);
                }
            }
        }
        // Its events (epochs) are the run folder's, which the env does not write.
        let _ = self
            .coordinator
            .on_tick(&self.tick, &mut self.bus.coordinator())?;
        self.open = true;
        Ok(())
    }

    /// The kills and respawns due before the tick about to be published, as the lockstep world
    /// does them (`hold_for_planned_faults`): a killed hunter is lost to the world (its drone to
    /// the failsafe, the tick's `lost` tells the coordinator) and computes nothing; a respawned
    /// one is a new process (a fresh built-in hunter) the world expects commands from again,
    /// unless its drone crashed meanwhile; a killed coordinator is restarted at once.
    fn apply_faults(&mut self) -> Result<(), EngineError> {
        let k = self.world.world().tick();
        let due = self.faults.iter().take_while(|f| f.tick <= k).count();
        for f in self.faults.drain(..due).collect::<Vec<_>>() {
            match (f.agent, f.respawn) {
                (AgentId::Hunter(i), false) if i < self.gone.len() => {
                    if !self.world.is_lost(i) {
                        self.world.mark_lost(i);
                    }
                    self.gone[i] = true;
                }
                (AgentId::Hunter(i), true) if i < self.gone.len() => {
                    let crashed = self.status(i) == UavStatus::Crashed;
                    if self.gone[i] && !crashed {
                        // The new process subscribes during the hold: what was sent before
                        // it (the last tick's states and assignment) never reaches it.
                        let (mut states, mut assignments) = (Vec::new(), Vec::new());
                        let mut port = self.bus.hunter(i);
                        port.receive_states(&mut states)?;
                        port.receive_assignments(&mut assignments)?;
                        self.world.mark_found(i);
                        self.hunters[i] = HunterTask::new(&self.cfg, i as u32);
                        self.gone[i] = false;
                        self.respawned[i] = Some(k);
                    }
                }
                (AgentId::Coordinator, false) => {
                    // Likewise for a restarted coordinator.
                    let mut states = Vec::new();
                    self.bus.coordinator().receive_states(&mut states)?;
                    self.world.mark_coordinator_lost();
                    // The launcher restarts it at once, resuming (`--resume`).
                    self.coordinator = CoordinatorTask::resuming(&self.cfg);
                    self.world.mark_coordinator_found();
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Kills hunter i's process at the next tick (the step about to be taken is its last), with
    /// a respawn `respawn_ticks` later if given: a `[[faults]]` kill added mid-episode.
    pub fn kill(&mut self, i: usize, respawn_ticks: Option<u64>) -> Result<(), EngineError> {
        let n = self.hunters.len();
        if i >= n {
            return Err(EngineError::Actions(format!(
                "kill: hunter-{i}, the team has {n} hunters"
            )));
        }
        if !self.open {
            return Err(EngineError::Over(self.tick()));
        }
        let at = self.tick() + 1;
        let agent = AgentId::Hunter(i);
        let mut add = vec![Fault {
            tick: at,
            agent,
            respawn: false,
        }];
        if let Some(r) = respawn_ticks {
            add.push(Fault {
                tick: at + r.max(1),
                agent,
                respawn: true,
            });
        }
        self.faults.extend(add);
        self.faults.sort_by_key(|f| (f.tick, f.respawn));
        Ok(())
    }

    /// Is hunter i's process gone (killed, not back yet)?
    pub fn gone(&self, i: usize) -> bool {
        self.gone.get(i).copied().unwrap_or(false)
    }

    /// Is hunter i flown by its hunter again since this tick, its drone still the failsafe's
    /// until the tick's command is taken in?
    pub fn rejoining(&self, i: usize) -> bool {
        !self.gone(i)
            && self.respawned.get(i) == Some(&Some(self.tick()))
            && self.status(i) == UavStatus::Failsafe
    }

    /// Closes the tick in progress with hunter i's acceleration `accel[i]` (m/s²), or its
    /// built-in hunter's own command where `accel[i]` is `None`, and opens the next, if any.
    pub fn step(&mut self, accel: &[Option<Vec3>]) -> Result<(), EngineError> {
        if !self.open {
            return Err(EngineError::Over(self.tick()));
        }
        if accel.len() != self.hunters.len() {
            return Err(EngineError::Actions(format!(
                "{} given, the team has {} hunters",
                accel.len(),
                self.hunters.len()
            )));
        }
        if let Some((i, a)) = accel.iter().enumerate().find_map(|(i, a)| {
            a.filter(|a| !a.iter().all(|x| x.is_finite()))
                .map(|a| (i, a))
        }) {
            return Err(EngineError::Actions(format!(
                "hunter-{i}: not finite: [{}, {}, {}]",
                a.x, a.y, a.z
            )));
        }
        let k = self.tick.tick;
        for (i, a) in accel.iter().enumerate() {
            let cmd = match a {
                // Its process is gone: nothing is sent, whatever the action.
                _ if self.gone[i] => None,
                Some(a) if self.door[i] => Some(self.limits.door_command(*a).to_wire(i as u32, k)),
                Some(a) => Some(self.limits.command(*a).to_wire(i as u32, k)),
                None => self.views[i].expert_command,
            };
            if let Some(c) = cmd {
                self.bus.hunter(i).publish_command(&c)?;
            }
        }
        self.world.collect(&mut self.bus.world())?;
        // The coordinator's orders of tick k are what the hunters fly by at k + 1.
        let fresh = self.world.assignment().and_then(Assignment::orders);
        let _ = self.world.end_tick();
        if fresh.is_some() {
            self.orders = fresh;
        }
        self.open = false;
        if self.tick() < self.ticks {
            self.open_tick()?;
        } else {
            self.record_rows();
        }
        Ok(())
    }

    /// The built-in hunter's action of the tick in progress (its cascade PI's acceleration).
    pub fn expert_accel(&self, i: usize) -> Option<Vec3> {
        self.views.get(i)?.expert.map(|p| p.accel)
    }

    /// Whether hunter i's built-in hunter would hold (Algorithm 1's gate) this tick.
    pub fn expert_holding(&self, i: usize) -> bool {
        self.views
            .get(i)
            .and_then(|v| v.expert)
            .is_some_and(|p| p.holding)
    }
}

//! The in-process engine of `swarmhunt run --transport inproc` (launch/src/engine.rs), cut at
//! the one point where a learned policy decides: each tick is opened (the world publishes, every
//! built-in hunter and the coordinator compute) and closed (the commands go in, the world
//! integrates) by separate calls. The order of the calls within a tick is `run_inproc`'s, so the
//! built-in hunters' commands flown back give its trajectory to the bit (the env's test).

use swarmhunt_agents::coordinator::CoordinatorTask;
use swarmhunt_agents::hunter::{HunterTask, Published};
use swarmhunt_agents::timing::NoTimer;
use swarmhunt_shared::GRAVITY;
use swarmhunt_shared::Scenario;
use swarmhunt_shared::domain::{AttitudeCmd, Orders, Perception};
use swarmhunt_shared::geometry::{Vec3, attitude_for_accel};
use swarmhunt_shared::messages::{
    Assignment, Command, HunterState, Observation, RUN_RUNNING, TickMsg, Window,
};
use swarmhunt_shared::runfolder::{self, UavStatus};
use swarmhunt_shared::transport::{self, HunterPort, InProcBus};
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
    open: bool,
}

impl Engine {
    /// A new episode of `cfg` (already loaded with its seed), its tick 0 opened.
    pub fn new(cfg: Scenario, record: bool, door: &[usize]) -> Result<Self, EngineError> {
        let n = cfg.hunters.len();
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
        self.tick = self.world.begin_tick(&mut self.bus.world(), RUN_RUNNING)?;
        let window = Window::exact(self.hunters.len() as u32, self.tick.tick);
        self.views.clear();
        for h in &mut self.hunters {
            let i = h.id() as usize;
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
        // Its events (epochs) are the run folder's, which the env does not write.
        let _ = self
            .coordinator
            .on_tick(&self.tick, &mut self.bus.coordinator())?;
        self.open = true;
        Ok(())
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

//! `swarmhunt._native`: the in-process engine as a Python class, for `swarmhunt.env`. Arrays
//! cross as little-endian bytes (numpy reads them with `frombuffer`, no copy per element), and
//! every bad argument is a `ValueError` naming it: nothing here panics on input.

mod engine;
mod observe;
mod reward;

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use swarmhunt_shared::GRAVITY;
use swarmhunt_shared::Scenario;
use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::scenario::{self, Override};

use engine::{Engine, EngineError};
use observe::Layout;
use reward::{Referee, Weights};

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

impl From<EngineError> for PyErr {
    fn from(e: EngineError) -> Self {
        match e {
            EngineError::Scenario(_) | EngineError::Actions(_) => value_error(e),
            EngineError::Over(_) | EngineError::Transport(_) => {
                PyRuntimeError::new_err(e.to_string())
            }
        }
    }
}

/// One episode at a time of one scenario (a built-in name, a file, a family with
/// `[randomise]`), each hunter flown by an acceleration or by its built-in hunter.
#[pyclass(module = "swarmhunt._native", unsendable)]
struct Env {
    source: String,
    set: Vec<Override>,
    /// The seed of the episode in progress.
    seed: Option<u64>,
    /// No reset yet: the first `reset()` without a seed flies the constructor's.
    first: bool,
    layout: Layout,
    referee: Referee,
    record: bool,
    /// The hunters flown as a Python process flies them (`python_agents`).
    door: Vec<usize>,
    faults: Faults,
    engine: Engine,
}

/// Faults added to the scenario's own, as `--kill AGENT@S` adds them, and the run's default
/// respawn delay (`--respawn-after S`) for hunters' faults without one of their own.
#[derive(Debug, Clone, Default)]
struct Faults {
    added: Vec<scenario::FaultSpec>,
    respawn_after_s: Option<f64>,
}

fn load(
    source: &str,
    seed: Option<u64>,
    set: &[Override],
    faults: &Faults,
) -> Result<Scenario, EngineError> {
    let mut cfg = scenario::load_set(source, seed, None, set)?;
    if !faults.added.is_empty() || faults.respawn_after_s.is_some() {
        for f in &faults.added {
            let mut f = f.clone();
            scenario::round_fault(&mut f, cfg.control_dt_s);
            cfg.faults.push(f);
        }
        if let Some(r) = faults.respawn_after_s {
            if !(r.is_finite() && r > 0.0) {
                return Err(EngineError::Actions(format!(
                    "respawn_after_s: {r}, want a positive number of seconds"
                )));
            }
            scenario::default_respawns(&mut cfg, r);
        }
        // Judged as a file's [[faults]] are: a known agent, a time within the run.
        scenario::validate(&cfg, source)?;
    }
    if let Some(agent) = cfg.agents.keys().next() {
        return Err(EngineError::Actions(format!(
            "agents.{agent}: the scenario names a program of its own for this hunter; the \
             environment flies the built-in hunters and the policy (drop [agents])"
        )));
    }
    Ok(cfg)
}

#[pymethods]
impl Env {
    #[new]
    #[pyo3(signature = (scenario, seed=None, set=Vec::new(), neighbours=4, obstacles=4, weights=Vec::new(), stop_at_capture=true, record=false, python_agents=Vec::new(), faults=Vec::new(), respawn_after_s=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: &str,
        seed: Option<u64>,
        set: Vec<String>,
        neighbours: usize,
        obstacles: usize,
        weights: Vec<(String, f64)>,
        stop_at_capture: bool,
        record: bool,
        python_agents: Vec<usize>,
        faults: Vec<(String, f64, Option<f64>)>,
        respawn_after_s: Option<f64>,
    ) -> PyResult<Self> {
        let faults = Faults {
            added: faults
                .into_iter()
                .map(|(agent, at_s, respawn_after_s)| scenario::FaultSpec {
                    agent,
                    at_s,
                    respawn_after_s,
                })
                .collect(),
            respawn_after_s,
        };
        let set = set
            .iter()
            .map(|s| Override::parse(s))
            .collect::<Result<Vec<_>, _>>()
            .map_err(value_error)?;
        let weights = Weights::from_pairs(&weights).map_err(value_error)?;
        let cfg = load(scenario, seed, &set, &faults)?;
        let seed = Some(cfg.seed);
        let engine = Engine::new(cfg, record, &python_agents)?;
        let referee = Referee::new(weights, stop_at_capture);
        Ok(Self {
            source: scenario.to_string(),
            set,
            seed,
            first: true,
            layout: Layout {
                neighbours,
                obstacles,
            },
            referee,
            record,
            door: python_agents,
            faults,
            engine,
        })
    }

    /// Starts an episode: with `seed`, or else the constructor's seed the first time and the
    /// last episode's seed + 1 after that (a family draws anew, and a run of resets is still
    /// reproducible).
    #[pyo3(signature = (seed=None))]
    fn reset(&mut self, seed: Option<u64>) -> PyResult<()> {
        let next = |s: u64| {
            if self.first {
                s
            } else {
                s.wrapping_add(1) & (i64::MAX as u64)
            }
        };
        let seed = seed.or_else(|| self.seed.map(next));
        self.first = false;
        let cfg = load(&self.source, seed, &self.set, &self.faults)?;
        self.seed = Some(cfg.seed);
        self.engine = Engine::new(cfg, self.record, &self.door)?;
        self.referee = Referee::new(self.referee.weights(), self.referee.stops());
        Ok(())
    }

    #[getter]
    fn seed(&self) -> Option<u64> {
        self.seed
    }

    #[getter]
    fn hunters(&self) -> usize {
        self.engine.hunters()
    }

    #[getter]
    fn tick(&self) -> u64 {
        self.engine.tick()
    }

    #[getter]
    fn ticks(&self) -> u64 {
        self.engine.ticks()
    }

    #[getter]
    fn dt(&self) -> f64 {
        self.engine.scenario().control_dt_s
    }

    #[getter]
    fn name(&self) -> String {
        self.engine.scenario().name.clone()
    }

    /// The bound of each action component (m/s²): the vehicle's `max_accel_mps2`.
    #[getter]
    fn accel_limit(&self) -> f64 {
        self.engine.limits().max_accel_mps2
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        self.layout.len()
    }

    fn obs_names(&self) -> Vec<String> {
        self.layout.names()
    }

    #[getter]
    fn over(&self) -> bool {
        self.engine.over()
    }

    #[getter]
    fn captured(&self) -> bool {
        self.engine.world().captured()
    }

    /// Every hunter's observation of the tick in progress: hunters × obs_dim float32.
    fn observations<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let weight = self.engine.scenario().vehicle.mass_kg * GRAVITY;
        let n = self.engine.hunters();
        let mut out = Vec::with_capacity(n * self.layout.len());
        for i in 0..n {
            let seen = self.engine.views().get(i).and_then(|v| v.seen.as_ref());
            self.layout
                .write(i, seen, self.engine.orders(), weight, &mut out);
        }
        let bytes: Vec<u8> = out.iter().flat_map(|x| x.to_le_bytes()).collect();
        PyBytes::new(py, &bytes)
    }

    /// The built-in hunters' actions of the tick in progress: hunters × 3 float64 (m/s²), NaN
    /// for a hunter that computed none (no observation: it crashed).
    fn expert_actions<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let n = self.engine.hunters();
        let bytes: Vec<u8> = (0..n)
            .flat_map(|i| {
                let a = self
                    .engine
                    .expert_accel(i)
                    .unwrap_or(Vec3::repeat(f64::NAN));
                [a.x, a.y, a.z]
            })
            .flat_map(f64::to_le_bytes)
            .collect();
        PyBytes::new(py, &bytes)
    }

    /// Closes the tick: `actions` is hunters × 3 float64 (m/s², bytes), `expert[i]` flies
    /// hunter i's built-in hunter instead (its own command, to the bit). Returns the rewards,
    /// who is terminated, and whether the episode was truncated (its duration is up).
    fn step(&mut self, actions: &[u8], expert: Vec<bool>) -> PyResult<(Vec<f64>, Vec<bool>, bool)> {
        let n = self.engine.hunters();
        if actions.len() != n * 24 {
            return Err(value_error(format!(
                "actions: {} bytes, want {} (hunters × 3 float64)",
                actions.len(),
                n * 24
            )));
        }
        if expert.len() != n {
            return Err(value_error(format!(
                "expert: {} flags, want {} (one per hunter)",
                expert.len(),
                n
            )));
        }
        let f = |j: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&actions[8 * j..8 * j + 8]);
            f64::from_le_bytes(b)
        };
        let accel: Vec<Option<Vec3>> = (0..n)
            .map(|i| (!expert[i]).then(|| Vec3::new(f(3 * i), f(3 * i + 1), f(3 * i + 2))))
            .collect();
        let before = self.referee.before(&self.engine);
        self.engine.step(&accel)?;
        let (rewards, terminated) = self.referee.after(&self.engine, &before);
        Ok((rewards, terminated, self.engine.over()))
    }

    /// Kills hunter i's process at the next tick (the step about to be taken is its last), back
    /// `respawn_after_s` later (whole control periods, at least one) if given: a `[[faults]]`
    /// kill added mid-episode.
    #[pyo3(signature = (i, respawn_after_s=None))]
    fn kill(&mut self, i: usize, respawn_after_s: Option<f64>) -> PyResult<()> {
        let dt = self.engine.scenario().control_dt_s;
        let ticks = match respawn_after_s {
            Some(r) if !(r.is_finite() && r > 0.0) => {
                return Err(value_error(format!(
                    "respawn_after_s: {r}, want a positive number of seconds"
                )));
            }
            Some(r) => Some(swarmhunt_shared::scenario::to_ticks(r, dt).max(1)),
            None => None,
        };
        Ok(self.engine.kill(i, ticks)?)
    }

    /// Which hunters' processes are gone (killed, not respawned yet), in id order.
    fn gone(&self) -> Vec<bool> {
        (0..self.engine.hunters())
            .map(|i| self.engine.gone(i))
            .collect()
    }

    /// Hunter i's drone: "alive", "failsafe", "landed" or "crashed".
    fn status(&self, i: usize) -> PyResult<&'static str> {
        if i >= self.engine.hunters() {
            return Err(value_error(format!(
                "hunter-{i}: the team has {} hunters",
                self.engine.hunters()
            )));
        }
        Ok(self.engine.status(i).as_str())
    }

    /// Every hunter's [`Env::status`], in id order.
    fn statuses(&self) -> Vec<&'static str> {
        (0..self.engine.hunters())
            .map(|i| self.engine.status(i).as_str())
            .collect()
    }

    /// Whether hunter i's built-in hunter holds this tick (Algorithm 1's gate).
    fn expert_holding(&self, i: usize) -> bool {
        self.engine.expert_holding(i)
    }

    /// The run's metrics so far, as summary.json's `metrics` (JSON text).
    fn metrics_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.engine.world().metrics())
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// trajectory.csv of the episode so far, byte for byte as `swarmhunt run` writes it
    /// (with `record=True`; `None` otherwise).
    fn trajectory_csv(&self) -> Option<String> {
        self.engine.trajectory_csv().map(str::to_string)
    }

    /// The episode's scenario, every key resolved (`scenario.toml` of a run folder).
    fn scenario_toml(&self) -> String {
        self.engine.scenario().to_toml()
    }
}

/// A Python hunter process's observation vector, exactly as the env makes it: from the raw
/// bytes of its `Observation` message and of the assignment it flies by (`None` before the
/// first), in a team of `hunters`, hunter `me`. What `swarmhunt.policy.PolicyHunter` feeds its
/// policy, so a policy flies the same in a swarm as in the env.
#[pyfunction]
#[pyo3(name = "observe", signature = (me, hunters, observation, assignment, neighbours=4, obstacles=4, weight_n=1.0))]
#[allow(clippy::too_many_arguments)]
fn observe_messages<'py>(
    py: Python<'py>,
    me: u32,
    hunters: u32,
    observation: &[u8],
    assignment: Option<&[u8]>,
    neighbours: usize,
    obstacles: usize,
    weight_n: f64,
) -> PyResult<Bound<'py, PyBytes>> {
    use swarmhunt_shared::messages::{Assignment, Observation, Window};
    use zerocopy::FromBytes;
    let o = Observation::read_from_bytes(observation).map_err(|_| {
        value_error(format!(
            "observation: {} bytes, an Observation has {}",
            observation.len(),
            std::mem::size_of::<Observation>()
        ))
    })?;
    let seen = o
        .parse(&Window::exact(hunters, o.tick), me)
        .map_err(|e| value_error(format!("observation: rejected: {e:?}")))?;
    let orders = match assignment {
        Some(b) => Assignment::read_from_bytes(b)
            .map_err(|_| {
                value_error(format!(
                    "assignment: {} bytes, an Assignment has {}",
                    b.len(),
                    std::mem::size_of::<Assignment>()
                ))
            })?
            .orders(),
        None => None,
    };
    let layout = Layout {
        neighbours,
        obstacles,
    };
    let mut out = Vec::with_capacity(layout.len());
    layout.write(
        me as usize,
        Some(&seen),
        orders.as_ref(),
        weight_n,
        &mut out,
    );
    let bytes: Vec<u8> = out.iter().flat_map(|x| x.to_le_bytes()).collect();
    Ok(PyBytes::new(py, &bytes))
}

/// The attitude command (roll, pitch, yaw, thrust_n) the env flies for acceleration `accel`
/// (m/s²) with the vehicle's mass (kg), tilt limit (degrees) and thrust ratio, cut to the limits
/// as the Python base class cuts it: the env's `python_agents` command, to the bit.
#[pyfunction]
fn command(
    accel: (f64, f64, f64),
    mass_kg: f64,
    max_tilt_deg: f64,
    max_thrust_ratio: f64,
) -> PyResult<(f64, f64, f64, f64)> {
    let a = Vec3::new(accel.0, accel.1, accel.2);
    if !a.iter().all(|x| x.is_finite()) {
        return Err(value_error(format!("accel: not finite: {accel:?}")));
    }
    let limits = engine::Limits {
        mass_kg,
        max_tilt_rad: max_tilt_deg.to_radians(),
        max_thrust_n: max_thrust_ratio * mass_kg * GRAVITY,
        max_accel_mps2: f64::INFINITY,
    };
    let c = limits.door_command(a);
    Ok((c.roll, c.pitch, c.yaw, c.thrust_n))
}

/// The names of the built-in scenarios.
#[pyfunction]
fn builtin_scenarios() -> Vec<&'static str> {
    scenario::BUILTIN.iter().map(|(n, _)| *n).collect()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_function(wrap_pyfunction!(builtin_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(observe_messages, m)?)?;
    m.add_function(wrap_pyfunction!(command, m)?)?;
    Ok(())
}

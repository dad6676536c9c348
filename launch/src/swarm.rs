//! The multi-process swarm: one process for the world, one for the coordinator, one per hunter,
//! over iceoryx2. The launcher spawns them, relays their logs, writes pids.json, watches the
//! ticks, stops every child on Ctrl-C or SIGTERM, and leaves no process and no shared-memory
//! file of the run behind, whatever the ending.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use swarmhunt_shared::ipc::{RunIpc, TickMonitor};
use swarmhunt_shared::runfolder::{self, Event, EventWriter};
use swarmhunt_shared::{Scenario, codec, hunter_name};

use crate::engine::{RunOutcome, prepare_run_folder, serde_name};
use crate::summary::Summary;

/// How long children get to stop on their own before they are killed.
const STOP_GRACE: Duration = Duration::from_millis(1500);

/// Options of a multi-process run.
#[derive(Debug, Clone)]
pub struct SwarmOptions {
    /// Lockstep: per-tick wall-clock deadline for the commands.
    pub deadline_ms: u64,
}

impl Default for SwarmOptions {
    fn default() -> Self {
        Self { deadline_ms: 5000 }
    }
}

/// Which agent a process is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Agent {
    World,
    Coordinator,
    Hunter(usize),
}

impl Agent {
    pub fn name(self) -> String {
        match self {
            Agent::World => "world".into(),
            Agent::Coordinator => "coordinator".into(),
            Agent::Hunter(i) => hunter_name(i),
        }
    }

    fn binary(self) -> &'static str {
        match self {
            Agent::World => "swarmhunt-world",
            Agent::Coordinator => "swarmhunt-coordinator",
            Agent::Hunter(_) => "swarmhunt-hunter",
        }
    }

    fn subcommand(self) -> &'static str {
        match self {
            Agent::World => "world",
            Agent::Coordinator => "coordinator",
            Agent::Hunter(_) => "hunter",
        }
    }
}

/// A fresh run id: short (it names files and sockets), unique per launcher and moment.
pub fn new_run_id() -> String {
    static COUNTER: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let c = COUNTER.fetch_add(1, Ordering::Relaxed);
    format!("{:x}{:x}{:x}", std::process::id(), nanos & 0xfff_ffff, c)
}

/// The command that starts `agent`: its own binary beside this one, or — when only `swarmhunt`
/// was built, as `cargo run` does — this binary's hidden `agent` subcommand, which runs the
/// same library code.
fn agent_command(
    agent: Agent,
    run_id: &str,
    run_dir: &Path,
    opts: &SwarmOptions,
) -> anyhow::Result<Command> {
    let me = std::env::current_exe().context("cannot find the launcher's own executable")?;
    let beside = me.parent().map(|d| d.join(agent.binary()));
    let mut cmd = match beside {
        Some(bin) if bin.exists() => Command::new(bin),
        _ => {
            let mut c = Command::new(&me);
            c.args(["agent", agent.subcommand()]);
            c
        }
    };
    cmd.arg("--run-id")
        .arg(run_id)
        .arg("--run-dir")
        .arg(run_dir);
    match agent {
        Agent::World => {
            cmd.arg("--deadline-ms").arg(opts.deadline_ms.to_string());
        }
        Agent::Hunter(i) => {
            cmd.arg("--id").arg(i.to_string());
        }
        Agent::Coordinator => {}
    }
    cmd.stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    Ok(cmd)
}

/// One running agent process.
#[derive(Debug)]
struct Running {
    agent: Agent,
    child: Child,
    status: Option<ExitStatus>,
}

/// Relays a child's output, line by line, with its name in front.
fn relay(name: String, stream: impl std::io::Read + Send + 'static) {
    std::thread::spawn(move || {
        for line in BufReader::new(stream).lines().map_while(Result::ok) {
            let _ = writeln!(std::io::stderr(), "[{name}] {line}");
        }
    });
}

fn spawn(
    agent: Agent,
    run_id: &str,
    run_dir: &Path,
    scenario: &[u8],
    opts: &SwarmOptions,
) -> anyhow::Result<Running> {
    let mut cmd = agent_command(agent, run_id, run_dir, opts)?;
    let mut child = cmd
        .spawn()
        .with_context(|| format!("cannot start {}", agent.name()))?;
    if let Some(mut stdin) = child.stdin.take() {
        // The resolved scenario, one encoded message; closing stdin ends it.
        stdin
            .write_all(scenario)
            .with_context(|| format!("cannot send the scenario to {}", agent.name()))?;
    }
    if let Some(out) = child.stdout.take() {
        relay(agent.name(), out);
    }
    if let Some(err) = child.stderr.take() {
        relay(agent.name(), err);
    }
    Ok(Running {
        agent,
        child,
        status: None,
    })
}

/// Ctrl-C and SIGTERM for the launcher.
fn install_interrupt() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register(sig, Arc::clone(&flag));
    }
    flag
}

fn signal(r: &Running, sig: Signal) {
    if r.status.is_none() {
        let _ = kill(Pid::from_raw(r.child.id() as i32), sig);
    }
}

fn reap(children: &mut [Running]) {
    for r in children.iter_mut().filter(|r| r.status.is_none()) {
        if let Ok(Some(s)) = r.child.try_wait() {
            r.status = Some(s);
        }
    }
}

/// Asks every child to stop, waits up to the grace period, then kills what is left.
fn stop_all(children: &mut [Running]) {
    children.iter().for_each(|r| signal(r, Signal::SIGTERM));
    let start = Instant::now();
    while start.elapsed() < STOP_GRACE {
        reap(children);
        if children.iter().all(|r| r.status.is_some()) {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    for r in children.iter_mut().filter(|r| r.status.is_none()) {
        let _ = r.child.kill();
        r.status = r.child.wait().ok();
    }
}

/// Runs `cfg` as a multi-process swarm and writes the run folder `dir`.
pub fn run_ipc(
    cfg: &Scenario,
    dir: &Path,
    opts: &SwarmOptions,
    progress: crate::engine::Progress<'_>,
) -> anyhow::Result<RunOutcome> {
    let interrupt = install_interrupt();
    prepare_run_folder(cfg, dir)?;
    let dir = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    let n = cfg.hunters.len();
    let run_id = new_run_id();
    let run = RunIpc::new(&run_id, n);
    // A dead earlier run with this id would have left files: they go first.
    let _ = run.remove_all();
    let bytes = codec::encode_scenario(cfg)?;
    let mut events = EventWriter::open(&dir).context("cannot create events.jsonl")?;
    let origin = Instant::now();
    let log = |events: &mut EventWriter, mut e: Event| {
        e.wall_s = origin.elapsed().as_secs_f64();
        let _ = events.write(&e);
    };
    log(
        &mut events,
        Event::new(0.0, "start")
            .with("transport", "ipc")
            .with("hunters", n)
            .with("run_id", run_id.clone()),
    );

    let result = supervise(cfg, &dir, &run, &bytes, opts, &interrupt, progress);
    // Whatever happened: no process, no file of the run is left.
    let (children, outcome) = match result {
        Ok(v) => v,
        Err((mut children, e)) => {
            stop_all(&mut children);
            let _ = run.remove_all();
            return Err(e);
        }
    };
    let removed = run.remove_all();
    let wall = origin.elapsed().as_secs_f64();
    let summary = compose_summary(cfg, &dir, wall, outcome.interrupted);
    log(
        &mut events,
        Event::new(summary.metrics.sim_time_s, "end").with("interrupted", outcome.interrupted),
    );
    runfolder::write_json(&dir, runfolder::SUMMARY_FILE, &summary)
        .context("cannot write summary.json")?;
    if let Err(e) = removed {
        tracing::warn!("could not remove the run's shared memory: {e}");
    }
    if let Some(failure) = outcome.failure {
        let codes: Vec<String> = children
            .iter()
            .map(|r| format!("{}={:?}", r.agent.name(), r.status.and_then(|s| s.code())))
            .collect();
        bail!("{failure} (exit codes: {})", codes.join(", "));
    }
    Ok(RunOutcome {
        dir: dir.to_path_buf(),
        summary,
    })
}

#[derive(Debug)]
struct Ending {
    interrupted: bool,
    failure: Option<String>,
}

type Supervised = (Vec<Running>, Ending);

fn supervise(
    cfg: &Scenario,
    dir: &Path,
    run: &RunIpc,
    scenario: &[u8],
    opts: &SwarmOptions,
    interrupt: &AtomicBool,
    progress: crate::engine::Progress<'_>,
) -> Result<Supervised, (Vec<Running>, anyhow::Error)> {
    let n = cfg.hunters.len();
    let mut children: Vec<Running> = Vec::with_capacity(n + 2);
    let agents = [Agent::World, Agent::Coordinator]
        .into_iter()
        .chain((0..n).map(Agent::Hunter));
    for agent in agents {
        match spawn(agent, &run.run_id, dir, scenario, opts) {
            Ok(r) => children.push(r),
            Err(e) => return Err((children, e)),
        }
    }
    if let Err(e) = write_pids(dir, &children) {
        return Err((children, e));
    }
    let monitor = match TickMonitor::open(run) {
        Ok(m) => m,
        Err(e) => return Err((children, e.into())),
    };
    let ticks = cfg.ticks();
    let mut ending = Ending {
        interrupted: false,
        failure: None,
    };
    loop {
        if let Ok(Some(t)) = monitor.wait(Duration::from_millis(20)) {
            progress(t.tick, ticks);
        }
        reap(&mut children);
        if interrupt.load(Ordering::Relaxed) {
            ending.interrupted = true;
            stop_all(&mut children);
            break;
        }
        let world_done = children[0].status;
        if let Some(status) = world_done {
            if !status.success() {
                ending.failure = Some(format!("the world process ended with {status}"));
            }
            // The others stop on the world's last tick; give them the grace period.
            let start = Instant::now();
            while start.elapsed() < STOP_GRACE && children.iter().any(|r| r.status.is_none()) {
                reap(&mut children);
                std::thread::sleep(Duration::from_millis(10));
            }
            stop_all(&mut children);
            break;
        }
        if let Some(dead) = children
            .iter()
            .find(|r| r.status.is_some_and(|s| !s.success()))
        {
            ending.failure = Some(format!(
                "{} ended with {}",
                dead.agent.name(),
                dead.status.map_or("?".to_string(), |s| s.to_string())
            ));
            stop_all(&mut children);
            break;
        }
    }
    drop(monitor);
    Ok((children, ending))
}

fn write_pids(dir: &Path, children: &[Running]) -> anyhow::Result<()> {
    let mut pids = serde_json::Map::new();
    pids.insert("launcher".into(), std::process::id().into());
    for r in children {
        pids.insert(r.agent.name(), r.child.id().into());
    }
    runfolder::write_json(dir, runfolder::PIDS_FILE, &pids).context("cannot write pids.json")
}

fn read_json(path: PathBuf) -> Option<serde_json::Value> {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
}

/// summary.json from the world's and the agents' statistics.
fn compose_summary(cfg: &Scenario, dir: &Path, wall_s: f64, interrupted: bool) -> Summary {
    use swarmhunt_shared::process::stats_path;
    let world = read_json(stats_path(dir, "world"));
    let metrics = world
        .as_ref()
        .and_then(|w| {
            serde_json::from_value::<swarmhunt_world::metrics::MetricsSummary>(w["metrics"].clone())
                .ok()
        })
        .unwrap_or_else(|| swarmhunt_world::World::new(cfg).metrics());
    let mut rejected = world
        .as_ref()
        .and_then(|w| w["rejected_messages"].as_u64())
        .unwrap_or(0);
    for name in
        std::iter::once("coordinator".to_string()).chain((0..cfg.hunters.len()).map(hunter_name))
    {
        rejected += read_json(stats_path(dir, &name))
            .and_then(|v| v["rejected"].as_u64())
            .unwrap_or(0);
    }
    let mut latency = serde_json::Map::new();
    if let Some(w) = &world {
        for key in ["tick_round_trip_us", "tick_jitter_us"] {
            if w[key]["count"].as_u64().unwrap_or(0) > 0 {
                latency.insert(key.trim_end_matches("_us").to_string(), w[key].clone());
            }
        }
        if let Some(m) = w["deadline_misses"].as_u64() {
            latency.insert("deadline_misses".into(), m.into());
        }
    }
    let sim = metrics.sim_time_s;
    Summary {
        scenario: cfg.name.clone(),
        seed: cfg.seed,
        transport: "ipc".into(),
        mode: serde_name(&cfg.mode),
        hunters: cfg.hunters.len(),
        planner: serde_name(&cfg.planner.kind),
        avoidance: cfg.avoidance.enabled,
        downwash_model: serde_name(&cfg.downwash.model),
        metrics,
        wall_time_s: wall_s,
        real_time_factor: if wall_s > 0.0 { sim / wall_s } else { 0.0 },
        faults: Vec::new(),
        rejected_messages: rejected,
        latency_us: latency,
        interrupted: interrupted
            || world.as_ref().is_some_and(|w| w["interrupted"] == true)
            || world.is_none(),
    }
}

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
use swarmhunt_shared::messages::RUN_STOPPING;
use swarmhunt_shared::runfolder::{self, Event, EventWriter};
use swarmhunt_shared::{Scenario, codec, hunter_name};

use crate::engine::{RunOutcome, prepare_run_folder};
use crate::summary::Summary;

/// How long children get to stop on their own before they are killed.
const STOP_GRACE: Duration = Duration::from_millis(1500);

/// Options of a multi-process run.
#[derive(Debug, Clone)]
pub struct SwarmOptions {
    /// Lockstep: per-tick wall-clock deadline for the commands.
    pub deadline_ms: u64,
    /// Restart a hunter this long (simulated s) after it died, killed by plan or by hand,
    /// unless its fault says otherwise.
    pub respawn_after_s: Option<f64>,
    /// The run's start on CLOCK_MONOTONIC (ns), set by `run_ipc`.
    pub origin_ns: u64,
}

impl Default for SwarmOptions {
    fn default() -> Self {
        Self {
            deadline_ms: 5000,
            respawn_after_s: None,
            origin_ns: 0,
        }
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
    resume: bool,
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
            cmd.arg("--origin-ns").arg(opts.origin_ns.to_string());
        }
        Agent::Coordinator => {
            cmd.arg("--origin-ns").arg(opts.origin_ns.to_string());
            if resume {
                cmd.arg("--resume");
            }
        }
        Agent::Hunter(i) => {
            cmd.arg("--id").arg(i.to_string());
        }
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
    /// Its death has been dealt with.
    handled: bool,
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
    resume: bool,
    agent: Agent,
    run_id: &str,
    run_dir: &Path,
    scenario: &[u8],
    opts: &SwarmOptions,
) -> anyhow::Result<Running> {
    let mut cmd = agent_command(agent, run_id, run_dir, opts, resume)?;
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
        handled: false,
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
    let origin_ns = swarmhunt_shared::clock::monotonic_ns();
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

    let mut opts = opts.clone();
    opts.origin_ns = origin_ns;
    let mut sup_log = Log {
        events: &mut events,
        origin_ns,
    };
    let result = supervise(
        cfg,
        &dir,
        &run,
        &bytes,
        &opts,
        &interrupt,
        progress,
        &mut sup_log,
    );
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
    let summary = compose_summary(cfg, &dir, wall, outcome.interrupted, outcome.last_sim_s);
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
    /// The last simulated time the launcher saw.
    last_sim_s: f64,
}

type Supervised = (Vec<Running>, Ending);

/// A kill the launcher has to do at a simulated time, and what to do after it.
#[derive(Debug, Clone)]
struct PlannedKill {
    agent: String,
    at_s: f64,
    respawn_after_s: Option<f64>,
}

/// Everything the supervisor logs goes through here, with wall time from the run's origin.
struct Log<'a> {
    events: &'a mut EventWriter,
    origin_ns: u64,
}

impl Log<'_> {
    fn event(&mut self, mut e: Event) {
        e.wall_s =
            swarmhunt_shared::clock::monotonic_ns().saturating_sub(self.origin_ns) as f64 / 1e9;
        let _ = self.events.write(&e);
    }
}

fn agent_of(name: &str, hunters: usize) -> Option<Agent> {
    match name {
        "world" => Some(Agent::World),
        "coordinator" => Some(Agent::Coordinator),
        _ => name
            .strip_prefix("hunter-")
            .and_then(|i| i.parse().ok())
            .filter(|i| *i < hunters)
            .map(Agent::Hunter),
    }
}

#[allow(clippy::too_many_arguments)]
fn supervise(
    cfg: &Scenario,
    dir: &Path,
    run: &RunIpc,
    scenario: &[u8],
    opts: &SwarmOptions,
    interrupt: &AtomicBool,
    progress: crate::engine::Progress<'_>,
    log: &mut Log<'_>,
) -> Result<Supervised, (Vec<Running>, anyhow::Error)> {
    let n = cfg.hunters.len();
    let mut children: Vec<Running> = Vec::with_capacity(n + 2);
    let agents = [Agent::World, Agent::Coordinator]
        .into_iter()
        .chain((0..n).map(Agent::Hunter));
    for agent in agents {
        match spawn(false, agent, &run.run_id, dir, scenario, opts) {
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
    let mut kills: Vec<PlannedKill> = cfg
        .faults
        .iter()
        .map(|f| PlannedKill {
            agent: f.agent.clone(),
            at_s: f.at_s,
            respawn_after_s: f.respawn_after_s.or(opts.respawn_after_s),
        })
        .collect();
    kills.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    // (agent, simulated time to restart it at)
    let mut respawns: Vec<(Agent, f64)> = Vec::new();
    // Deaths the launcher caused, so they are not also reported as unexpected.
    let mut killed_by_plan: Vec<u32> = Vec::new();
    let ticks = cfg.ticks();
    let mut sim_t = 0.0;
    let mut stopping = false;
    let mut ending = Ending {
        interrupted: false,
        failure: None,
        last_sim_s: 0.0,
    };
    let index = |children: &[Running], agent: Agent| children.iter().position(|r| r.agent == agent);
    loop {
        if let Ok(Some(t)) = monitor.wait_tick(Duration::from_millis(20)) {
            sim_t = t.sim_time_s;
            stopping |= t.run_state == RUN_STOPPING;
            progress(t.tick, ticks);
        }
        // Planned kills due at this simulated time (the world holds the tick until it is done).
        while !stopping && kills.first().is_some_and(|k| k.at_s <= sim_t + 1e-9) {
            let k = kills.remove(0);
            let Some(agent) = agent_of(&k.agent, n) else {
                continue;
            };
            let Some(i) = index(&children, agent) else {
                continue;
            };
            let r = &mut children[i];
            if r.status.is_none() {
                let pid = r.child.id();
                let _ = r.child.kill();
                r.status = r.child.wait().ok();
                killed_by_plan.push(pid);
                log.event(
                    Event::new(sim_t, "kill")
                        .with("agent", k.agent.clone())
                        .with("pid", pid)
                        .with("signal", "SIGKILL"),
                );
                if agent == Agent::World {
                    ending.failure = Some("the world process was killed".into());
                }
                // The planned time, as the world computes it, not the time it was seen.
                if let (Agent::Hunter(_), Some(after)) = (agent, k.respawn_after_s) {
                    respawns.push((agent, k.at_s + after));
                }
            }
        }
        reap(&mut children);
        if interrupt.load(Ordering::Relaxed) {
            ending.interrupted = true;
            stop_all(&mut children);
            break;
        }
        if let Some(status) = children[0].status {
            if !status.success() && ending.failure.is_none() {
                ending.failure = Some(format!("the world process ended with {status}"));
            }
            // The others stop on the world's last tick, or within a second of its death.
            let start = Instant::now();
            while start.elapsed() < STOP_GRACE && children.iter().any(|r| r.status.is_none()) {
                reap(&mut children);
                std::thread::sleep(Duration::from_millis(10));
            }
            stop_all(&mut children);
            break;
        }
        // Agents that died: the swarm carries on; the coordinator always comes back. Once the
        // world has said the run is over, agents leaving is the normal ending, not a fault.
        if let Ok(Some(t)) = monitor.wait_tick(Duration::ZERO) {
            sim_t = t.sim_time_s;
            stopping |= t.run_state == RUN_STOPPING;
        }
        for r in children.iter_mut().skip(1) {
            let Some(status) = r.status else {
                continue;
            };
            if r.handled {
                continue;
            }
            r.handled = true;
            if stopping {
                continue;
            }
            let agent = r.agent;
            let pid = r.child.id();
            if !killed_by_plan.contains(&pid) {
                log.event(
                    Event::new(sim_t, "exit")
                        .with("agent", agent.name())
                        .with("pid", pid)
                        .with("status", status.to_string()),
                );
                if let (Agent::Hunter(_), Some(after)) = (agent, opts.respawn_after_s) {
                    respawns.push((agent, sim_t + after));
                }
            }
            // Free the dead node's resources so its successor finds its ports' slots.
            let _ = run.clean_dead_nodes();
            if agent == Agent::Coordinator {
                respawns.push((agent, sim_t));
            }
        }
        // Restarts that are due.
        let due: Vec<(Agent, f64)> = respawns
            .iter()
            .copied()
            .filter(|(_, at)| *at <= sim_t + 1e-9)
            .collect();
        respawns.retain(|(_, at)| *at > sim_t + 1e-9);
        for (agent, _) in due {
            let resume = agent == Agent::Coordinator;
            match spawn(resume, agent, &run.run_id, dir, scenario, opts) {
                Ok(r) => {
                    log.event(
                        Event::new(sim_t, "respawn")
                            .with("agent", agent.name())
                            .with("pid", r.child.id()),
                    );
                    if let Some(i) = index(&children, agent) {
                        children[i] = r;
                    }
                    if let Err(e) = write_pids(dir, &children) {
                        return Err((children, e));
                    }
                }
                Err(e) => return Err((children, e)),
            }
        }
    }
    drop(monitor);
    ending.last_sim_s = sim_t;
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

/// One record per fault of the run (planned kill, or a death the launcher saw), with what
/// followed it in events.jsonl: detection (and its latency), failsafe, re-formation, respawn,
/// rejoin and the next capture.
pub fn faults_from_events(dir: &Path) -> Vec<serde_json::Value> {
    use serde_json::{Value, json};
    let text = std::fs::read_to_string(dir.join(runfolder::EVENTS_FILE)).unwrap_or_default();
    let mut events: Vec<Value> = text
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    events.sort_by(|a, b| {
        let key = |v: &Value| {
            (
                v["t"].as_f64().unwrap_or(0.0),
                v["wall_s"].as_f64().unwrap_or(0.0),
            )
        };
        key(a)
            .partial_cmp(&key(b))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let is = |e: &Value, kind: &str| e["event"] == kind;
    let mut faults = Vec::new();
    for (k, e) in events.iter().enumerate() {
        if !(is(e, "kill") || is(e, "exit")) {
            continue;
        }
        let agent = e["agent"].as_str().unwrap_or("").to_string();
        let (t0, w0) = (
            e["t"].as_f64().unwrap_or(0.0),
            e["wall_s"].as_f64().unwrap_or(0.0),
        );
        // What followed the fault in simulated time. Events of the same tick may carry a wall
        // time a little before the kill's (the world can see the node gone before the launcher
        // has written its kill line), so they count as after it too.
        let after: Vec<&Value> = events
            .iter()
            .enumerate()
            .filter(|(j, x)| *j != k && x["t"].as_f64().unwrap_or(0.0) >= t0 - 1e-9)
            .map(|(_, x)| x)
            .collect();
        let find = |pred: &dyn Fn(&Value) -> bool| after.iter().copied().find(|x| pred(x));
        let of_agent = |x: &Value| x["agent"] == agent.as_str();
        // A hunter's loss is detected by the coordinator; the coordinator's by the world.
        let detection = if agent.starts_with("hunter-") {
            find(&|x| is(x, "detection") && of_agent(x))
        } else {
            find(&|x| is(x, "lost") && of_agent(x))
        };
        let when = |x: Option<&Value>| x.map(|v| json!({ "t": v["t"], "wall_s": v["wall_s"] }));
        let latency = detection.map(|d| {
            json!({
                "sim_s": d["t"].as_f64().unwrap_or(0.0) - t0,
                "wall_ms": (d["wall_s"].as_f64().unwrap_or(0.0) - w0) * 1000.0,
            })
        });
        let reform = find(&|x| is(x, "assignment") || is(x, "resume"));
        let respawn = find(&|x| is(x, "respawn") && of_agent(x));
        let rejoin = find(&|x| is(x, "rejoin") && of_agent(x));
        let recapture = find(&|x| is(x, "capture") || is(x, "recapture"));
        faults.push(json!({
            "agent": agent,
            "kind": if is(e, "kill") { "planned kill" } else { "died" },
            "t": t0,
            "wall_s": w0,
            "detection": when(detection),
            "detection_latency": latency,
            "failsafe": when(find(&|x| is(x, "failsafe") && of_agent(x))),
            "reformation": reform.map(|r| json!({ "t": r["t"], "epoch": r["epoch"] })),
            "respawn": when(respawn),
            "rejoin": when(rejoin),
            "recapture": when(recapture),
            "kill_to_recapture_s": recapture.map(|r| r["t"].as_f64().unwrap_or(0.0) - t0),
        }));
    }
    faults
}

/// summary.json from the world's and the agents' statistics.
fn compose_summary(
    cfg: &Scenario,
    dir: &Path,
    wall_s: f64,
    interrupted: bool,
    last_sim_s: f64,
) -> Summary {
    use swarmhunt_shared::process::stats_path;
    let world = read_json(stats_path(dir, "world"));
    let metrics = world
        .as_ref()
        .and_then(|w| {
            serde_json::from_value::<swarmhunt_world::metrics::MetricsSummary>(w["metrics"].clone())
                .ok()
        })
        .unwrap_or_else(|| {
            // The world died before it could report: what is known is how far it got.
            let mut m = swarmhunt_world::World::new(cfg).metrics();
            m.sim_time_s = last_sim_s;
            m
        });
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
    let mut latency = read_json(dir.join(runfolder::LATENCY_FILE))
        .map(|l| crate::summary::latency_digest(&l))
        .unwrap_or_default();
    if let Some(w) = &world {
        for key in ["tick_round_trip_us", "tick_jitter_us"] {
            let hop = key.trim_end_matches("_us");
            if w[key]["count"].as_u64().unwrap_or(0) > 0 && !latency.contains_key(hop) {
                latency.insert(hop.to_string(), w[key].clone());
            }
        }
        if let Some(m) = w["deadline_misses"].as_u64() {
            latency.insert("deadline_misses".into(), m.into());
        }
    }
    let mut s = Summary::new(cfg, "ipc", metrics, wall_s);
    s.faults = faults_from_events(dir);
    s.rejected_messages = rejected;
    s.latency_us = latency;
    s.interrupted = interrupted || world.as_ref().is_none_or(|w| w["interrupted"] == true);
    s
}

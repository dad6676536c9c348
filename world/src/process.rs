//! The `swarmhunt-world` process: the world node over iceoryx2. It waits for every agent's
//! hello, then runs the ticks — in lockstep (wait for every command, or a wall-clock deadline)
//! or in real time (paced by the wall clock, commands applied from the physics step after they
//! arrive) — and writes trajectory.csv, its events and `agents/world.json`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::Parser;
use serde::Serialize;
use swarmhunt_shared::clock::monotonic_ns;
use swarmhunt_shared::ipc::{RunIpc, WorldEndpoint};
use swarmhunt_shared::latency::{LatencyBook, LatencyHist, Percentiles, hop};
use swarmhunt_shared::messages::{Hello, RUN_RUNNING, RUN_STOPPING, Role};
use swarmhunt_shared::process::{StopFlag, die_with_parent, scenario_from_stdin, write_stats};
use swarmhunt_shared::runfolder::{Event, Recorder};
use swarmhunt_shared::scenario::Mode;
use swarmhunt_shared::transport::WorldPort;

use crate::metrics::MetricsSummary;
use crate::node::{WorldNode, record_tick_latency};

/// The world process of a swarmhunt run (started by `swarmhunt run`; the scenario comes on stdin).
#[derive(Debug, Clone, Parser)]
#[command(name = "swarmhunt-world", version)]
pub struct WorldArgs {
    /// The run's id: names its iceoryx2 prefix and root.
    #[arg(long)]
    pub run_id: String,
    /// The run folder to write into.
    #[arg(long)]
    pub run_dir: PathBuf,
    /// Lockstep: how long to wait for the commands of one tick before going on without them.
    #[arg(long, default_value_t = 5000)]
    pub deadline_ms: u64,
    /// How long to wait for every agent's hello at the start.
    #[arg(long, default_value_t = 30_000)]
    pub start_timeout_ms: u64,
    /// The run's start on CLOCK_MONOTONIC (ns): event wall times count from it.
    #[arg(long)]
    pub origin_ns: Option<u64>,
}

/// What the world leaves in `agents/world.json` for the launcher's summary.
#[derive(Debug, Clone, Serialize)]
pub struct WorldStats {
    pub metrics: MetricsSummary,
    pub ticks: u64,
    pub rejected_messages: u64,
    pub deadline_misses: u64,
    pub interrupted: bool,
    /// Publish of tick k to the last command of k (lockstep), µs.
    pub tick_round_trip_us: Percentiles,
    /// Actual minus scheduled tick start (real time), µs.
    pub tick_jitter_us: Percentiles,
    pub wall_time_s: f64,
}

/// Runs the world with parsed arguments; returns the exit code.
pub fn run_main(args: WorldArgs) -> i32 {
    crate::process::init_tracing();
    die_with_parent();
    match run(&args) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("world: {e:#}");
            1
        }
    }
}

pub use swarmhunt_shared::process::init_tracing;

fn run(args: &WorldArgs) -> anyhow::Result<()> {
    let stop = StopFlag::install();
    let cfg = scenario_from_stdin()?;
    let n = cfg.hunters.len();
    let run = RunIpc::new(&args.run_id, n);
    let mut ep = WorldEndpoint::open(&run).context("opening the world's services")?;
    // Event wall times count from the launcher's start, as in every process of the run.
    let since_origin = args
        .origin_ns
        .map_or(0, |o| monotonic_ns().saturating_sub(o));
    let origin = Instant::now()
        .checked_sub(Duration::from_nanos(since_origin))
        .unwrap_or_else(Instant::now);
    let mut rec = Recorder::create(&args.run_dir, origin).context("creating trajectory.csv")?;
    let mut node = WorldNode::new(&cfg);

    wait_for_hellos(
        &mut ep,
        n,
        Duration::from_millis(args.start_timeout_ms),
        &stop,
    )?;
    rec.event(
        Event::new(0.0, "world_start").with("mode", format!("{:?}", cfg.mode).to_lowercase()),
    )?;

    let ticks = cfg.ticks();
    let mut faults = PlannedKills::new(&cfg);
    let deadline = Duration::from_millis(args.deadline_ms);
    let mut round_trip = LatencyHist::new();
    let mut book = LatencyBook::default();
    let mut jitter = LatencyHist::new();
    let mut deadline_misses = 0;
    let mut interrupted = false;
    let dt = Duration::try_from_secs_f64(cfg.control_dt_s).context("control_dt_s")?;
    let h = Duration::try_from_secs_f64(cfg.physics_dt_s).context("physics_dt_s")?;
    let substeps = cfg.physics_substeps();
    let start = Instant::now();

    for k in 0..ticks {
        if stop.stopped() {
            interrupted = true;
            break;
        }
        rec.rows(&node.world().rows())?;
        match cfg.mode {
            Mode::Lockstep => {
                node.begin_tick(&mut ep, RUN_RUNNING)?;
                let published = Instant::now();
                // A planned kill at this tick: hold the tick until the launcher has done it, so
                // the fault lands at its simulated time however fast lockstep runs.
                let now_t = node.world().time_s();
                for victim in faults.due(now_t) {
                    await_death(&run, &victim, &ep, Duration::from_secs(3))?;
                    lose(&mut node, &victim, "planned kill", &mut rec)?;
                    if victim == "coordinator" {
                        // The launcher restarts it at once: hold the tick until it is up.
                        await_hello(&mut ep, &mut node, &victim, Duration::from_secs(10))?;
                    }
                }
                for back in faults.respawns_due(now_t) {
                    await_hello(&mut ep, &mut node, &back, Duration::from_secs(10))?;
                }
                let mut last_sweep = published;
                loop {
                    node.collect(&mut ep)?;
                    welcome_back(&mut ep, &mut node)?;
                    if node.complete() {
                        let rtt = published.elapsed().as_nanos() as u64;
                        round_trip.record_ns(rtt);
                        book.record(hop::TICK_ROUND_TRIP, "world", rtt);
                        let slowest = node
                            .pending()
                            .iter()
                            .flatten()
                            .map(|c| c.stage_ns.iter().fold(0u64, |a, b| a.saturating_add(*b)))
                            .max();
                        book.record(
                            hop::TICK_OVERHEAD,
                            "world",
                            rtt.saturating_sub(slowest.unwrap_or(0)),
                        );
                        break;
                    }
                    let waited = published.elapsed();
                    // Something is late: is its process still there?
                    if waited >= SWEEP_AFTER && last_sweep.elapsed() >= SWEEP_AFTER {
                        let (hunters, assignment) = node.missing();
                        sweep(&run, &mut node, &mut rec, hunters, assignment)?;
                        last_sweep = Instant::now();
                        continue;
                    }
                    if waited >= deadline || stop.stopped() {
                        deadline_misses += 1;
                        let missing: Vec<String> = node
                            .missing()
                            .0
                            .into_iter()
                            .map(swarmhunt_shared::hunter_name)
                            .collect();
                        rec.event(
                            Event::new(node.world().time_s(), "deadline_miss")
                                .with("missing", missing),
                        )?;
                        break;
                    }
                    ep.wait_inbox((deadline - waited).min(SWEEP_AFTER))?;
                }
                let cmds: Vec<_> = node.pending().iter().flatten().copied().collect();
                record_tick_latency(&mut book, &cmds, node.assignment());
                rec.events(node.end_tick())?;
            }
            Mode::Realtime => {
                let scheduled = start + dt * k as u32;
                sleep_until(&ep, scheduled)?;
                book.record(
                    hop::TICK_JITTER,
                    "world",
                    Instant::now()
                        .saturating_duration_since(scheduled)
                        .as_nanos() as u64,
                );
                jitter.record_ns(
                    Instant::now()
                        .saturating_duration_since(scheduled)
                        .as_nanos() as u64,
                );
                // Whoever stayed silent through the last period: is its process still there?
                welcome_back(&mut ep, &mut node)?;
                let silent = node.silent_hunters();
                if k > 0 && !silent.is_empty() {
                    sweep(&run, &mut node, &mut rec, silent, false)?;
                }
                node.begin_tick(&mut ep, RUN_RUNNING)?;
                node.begin_period_realtime();
                for s in 0..substeps {
                    let at = scheduled + h * s;
                    // Sleep until this physics step, taking in whatever arrives meanwhile.
                    loop {
                        let applied = node.collect_realtime(&mut ep)?;
                        record_tick_latency(&mut book, &applied, None);
                        let now = Instant::now();
                        if now >= at {
                            break;
                        }
                        ep.wait_inbox(at - now)?;
                    }
                    node.substep(s);
                }
                let applied = node.collect_realtime(&mut ep)?;
                record_tick_latency(&mut book, &applied, node.assignment());
                rec.events(node.end_period_realtime())?;
            }
        }
        let _ = k;
    }
    rec.rows(&node.world().rows())?;
    // Tell everyone the run is over.
    let last = node.world().tick();
    ep.publish_tick(&swarmhunt_shared::messages::TickMsg {
        tick: last,
        sim_time_s: node.world().time_s(),
        t_send_ns: monotonic_ns(),
        run_state: RUN_STOPPING,
        lost: 0,
    })?;
    rec.event(Event::new(node.world().time_s(), "world_end").with("interrupted", interrupted))?;
    rec.finish()?;
    let stats = WorldStats {
        metrics: node.world().metrics(),
        ticks: node.world().tick(),
        rejected_messages: node.rejected + ep.rejected(),
        deadline_misses,
        interrupted,
        tick_round_trip_us: round_trip.percentiles_us(),
        tick_jitter_us: jitter.percentiles_us(),
        wall_time_s: start.elapsed().as_secs_f64(),
    };
    write_stats(&args.run_dir, "world", &stats)?;
    let mut latency = book.to_json();
    latency["transport"] = "ipc".into();
    latency["mode"] = format!("{:?}", cfg.mode).to_lowercase().into();
    latency["ticks"] = node.world().tick().into();
    swarmhunt_shared::runfolder::write_json(
        &args.run_dir,
        swarmhunt_shared::runfolder::LATENCY_FILE,
        &latency,
    )?;
    Ok(())
}

/// How long a late command may be before the world checks on its sender's process.
const SWEEP_AFTER: Duration = Duration::from_millis(2);

/// The scenario's planned kills and respawns, in time order, each handled once.
#[derive(Debug)]
struct PlannedKills {
    kills: Vec<(f64, String)>,
    respawns: Vec<(f64, String)>,
}

impl PlannedKills {
    fn new(cfg: &swarmhunt_shared::Scenario) -> Self {
        let mut kills: Vec<(f64, String)> = cfg
            .faults
            .iter()
            .map(|f| (f.at_s, f.agent.clone()))
            .collect();
        let mut respawns: Vec<(f64, String)> = cfg
            .faults
            .iter()
            .filter(|f| f.agent.starts_with("hunter-"))
            .filter_map(|f| f.respawn_after_s.map(|r| (f.at_s + r, f.agent.clone())))
            .collect();
        kills.sort_by(|a, b| a.0.total_cmp(&b.0));
        respawns.sort_by(|a, b| a.0.total_cmp(&b.0));
        Self { kills, respawns }
    }

    fn take_due(list: &mut Vec<(f64, String)>, t: f64) -> Vec<String> {
        let n = list.iter().take_while(|(at, _)| *at <= t + 1e-9).count();
        list.drain(..n).map(|(_, a)| a).collect()
    }

    /// The agents to be killed at simulated time `t`.
    fn due(&mut self, t: f64) -> Vec<String> {
        Self::take_due(&mut self.kills, t)
    }

    /// The hunters to be restarted at simulated time `t`.
    fn respawns_due(&mut self, t: f64) -> Vec<String> {
        Self::take_due(&mut self.respawns, t)
    }
}

/// Hellos from restarted agents: hand them the tick in progress and expect them again.
fn welcome_back(ep: &mut WorldEndpoint, node: &mut WorldNode) -> anyhow::Result<()> {
    let mut hellos = Vec::new();
    ep.receive_hellos(&mut hellos)?;
    for h in hellos {
        greet(ep, node, &h)?;
    }
    Ok(())
}

fn greet(ep: &mut WorldEndpoint, node: &mut WorldNode, h: &Hello) -> anyhow::Result<()> {
    match h.role() {
        Some(Role::Hunter) if node.is_lost(h.id as usize) => {
            ep.reconnect(Some(h.id as usize))?;
            node.mark_found(h.id as usize);
        }
        Some(Role::Coordinator) if node.coordinator_lost() => ep.reconnect(None)?,
        _ => {}
    }
    Ok(())
}

/// Holds the current tick until `agent` (restarted) says hello, at most `limit`.
fn await_hello(
    ep: &mut WorldEndpoint,
    node: &mut WorldNode,
    agent: &str,
    limit: Duration,
) -> anyhow::Result<()> {
    let want = |h: &Hello| match (agent, h.role()) {
        ("coordinator", role) => role == Some(Role::Coordinator),
        (_, role) => {
            role == Some(Role::Hunter) && swarmhunt_shared::hunter_name(h.id as usize) == agent
        }
    };
    let start = Instant::now();
    let mut hellos = Vec::new();
    while start.elapsed() < limit {
        hellos.clear();
        ep.receive_hellos(&mut hellos)?;
        let mut found = false;
        for h in &hellos {
            greet(ep, node, h)?;
            found |= want(h);
        }
        if found {
            return Ok(());
        }
        ep.wait_inbox(Duration::from_millis(5))?;
    }
    Ok(())
}

/// Waits until `agent`'s node is no longer alive (at most `limit`).
fn await_death(
    run: &RunIpc,
    agent: &str,
    ep: &WorldEndpoint,
    limit: Duration,
) -> anyhow::Result<()> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if !run.nodes()?.is_alive(agent) {
            return Ok(());
        }
        ep.wait_inbox(Duration::from_millis(2))?;
    }
    Ok(())
}

/// Marks `agent` as gone in the world and logs it.
fn lose(node: &mut WorldNode, agent: &str, how: &str, rec: &mut Recorder) -> anyhow::Result<()> {
    let t = node.world().time_s();
    if agent == "coordinator" {
        if !node.coordinator_lost() {
            node.mark_coordinator_lost();
            rec.event(Event::new(t, "lost").with("agent", agent).with("via", how))?;
        }
    } else if let Some(i) = agent
        .strip_prefix("hunter-")
        .and_then(|i| i.parse::<usize>().ok())
        && !node.is_lost(i)
    {
        node.mark_lost(i);
        rec.event(Event::new(t, "lost").with("agent", agent).with("via", how))?;
    }
    Ok(())
}

/// Looks at the node states of `hunters` (and the coordinator's if `coordinator`); the dead
/// are marked lost.
fn sweep(
    run: &RunIpc,
    node: &mut WorldNode,
    rec: &mut Recorder,
    hunters: Vec<usize>,
    coordinator: bool,
) -> anyhow::Result<()> {
    let nodes = run.nodes()?;
    let alive = |name: &str| nodes.is_alive(name);
    for i in hunters {
        let name = swarmhunt_shared::hunter_name(i);
        if !alive(&name) {
            lose(node, &name, "node state", rec)?;
        }
    }
    if coordinator && !alive("coordinator") {
        lose(node, "coordinator", "node state", rec)?;
    }
    Ok(())
}

fn sleep_until(ep: &WorldEndpoint, at: Instant) -> anyhow::Result<()> {
    loop {
        let now = Instant::now();
        if now >= at {
            return Ok(());
        }
        ep.wait_inbox(at - now)?;
    }
}

/// The start barrier: every hunter and the coordinator have their ports open.
fn wait_for_hellos(
    ep: &mut WorldEndpoint,
    hunters: usize,
    timeout: Duration,
    stop: &StopFlag,
) -> anyhow::Result<()> {
    let mut seen_hunters = vec![false; hunters];
    let mut seen_coordinator = false;
    let mut hellos: Vec<Hello> = Vec::new();
    let start = Instant::now();
    loop {
        hellos.clear();
        ep.receive_hellos(&mut hellos)?;
        for h in &hellos {
            match h.role() {
                Some(Role::Hunter) if (h.id as usize) < hunters => {
                    seen_hunters[h.id as usize] = true;
                }
                Some(Role::Coordinator) => seen_coordinator = true,
                _ => {}
            }
        }
        if seen_coordinator && seen_hunters.iter().all(|s| *s) {
            return Ok(());
        }
        if start.elapsed() > timeout || stop.stopped() {
            let mut missing: Vec<String> = (0..hunters)
                .filter(|&i| !seen_hunters[i])
                .map(swarmhunt_shared::hunter_name)
                .collect();
            if !seen_coordinator {
                missing.push("coordinator".into());
            }
            bail!("agents never came up: {}", missing.join(", "));
        }
        ep.wait_inbox(Duration::from_millis(20))?;
    }
}

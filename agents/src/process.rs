//! The `swarmhunt-hunter` and `swarmhunt-coordinator` processes: the hunter and coordinator
//! nodes over iceoryx2. Each opens its ports, repeats its hello until the first tick, then
//! sleeps on the tick event and computes each tick it is woken for. It ends on the world's
//! stopping tick, on SIGINT/SIGTERM, or — within a second — when the world's node is gone.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Parser;
use serde::Serialize;
use swarmhunt_shared::clock::monotonic_ns;
use swarmhunt_shared::ipc::{CoordinatorEndpoint, HunterEndpoint, RunIpc, TickSource};
use swarmhunt_shared::messages::{RUN_STOPPING, STAGE_PLANNING, TickMsg};
use swarmhunt_shared::process::{StopFlag, die_with_parent, scenario_from_stdin, write_stats};
use swarmhunt_shared::runfolder::EventWriter;
use swarmhunt_shared::{Scenario, hunter_name};

use crate::coordinator::CoordinatorNode;
use crate::hunter::{HunterNode, Rejected};
use crate::timing::ClockTimer;

/// How long an agent waits for a tick before it checks that the world is still there.
const WORLD_CHECK_AFTER: Duration = Duration::from_millis(200);

/// A hunter process of a swarmhunt run (started by `swarmhunt run`; the scenario comes on stdin).
#[derive(Debug, Clone, Parser)]
#[command(name = "swarmhunt-hunter", version)]
pub struct HunterArgs {
    #[arg(long)]
    pub run_id: String,
    #[arg(long)]
    pub run_dir: PathBuf,
    /// Which hunter (0-based).
    #[arg(long)]
    pub id: usize,
}

/// The coordinator process of a swarmhunt run.
#[derive(Debug, Clone, Parser)]
#[command(name = "swarmhunt-coordinator", version)]
pub struct CoordinatorArgs {
    #[arg(long)]
    pub run_id: String,
    #[arg(long)]
    pub run_dir: PathBuf,
    /// Restarted mid-run: gather the hunters' states before re-forming.
    #[arg(long)]
    pub resume: bool,
    /// The run's start on CLOCK_MONOTONIC (ns): event wall times count from it.
    #[arg(long)]
    pub origin_ns: Option<u64>,
}

/// Seconds since `origin_ns` on CLOCK_MONOTONIC.
fn wall_s(origin_ns: u64) -> f64 {
    monotonic_ns().saturating_sub(origin_ns) as f64 / 1e9
}

#[derive(Debug, Clone, Serialize)]
struct HunterStats {
    ticks: u64,
    rejected: u64,
    rejected_by_port: RejectedJson,
}

#[derive(Debug, Clone, Serialize)]
struct RejectedJson {
    observations: u64,
    states: u64,
    assignments: u64,
    ticks: u64,
}

#[derive(Debug, Clone, Serialize)]
struct CoordinatorStats {
    ticks: u64,
    rejected: u64,
}

pub use swarmhunt_shared::process::init_tracing;

fn exit_code(name: &str, r: anyhow::Result<()>) -> i32 {
    match r {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("{name}: {e:#}");
            1
        }
    }
}

pub fn hunter_main(args: HunterArgs) -> i32 {
    init_tracing();
    die_with_parent();
    exit_code(&hunter_name(args.id), run_hunter(&args))
}

pub fn coordinator_main(args: CoordinatorArgs) -> i32 {
    init_tracing();
    die_with_parent();
    exit_code("coordinator", run_coordinator(&args))
}

/// Is the world's node still alive? (Absent counts as gone once the run has started.)
fn world_alive(run: &RunIpc) -> bool {
    run.nodes()
        .map(|nodes| nodes.is_alive("world"))
        .unwrap_or(true)
}

/// Accepts ticks that move forward; counts the others.
#[derive(Debug, Default)]
struct TickGate {
    last: Option<u64>,
    rejected: u64,
}

impl TickGate {
    fn accept(&mut self, t: &TickMsg, ticks: u64) -> bool {
        let fresh =
            t.sim_time_s.is_finite() && t.tick <= ticks && self.last.is_none_or(|l| t.tick > l);
        if fresh || t.run_state == RUN_STOPPING {
            self.last = Some(t.tick);
            true
        } else {
            self.rejected += 1;
            false
        }
    }
}

/// The loop of every agent process: hello until the first tick, then `on_tick` once per new
/// tick. It ends on the world's stopping tick, on SIGINT/SIGTERM, or when the world's node is
/// gone after a quiet spell. Returns how many ticks were rejected (stale or malformed).
fn drive<E: TickSource>(
    ep: &mut E,
    run: &RunIpc,
    stop: &StopFlag,
    ticks: u64,
    mut on_tick: impl FnMut(&mut E, &TickMsg) -> anyhow::Result<()>,
) -> anyhow::Result<u64> {
    let mut gate = TickGate::default();
    let mut quiet_since = Instant::now();
    let mut started = false;
    while !stop.stopped() {
        let wait = if started {
            Duration::from_millis(100)
        } else {
            Duration::from_millis(20)
        };
        match ep.wait_tick(wait)? {
            Some(t) if gate.accept(&t, ticks) => {
                started = true;
                quiet_since = Instant::now();
                if t.run_state == RUN_STOPPING {
                    break;
                }
                on_tick(ep, &t)?;
            }
            Some(_) => {}
            None if !started => ep.say_hello()?,
            None => {
                if quiet_since.elapsed() >= WORLD_CHECK_AFTER {
                    if !world_alive(run) {
                        anyhow::bail!("the world is gone; stopping");
                    }
                    quiet_since = Instant::now();
                }
            }
        }
    }
    Ok(gate.rejected)
}

fn check_scenario(cfg: &Scenario, id: Option<usize>) -> anyhow::Result<()> {
    if let Some(id) = id
        && id >= cfg.hunters.len()
    {
        anyhow::bail!("--id {id}: the scenario has {} hunters", cfg.hunters.len());
    }
    Ok(())
}

fn run_hunter(args: &HunterArgs) -> anyhow::Result<()> {
    let stop = StopFlag::install();
    let cfg = scenario_from_stdin()?;
    check_scenario(&cfg, Some(args.id))?;
    let run = RunIpc::new(&args.run_id, cfg.hunters.len());
    let mut ep = HunterEndpoint::open(&run, args.id).context("opening the hunter's services")?;
    let mut node = HunterNode::new(&cfg, args.id as u32);
    let delay = Duration::from_secs_f64(cfg.hunters[args.id].compute_delay_ms / 1000.0);
    let mut computed = 0;
    let rejected_ticks = drive(&mut ep, &run, &stop, cfg.ticks(), |ep, t| {
        let mut timer = ClockTimer::start(monotonic_ns).with_delay(STAGE_PLANNING, delay);
        if node.on_tick(t, ep, &mut timer)?.is_some() {
            computed += 1;
        }
        Ok(())
    })?;
    let Rejected {
        observations,
        states,
        assignments,
    } = node.rejected;
    let stats = HunterStats {
        ticks: computed,
        rejected: node.rejected.total() + rejected_ticks + ep.rejected(),
        rejected_by_port: RejectedJson {
            observations,
            states: states + ep.rejected(),
            assignments,
            ticks: rejected_ticks,
        },
    };
    write_stats(&args.run_dir, &hunter_name(args.id), &stats)?;
    Ok(())
}

fn run_coordinator(args: &CoordinatorArgs) -> anyhow::Result<()> {
    let stop = StopFlag::install();
    let cfg = scenario_from_stdin()?;
    check_scenario(&cfg, None)?;
    let run = RunIpc::new(&args.run_id, cfg.hunters.len());
    let mut ep = CoordinatorEndpoint::open(&run).context("opening the coordinator's services")?;
    let mut node = if args.resume {
        CoordinatorNode::resuming(&cfg)
    } else {
        CoordinatorNode::new(&cfg)
    };
    let mut events = EventWriter::open(&args.run_dir).context("opening events.jsonl")?;
    let origin = args.origin_ns.unwrap_or_else(monotonic_ns);
    let mut computed = 0;
    let rejected_ticks = drive(&mut ep, &run, &stop, cfg.ticks(), |ep, t| {
        // Someone's state of the last tick is missing: is its process still there?
        let stale = node.stale_hunters(t.tick, ep)?;
        if !stale.is_empty()
            && let Ok(nodes) = run.nodes()
        {
            for i in stale {
                if !nodes.is_alive(&hunter_name(i)) {
                    node.set_node_dead(i);
                }
            }
        }
        for mut e in node.on_tick(t, ep)? {
            e.wall_s = wall_s(origin);
            events.write(&e)?;
        }
        computed += 1;
        Ok(())
    })?;
    write_stats(
        &args.run_dir,
        "coordinator",
        &CoordinatorStats {
            ticks: computed,
            rejected: node.rejected + rejected_ticks + ep.rejected(),
        },
    )?;
    Ok(())
}

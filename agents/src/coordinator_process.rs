//! The `swarmhunt-coordinator` process: the coordinator node over iceoryx2, driven by the
//! agents' tick loop. It checks on hunters whose state is missing, writes its events to
//! events.jsonl and leaves its tick count and rejects in `agents/coordinator.json`.

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use swarmhunt_shared::AgentId;
use swarmhunt_shared::clock::RunClock;
use swarmhunt_shared::ipc::{CoordinatorEndpoint, RunIpc, TickSource, Way};
use swarmhunt_shared::process::{StopFlag, run_process, scenario_from_stdin};
use swarmhunt_shared::runfolder::write_stats;
use swarmhunt_shared::runfolder::{CoordinatorStats, EventWriter};

use crate::coordinator::CoordinatorTask;
use crate::tick_loop::drive;

/// The coordinator process of a swarmhunt run.
#[derive(Debug, Clone, Parser)]
#[command(name = "swarmhunt-coordinator", version = crate::VERSION)]
pub struct CoordinatorArgs {
    #[arg(long)]
    pub run_id: swarmhunt_shared::RunId,
    #[arg(long)]
    pub run_dir: PathBuf,
    /// Restarted mid-run: gather the hunters' states before re-forming.
    #[arg(long)]
    pub resume: bool,
    /// The run's start on CLOCK_MONOTONIC (ns): event wall times count from it.
    #[arg(long)]
    pub origin_ns: Option<u64>,
    /// Over Zenoh: the run's router (`tcp/127.0.0.1:PORT`, chosen by the launcher); without
    /// it, iceoryx2.
    #[arg(long, value_name = "LOCATOR")]
    pub zenoh: Option<String>,
}

pub fn coordinator_main(args: CoordinatorArgs) -> i32 {
    run_process("coordinator", || run_coordinator(&args))
}

fn run_coordinator(args: &CoordinatorArgs) -> anyhow::Result<()> {
    let stop = StopFlag::install();
    let cfg = scenario_from_stdin()?;
    let run = RunIpc::new(&args.run_id, cfg.hunters.len());
    let way = Way::from_arg(args.zenoh.as_deref());
    let mut ep =
        CoordinatorEndpoint::open(&run, &way).context("opening the coordinator's services")?;
    let mut task = if args.resume {
        CoordinatorTask::resuming(&cfg)
    } else {
        CoordinatorTask::new(&cfg)
    };
    let mut events = EventWriter::open(&args.run_dir).context("opening events.jsonl")?;
    let clock = RunClock::from_arg(args.origin_ns);
    let mut computed = 0;
    let rejected_ticks = drive(&mut ep, &stop, cfg.ticks(), |ep, t| {
        // Someone's state of the last tick is missing: is its process still there?
        let stale = task.stale_hunters(t.tick, ep)?;
        if !stale.is_empty()
            && let Ok(nodes) = ep.nodes()
        {
            for i in stale {
                if !nodes.is_alive(&AgentId::Hunter(i).to_string()) {
                    task.set_node_dead(i);
                }
            }
        }
        for mut e in task.on_tick(t, ep)? {
            e.wall_s = clock.wall_s();
            events.write(&e)?;
        }
        computed += 1;
        Ok(())
    })?;
    let stats = CoordinatorStats {
        ticks: computed,
        rejected: task.rejected + rejected_ticks + ep.rejected(),
    };
    write_stats(&args.run_dir, "coordinator", &stats)?;
    Ok(())
}

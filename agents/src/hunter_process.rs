//! The `swarmhunt-hunter` process: one hunter node over iceoryx2, driven by the agents' tick
//! loop; it leaves its tick count and rejects in `agents/hunter-<i>.json`.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use swarmhunt_shared::AgentId;
use swarmhunt_shared::clock::monotonic_ns;
use swarmhunt_shared::ipc::{HunterEndpoint, RunIpc, Way};
use swarmhunt_shared::messages::STAGE_PLANNING;
use swarmhunt_shared::process::{StopFlag, run_process, scenario_from_stdin};
use swarmhunt_shared::runfolder::write_stats;
use swarmhunt_shared::runfolder::{HunterStats, LostByLink, RejectedByPort};

use crate::hunter::{HunterTask, Rejected};
use crate::tick_loop::drive;
use crate::timing::ClockTimer;

/// A hunter process of a swarmhunt run (started by `swarmhunt run`; the scenario comes on stdin).
#[derive(Debug, Clone, Parser)]
#[command(name = "swarmhunt-hunter", version = crate::VERSION)]
pub struct HunterArgs {
    #[arg(long)]
    pub run_id: swarmhunt_shared::RunId,
    #[arg(long)]
    pub run_dir: PathBuf,
    /// Which hunter (0-based).
    #[arg(long)]
    pub id: usize,
    /// Over Zenoh: the run's router (`tcp/127.0.0.1:PORT`, chosen by the launcher); without
    /// it, iceoryx2.
    #[arg(long, value_name = "LOCATOR")]
    pub zenoh: Option<String>,
}

pub fn hunter_main(args: HunterArgs) -> i32 {
    run_process(&AgentId::Hunter(args.id).to_string(), || run_hunter(&args))
}

fn run_hunter(args: &HunterArgs) -> anyhow::Result<()> {
    let stop = StopFlag::install();
    let cfg = scenario_from_stdin()?;
    if args.id >= cfg.hunters.len() {
        anyhow::bail!(
            "--id {}: the scenario has {} hunters",
            args.id,
            cfg.hunters.len()
        );
    }
    let run = RunIpc::new(&args.run_id, cfg.hunters.len());
    let way = Way::from_arg(args.zenoh.as_deref());
    let mut ep =
        HunterEndpoint::open(&run, &way, args.id).context("opening the hunter's services")?;
    let mut task = HunterTask::new(&cfg, args.id as u32);
    let delay = Duration::from_secs_f64(cfg.hunters[args.id].compute_delay_ms / 1000.0);
    let input_delay = Duration::from_secs_f64(cfg.hunters[args.id].input_delay_ms / 1000.0);
    // At `info` (RUST_LOG=info): what a host's gathered log of this hunter says it did.
    tracing::info!(
        "hunter-{} joined run {} ({} hunters, {} ticks)",
        args.id,
        args.run_id,
        cfg.hunters.len(),
        cfg.ticks()
    );
    let mut computed = 0;
    let rejected_ticks = drive(&mut ep, &stop, cfg.ticks(), |ep, t| {
        std::thread::sleep(input_delay);
        let mut timer = ClockTimer::start(monotonic_ns).with_delay(STAGE_PLANNING, delay);
        if task.on_tick(t, ep, &mut timer)?.is_some() {
            computed += 1;
        }
        Ok(())
    })?;
    let Rejected {
        observations,
        states,
        assignments,
    } = task.rejected;
    let stats = HunterStats {
        ticks: computed,
        rejected: task.rejected.total() + rejected_ticks + ep.rejected(),
        rejected_by_port: RejectedByPort {
            observations,
            states: states + ep.rejected(),
            assignments,
            ticks: rejected_ticks,
        },
        lost_by_link: LostByLink {
            states: task.lost.states,
            assignments: task.lost.assignments,
        },
    };
    tracing::info!(
        "hunter-{} leaves: {} ticks computed, {} messages rejected",
        args.id,
        stats.ticks,
        stats.rejected
    );
    write_stats(&args.run_dir, &AgentId::Hunter(args.id).to_string(), &stats)?;
    Ok(())
}

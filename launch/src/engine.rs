//! The in-process engine: the same world, hunter and coordinator nodes as the multi-process
//! swarm, called in a fixed order each tick over the in-process bus.

use std::path::Path;

use anyhow::Context;
use swarmhunt_agents::coordinator::CoordinatorTask;
use swarmhunt_agents::hunter::HunterTask;
use swarmhunt_agents::timing::ClockTimer;
use swarmhunt_shared::Scenario;
use swarmhunt_shared::clock::{RunClock, monotonic_ns};
use swarmhunt_shared::latency::{LatencyBook, hop};
use swarmhunt_shared::messages::{RUN_RUNNING, STAGE_PLANNING};
use swarmhunt_shared::runfolder::{self, LatencyReport, Recorder, RunEvent};
use swarmhunt_shared::transport::InProcBus;
use swarmhunt_world::task::{WorldTask, record_tick_latency};

use crate::run_dir::{Progress, RunOutcome, prepare_run_folder};
use crate::summary::{latency_digest, summarise};

/// Runs `cfg` in this process and writes the run folder `dir`.
pub fn run_inproc(
    cfg: &Scenario,
    dir: &Path,
    progress: Progress<'_>,
) -> anyhow::Result<RunOutcome> {
    // In process there are no processes: a program of the user's own has no slot to run in,
    // and flying the built-in hunter in its place would be a silent lie.
    if let Some(agent) = cfg.agents.keys().next() {
        anyhow::bail!(
            "agents.{agent}: a program of your own needs the multi-process swarm \
             (`swarmhunt run --transport ipc`); in-process runs fly only the built-in agents"
        );
    }
    prepare_run_folder(cfg, dir)?;
    let n = cfg.hunters.len();
    let mut bus = InProcBus::new(n);
    let mut world = WorldTask::new(cfg);
    let mut hunters: Vec<HunterTask> = (0..n as u32).map(|i| HunterTask::new(cfg, i)).collect();
    let mut coordinator = CoordinatorTask::new(cfg);
    let ticks = cfg.ticks();
    let clock = RunClock::start();
    let mut book = LatencyBook::default();
    let mut rec =
        Recorder::create(dir, clock).context("cannot create the run's CSV files / events.jsonl")?;
    let start = RunEvent::Start {
        transport: "inproc".into(),
        hunters: n,
        run_id: None,
    };
    rec.event(start.at(0.0))?;

    for _ in 0..ticks {
        rec.rows(&world.world().records())
            .context("cannot write trajectory.csv / obstacles.csv / vertices.csv")?;
        let tick = world.begin_tick(&mut bus.world(), RUN_RUNNING)?;
        let tick_start = monotonic_ns();
        for h in &mut hunters {
            let delay = std::time::Duration::from_secs_f64(
                cfg.hunters[h.id() as usize].compute_delay_ms / 1000.0,
            );
            std::thread::sleep(std::time::Duration::from_secs_f64(
                cfg.hunters[h.id() as usize].input_delay_ms / 1000.0,
            ));
            let mut timer = ClockTimer::start(monotonic_ns).with_delay(STAGE_PLANNING, delay);
            h.on_tick(&tick, &mut bus.hunter(h.id() as usize), &mut timer)?;
        }
        rec.events(coordinator.on_tick(&tick, &mut bus.coordinator())?)?;
        world.collect(&mut bus.world())?;
        // In one process there is no delivery to measure: compute stages and the whole tick.
        book.record(
            hop::TICK_ROUND_TRIP,
            "world",
            monotonic_ns().saturating_sub(tick_start),
        );
        let cmds: Vec<_> = world.pending().iter().flatten().copied().collect();
        record_tick_latency(&mut book, &cmds, world.assignment());
        rec.events(world.end_tick())?;
        progress(tick.tick + 1, ticks);
    }
    rec.rows(&world.world().records())?;
    let wall = clock.wall_s();
    let rejected = world.rejected
        + coordinator.rejected
        + hunters.iter().map(|h| h.rejected.total()).sum::<u64>();
    let mut summary = summarise(cfg, &world, "inproc", wall, rejected, false);
    let latency = LatencyReport::new(&book, "inproc", "lockstep", world.world().tick())?;
    summary.latency_us = latency_digest(&latency);
    let end = RunEvent::End {
        interrupted: None,
        captured: Some(summary.metrics.captured),
    };
    rec.event(end.at(world.world().time_s()))?;
    rec.finish()?;
    latency.write(dir).context("cannot write latency.json")?;
    runfolder::write_json(dir, runfolder::SUMMARY_FILE, &summary)
        .context("cannot write summary.json")?;
    Ok(RunOutcome {
        dir: dir.to_path_buf(),
        summary,
    })
}

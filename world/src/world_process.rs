//! The `swarmhunt-world` process: the world task over iceoryx2. It waits for every agent's
//! hello, then runs the ticks — in lockstep (wait for every command, or a wall-clock deadline)
//! or in real time (paced by the wall clock, commands applied from the physics step after they
//! arrive) — and writes trajectory.csv, its events and `agents/world.json`.
//!
//! Who is there and who is lost is `liveness.rs`'s business; this file runs the ticks, a
//! lockstep tick (its planned faults, its deadline, the silent given up) is in `lockstep.rs`.

mod lockstep;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Parser;
use swarmhunt_shared::AgentId;
use swarmhunt_shared::clock::{RunClock, monotonic_ns};
use swarmhunt_shared::ipc::{RunIpc, Way, WorldEndpoint};
use swarmhunt_shared::latency::{LatencyBook, LatencyHist, hop};
use swarmhunt_shared::messages::{RUN_RUNNING, RUN_STOPPING, TickMsg};
use swarmhunt_shared::process::{StopFlag, run_process, scenario_from_stdin};
use swarmhunt_shared::runfolder::write_stats;
use swarmhunt_shared::runfolder::{LatencyReport, Recorder, RunEvent, WorldStats};
use swarmhunt_shared::scenario::{FaultPlan, Mode, Scenario};
use swarmhunt_shared::transport::WorldPort;

use crate::liveness::{Processes, sweep, wait_for_hellos, welcome_back};
use crate::metrics::MetricsSummary;
use crate::task::{WorldTask, record_tick_latency};

/// The world process of a swarmhunt run (started by `swarmhunt run`; the scenario comes on stdin).
#[derive(Debug, Clone, Parser)]
#[command(name = "swarmhunt-world", version = crate::VERSION)]
pub struct WorldArgs {
    /// The run's id: names its iceoryx2 prefix and root.
    #[arg(long)]
    pub run_id: swarmhunt_shared::RunId,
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
    /// Over Zenoh: the run's router (`tcp/127.0.0.1:PORT`, chosen by the launcher); without
    /// it, iceoryx2.
    #[arg(long, value_name = "LOCATOR")]
    pub zenoh: Option<String>,
}

/// Runs the world with parsed arguments; returns the exit code.
pub fn run_main(args: WorldArgs) -> i32 {
    run_process("world", || run(&args))
}

fn run(args: &WorldArgs) -> anyhow::Result<()> {
    let stop = StopFlag::install();
    let cfg = scenario_from_stdin()?;
    let mut w = WorldProcess::open(args, &cfg, stop)?;
    wait_for_hellos(
        &mut w.ep,
        &mut w.procs,
        cfg.hunters.len(),
        Duration::from_millis(args.start_timeout_ms),
        &w.stop,
    )?;
    let mode = format!("{:?}", cfg.mode).to_lowercase();
    w.rec.event(RunEvent::WorldStart { mode }.at(0.0))?;
    let mut pace = Pace::new(&cfg)?;
    let interrupted = w.fly(args, &cfg, &mut pace)?;
    w.finish(args, &cfg, interrupted, pace.start)
}

/// How to pace the ticks: the control period, the physics step and the run's start.
#[derive(Debug)]
struct Pace {
    dt: Duration,
    h: Duration,
    substeps: u32,
    start: Instant,
    /// How far the schedule has moved on after stalls (a paused world, an overloaded machine).
    slip: Duration,
}

impl Pace {
    fn new(cfg: &Scenario) -> anyhow::Result<Self> {
        Ok(Self {
            dt: Duration::try_from_secs_f64(cfg.control_dt_s).context("control_dt_s")?,
            h: Duration::try_from_secs_f64(cfg.physics_dt_s).context("physics_dt_s")?,
            substeps: cfg.physics_substeps(),
            start: Instant::now(),
            slip: Duration::ZERO,
        })
    }
}

/// The world process between its start and its end: the task, its endpoint and its records.
#[derive(Debug)]
struct WorldProcess {
    stop: StopFlag,
    /// How the run's processes talk (`ipc`, `zenoh`): the latency report says it.
    transport: &'static str,
    ep: WorldEndpoint,
    task: WorldTask,
    rec: Recorder,
    faults: FaultPlan,
    deadline: Duration,
    deadline_misses: u64,
    /// Deadlines each hunter has missed in a row; at `silent_after` the world stops waiting for
    /// it (a stopped or hung process), until its commands come again.
    missed_in_a_row: Vec<u32>,
    /// The same for the coordinator's assignments.
    coordinator_missed_in_a_row: u32,
    /// Real time: the coordinator's assignment for the last period came in.
    assignment_heard: bool,
    /// Real time: the coordinator's silence has been logged (until it is heard again).
    coordinator_hung: bool,
    /// The process behind each agent, from its hellos.
    procs: Processes,
    silent_after: u32,
    round_trip: LatencyHist,
    jitter: LatencyHist,
    /// Real time: ticks that started more than two periods late (more than three periods after
    /// the tick before).
    stalls: u64,
    book: LatencyBook,
}

/// Counts one more deadline missed (or resets the count); true when it reaches `limit`, which
/// starts the count again.
fn count_miss(count: &mut u32, missed: bool, limit: u32) -> bool {
    *count = if missed { *count + 1 } else { 0 };
    let reached = *count >= limit;
    if reached {
        *count = 0;
    }
    reached
}

/// How long a late command may be before the world checks on its sender's process.
const SWEEP_AFTER: Duration = Duration::from_millis(2);
/// How long a hold waits for the launcher to carry out a planned kill, or for a restarted
/// agent's hello (a loaded machine can take seconds to start a process).
const PLANNED_FAULT_WAIT: Duration = Duration::from_secs(10);
/// How often the world leaves its statistics so far (wall time).
const SNAPSHOT_EVERY: Duration = Duration::from_millis(500);

impl WorldProcess {
    fn open(args: &WorldArgs, cfg: &Scenario, stop: StopFlag) -> anyhow::Result<Self> {
        let run = RunIpc::new(&args.run_id, cfg.hunters.len());
        let way = Way::from_arg(args.zenoh.as_deref());
        let ep = WorldEndpoint::open(&run, &way).context("opening the world's services")?;
        // Event wall times count from the launcher's start, as in every process of the run.
        let clock = RunClock::from_arg(args.origin_ns);
        let rec = Recorder::create(&args.run_dir, clock).context("creating the run's CSV files")?;
        Ok(Self {
            stop,
            transport: way.name(),
            ep,
            task: WorldTask::new(cfg),
            rec,
            faults: FaultPlan::new(cfg),
            deadline: Duration::from_millis(args.deadline_ms),
            deadline_misses: 0,
            missed_in_a_row: vec![0; cfg.hunters.len()],
            coordinator_missed_in_a_row: 0,
            assignment_heard: false,
            coordinator_hung: false,
            procs: Processes::new(cfg.hunters.len()),
            silent_after: cfg.failsafe.silent_ticks.max(1),
            round_trip: LatencyHist::new(),
            jitter: LatencyHist::new(),
            stalls: 0,
            book: LatencyBook::default(),
        })
    }

    /// Runs every tick; returns whether SIGINT/SIGTERM cut the run short. Every half second of
    /// wall time the world's statistics so far go to `agents/world.json`, marked interrupted, so
    /// a world that dies before its end (killed, or too slow to stop) still leaves what it did.
    fn fly(&mut self, args: &WorldArgs, cfg: &Scenario, pace: &mut Pace) -> anyhow::Result<bool> {
        let mut snapshot = Instant::now();
        for k in 0..cfg.ticks() {
            if self.stop.stopped() {
                return Ok(true);
            }
            let world = self.task.world();
            self.rec.rows(&world.records())?;
            match cfg.mode {
                Mode::Lockstep => self.lockstep_tick()?,
                Mode::Realtime => self.realtime_tick(k, pace)?,
            }
            if snapshot.elapsed() >= SNAPSHOT_EVERY {
                write_stats(&args.run_dir, "world", &self.stats(true, pace.start))?;
                snapshot = Instant::now();
            }
        }
        Ok(false)
    }

    /// The world's statistics now.
    fn stats(&self, interrupted: bool, start: Instant) -> WorldStats<MetricsSummary> {
        let world = self.task.world();
        WorldStats {
            metrics: world.metrics(),
            ticks: world.tick(),
            rejected_messages: self.task.rejected + self.ep.rejected(),
            deadline_misses: self.deadline_misses,
            interrupted,
            tick_round_trip_us: self.round_trip.percentiles_us(),
            tick_jitter_us: self.jitter.percentiles_us(),
            stalls: self.stalls,
            wall_time_s: start.elapsed().as_secs_f64(),
        }
    }

    /// Real time: start tick k on the wall clock, check on whoever stayed silent, then step the
    /// physics on schedule, applying each command from the step after it arrives.
    ///
    /// A world that falls more than a period behind (paused by SIGSTOP or a debugger, or starved
    /// of CPU) moves its schedule on instead of catching up: a burst of ticks back to back would
    /// leave every hunter a few ticks behind and silent, and they would all be taken for hung.
    fn realtime_tick(&mut self, k: u64, pace: &mut Pace) -> anyhow::Result<()> {
        let mut scheduled = pace.start + pace.slip + pace.dt * k as u32;
        self.sleep_until(scheduled)?;
        let behind = Instant::now().saturating_duration_since(scheduled);
        let late = behind.as_nanos() as u64;
        if behind > 2 * pace.dt {
            self.stalls += 1;
        }
        if behind > pace.dt {
            tracing::warn!(
                tick = k,
                behind_ms = behind.as_millis() as u64,
                "the world fell behind real time; its schedule moves on"
            );
            pace.slip += behind;
            scheduled += behind;
        }
        self.book.record(hop::TICK_JITTER, "world", late);
        self.jitter.record_ns(late);
        // Whoever stayed silent through the last period, the coordinator too: is its process
        // still there? (A restarted one's hello has told already.)
        welcome_back(&mut self.ep, &mut self.task, &mut self.procs, &mut self.rec)?;
        let silent = self.task.silent_hunters();
        let coordinator = !self.assignment_heard && !self.task.coordinator_lost();
        if k > 0 && (!silent.is_empty() || coordinator) {
            sweep(&self.ep, &mut self.task, &mut self.rec, silent, coordinator)?;
        }
        self.note_a_silent_coordinator(k, pace.dt)?;
        self.task.begin_tick(&mut self.ep, RUN_RUNNING)?;
        self.task.begin_period_realtime();
        for s in 0..pace.substeps {
            // Sleep until this physics step, taking in whatever arrives meanwhile.
            let at = scheduled + pace.h * s;
            loop {
                let applied = self.task.collect_realtime(&mut self.ep)?;
                record_tick_latency(&mut self.book, &applied, None);
                if Instant::now() >= at {
                    break;
                }
                self.ep.wait_inbox_until(at)?;
            }
            self.task.substep(s);
        }
        let applied = self.task.collect_realtime(&mut self.ep)?;
        record_tick_latency(&mut self.book, &applied, self.task.assignment());
        // Of this tick or, late, of the tick before (real time accepts both).
        self.assignment_heard = self.task.heard_assignment_since(k.saturating_sub(1));
        self.rec.events(self.task.end_period_realtime())?;
        Ok(())
    }

    /// Real time: a coordinator alive but silent for `silent_ticks` periods (stopped, hung) is
    /// logged as a `hang`, once until its assignments come again. It is not lost: the world
    /// waits for no one in real time, and the hunters fly their last assignment meanwhile.
    fn note_a_silent_coordinator(&mut self, k: u64, dt: Duration) -> anyhow::Result<()> {
        // Before tick 0 there was no period to be silent in.
        if k == 0 || self.assignment_heard || self.task.coordinator_lost() {
            self.coordinator_missed_in_a_row = 0;
            self.coordinator_hung = false;
            return Ok(());
        }
        self.coordinator_missed_in_a_row += 1;
        let silent = self.coordinator_missed_in_a_row;
        if silent >= self.silent_after && !self.coordinator_hung {
            self.coordinator_hung = true;
            let hang = RunEvent::Hang {
                agent: AgentId::Coordinator.to_string(),
                silent_s: (dt * silent).as_secs_f64(),
            };
            self.rec.event(hang.at(self.task.world().time_s()))?;
        }
        Ok(())
    }

    /// Sleeps until `at`, on time, taking the inbox's wake-ups meanwhile (what they bring is
    /// collected after).
    fn sleep_until(&self, at: Instant) -> anyhow::Result<()> {
        while Instant::now() < at {
            self.ep.wait_inbox_until(at)?;
        }
        Ok(())
    }

    /// Tells everyone the run is over and leaves the world's records.
    fn finish(
        mut self,
        args: &WorldArgs,
        cfg: &Scenario,
        interrupted: bool,
        start: Instant,
    ) -> anyhow::Result<()> {
        let world = self.task.world();
        self.rec.rows(&world.records())?;
        self.ep.publish_tick(&TickMsg {
            tick: world.tick(),
            sim_time_s: world.time_s(),
            t_send_ns: monotonic_ns(),
            run_state: RUN_STOPPING,
            ..TickMsg::default()
        })?;
        let end = RunEvent::WorldEnd { interrupted };
        self.rec.event(end.at(world.time_s()))?;
        let stats = self.stats(interrupted, start);
        self.rec.finish()?;
        write_stats(&args.run_dir, "world", &stats)?;
        let mode = format!("{:?}", cfg.mode).to_lowercase();
        LatencyReport::new(&self.book, self.transport, &mode, world.tick())?
            .write(&args.run_dir)?;
        Ok(())
    }
}

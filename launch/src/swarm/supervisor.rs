//! The supervisor of one multi-process run: it owns the run's children and shared memory, and
//! watches the ticks. Each pass of [`Supervisor::watch`] reads the newest tick, applies the
//! planned kills that are due, notes the agents that died and restarts the ones that are due
//! to come back; it ends when the world ends or the launcher is interrupted. Dropping it stops
//! every child and removes the run's shared memory, whatever happened before. Deaths, planned
//! kills and respawns are in `supervisor/deaths.rs`.

mod deaths;

use deaths::{Caught, Respawn};

use std::process::ExitStatus;
use std::time::Duration;

use anyhow::Context;
use swarmhunt_shared::clock::RunClock;
use swarmhunt_shared::ipc::{LocalRouter, RunIpc, RunLock, TickMonitor, Way};
use swarmhunt_shared::messages::RUN_STOPPING;
use swarmhunt_shared::process::StopFlag;
use swarmhunt_shared::runfolder::{Event, EventWriter, RunEvent};
use swarmhunt_shared::scenario::FaultPlan;
use swarmhunt_shared::{AgentId, Scenario, codec};

use super::crash_loop::CrashLoops;
use super::{SwarmOptions, new_run_id};
use crate::agent_process::{
    Foreign, Running, STOP_GRACE, Spawner, reap, stop_all, wait_all, write_pids,
};
use crate::hosts::remote::RemoteHosts;
use crate::run_dir::Progress;

/// How long one pass waits for a tick.
const TICK_WAIT: Duration = Duration::from_millis(20);

/// How long a live world may go without a new tick before the run is declared hung: before its
/// first tick it waits for every hello (30 s at most); after, a lockstep tick can take two
/// command deadlines and a respawned hunter's hello (10 s) at the most.
fn world_hang_limit(first_tick_seen: bool, deadline_ms: u64) -> Duration {
    if first_tick_seen {
        Duration::from_millis(2 * deadline_ms) + Duration::from_secs(12)
    } else {
        Duration::from_secs(60)
    }
}

/// How the watch ended.
#[derive(Debug)]
pub(super) struct Ending {
    pub interrupted: bool,
    pub failure: Option<String>,
    /// The last simulated time the launcher saw.
    pub last_sim_s: f64,
}

#[derive(Debug)]
pub(super) struct Supervisor<'a> {
    cfg: &'a Scenario,
    run: RunIpc,
    spawner: Spawner<'a>,
    events: EventWriter,
    children: Vec<Running>,
    monitor: Option<TickMonitor>,
    /// `--transport zenoh`: the run's router, which every agent connects to (dropped after
    /// the children are stopped).
    router: Option<LocalRouter>,
    /// How the launcher's monitor joins the run.
    way: Way,
    /// The other machines of a run across hosts (dropped before the shared memory goes).
    remote: Option<RemoteHosts>,
    /// Planned kills still to do.
    faults: FaultPlan,
    /// Agents to restart.
    respawns: Vec<Respawn>,
    /// Agents that keep dying just after they start.
    crash_loops: CrashLoops,
    /// Deaths the launcher caused, so they are not also reported as unexpected.
    killed_by_plan: Vec<u32>,
    /// Clean exits noticed before the world's stopping tick was.
    clean_exits: deaths::CleanExits,
    /// Hunters whose drone crashed while they were dead: never restarted.
    grounded: Vec<AgentId>,
    /// The newest tick seen, and its simulated time.
    tick: u64,
    sim_t: f64,
    /// The world has said the run is over.
    stopping: bool,
    failure: Option<String>,
    shm_removed: bool,
    /// `--respawn-after`: when a hunter that died unplanned is started again.
    respawn_after_s: Option<f64>,
    /// Held for the launcher's life: a later run sees this run as live (dropped last).
    _lock: RunLock,
}

impl<'a> Supervisor<'a> {
    /// A supervisor for a run of `cfg` into `dir` (which exists): a fresh run id, no file of
    /// an earlier run with it, events.jsonl open and its `start` line written.
    pub fn new(
        cfg: &'a Scenario,
        dir: &'a std::path::Path,
        opts: &'a SwarmOptions,
    ) -> anyhow::Result<Self> {
        for id in swarmhunt_shared::ipc::remove_stale_runs() {
            tracing::info!("removed the leftovers of run {id}, whose launcher died");
        }
        let run_id = new_run_id();
        let run = RunIpc::new(&run_id, cfg.hunters.len());
        // The lock first: then a dead earlier run's files with this id can go, and no live
        // run's can.
        let lock = run.lock().context("cannot take the run's lock")?;
        let _ = run.remove_resources();
        let scenario = codec::encode_scenario(cfg)?;
        let clock = RunClock::start();
        let remote = if opts.hosts.is_empty() {
            None
        } else {
            Some(RemoteHosts::start(
                &opts.hosts,
                &opts.placement,
                &run,
                &cfg.to_toml(),
                &opts.zenoh,
                (opts.deadline_ms, clock.origin_ns()),
            )?)
        };
        let router = if opts.over_zenoh {
            Some(LocalRouter::start(&run).context("cannot start the run's Zenoh router")?)
        } else {
            None
        };
        let way = router.as_ref().map_or(Way::Ipc, LocalRouter::way);
        let events = EventWriter::open(dir).context("cannot create events.jsonl")?;
        let foreign = foreign_agents(cfg, dir, &run, (clock.origin_ns(), opts.deadline_ms))?;
        let mut sup = Self {
            cfg,
            run,
            spawner: Spawner {
                run_id: run_id.clone(),
                run_dir: dir,
                scenario,
                deadline_ms: opts.deadline_ms,
                spin_us: opts.spin_us,
                router: match &way {
                    Way::Zenoh(locator) => Some(locator.clone()),
                    Way::Ipc => None,
                },
                clock,
                log_dir: None,
                foreign,
            },
            events,
            children: Vec::with_capacity(cfg.hunters.len() + 2),
            monitor: None,
            router,
            way,
            remote,
            faults: FaultPlan::new(cfg),
            respawns: Vec::new(),
            crash_loops: CrashLoops::default(),
            killed_by_plan: Vec::new(),
            clean_exits: deaths::CleanExits::default(),
            grounded: Vec::new(),
            tick: 0,
            sim_t: 0.0,
            stopping: false,
            respawn_after_s: opts.respawn_after_s,
            failure: None,
            shm_removed: false,
            _lock: lock,
        };
        let start = RunEvent::Start {
            transport: sup_transport(opts).into(),
            hunters: cfg.hunters.len(),
            run_id: Some(run_id.to_string()),
        };
        sup.log(start.at(0.0));
        Ok(sup)
    }

    /// Wall time since the run started (s).
    pub fn wall_s(&self) -> f64 {
        self.spawner.clock.wall_s()
    }

    /// Appends `e` to events.jsonl with its wall time.
    pub fn log(&mut self, mut e: Event) {
        e.wall_s = self.wall_s();
        let _ = self.events.write(&e);
    }

    /// Starts the world, the coordinator and every hunter, writes pids.json and opens the tick
    /// monitor.
    pub fn spawn_all(&mut self) -> anyhow::Result<()> {
        let agents = [AgentId::World, AgentId::Coordinator]
            .into_iter()
            .chain((0..self.cfg.hunters.len()).map(AgentId::Hunter));
        for agent in agents {
            let r = self.spawn(agent, false)?;
            self.children.push(r);
        }
        write_pids(self.spawner.run_dir, &self.children)?;
        self.monitor = Some(TickMonitor::open(&self.run, &self.way)?);
        Ok(())
    }

    /// Starts `agent` here, or on its host.
    fn spawn(&self, agent: AgentId, resume: bool) -> anyhow::Result<Running> {
        match (&self.remote, agent) {
            (Some(remote), _) if remote.is_remote(agent) => Ok(Running::remote(
                agent,
                Box::new(remote.spawn(agent, resume)?),
            )),
            _ => self.spawner.spawn(agent, resume),
        }
    }

    /// Ends the run on the other hosts and gathers their agents' files and last events into
    /// the run folder (before the summary reads them).
    pub fn finish_remote(&mut self) {
        let dir = self.spawner.run_dir;
        if let Some(remote) = &mut self.remote {
            let stats = remote.finish(Some(dir));
            let _ = swarmhunt_shared::runfolder::write_stats(dir, "bridge-launcher", &stats);
        }
        self.take_remote_events();
    }

    /// Appends to events.jsonl the lines a remote world or coordinator wrote since the last
    /// pass, each checked to be an event first (a line that is not is dropped and said).
    fn take_remote_events(&mut self) {
        let Some(lines) = self.remote.as_ref().map(RemoteHosts::take_events) else {
            return;
        };
        for line in lines.lines().filter(|l| !l.trim().is_empty()) {
            if !swarmhunt_shared::runfolder::is_event_line(line) {
                tracing::warn!("dropped a remote events.jsonl line that is not an event: {line}");
                continue;
            }
            if let Err(e) = self.events.write_line(line) {
                tracing::warn!("cannot append a remote event to events.jsonl: {e}");
            }
        }
    }

    /// Watches the run until the world ends or `stop` is set; every child has ended then.
    pub fn watch(&mut self, stop: &StopFlag, progress: Progress<'_>) -> anyhow::Result<Ending> {
        let ticks = self.cfg.ticks();
        let mut interrupted = false;
        let (mut last_progress, mut newest) = (std::time::Instant::now(), None);
        loop {
            if let Some(tick) = self.observe(TICK_WAIT) {
                progress(tick, ticks);
                if newest.is_none_or(|n| tick > n) {
                    (last_progress, newest) = (std::time::Instant::now(), Some(tick));
                }
            }
            let silent = last_progress.elapsed();
            if !self.stopping
                && silent > world_hang_limit(newest.is_some(), self.spawner.deadline_ms)
            {
                self.world_hung(silent);
                break;
            }
            self.take_remote_events();
            self.apply_due_kills();
            reap(&mut self.children);
            if stop.stopped() {
                interrupted = true;
                stop_all(&mut self.children);
                break;
            }
            if let Some(status) = self.world_status() {
                self.drain_after_world_exit(status);
                break;
            }
            self.observe(Duration::ZERO);
            if self.note_deaths() == Caught::InARestartLoop {
                stop_all(&mut self.children);
                break;
            }
            self.respawn_due()?;
        }
        self.monitor = None;
        Ok(Ending {
            interrupted,
            failure: self.failure.take(),
            last_sim_s: self.sim_t,
        })
    }

    /// A world alive but silent: the run cannot go on. Every child is stopped (a stopped world
    /// too: it gets SIGKILL after the grace) and the run fails.
    fn world_hung(&mut self, silent: Duration) {
        let silent_s = silent.as_secs_f64();
        let hang = RunEvent::Hang {
            agent: AgentId::World.to_string(),
            silent_s: (silent_s * 10.0).round() / 10.0,
        };
        self.log(hang.at(self.sim_t));
        stop_all(&mut self.children);
        self.failure = Some(format!(
            "the world made no progress for {silent_s:.0} s (hung or stopped); the run was ended"
        ));
    }

    /// Reads the newest tick, if one came within `timeout`; returns its number.
    fn observe(&mut self, timeout: Duration) -> Option<u64> {
        let t = self.monitor.as_ref()?.wait_tick(timeout).ok().flatten()?;
        self.tick = t.tick;
        self.sim_t = t.sim_time_s;
        self.stopping |= t.run_state == RUN_STOPPING;
        Some(t.tick)
    }

    /// The world's exit status, once it has ended.
    fn world_status(&self) -> Option<ExitStatus> {
        self.children
            .iter()
            .find(|r| r.agent == AgentId::World)
            .and_then(|r| r.status)
    }

    /// The world ended: the others stop on its last tick, or within a grace period of its
    /// death; then whatever is left is stopped.
    fn drain_after_world_exit(&mut self, status: ExitStatus) {
        if !status.success() && self.failure.is_none() {
            let gone_host = self
                .remote
                .as_ref()
                .and_then(|r| r.gone_host(AgentId::World));
            self.failure = Some(match gone_host {
                Some(host) => format!(
                    "host `{host}`, which ran the world, is gone (it died, or the link to it \
                     is cut)"
                ),
                None => format!("the world process ended with {status}"),
            });
        }
        wait_all(&mut self.children, STOP_GRACE);
        stop_all(&mut self.children);
    }

    /// Removes the run's shared memory now (dropping does it too, silently).
    pub fn remove_shared_memory(&mut self) -> std::io::Result<usize> {
        self.monitor = None;
        self.shm_removed = true;
        self.run.remove_all()
    }

    /// `world=Some(0), coordinator=Some(0), ...`: how each child ended.
    pub fn exit_codes(&self) -> String {
        let codes: Vec<String> = self
            .children
            .iter()
            .map(|r| format!("{}={:?}", r.agent, r.status.and_then(|s| s.code())))
            .collect();
        codes.join(", ")
    }
}

/// The agents of `cfg` run by programs of the user's own, and — if there is one — the join
/// file that tells them where the run is.
fn foreign_agents(
    cfg: &Scenario,
    dir: &std::path::Path,
    run: &RunIpc,
    clock: (u64, u64),
) -> anyhow::Result<Foreign> {
    let mut commands = std::collections::BTreeMap::new();
    for (agent, command) in &cfg.agents {
        let words = swarmhunt_shared::scenario::command_words(command)
            .map_err(|e| anyhow::anyhow!("agents.{agent}: {e}"))?;
        commands.insert(*agent, words);
    }
    let join_file = if commands.is_empty() {
        std::path::PathBuf::new()
    } else {
        super::join::write_join_file(dir, cfg, run, clock)?
    };
    Ok(Foreign {
        commands,
        join_file,
    })
}

/// The transport's name in events.jsonl.
fn sup_transport(opts: &SwarmOptions) -> &'static str {
    if opts.over_zenoh { "zenoh" } else { "ipc" }
}

impl Drop for Supervisor<'_> {
    /// No process and no shared-memory file of the run is left, whatever happened.
    fn drop(&mut self) {
        self.monitor = None;
        stop_all(&mut self.children);
        self.remote = None;
        self.router = None;
        if !self.shm_removed {
            let _ = self.run.remove_all();
        }
    }
}

//! The multi-process swarm: one process for the world, one for the coordinator, one per hunter,
//! over iceoryx2. The launcher spawns them, relays their logs, writes pids.json, watches the
//! ticks, stops every child on Ctrl-C or SIGTERM, and leaves no process and no shared-memory
//! file of the run behind, whatever the ending.
//!
//! - `child`: the agents' commands, starting and stopping them;
//! - `join`: the join file a program of the user's own finds the run through;
//! - `supervisor`: the [`Supervisor`](supervisor::Supervisor) that owns the children while the
//!   run goes.

mod crash_loop;
pub(crate) mod join;
mod supervisor;

use std::path::Path;
use std::sync::atomic::Ordering;

use anyhow::{Context, bail};
use swarmhunt_shared::process::StopFlag;
use swarmhunt_shared::runfolder::{self, RunEvent};
use swarmhunt_shared::{RunId, Scenario};

use supervisor::Supervisor;

use crate::run_dir::{Progress, RunOutcome, prepare_run_folder};
use crate::summary::compose_summary;

/// Lockstep: how long the world waits for one tick's commands by default (ms).
pub const DEFAULT_DEADLINE_MS: u64 = 5000;

/// Options of a multi-process run.
#[derive(Debug, Clone)]
pub struct SwarmOptions {
    /// Lockstep: per-tick wall-clock deadline for the commands.
    pub deadline_ms: u64,
    /// Restart a hunter this long (simulated s) after it died, killed by plan or by hand,
    /// unless its fault says otherwise.
    pub respawn_after_s: Option<f64>,
    /// Other machines running `swarmhunt host`, and which agents each runs (empty: one host).
    pub hosts: Vec<crate::hosts::HostSpec>,
    pub placement: crate::hosts::Placement,
    /// The Zenoh settings the links to the hosts start from (`--zenoh-config`).
    pub zenoh: crate::hosts::ZenohBase,
    /// The low-latency wait of the agents started here: how long (µs) a wait spins on its
    /// topics before it sleeps on their wake-up; 0, the default, sleeps at once.
    pub spin_us: u64,
    /// `--transport zenoh`: every agent a Zenoh client of a router in the launcher, on the
    /// loopback, instead of iceoryx2.
    pub over_zenoh: bool,
}

impl Default for SwarmOptions {
    fn default() -> Self {
        Self {
            deadline_ms: DEFAULT_DEADLINE_MS,
            respawn_after_s: None,
            hosts: Vec::new(),
            placement: crate::hosts::Placement::default(),
            zenoh: crate::hosts::ZenohBase::default(),
            spin_us: 0,
            over_zenoh: false,
        }
    }
}

/// A fresh run id: short (it names files and sockets), unique per launcher and moment.
pub fn new_run_id() -> RunId {
    static COUNTER: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let c = COUNTER.fetch_add(1, Ordering::Relaxed);
    // At most 8 + 7 + 8 hex digits: always a run id.
    format!("{:x}{:x}{:x}", std::process::id(), nanos & 0xfff_ffff, c)
        .parse()
        .expect("hex digits make a run id")
}

/// Runs `cfg` as a multi-process swarm and writes the run folder `dir`.
pub fn run_ipc(
    cfg: &Scenario,
    dir: &Path,
    opts: &SwarmOptions,
    progress: Progress<'_>,
) -> anyhow::Result<RunOutcome> {
    let stop = StopFlag::install();
    prepare_run_folder(cfg, dir)?;
    let dir = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    // From here on, dropping `sup` stops every child and removes the run's shared memory.
    let mut sup = Supervisor::new(cfg, &dir, opts)?;
    sup.spawn_all()?;
    let ending = sup.watch(&stop, progress)?;
    sup.finish_remote();
    let removed = sup.remove_shared_memory();
    let wall = sup.wall_s();
    let mut summary = compose_summary(cfg, &dir, wall, ending.interrupted, ending.last_sim_s);
    if opts.over_zenoh {
        summary.transport = "zenoh".into();
    }
    let end = RunEvent::End {
        interrupted: Some(ending.interrupted),
        captured: None,
    };
    sup.log(end.at(summary.metrics.sim_time_s));
    runfolder::write_json(&dir, runfolder::SUMMARY_FILE, &summary)
        .context("cannot write summary.json")?;
    if let Err(e) = removed {
        tracing::warn!("could not remove the run's shared memory: {e}");
    }
    if let Some(failure) = ending.failure {
        bail!("{failure} (exit codes: {})", sup.exit_codes());
    }
    Ok(RunOutcome {
        dir: dir.to_path_buf(),
        summary,
    })
}

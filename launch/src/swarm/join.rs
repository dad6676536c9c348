//! `join.json`: what a program of the user's own needs to join the run as an agent — the run's
//! iceoryx2 prefix and root, the resolved scenario, the run's clock and the wire contract of this
//! build (so it can check its message definitions before it opens a service).

use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Serialize;
use swarmhunt_shared::ipc::{Contract, RunIpc};
use swarmhunt_shared::{Scenario, runfolder};

/// The join file's format; a later format adds keys and raises it.
pub const JOIN_VERSION: u32 = 1;

#[derive(Debug, Serialize)]
struct Join<'a> {
    version: u32,
    run_id: &'a str,
    run_dir: &'a Path,
    /// The resolved scenario (scenario.toml of the run folder).
    scenario: PathBuf,
    hunters: usize,
    mode: String,
    ticks: u64,
    control_dt_s: f64,
    iceoryx2: Iceoryx2,
    /// The run's start on CLOCK_MONOTONIC (ns): event wall times count from it.
    origin_ns: u64,
    /// Lockstep: how long the world waits for a tick's commands (ms).
    deadline_ms: u64,
    wire: Contract,
}

#[derive(Debug, Serialize)]
struct Iceoryx2 {
    prefix: String,
    root: PathBuf,
}

/// Writes `join.json` into the run folder `dir`; returns its path.
pub(crate) fn write_join_file(
    dir: &Path,
    cfg: &Scenario,
    run: &RunIpc,
    clock: (u64, u64),
) -> anyhow::Result<PathBuf> {
    write_join_file_at(dir, dir, cfg, run, clock)
}

/// Writes `join.json` into `at`, beside the resolved scenario there, for agents whose files go
/// into `run_dir` (on a host: its scratch folder, sent back at the end); returns its path.
pub(crate) fn write_join_file_at(
    at: &Path,
    run_dir: &Path,
    cfg: &Scenario,
    run: &RunIpc,
    (origin_ns, deadline_ms): (u64, u64),
) -> anyhow::Result<PathBuf> {
    let join = Join {
        version: JOIN_VERSION,
        run_id: run.run_id.as_str(),
        run_dir,
        scenario: at.join(runfolder::SCENARIO_FILE),
        hunters: cfg.hunters.len(),
        mode: format!("{:?}", cfg.mode).to_lowercase(),
        ticks: cfg.ticks(),
        control_dt_s: cfg.control_dt_s,
        iceoryx2: Iceoryx2 {
            prefix: run.prefix(),
            root: run.root(),
        },
        origin_ns,
        deadline_ms,
        wire: Contract::of_this_build(),
    };
    runfolder::write_json(at, runfolder::JOIN_FILE, &join).context("cannot write join.json")?;
    Ok(at.join(runfolder::JOIN_FILE))
}

//! `swarmhunt batch`: many seeds of one scenario in process, in parallel, with a success rate and
//! its confidence interval (SPEC §12). This module is the logic without the terminal: the seed
//! list, one record per seed, the statistics, batch.csv / batch.json, and the resume state.
//!
//! Batch folder:
//! - `runs/seed-<S>/`: each seed's run folder; successful ones are deleted unless `keep_runs`.
//! - `progress.jsonl`: one [`SeedRecord`] per finished seed, appended and flushed as it finishes.
//!   It is the source of truth for a resume; everything else is derived from it.
//! - `batch.csv`, `batch.json`: rewritten (atomically) from the records at the start, after every
//!   finished seed and at the end; rows sorted by seed, so they do not depend on the order
//!   workers finish in, nor on whether the batch was interrupted and resumed.
//!
//! Modules: [`record`] (one seed's result and its batch.csv row), [`stats`] (the Wilson
//! interval, nearest-rank percentiles), [`report`] (batch.json), [`store`] (the batch folder,
//! progress.jsonl and the resume) and [`runner`] (the worker threads).

pub mod record;
pub mod report;
pub mod runner;
pub mod stats;
pub mod store;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use swarmhunt_shared::Scenario;
use swarmhunt_shared::scenario::{self, Mode, Profile, ScenarioError};

pub use record::{CSV_HEADER, MAX_EXPOSURE_S, SeedMetrics, SeedRecord, csv};
pub use report::{CollisionTotals, Failure, Percentiles, Report, WallTimes};
pub use runner::{Ending, run};
pub use stats::{Z_95, percentile, wilson};
pub use store::{Store, run_dir};

pub const PROGRESS_FILE: &str = "progress.jsonl";
pub const CSV_FILE: &str = "batch.csv";
pub const JSON_FILE: &str = "batch.json";
pub const RUNS_DIR: &str = "runs";

/// What makes two batches the same batch: a resume must match these exactly. Jobs, `keep_runs`
/// and output flags are not in it, because they do not change any seed's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatchKey {
    pub scenario: String,
    pub first_seed: u64,
    pub seeds: u64,
    pub duration_s: Option<f64>,
    /// FNV-1a of the first seed's resolved scenario: an edited scenario file is another batch,
    /// even under the same path.
    pub scenario_fingerprint: String,
    /// `--profile`, if given (absent from batch.json otherwise, as before profiles).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<Profile>,
}

/// The bad-input reasons of a batch (exit 2).
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("{0}")]
    Args(String),
    #[error("--out {}: {reason}", dir.display())]
    Out { dir: PathBuf, reason: String },
}

/// What one batch runs: the seeds `first_seed .. first_seed + seeds` of `scenario`.
#[derive(Debug, Clone)]
pub struct Plan {
    pub key: BatchKey,
    /// The scenario's own name (for the default folder and the report).
    pub name: String,
    pub jobs: usize,
    pub keep_runs: bool,
}

impl Plan {
    /// Checks the arguments and the scenario (loaded once with the first seed).
    pub fn new(
        scenario: &str,
        first_seed: u64,
        seeds: u64,
        duration_s: Option<f64>,
        jobs: usize,
        keep_runs: bool,
        profile: Option<Profile>,
    ) -> Result<Self, BatchError> {
        check_counts(first_seed, seeds, duration_s, jobs)?;
        let cfg = seed_config(scenario, first_seed, duration_s, profile)?;
        check_in_process(scenario, &cfg)?;
        Ok(Self {
            key: BatchKey {
                scenario: scenario.to_string(),
                first_seed,
                seeds,
                duration_s,
                scenario_fingerprint: format!("{:016x}", fnv1a(cfg.to_toml().as_bytes())),
                profile,
            },
            name: cfg.name,
            jobs,
            keep_runs,
        })
    }

    /// The seeds, `first_seed .. first_seed + seeds` (checked in [`Plan::new`] not to overflow).
    pub fn seed_list(&self) -> std::ops::Range<u64> {
        let k = &self.key;
        k.first_seed..k.first_seed + k.seeds
    }

    /// The command that replays one seed exactly.
    pub fn replay(&self, seed: u64) -> String {
        let mut s = format!(
            "swarmhunt run {} --transport inproc --seed {seed}",
            self.key.scenario
        );
        if let Some(d) = self.key.duration_s {
            s.push_str(&format!(" --duration {d}"));
        }
        if let Some(p) = self.key.profile {
            s.push_str(&format!(" --profile {p}"));
        }
        s
    }
}

/// The numbers of a batch: at least one seed and one job, the last seed a valid `--seed`, a
/// positive duration.
fn check_counts(
    first_seed: u64,
    seeds: u64,
    duration_s: Option<f64>,
    jobs: usize,
) -> Result<(), BatchError> {
    if seeds == 0 {
        return Err(BatchError::Args("--seeds: must be at least 1".into()));
    }
    if jobs == 0 {
        return Err(BatchError::Args("--jobs: must be at least 1".into()));
    }
    if first_seed
        .checked_add(seeds - 1)
        .is_none_or(|last| last > i64::MAX as u64)
    {
        return Err(BatchError::Args(format!(
            "--first-seed {first_seed} --seeds {seeds}: the last seed must be at most 2^63 - 1"
        )));
    }
    if let Some(d) = duration_s
        && !(d.is_finite() && d > 0.0)
    {
        return Err(BatchError::Args(format!(
            "--duration: must be a positive number of seconds, got {d}"
        )));
    }
    Ok(())
}

/// A batch runs in process: no faults, no real time.
fn check_in_process(scenario: &str, cfg: &Scenario) -> Result<(), BatchError> {
    if !cfg.faults.is_empty() {
        return Err(BatchError::Args(format!(
            "{scenario}: faults: killing agents needs the multi-process swarm; a batch runs in process"
        )));
    }
    if cfg.mode == Mode::Realtime {
        return Err(BatchError::Args(format!(
            "{scenario}: mode: real time needs the multi-process swarm; a batch runs in process"
        )));
    }
    Ok(())
}

/// The configuration of one seed, exactly as `swarmhunt run SCENARIO --seed S [--duration D]
/// [--profile P]` builds it, so that the replay command of a failure reproduces it.
pub fn seed_config(
    scenario: &str,
    seed: u64,
    duration_s: Option<f64>,
    profile: Option<Profile>,
) -> Result<Scenario, ScenarioError> {
    let mut cfg = scenario::load_with(scenario, Some(seed), profile)?;
    if let Some(d) = duration_s {
        cfg.duration_s = d;
    }
    scenario::validate(&cfg, scenario)?;
    Ok(cfg)
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

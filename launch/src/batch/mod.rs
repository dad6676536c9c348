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
//! progress.jsonl and the resume), [`runner`] (the worker threads), [`merge`] (shard folders
//! into one batch) and [`slurm`] (a job array that runs the shards on a cluster).

pub mod merge;
pub mod record;
pub mod report;
pub mod runner;
pub mod slurm;
pub mod stats;
pub mod store;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use swarmhunt_shared::Scenario;
use swarmhunt_shared::scenario::{self, Mode, Override, PlannerKind, Profile, ScenarioError};

pub use merge::{MergeError, merge};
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
    /// `--planner`, if given: `planner.kind` of every seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planner: Option<PlannerKind>,
    /// `--shard I/K`: this folder holds one slice of the seeds (absent for a whole batch).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
    /// `--set KEY=VALUE`, sorted by key (no two touch, so their order does not matter): a batch
    /// resumed with other values is another batch. Absent when none was given, as before.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set: Vec<Override>,
}

/// What a batch lays over every seed's scenario, as the same flags of `swarmhunt run` do.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    pub duration_s: Option<f64>,
    pub profile: Option<Profile>,
    pub planner: Option<PlannerKind>,
    /// `--set`, checked by [`check_set`].
    pub set: Vec<Override>,
}

impl BatchKey {
    pub fn overrides(&self) -> Overrides {
        Overrides {
            duration_s: self.duration_s,
            profile: self.profile,
            planner: self.planner,
            set: self.set.clone(),
        }
    }

    /// The key of the whole batch this one is a slice of.
    pub fn whole(&self) -> Self {
        Self {
            shard: None,
            ..self.clone()
        }
    }

    /// The seeds of this key: all of `first_seed .. first_seed + seeds`, or its shard's slice.
    pub fn seed_list(&self) -> std::ops::Range<u64> {
        let all = self.first_seed..self.first_seed + self.seeds;
        match self.shard {
            Some(s) => s.slice(all),
            None => all,
        }
    }
}

/// Slice `index` (1-based) of `count` of a batch's seeds: contiguous, in seed order, sizes that
/// differ by one at most, so K shards of any N seeds cover them exactly once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// Parses `I/K` (1 ≤ I ≤ K ≤ seeds).
    pub fn parse(text: &str, seeds: u64) -> Result<Self, BatchError> {
        let bad = |why: &str| BatchError::Args(format!("--shard {text}: {why}"));
        let (i, k) = text
            .split_once('/')
            .ok_or_else(|| bad("expected I/K, e.g. 2/8"))?;
        let parse = |v: &str| {
            v.trim()
                .parse::<u64>()
                .map_err(|_| bad("expected I/K, e.g. 2/8"))
        };
        let (index, count) = (parse(i)?, parse(k)?);
        if index == 0 || index > count {
            return Err(bad("I must be between 1 and K"));
        }
        if count > seeds {
            return Err(bad(&format!(
                "{count} shards of {seeds} seeds leave some empty"
            )));
        }
        Ok(Self { index, count })
    }

    /// This shard's part of `all`.
    pub fn slice(self, all: std::ops::Range<u64>) -> std::ops::Range<u64> {
        let n = u128::from(all.end - all.start);
        let at = |i: u64| all.start + (n * u128::from(i) / u128::from(self.count)) as u64;
        at(self.index - 1)..at(self.index)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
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
        overrides: Overrides,
        jobs: usize,
        keep_runs: bool,
    ) -> Result<Self, BatchError> {
        check_counts(first_seed, seeds, overrides.duration_s, jobs)?;
        let set = by_key(check_set(&overrides)?);
        let cfg = seed_config(scenario, first_seed, &overrides)?;
        check_in_process(scenario, &cfg)?;
        Ok(Self {
            key: BatchKey {
                scenario: scenario.to_string(),
                first_seed,
                seeds,
                duration_s: overrides.duration_s,
                scenario_fingerprint: format!("{:016x}", fnv1a(cfg.to_toml().as_bytes())),
                profile: overrides.profile,
                planner: overrides.planner,
                shard: None,
                set,
            },
            name: cfg.name,
            jobs,
            keep_runs,
        })
    }

    /// This plan's slice `shard` of the seeds (`None`: all of them).
    pub fn sharded(mut self, shard: Option<Shard>) -> Self {
        self.key.shard = shard;
        self
    }

    /// The seeds this plan runs: `first_seed .. first_seed + seeds` (checked in [`Plan::new`]
    /// not to overflow), or its shard's slice of them.
    pub fn seed_list(&self) -> std::ops::Range<u64> {
        self.key.seed_list()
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
        if let Some(p) = self.key.planner {
            s.push_str(&format!(" --planner {p}"));
        }
        for o in &self.key.set {
            s.push_str(&format!(" --set {}", shell_quote(&o.to_string())));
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

/// `--set` of a batch: no key twice (nor one inside another, whose order would matter), none
/// that a flag of the batch sets too, and not `seed`, which the batch sets for each run.
pub fn check_set(overrides: &Overrides) -> Result<Vec<Override>, BatchError> {
    scenario::check_set(&overrides.set, &taken_keys(overrides, "a batch"))?;
    Ok(overrides.set.clone())
}

/// The keys the flags of `overrides` set and `seed`, which `who` (`a batch`, `a sweep`) sets for
/// each run: each with the reason a `--set` of it is refused.
pub(crate) fn taken_keys(overrides: &Overrides, who: &str) -> Vec<(&'static str, String)> {
    let mut taken = given_flags(&[
        ("duration_s", "--duration", overrides.duration_s.is_some()),
        ("profile", "--profile", overrides.profile.is_some()),
        ("planner.kind", "--planner", overrides.planner.is_some()),
    ]);
    taken.push((
        "seed",
        format!("{who} sets each run's seed (--first-seed, --seeds)"),
    ));
    taken
}

/// `set` sorted by key, as a batch's and a sweep's key hold it (no two touch, so the order
/// they were given in does not matter).
pub(crate) fn by_key(mut set: Vec<Override>) -> Vec<Override> {
    set.sort_by(|a, b| a.key().cmp(b.key()));
    set
}

/// The keys that the flags given (`(key, flag, given)`) set, each with the reason a `--set` of
/// it too is refused: a key is set once.
pub(crate) fn given_flags<'a>(flags: &[(&'a str, &str, bool)]) -> Vec<(&'a str, String)> {
    flags
        .iter()
        .filter(|f| f.2)
        .map(|&(key, flag, _)| (key, format!("also given as {flag}; say it once")))
        .collect()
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
    if let Some(agent) = cfg.agents.keys().next() {
        return Err(BatchError::Args(format!(
            "{scenario}: agents.{agent}: a program of your own needs the multi-process swarm; \
             a batch runs in process"
        )));
    }
    Ok(())
}

/// The configuration of one seed, exactly as `swarmhunt run SCENARIO --seed S [--duration D]
/// [--profile P] [--planner K] [--set KEY=VALUE]...` builds it, so that the replay command of a
/// failure reproduces it.
pub fn seed_config(
    scenario: &str,
    seed: u64,
    overrides: &Overrides,
) -> Result<Scenario, ScenarioError> {
    let mut cfg = scenario::load_set(scenario, Some(seed), overrides.profile, &overrides.set)?;
    if let Some(d) = overrides.duration_s {
        cfg.duration_s = d;
    }
    if let Some(k) = overrides.planner {
        cfg.planner.kind = k;
    }
    scenario::validate(&cfg, scenario)?;
    Ok(cfg)
}

/// `s` as one shell word (for the commands batch.json and the Slurm scripts print).
pub(crate) fn shell_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:+@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// FNV-1a of `bytes` (the scenario fingerprint, a sweep's folder names).
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

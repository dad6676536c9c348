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

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use swarmhunt_shared::Scenario;
use swarmhunt_shared::scenario::{self, Mode, ScenarioError};
use swarmhunt_world::metrics::CollisionCounts;

use crate::summary::Summary;

/// z of a two-sided 95 % interval.
pub const Z_95: f64 = 1.959_964;
/// A run with more downwash exposure than this (s) is a failure (SPEC §12).
pub const MAX_EXPOSURE_S: f64 = 0.5;

pub const PROGRESS_FILE: &str = "progress.jsonl";
pub const CSV_FILE: &str = "batch.csv";
pub const JSON_FILE: &str = "batch.json";
pub const RUNS_DIR: &str = "runs";

/// The columns of batch.csv. Wall time is the only one that is not deterministic: it is last,
/// so a comparison can cut it off.
pub const CSV_HEADER: &str = "seed,success,captured,capture_time_s,collisions_hunter_hunter,\
collisions_hunter_target,collisions_hunter_obstacle,collisions_hunter_ground,collisions_target,\
min_separation_m,min_obstacle_clearance_m,exposure_s,path_length_m,wall_time_s";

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
    ) -> Result<Self, BatchError> {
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
        let cfg = seed_config(scenario, first_seed, duration_s)?;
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
        Ok(Self {
            key: BatchKey {
                scenario: scenario.to_string(),
                first_seed,
                seeds,
                duration_s,
                scenario_fingerprint: format!("{:016x}", fnv1a(cfg.to_toml().as_bytes())),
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
        s
    }
}

/// The configuration of one seed, exactly as `swarmhunt run SCENARIO --seed S [--duration D]`
/// builds it, so that the replay command of a failure reproduces it.
pub fn seed_config(
    scenario: &str,
    seed: u64,
    duration_s: Option<f64>,
) -> Result<Scenario, ScenarioError> {
    let mut cfg = scenario::load_seeded(scenario, Some(seed))?;
    if let Some(d) = duration_s {
        cfg.duration_s = d;
    }
    scenario::round_faults(&mut cfg);
    scenario::validate(&cfg, scenario)?;
    Ok(cfg)
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The figures of one finished run that the batch keeps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedMetrics {
    pub captured: bool,
    pub capture_time_s: Option<f64>,
    pub collisions: CollisionCounts,
    /// `None` only if it was not finite (nothing to measure).
    pub min_separation_m: Option<f64>,
    pub min_obstacle_clearance_m: Option<f64>,
    pub exposure_s: f64,
    pub path_length_m: f64,
}

/// One seed's result, as progress.jsonl stores it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedRecord {
    pub seed: u64,
    pub success: bool,
    /// Why it failed: `not captured`, `hunter collision`, `exposure 0.73 s`, `error: ...`.
    pub reasons: Vec<String>,
    /// `None` when the run errored.
    pub metrics: Option<SeedMetrics>,
    /// Wall time of the run when it first ran (a resume keeps it).
    pub wall_time_s: f64,
}

impl SeedRecord {
    pub fn from_summary(seed: u64, s: &Summary) -> Self {
        let m = &s.metrics;
        let metrics = SeedMetrics {
            captured: m.captured,
            capture_time_s: m.capture_time_s,
            collisions: m.collisions_by_kind,
            min_separation_m: Some(m.min_separation_m).filter(|v| v.is_finite()),
            min_obstacle_clearance_m: m.min_obstacle_clearance_m.filter(|v| v.is_finite()),
            exposure_s: m.downwash.exposure_s,
            path_length_m: m.path_length_m.total,
        };
        let mut reasons = Vec::new();
        if !metrics.captured {
            reasons.push("not captured".to_string());
        }
        if metrics.collisions.hunter() > 0 {
            reasons.push("hunter collision".to_string());
        }
        if metrics.exposure_s > MAX_EXPOSURE_S {
            reasons.push(format!("exposure {:.2} s", metrics.exposure_s));
        }
        Self {
            seed,
            success: reasons.is_empty(),
            reasons,
            metrics: Some(metrics),
            wall_time_s: s.wall_time_s,
        }
    }

    pub fn error(seed: u64, message: &str, wall_time_s: f64) -> Self {
        Self {
            seed,
            success: false,
            reasons: vec![format!("error: {message}")],
            metrics: None,
            wall_time_s,
        }
    }

    pub fn errored(&self) -> bool {
        self.metrics.is_none()
    }

    /// One line of batch.csv (no newline).
    pub fn csv_row(&self) -> String {
        let f3 = |v: f64| format!("{v:.3}");
        let o3 = |v: Option<f64>| v.map(f3).unwrap_or_default();
        let mut cols = vec![self.seed.to_string(), self.success.to_string()];
        match &self.metrics {
            Some(m) => {
                let c = &m.collisions;
                cols.extend([
                    m.captured.to_string(),
                    o3(m.capture_time_s),
                    c.hunter_hunter.to_string(),
                    c.hunter_target.to_string(),
                    c.hunter_obstacle.to_string(),
                    c.hunter_ground.to_string(),
                    c.target().to_string(),
                    o3(m.min_separation_m),
                    o3(m.min_obstacle_clearance_m),
                    f3(m.exposure_s),
                    f3(m.path_length_m),
                ]);
            }
            None => {
                cols.push("false".into());
                cols.extend(std::iter::repeat_n(String::new(), 10));
            }
        }
        cols.push(f3(self.wall_time_s));
        cols.join(",")
    }
}

/// batch.csv: the header and one row per record, in seed order (a `BTreeMap` is sorted).
pub fn csv(records: &BTreeMap<u64, SeedRecord>) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in records.values() {
        s.push_str(&r.csv_row());
        s.push('\n');
    }
    s
}

/// The Wilson score interval of `k` successes in `n` trials: unlike the normal approximation it
/// stays inside [0, 1] and is not degenerate at 0/n and n/n, which a good batch often is.
/// `n = 0` says nothing: [0, 1].
pub fn wilson(k: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let center = (p + z2 / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    // At 0/n and n/n the bound is exactly 0 or 1; rounding would leave 1e-16 of it.
    let lo = if k == 0.0 {
        0.0
    } else {
        (center - half).max(0.0)
    };
    let hi = if k == n {
        1.0
    } else {
        (center + half).min(1.0)
    };
    (lo, hi)
}

/// The nearest-rank percentile of `sorted` (ascending): the smallest value with at least `p` %
/// of the values at or below it. It is always one of the values (a capture time that happened),
/// and needs no interpolation rule. `None` for no values.
pub fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    Some(sorted[rank.clamp(1, sorted.len()) - 1])
}

/// Collision totals of a batch, by kind.
#[derive(Debug, Clone, Default, Serialize)]
pub struct CollisionTotals {
    #[serde(flatten)]
    pub by_kind: CollisionCounts,
    pub hunter: u64,
    pub target: u64,
    pub total: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Percentiles {
    pub p50: f64,
    pub p90: f64,
    pub method: &'static str,
}

#[derive(Debug, Clone, Serialize)]
pub struct WallTimes {
    /// Sum of the runs' wall times (each as first run).
    pub total_runs: f64,
    pub per_run_median: Option<f64>,
    /// Wall time of this invocation of `swarmhunt batch` (a resume counts only its own part).
    pub elapsed: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Failure {
    pub seed: u64,
    pub reasons: Vec<String>,
    pub replay: String,
    pub run_dir: String,
}

/// batch.json.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub scenario: String,
    pub first_seed: u64,
    pub seeds: u64,
    pub jobs: usize,
    /// Seeds with a result (`seeds` once the batch is complete).
    pub done: u64,
    pub complete: bool,
    pub successes: u64,
    /// successes / done.
    pub success_rate: f64,
    pub wilson_95: [f64; 2],
    pub captured: u64,
    /// Over captured seeds, nearest rank; `null` when none was captured.
    pub capture_time_s: Option<Percentiles>,
    pub collisions: CollisionTotals,
    pub exposure_s_max: Option<f64>,
    pub min_separation_m_min: Option<f64>,
    pub min_obstacle_clearance_m_min: Option<f64>,
    pub errors: u64,
    pub wall_time_s: WallTimes,
    pub failures: Vec<Failure>,
    /// What a resume checks.
    pub args: BatchKey,
}

impl Report {
    pub fn new(
        plan: &Plan,
        dir: &Path,
        records: &BTreeMap<u64, SeedRecord>,
        elapsed_s: f64,
    ) -> Self {
        let done = records.len() as u64;
        let successes = records.values().filter(|r| r.success).count() as u64;
        let metrics: Vec<&SeedMetrics> = records
            .values()
            .filter_map(|r| r.metrics.as_ref())
            .collect();
        let mut captures: Vec<f64> = metrics
            .iter()
            .filter(|m| m.captured)
            .filter_map(|m| m.capture_time_s)
            .collect();
        captures.sort_by(f64::total_cmp);
        let capture_time_s = match (percentile(&captures, 50.0), percentile(&captures, 90.0)) {
            (Some(p50), Some(p90)) => Some(Percentiles {
                p50,
                p90,
                method: "nearest-rank",
            }),
            _ => None,
        };
        let mut by_kind = CollisionCounts::default();
        for m in &metrics {
            let c = &m.collisions;
            by_kind.hunter_hunter += c.hunter_hunter;
            by_kind.hunter_target += c.hunter_target;
            by_kind.hunter_obstacle += c.hunter_obstacle;
            by_kind.hunter_ground += c.hunter_ground;
            by_kind.target_obstacle += c.target_obstacle;
            by_kind.target_ground += c.target_ground;
        }
        let mut walls: Vec<f64> = records.values().map(|r| r.wall_time_s).collect();
        walls.sort_by(f64::total_cmp);
        let (lo, hi) = wilson(successes, done, Z_95);
        Self {
            scenario: plan.key.scenario.clone(),
            first_seed: plan.key.first_seed,
            seeds: plan.key.seeds,
            jobs: plan.jobs,
            done,
            complete: done == plan.key.seeds,
            successes,
            success_rate: if done > 0 {
                successes as f64 / done as f64
            } else {
                0.0
            },
            wilson_95: [lo, hi],
            captured: metrics.iter().filter(|m| m.captured).count() as u64,
            capture_time_s,
            collisions: CollisionTotals {
                hunter: by_kind.hunter(),
                target: by_kind.target(),
                total: by_kind.total(),
                by_kind,
            },
            exposure_s_max: metrics.iter().map(|m| m.exposure_s).reduce(f64::max),
            min_separation_m_min: metrics
                .iter()
                .filter_map(|m| m.min_separation_m)
                .reduce(f64::min),
            min_obstacle_clearance_m_min: metrics
                .iter()
                .filter_map(|m| m.min_obstacle_clearance_m)
                .reduce(f64::min),
            errors: records.values().filter(|r| r.errored()).count() as u64,
            wall_time_s: WallTimes {
                total_runs: walls.iter().sum(),
                per_run_median: percentile(&walls, 50.0),
                elapsed: elapsed_s,
            },
            failures: records
                .values()
                .filter(|r| !r.success)
                .map(|r| Failure {
                    seed: r.seed,
                    reasons: r.reasons.clone(),
                    replay: plan.replay(r.seed),
                    run_dir: run_dir(dir, r.seed).display().to_string(),
                })
                .collect(),
            args: plan.key.clone(),
        }
    }
}

/// A seed's run folder inside the batch folder.
pub fn run_dir(dir: &Path, seed: u64) -> PathBuf {
    dir.join(RUNS_DIR).join(format!("seed-{seed}"))
}

/// `name` in `dir`, written whole or not at all.
fn write_atomic(dir: &Path, name: &str, bytes: &[u8]) -> std::io::Result<()> {
    swarmhunt_shared::runfolder::write_atomic(&dir.join(name), bytes)
}

/// Round-trips a record through its progress.jsonl line. A fresh result goes through the same
/// text as a resumed one, so the two format identically in batch.csv whatever the float parser
/// does with the last digit.
fn through_line(rec: &SeedRecord) -> anyhow::Result<(String, SeedRecord)> {
    let line = serde_json::to_string(rec)?;
    let back = serde_json::from_str(&line)?;
    Ok((line, back))
}

/// The batch folder and its records: what is persisted and what a resume reads back.
#[derive(Debug)]
pub struct Store {
    pub dir: PathBuf,
    pub records: BTreeMap<u64, SeedRecord>,
    progress: std::fs::File,
    /// Seeds already recorded when the batch (re)started.
    pub resumed: usize,
}

impl Store {
    /// Opens `dir` for `plan`: a missing or empty folder starts a batch, a folder with a batch of
    /// the same key resumes it; anything else is refused, or with `force` cleared of a batch's
    /// files (`runs/`, progress.jsonl, batch.csv, batch.json) and started afresh.
    pub fn open(dir: &Path, plan: &Plan, force: bool) -> Result<Self, BatchError> {
        let out = |reason: String| BatchError::Out {
            dir: dir.to_path_buf(),
            reason,
        };
        if dir.exists() && !dir.is_dir() {
            return Err(out("exists and is not a folder".into()));
        }
        let empty = match std::fs::read_dir(dir) {
            Ok(mut entries) => entries.next().is_none(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
            Err(e) => return Err(out(format!("cannot read: {e}"))),
        };
        let resume = !empty && same_batch(dir, &plan.key)?;
        if !empty && !resume {
            if !force {
                return Err(out(
                    "not empty and not a batch of these arguments (use another folder, or --force to start afresh)"
                        .into(),
                ));
            }
            for name in [PROGRESS_FILE, CSV_FILE, JSON_FILE] {
                let _ = std::fs::remove_file(dir.join(name));
            }
            let _ = std::fs::remove_dir_all(dir.join(RUNS_DIR));
        }
        let io = |what: &str, e: std::io::Error| out(format!("cannot {what}: {e}"));
        std::fs::create_dir_all(dir.join(RUNS_DIR)).map_err(|e| io("create runs/", e))?;

        let mut records = BTreeMap::new();
        // Each kept record's line as it was written: rewritten verbatim, not re-serialised, since
        // serde_json's float parsing need not round-trip to the last bit.
        let mut lines: BTreeMap<u64, String> = BTreeMap::new();
        if resume {
            let text = std::fs::read_to_string(dir.join(PROGRESS_FILE)).unwrap_or_default();
            let range = plan.seed_list();
            // A SIGKILL can tear the last line: whole lines only, the first record of a seed.
            for line in text.lines() {
                if let Ok(rec) = serde_json::from_str::<SeedRecord>(line)
                    && range.contains(&rec.seed)
                    && !records.contains_key(&rec.seed)
                {
                    lines.insert(rec.seed, line.to_string());
                    records.insert(rec.seed, rec);
                }
            }
        }
        // Rewrite the records cleanly (no torn tail) before appending to them.
        let mut text = String::new();
        for line in lines.values() {
            text.push_str(line);
            text.push('\n');
        }
        write_atomic(dir, PROGRESS_FILE, text.as_bytes()).map_err(|e| io("write", e))?;
        let progress = std::fs::OpenOptions::new()
            .append(true)
            .open(dir.join(PROGRESS_FILE))
            .map_err(|e| io("open progress.jsonl", e))?;
        if !plan.keep_runs {
            // A kill between recording a success and deleting its folder leaves the folder.
            for rec in records.values().filter(|r| r.success) {
                let _ = std::fs::remove_dir_all(run_dir(dir, rec.seed));
            }
        }
        let resumed = records.len();
        let store = Self {
            dir: dir.to_path_buf(),
            records,
            progress,
            resumed,
        };
        // batch.json (with the key) at once: from here on the folder is resumable.
        store
            .write_outputs(plan, 0.0)
            .map_err(|e| out(format!("cannot write the batch files: {e:#}")))?;
        Ok(store)
    }

    /// Persists one finished seed (a flushed line of progress.jsonl) and keeps it.
    pub fn record(&mut self, rec: SeedRecord) -> anyhow::Result<&SeedRecord> {
        let (mut line, rec) = through_line(&rec)?;
        line.push('\n');
        self.progress.write_all(line.as_bytes())?;
        self.progress.flush()?;
        let seed = rec.seed;
        Ok(self.records.entry(seed).or_insert(rec))
    }

    /// Rewrites batch.csv and batch.json from the records; returns the report.
    pub fn write_outputs(&self, plan: &Plan, elapsed_s: f64) -> anyhow::Result<Report> {
        let report = Report::new(plan, &self.dir, &self.records, elapsed_s);
        write_atomic(&self.dir, CSV_FILE, csv(&self.records).as_bytes())?;
        let json = serde_json::to_string_pretty(&report)?;
        write_atomic(&self.dir, JSON_FILE, format!("{json}\n").as_bytes())?;
        Ok(report)
    }
}

/// Does `dir` hold a batch of `key` (its batch.json's `args`)?
fn same_batch(dir: &Path, key: &BatchKey) -> Result<bool, BatchError> {
    let Ok(text) = std::fs::read_to_string(dir.join(JSON_FILE)) else {
        return Ok(false);
    };
    let Ok(doc) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Ok(false);
    };
    let Ok(stored) = serde_json::from_value::<BatchKey>(doc["args"].clone()) else {
        return Ok(false);
    };
    // Compare through JSON on both sides, as the stored key went.
    let ours = serde_json::to_value(key)
        .ok()
        .and_then(|v| serde_json::from_value::<BatchKey>(v).ok());
    Ok(ours.as_ref() == Some(&stored))
}

/// Runs one seed into its folder: never panics the batch, an error or a panic is a failed seed.
fn run_seed(plan: &Plan, dir: &Path, seed: u64) -> SeedRecord {
    let start = Instant::now();
    let rdir = run_dir(dir, seed);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let cfg = seed_config(&plan.key.scenario, seed, plan.key.duration_s)?;
        // A folder without a recorded result is a run cut short: start it again from nothing.
        if rdir.exists() {
            std::fs::remove_dir_all(&rdir)?;
        }
        crate::engine::run_inproc(&cfg, &rdir, &mut |_, _| {})
    }));
    match result {
        Ok(Ok(outcome)) => SeedRecord::from_summary(seed, &outcome.summary),
        Ok(Err(e)) => SeedRecord::error(seed, &format!("{e:#}"), start.elapsed().as_secs_f64()),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            SeedRecord::error(
                seed,
                &format!("panic: {msg}"),
                start.elapsed().as_secs_f64(),
            )
        }
    }
}

/// How a batch ended.
#[derive(Debug)]
pub struct Ending {
    pub report: Report,
    pub interrupted: bool,
}

/// Runs the seeds of `plan` that `store` has no result for, on `plan.jobs` threads, and
/// persists each as it finishes. `on_result` sees each new record (for a progress bar). Stops
/// handing out seeds once `stop` is set; the running ones finish and are recorded.
///
/// Plain scoped threads with an atomic index into the pending seeds, not a rayon pool: the work
/// items are whole runs (seconds each), so work stealing buys nothing, and a shared counter hands
/// seeds out in ascending order and makes "no new seed after Ctrl-C" a single check.
pub fn run(
    plan: &Plan,
    store: &mut Store,
    stop: &AtomicBool,
    on_result: &mut dyn FnMut(&SeedRecord, &Store),
) -> anyhow::Result<Ending> {
    let started = Instant::now();
    let pending: Vec<u64> = plan
        .seed_list()
        .filter(|s| !store.records.contains_key(s))
        .collect();
    let next = AtomicUsize::new(0);
    let dir = store.dir.clone();
    let mut failed: Option<anyhow::Error> = None;
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<SeedRecord>();
        for _ in 0..plan.jobs.min(pending.len()) {
            let tx = tx.clone();
            let (pending, next, dir) = (&pending, &next, &dir);
            scope.spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let Some(&seed) = pending.get(next.fetch_add(1, Ordering::Relaxed)) else {
                        break;
                    };
                    if tx.send(run_seed(plan, dir, seed)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for rec in rx {
            // After a failure to persist, drain (the workers stop at the flag) but record nothing.
            if failed.is_some() {
                continue;
            }
            let step = (|| -> anyhow::Result<()> {
                let rec = store.record(rec)?.clone();
                if rec.success && !plan.keep_runs {
                    let _ = std::fs::remove_dir_all(run_dir(&dir, rec.seed));
                }
                store.write_outputs(plan, started.elapsed().as_secs_f64())?;
                on_result(&rec, store);
                Ok(())
            })();
            if let Err(e) = step {
                failed = Some(e.context(format!("cannot record a result in {}", dir.display())));
                // Stop the other workers too: results we cannot keep are not worth computing.
                stop.store(true, Ordering::Relaxed);
            }
        }
    });
    if let Some(e) = failed {
        return Err(e);
    }
    let report = store.write_outputs(plan, started.elapsed().as_secs_f64())?;
    let interrupted = !report.complete;
    Ok(Ending {
        report,
        interrupted,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: (f64, f64), b: (f64, f64)) -> bool {
        (a.0 - b.0).abs() < 5e-5 && (a.1 - b.1).abs() < 5e-5
    }

    #[test]
    fn wilson_known_values() {
        assert!(
            close(wilson(8, 10, Z_95), (0.4902, 0.9433)),
            "{:?}",
            wilson(8, 10, Z_95)
        );
        assert!(
            close(wilson(0, 10, Z_95), (0.0, 0.2775)),
            "{:?}",
            wilson(0, 10, Z_95)
        );
        assert!(
            close(wilson(10, 10, Z_95), (0.7225, 1.0)),
            "{:?}",
            wilson(10, 10, Z_95)
        );
        assert!(
            close(wilson(97, 100, Z_95), (0.9155, 0.9897)),
            "{:?}",
            wilson(97, 100, Z_95)
        );
        assert_eq!(wilson(0, 0, Z_95), (0.0, 1.0));
    }

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(percentile(&v, 50.0), Some(5.0));
        assert_eq!(percentile(&v, 90.0), Some(9.0));
        assert_eq!(percentile(&v, 100.0), Some(10.0));
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert_eq!(percentile(&[3.5], 90.0), Some(3.5));
        assert_eq!(percentile(&[], 50.0), None);
        assert_eq!(percentile(&[1.0, 2.0, 3.0], 50.0), Some(2.0));
    }

    fn rec(seed: u64, captured: bool, exposure: f64, hh: u64) -> SeedRecord {
        let metrics = SeedMetrics {
            captured,
            capture_time_s: captured.then_some(12.25),
            collisions: CollisionCounts {
                hunter_hunter: hh,
                ..Default::default()
            },
            min_separation_m: Some(0.8),
            min_obstacle_clearance_m: None,
            exposure_s: exposure,
            path_length_m: 40.0,
        };
        let mut reasons = Vec::new();
        if !captured {
            reasons.push("not captured".into());
        }
        if hh > 0 {
            reasons.push("hunter collision".into());
        }
        if exposure > MAX_EXPOSURE_S {
            reasons.push(format!("exposure {exposure:.2} s"));
        }
        SeedRecord {
            seed,
            success: reasons.is_empty(),
            reasons,
            metrics: Some(metrics),
            wall_time_s: 1.5,
        }
    }

    #[test]
    fn csv_rows_are_sorted_and_fixed() {
        let mut m = BTreeMap::new();
        for r in [rec(3, true, 0.1, 0), rec(1, false, 0.73, 1)] {
            m.insert(r.seed, r);
        }
        m.insert(2, SeedRecord::error(2, "boom", 0.25));
        let text = csv(&m);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(
            lines[1],
            "1,false,false,,1,0,0,0,0,0.800,,0.730,40.000,1.500"
        );
        assert_eq!(lines[2], "2,false,false,,,,,,,,,,,0.250");
        assert_eq!(
            lines[3],
            "3,true,true,12.250,0,0,0,0,0,0.800,,0.100,40.000,1.500"
        );
        let cols = CSV_HEADER.split(',').count();
        assert!(lines.iter().all(|l| l.split(',').count() == cols));
    }

    #[test]
    fn records_survive_their_line() {
        let r = rec(5, true, 0.123_456_789_012_345_6, 0);
        let (line, back) = through_line(&r).expect("round trip");
        assert!(!line.contains('\n'));
        // The same line always gives the same record (what a resume relies on)...
        assert_eq!(
            serde_json::from_str::<SeedRecord>(&line).expect("parse"),
            back
        );
        // ... and, to the precision of batch.csv, the record that was written.
        assert_eq!(back.csv_row(), r.csv_row());
    }
}

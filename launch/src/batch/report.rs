//! batch.json: the batch's figures, derived from its records.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;
use swarmhunt_world::metrics::CollisionCounts;

use super::record::{SeedMetrics, SeedRecord};
use super::stats::{Z_95, percentile, wilson};
use super::{BatchKey, Plan, run_dir};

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
    /// The seed's run folder, relative to the batch folder: a batch folder can be moved, or
    /// merged from shards that ran elsewhere.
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
    pub fn new(plan: &Plan, records: &BTreeMap<u64, SeedRecord>, elapsed_s: f64) -> Self {
        let done = records.len() as u64;
        let successes = records.values().filter(|r| r.success).count() as u64;
        let metrics: Vec<&SeedMetrics> = records
            .values()
            .filter_map(|r| r.metrics.as_ref())
            .collect();
        let (lo, hi) = wilson(successes, done, Z_95);
        Self {
            scenario: plan.key.scenario.clone(),
            first_seed: plan.seed_list().start,
            seeds: plan.seed_list().count() as u64,
            jobs: plan.jobs,
            done,
            complete: done == plan.seed_list().count() as u64,
            successes,
            success_rate: if done > 0 {
                successes as f64 / done as f64
            } else {
                0.0
            },
            wilson_95: [lo, hi],
            captured: metrics.iter().filter(|m| m.captured).count() as u64,
            capture_time_s: Percentiles::of_captures(&metrics),
            collisions: CollisionTotals::of(&metrics),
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
            wall_time_s: WallTimes::of(records, elapsed_s),
            failures: records
                .values()
                .filter(|r| !r.success)
                .map(|r| Failure {
                    seed: r.seed,
                    reasons: r.reasons.clone(),
                    replay: plan.replay(r.seed),
                    run_dir: run_dir(Path::new(""), r.seed).display().to_string(),
                })
                .collect(),
            args: plan.key.clone(),
        }
    }
}

impl Percentiles {
    /// p50 and p90 of the captured seeds' capture times; `None` when none was captured.
    fn of_captures(metrics: &[&SeedMetrics]) -> Option<Self> {
        let mut captures: Vec<f64> = metrics
            .iter()
            .filter(|m| m.captured)
            .filter_map(|m| m.capture_time_s)
            .collect();
        captures.sort_by(f64::total_cmp);
        match (percentile(&captures, 50.0), percentile(&captures, 90.0)) {
            (Some(p50), Some(p90)) => Some(Self {
                p50,
                p90,
                method: "nearest-rank",
            }),
            _ => None,
        }
    }
}

impl CollisionTotals {
    fn of(metrics: &[&SeedMetrics]) -> Self {
        let mut by_kind = CollisionCounts::default();
        for m in metrics {
            let c = &m.collisions;
            by_kind += *c;
        }
        Self {
            hunter: by_kind.hunter(),
            target: by_kind.target(),
            total: by_kind.total(),
            by_kind,
        }
    }
}

impl WallTimes {
    fn of(records: &BTreeMap<u64, SeedRecord>, elapsed_s: f64) -> Self {
        let mut walls: Vec<f64> = records.values().map(|r| r.wall_time_s).collect();
        walls.sort_by(f64::total_cmp);
        Self {
            total_runs: walls.iter().sum(),
            per_run_median: percentile(&walls, 50.0),
            elapsed: elapsed_s,
        }
    }
}

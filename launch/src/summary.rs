//! summary.json (SPEC §10), built from the run folder's typed records, and the short tables
//! printed at the end of a run.
//!
//! - [`Summary::new`] and [`summarise`]: the facts every run has;
//! - [`compose_summary`]: a multi-process run's summary from what its processes left behind;
//! - [`faults_from_events`]: one [`FaultRecord`] per fault, mined from events.jsonl.

mod compose;
mod fault_records;

use std::collections::BTreeMap;

use serde::Serialize;
use swarmhunt_shared::Scenario;
use swarmhunt_shared::latency::{Percentiles, hop};
use swarmhunt_shared::runfolder::LatencyReport;
use swarmhunt_world::metrics::MetricsSummary;
use swarmhunt_world::task::WorldTask;

pub use compose::compose_summary;
pub use fault_records::{
    DetectionLatency, FaultKind, FaultRecord, NotRespawned, Reformation, When, faults_from_events,
    faults_in,
};

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub seed: u64,
    pub transport: String,
    pub mode: String,
    pub hunters: usize,
    pub planner: String,
    pub avoidance: bool,
    pub downwash_model: String,
    #[serde(flatten)]
    pub metrics: MetricsSummary,
    pub wall_time_s: f64,
    pub real_time_factor: f64,
    pub faults: Vec<FaultRecord>,
    pub rejected_messages: u64,
    /// Per hop (µs), plus `deadline_misses` over ipc.
    pub latency_us: BTreeMap<String, LatencyFigure>,
    pub interrupted: bool,
}

/// One entry of summary.json's `latency_us`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum LatencyFigure {
    Hop(HopFigures),
    /// `deadline_misses`.
    Count(u64),
}

impl LatencyFigure {
    pub fn hop(&self) -> Option<&HopFigures> {
        match self {
            LatencyFigure::Hop(h) => Some(h),
            LatencyFigure::Count(_) => None,
        }
    }
}

/// A hop's figures (µs). Fields in alphabetical order, as summary.json always had them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HopFigures {
    pub count: u64,
    pub max: f64,
    pub p50: f64,
    /// Only when the figures come from the world's own histogram (latency.json had none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p90: Option<f64>,
    pub p99: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p999: Option<f64>,
}

impl HopFigures {
    /// count, p50, p99 and max: what summary.json keeps of a hop of latency.json.
    pub fn digest(p: &Percentiles) -> Self {
        Self {
            p90: None,
            p999: None,
            ..Self::full(p)
        }
    }

    /// Every percentile of `p`.
    pub fn full(p: &Percentiles) -> Self {
        Self {
            count: p.count,
            max: p.max,
            p50: p.p50,
            p90: Some(p.p90),
            p99: p.p99,
            p999: Some(p.p999),
        }
    }
}

/// The per-hop aggregates of latency.json, as summary.json's `latency_us` carries them.
pub fn latency_digest(latency: &LatencyReport) -> BTreeMap<String, LatencyFigure> {
    latency
        .hops
        .iter()
        .map(|(name, h)| {
            let figures = HopFigures::digest(&h.aggregate);
            (name.clone(), LatencyFigure::Hop(figures))
        })
        .collect()
}

/// The name serde gives a unit enum variant (`pso_star`, `lockstep`, ...).
pub fn serde_name<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_value(v)
        .ok()
        .and_then(|j| j.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// summary.json from the world's metrics and the run's facts.
pub fn summarise(
    cfg: &Scenario,
    world: &WorldTask,
    transport: &str,
    wall_s: f64,
    rejected: u64,
    interrupted: bool,
) -> Summary {
    let mut s = Summary::new(cfg, transport, world.world().metrics(), wall_s);
    s.rejected_messages = rejected;
    s.interrupted = interrupted;
    s
}

impl Summary {
    /// The summary of a run of `cfg` over `transport` with the world's `metrics`; faults,
    /// rejected messages and latency are filled in by the caller.
    pub fn new(cfg: &Scenario, transport: &str, metrics: MetricsSummary, wall_s: f64) -> Self {
        let sim = metrics.sim_time_s;
        Self {
            scenario: cfg.name.clone(),
            seed: cfg.seed,
            transport: transport.to_string(),
            mode: serde_name(&cfg.mode),
            hunters: cfg.hunters.len(),
            planner: serde_name(&cfg.planner.kind),
            avoidance: cfg.avoidance.enabled,
            downwash_model: serde_name(&cfg.downwash.model),
            metrics,
            wall_time_s: wall_s,
            real_time_factor: if wall_s > 0.0 { sim / wall_s } else { 0.0 },
            faults: Vec::new(),
            rejected_messages: 0,
            latency_us: BTreeMap::new(),
            interrupted: false,
        }
    }

    /// The figures of hop `name`, if the run measured it.
    pub fn hop(&self, name: &str) -> Option<&HopFigures> {
        self.latency_us.get(name).and_then(LatencyFigure::hop)
    }

    /// A few lines for the terminal.
    pub fn table(&self) -> String {
        let m = &self.metrics;
        let capture = match m.capture_time_s {
            Some(t) => format!("yes, at {t:.1} s"),
            None => "no".to_string(),
        };
        let error = m
            .encirclement_error_m
            .as_ref()
            .map_or("-".to_string(), |e| {
                format!("{:.3} m mean, {:.3} m max", e.mean, e.max)
            });
        let clearance = m
            .min_obstacle_clearance_m
            .map_or("-".to_string(), |c| format!("{c:.2} m"));
        [
            format!(
                "scenario          {} (seed {}, {} hunters, {}, {})",
                self.scenario, self.seed, self.hunters, self.transport, self.mode
            ),
            format!("captured          {capture}"),
            format!("encirclement err  {error}"),
            format!(
                "collisions        {}{}",
                m.collisions,
                match m.collisions_by_kind.downed_obstacle {
                    0 => String::new(),
                    n => format!(" (and {n} drone(s) already down struck by an obstacle)"),
                }
            ),
            format!("min separation    {:.2} m", m.min_separation_m),
            format!("min clearance     {clearance}"),
            format!(
                "downwash          max {:.2} m/s², exposure {:.2} s above {:.1} m/s² ({})",
                m.downwash.max_mps2,
                m.downwash.exposure_s,
                m.downwash.tolerance_mps2,
                self.downwash_model
            ),
            format!("path length       {:.1} m total", m.path_length_m.total),
            format!(
                "time              {:.1} s simulated in {:.2} s wall (×{:.0})",
                m.sim_time_s, self.wall_time_s, self.real_time_factor
            ),
        ]
        .join("\n")
    }

    /// The latency table printed at the end of a run (µs, all agents together).
    pub fn latency_table(&self) -> String {
        let mut s = String::from("latency (µs)          p50        p99        max      count\n");
        for name in HOP_ORDER {
            let Some(h) = self.hop(name) else {
                continue;
            };
            s.push_str(&format!(
                "  {name:<20}{:>9.1}  {:>9.1}  {:>9.1}  {:>9}\n",
                h.p50, h.p99, h.max, h.count
            ));
        }
        s
    }
}

/// Hops in the order of a tick, for the table.
const HOP_ORDER: [&str; 15] = [
    hop::BRIDGE_DELIVERY,
    hop::TICK_DELIVERY,
    hop::OBS_DELIVERY,
    hop::SENSING,
    hop::PLANNING,
    hop::AVOIDANCE,
    hop::CONTROL,
    hop::HUNTER_COMPUTE,
    hop::COMMAND_DELIVERY,
    hop::COORDINATOR_COMPUTE,
    hop::ASSIGNMENT_DELIVERY,
    hop::ASSIGNMENT_AGE,
    hop::TICK_ROUND_TRIP,
    hop::TICK_OVERHEAD,
    hop::TICK_JITTER,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_figures_keep_their_json() {
        let p = Percentiles {
            count: 3,
            p50: 1.5,
            p90: 2.0,
            p99: 2.5,
            p999: 2.75,
            max: 3.0,
        };
        let digest = serde_json::to_string(&LatencyFigure::Hop(HopFigures::digest(&p)));
        assert_eq!(
            digest.expect("json"),
            r#"{"count":3,"max":3.0,"p50":1.5,"p99":2.5}"#
        );
        let full = serde_json::to_string(&LatencyFigure::Hop(HopFigures::full(&p)));
        assert_eq!(
            full.expect("json"),
            r#"{"count":3,"max":3.0,"p50":1.5,"p90":2.0,"p99":2.5,"p999":2.75}"#
        );
        let count = serde_json::to_string(&LatencyFigure::Count(4));
        assert_eq!(count.expect("json"), "4");
    }
}

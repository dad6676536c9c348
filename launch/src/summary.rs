//! summary.json (SPEC §10) and the short table printed at the end of a run.

use serde::Serialize;
use swarmhunt_world::metrics::MetricsSummary;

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
    pub faults: Vec<serde_json::Value>,
    pub rejected_messages: u64,
    pub latency_us: serde_json::Map<String, serde_json::Value>,
    pub interrupted: bool,
}

impl Summary {
    /// The summary of a run of `cfg` over `transport` with the world's `metrics`; faults,
    /// rejected messages and latency are filled in by the caller.
    pub fn new(
        cfg: &swarmhunt_shared::Scenario,
        transport: &str,
        metrics: MetricsSummary,
        wall_s: f64,
    ) -> Self {
        use crate::engine::serde_name;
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
            latency_us: serde_json::Map::new(),
            interrupted: false,
        }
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
            format!("collisions        {}", m.collisions),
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
}

/// The per-hop aggregates of latency.json, as summary.json's `latency_us` carries them.
pub fn latency_digest(latency: &serde_json::Value) -> serde_json::Map<String, serde_json::Value> {
    let mut out = serde_json::Map::new();
    if let Some(hops) = latency["hops"].as_object() {
        for (hop, v) in hops {
            let a = &v["aggregate"];
            out.insert(
                hop.clone(),
                serde_json::json!({ "count": a["count"], "p50": a["p50"], "p99": a["p99"], "max": a["max"] }),
            );
        }
    }
    out
}

/// Hops in the order of a tick, for the table.
const HOP_ORDER: [&str; 13] = [
    "tick_delivery",
    "obs_delivery",
    "sensing",
    "planning",
    "avoidance",
    "control",
    "hunter_compute",
    "command_delivery",
    "coordinator_compute",
    "assignment_delivery",
    "tick_round_trip",
    "tick_overhead",
    "tick_jitter",
];

impl Summary {
    /// The latency table printed at the end of a run (µs, all agents together).
    pub fn latency_table(&self) -> String {
        let mut s = String::from("latency (µs)          p50        p99        max      count\n");
        for hop in HOP_ORDER {
            let Some(v) = self.latency_us.get(hop) else {
                continue;
            };
            let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
            s.push_str(&format!(
                "  {hop:<20}{:>9.1}  {:>9.1}  {:>9.1}  {:>9}\n",
                f("p50"),
                f("p99"),
                f("max"),
                v["count"].as_u64().unwrap_or(0)
            ));
        }
        s
    }
}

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

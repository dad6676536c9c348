use std::path::PathBuf;

use clap::{Args, Subcommand};

use super::CliError;
use crate::bench;

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub which: BenchKind,
}

#[derive(Debug, Subcommand)]
pub enum BenchKind {
    /// Multi-process against in-process for growing hunter counts, side by side.
    Scale(ScaleArgs),
    /// Random hunter kills across runs: detection latency and time to re-capture.
    Faults(FaultsArgs),
}

#[derive(Debug, Args)]
pub struct FaultsArgs {
    /// The scenario the kills are made in.
    #[arg(long, default_value = "scenario2")]
    pub scenario: String,
    /// Runs (seeds 1..=runs).
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Random hunter kills per run.
    #[arg(long, default_value_t = 2)]
    pub kills: usize,
    /// Restart killed hunters after this many simulated seconds (default 5; 0 = never).
    #[arg(long, default_value_t = 5.0)]
    pub respawn_after: f64,
    #[arg(long)]
    pub json: bool,
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ScaleArgs {
    /// Hunter counts of the ring scenarios.
    #[arg(long, value_delimiter = ',', default_values_t = [4, 8, 12, 20])]
    pub hunters: Vec<usize>,
    /// Simulated seconds per run.
    #[arg(long, default_value_t = 30.0)]
    pub duration: f64,
    /// Also run these scenarios (built-in names or files).
    #[arg(long, value_delimiter = ',', default_values_t = ["scenario2".to_string()])]
    pub scenarios: Vec<String>,
    /// Print one JSON document instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Where the runs go (default: runs/bench-scale-<UTC time>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn bench(args: BenchArgs) -> Result<(), CliError> {
    match args.which {
        BenchKind::Scale(a) => scale(a),
        BenchKind::Faults(a) => faults(a),
    }
}

fn faults(a: FaultsArgs) -> Result<(), CliError> {
    if a.runs == 0 || a.kills == 0 {
        return Err(CliError::BadInput(
            "--runs and --kills: must be at least 1".into(),
        ));
    }
    if !(a.respawn_after.is_finite() && a.respawn_after >= 0.0) {
        return Err(CliError::BadInput(format!(
            "--respawn-after: must be >= 0, got {}",
            a.respawn_after
        )));
    }
    swarmhunt_shared::scenario::load(&a.scenario)?;
    let respawn = (a.respawn_after > 0.0).then_some(a.respawn_after);
    let out = a
        .out
        .unwrap_or_else(|| super::run::default_run_dir("bench-faults"));
    let r = bench::faults(&a.scenario, a.runs, a.kills, respawn, &out)?;
    if a.json {
        let doc = serde_json::json!({ "bench": "faults", "result": r, "out": out });
        say!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        say!(
            "{} kills in {} runs of {} (control period {} s)",
            r.kills,
            r.runs,
            r.scenario,
            r.control_dt_s
        );
        say!(
            "detection          {}/{}  p50 {:.3} s  max {:.3} s simulated  (wall p50 {:.1} ms, max {:.1} ms)",
            r.detected,
            r.kills,
            r.detection_sim_s.p50,
            r.detection_sim_s.max,
            r.detection_wall_ms.p50,
            r.detection_wall_ms.max
        );
        say!(
            "kill to re-capture {}/{}  p50 {:.1} s  max {:.1} s simulated",
            r.recaptured,
            r.kills,
            r.kill_to_recapture_s.p50,
            r.kill_to_recapture_s.max
        );
        say!("collisions         {}", r.collisions);
        say!("runs in {}", out.display());
    }
    Ok(())
}

fn scale(a: ScaleArgs) -> Result<(), CliError> {
    if !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(CliError::BadInput(format!(
            "--duration: must be a positive number of seconds, got {}",
            a.duration
        )));
    }
    let mut scenarios = Vec::new();
    for &n in &a.hunters {
        if n == 0 || n > swarmhunt_shared::MAX_HUNTERS {
            return Err(CliError::BadInput(format!(
                "--hunters: {n} is not within 1..={}",
                swarmhunt_shared::MAX_HUNTERS
            )));
        }
        scenarios.push(bench::ring_scenario(n, a.duration)?);
    }
    for name in &a.scenarios {
        scenarios.push(swarmhunt_shared::scenario::load(name)?);
    }
    let out = a
        .out
        .unwrap_or_else(|| super::run::default_run_dir("bench-scale"));
    let rows = bench::scale(&scenarios, &out)?;
    if a.json {
        let doc =
            serde_json::json!({ "bench": "scale", "mode": "lockstep", "rows": rows, "out": out });
        say!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        say!("{}", bench::scale_table(&rows));
        say!("runs in {}", out.display());
    }
    Ok(())
}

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
    }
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

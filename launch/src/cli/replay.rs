use std::path::PathBuf;

use clap::Args;

use super::CliError;
use crate::replay::{ReplayError, write_replay};

/// What `swarmhunt replay --help` ends with.
const EXAMPLES: &str = "\
Examples:
  # a run folder, then its replay: open runs/s1/replay.html in a browser
  swarmhunt run scenario1 --transport inproc --no-report --out runs/s1
  swarmhunt replay runs/s1";

#[derive(Debug, Args)]
#[command(after_help = EXAMPLES)]
pub struct ReplayArgs {
    /// The run folder (what `swarmhunt run` wrote).
    pub run_dir: PathBuf,
}

pub fn replay(args: &ReplayArgs) -> Result<(), CliError> {
    let started = std::time::Instant::now();
    let replayed = write_replay(&args.run_dir).map_err(|e| match e {
        ReplayError::BadInput { .. } => CliError::BadInput(e.to_string()),
        ReplayError::Write { .. } => CliError::Failed(anyhow::Error::new(e)),
    })?;
    for w in &replayed.warnings {
        eprintln!("warning: {w}");
    }
    let path = replayed.path;
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    crate::cli::say!(
        "wrote {} ({:.1} MB in {:.2} s); open it in a browser, no network needed",
        path.display(),
        size as f64 / 1e6,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

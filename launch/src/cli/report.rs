//! `swarmhunt report DIR`: the pictures and report.md of a run, batch or sweep folder.

use std::path::{Path, PathBuf};

use clap::Args;

use super::CliError;
use crate::report::{self, ReportError};

/// What `swarmhunt report --help` ends with.
const EXAMPLES: &str = "\
Examples:
  # draw the pictures of a run folder again (runs/s1/report.md)
  swarmhunt report runs/s1
  # a batch folder: capture times, failing seeds and the success rate
  swarmhunt report runs/clutter
  # a sweep folder: the success rate against the swept value (sweep.csv refreshed too)
  swarmhunt report runs/noise";

#[derive(Debug, Args)]
#[command(after_help = EXAMPLES)]
pub struct ReportArgs {
    /// A run folder (from `swarmhunt run`), a batch folder (from `swarmhunt batch`) or a sweep
    /// folder (from `swarmhunt sweep`).
    pub dir: PathBuf,
}

pub fn report(args: &ReportArgs) -> Result<(), CliError> {
    let written = report::report(&args.dir).map_err(|e| match e {
        ReportError::BadInput { .. } => CliError::BadInput(e.to_string()),
        ReportError::Write { .. } => CliError::Failed(anyhow::anyhow!(e)),
    })?;
    for w in &written.warnings {
        eprintln!("warning: {w}");
    }
    crate::cli::say!("report            {}", written.page.display());
    Ok(())
}

/// The report at the end of `swarmhunt run` and `compare`: a failure to draw is a warning, not
/// a failed run (the run folder is complete without pictures).
pub fn after_run(dir: &Path, quiet: bool) {
    match report::report(dir) {
        Ok(w) => {
            for line in &w.warnings {
                eprintln!("warning: {line}");
            }
            if !quiet {
                crate::cli::say!("report            {}", w.page.display());
            }
        }
        Err(e) => eprintln!("warning: no report: {e}"),
    }
}

use clap::Args;

use super::CliError;

/// What `swarmhunt validate --help` ends with.
const EXAMPLES: &str = "\
Examples:
  # a built-in scenario: its hunters, obstacles, length and seed once resolved
  swarmhunt validate scenario2
  # a file (this path from the repository's root)
  swarmhunt validate launch/scenarios/stress/team16-move.toml";

#[derive(Debug, Args)]
#[command(after_help = EXAMPLES)]
pub struct ValidateArgs {
    /// A built-in scenario name or a path to a TOML file.
    pub scenario: String,
}

pub fn validate(args: &ValidateArgs) -> Result<(), CliError> {
    let s = swarmhunt_shared::scenario::load(&args.scenario)?;
    crate::cli::say!(
        "ok: {} — {} hunters, {} obstacles, {:.0} s at {} s per tick, seed {}",
        s.name,
        s.hunters.len(),
        s.obstacles.len(),
        s.duration_s,
        s.control_dt_s,
        s.seed
    );
    Ok(())
}

use clap::Args;

use super::CliError;

/// What `swarmhunt validate --help` ends with.
const EXAMPLES: &str = "\
Examples:
  # a built-in scenario: its hunters, obstacles, length and seed once resolved
  swarmhunt validate scenario2
  # a file (this path from the repository's root)
  swarmhunt validate launch/scenarios/stress/team16-move.toml
  # check an override before a batch or a sweep uses it
  swarmhunt validate clutter-move05 --set sensing.noise_m=0.1";

#[derive(Debug, Args)]
#[command(after_help = EXAMPLES)]
pub struct ValidateArgs {
    /// A built-in scenario name or a path to a TOML file.
    pub scenario: String,
    /// Set a scenario key by its dotted path first, as `swarmhunt run --set` does. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

pub fn validate(args: &ValidateArgs) -> Result<(), CliError> {
    let set = super::run::parse_set(&args.set)?;
    swarmhunt_shared::scenario::check_set(&set, &[])?;
    let s = swarmhunt_shared::scenario::load_set(&args.scenario, None, None, &set)?;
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

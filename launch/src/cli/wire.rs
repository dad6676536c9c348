//! `swarmhunt wire`: the wire contract of this build — services, message layouts, the numbers
//! the messages carry — for an agent written in another language to check itself against.

use clap::Args;
use swarmhunt_shared::ipc::Contract;

use super::CliError;

const EXAMPLES: &str = "\
Examples:
  # the contract as Markdown tables
  swarmhunt wire
  # as JSON, for a program (the Python package checks its messages against it)
  swarmhunt wire --json";

#[derive(Debug, Args)]
#[command(after_help = EXAMPLES)]
pub struct WireArgs {
    /// Print one JSON document (what a run's join.json carries as `wire`).
    #[arg(long)]
    pub json: bool,
}

pub fn wire(args: &WireArgs) -> Result<(), CliError> {
    let contract = Contract::of_this_build();
    if args.json {
        let text = serde_json::to_string_pretty(&contract).map_err(anyhow::Error::from)?;
        crate::cli::say!("{text}");
    } else {
        crate::cli::say!("{}", contract.markdown().trim_end());
    }
    Ok(())
}

//! The command line (SPEC §7). One `Args` struct per subcommand, each in its own file.

/// `println!` that ignores a closed stdout (`swarmhunt ... | head` must not panic).
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}
pub(crate) use say;

mod batch;
mod bench;
mod compare;
mod replay;
mod report;
mod run;
mod scenarios;
mod soak;
mod sweep;
mod validate;
mod wire;

use clap::{Parser, Subcommand};

pub use run::RunArgs;

/// What `swarmhunt --help` ends with.
const EXAMPLES: &str = "\
Examples:
  # fly the built-in scenario2 as a multi-process swarm (the same as `swarmhunt run`)
  swarmhunt
  # list the built-in scenarios, then fly one in this process
  swarmhunt scenarios
  swarmhunt run scenario1 --transport inproc
Each command's --help ends with examples of its own.";

/// What `swarmhunt scenarios --help` ends with.
const SCENARIOS_EXAMPLES: &str = "\
Examples:
  # each built-in scenario with the first sentence of its description
  swarmhunt scenarios";

/// What `swarmhunt host --help` ends with.
const HOST_EXAMPLES: &str = "\
Examples:
  # serve runs over QUIC with mutual TLS (certificates in host.json5)
  swarmhunt host --listen quic/0.0.0.0:7447 --zenoh-config host.json5
  # serve one run over loopback TCP, then exit: a launcher on this machine uses
  # `swarmhunt run scenario2 --hosts b=tcp/127.0.0.1:7447`
  swarmhunt host --listen tcp/127.0.0.1:7447 --once
  # fly hunter-3 with a program of your own when a launcher places it here (--place hunter-3@b)
  swarmhunt host --listen tcp/127.0.0.1:7447 --agent hunter-3=agents/python/examples/vertex_hunter.py";

/// What `swarmhunt clean --help` ends with.
const CLEAN_EXAMPLES: &str = "\
Examples:
  # after a launcher was killed with SIGKILL
  swarmhunt clean";

/// `swarmhunt --version`: the agents' and the world's builds too, the ones an agent binary beside
/// the launcher must say to be started (`agent_process.rs`).
static VERSION: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
    format!(
        "{} (agents build {}, world build {})",
        env!("CARGO_PKG_VERSION"),
        swarmhunt_agents::BUILD_ID,
        swarmhunt_world::BUILD_ID,
    )
});

/// Multi-UAV cooperative hunting with downwash-aware formations.
///
/// With no command, runs the built-in `scenario2` and writes a run folder.
#[derive(Debug, Parser)]
#[command(name = "swarmhunt", version = VERSION.as_str(), about, long_about = None, after_help = EXAMPLES)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario and write a run folder.
    Run(RunArgs),
    /// Check a scenario file (or built-in name) and print what it resolves to.
    Validate(validate::ValidateArgs),
    /// List the built-in scenarios.
    #[command(after_help = SCENARIOS_EXAMPLES)]
    Scenarios,
    /// Measure: `bench ipc` (raw transport), `bench scale` (4–20 hunters), `bench faults`,
    /// `bench pso` (the paper's Table 1).
    Bench(bench::BenchArgs),
    /// The paper's method against the leader–follower baseline of its §7 on the same scenario
    /// and seed, side by side (default `fig21`, the paper's Fig. 21).
    Compare(compare::CompareArgs),
    /// Draw the pictures of a run, batch or sweep folder into `report/` and `report.md`
    /// (`run` and `compare` do it at their end unless `--no-report`).
    Report(report::ReportArgs),
    /// Run many seeds of a scenario in process, in parallel: success rate with a 95 % interval,
    /// batch.csv and batch.json; a stopped batch resumes with the same command.
    Batch(batch::BatchArgs),
    /// One batch per value of a scenario key (`--param KEY=V1,V2,...`): sweep.csv and a plot of
    /// the success rate against the value; a stopped sweep resumes with the same command.
    Sweep(sweep::SweepArgs),
    /// Fly a swarm for minutes or hours in real time while random hunters and the coordinator
    /// are killed and paused; report stalls, lost records, undetected faults and resource growth.
    Soak(soak::SoakArgs),
    /// Write `replay.html` into a run folder: a 3D replay of the run that opens offline.
    Replay(replay::ReplayArgs),
    /// Serve runs across machines: start and bridge the hunters a launcher's `--hosts` places
    /// on this machine (Zenoh between hosts, iceoryx2 within).
    #[command(after_help = HOST_EXAMPLES)]
    Host(HostArgs),
    /// Remove what runs whose launcher died (killed with SIGKILL, say) left in shared memory and
    /// the runtime folder. Every run does this at its start too.
    #[command(after_help = CLEAN_EXAMPLES)]
    Clean,
    /// Print the wire contract: every service, message layout and number an agent in another
    /// language must match (`--json` for a program).
    Wire(wire::WireArgs),
    /// Run one agent of a swarm (what `swarmhunt run` starts when the agent binaries are not
    /// beside it).
    #[command(hide = true, subcommand)]
    Agent(AgentCommand),
}

#[derive(Debug, Subcommand)]
pub enum AgentCommand {
    World(swarmhunt_world::world_process::WorldArgs),
    Hunter(swarmhunt_agents::hunter_process::HunterArgs),
    Coordinator(swarmhunt_agents::coordinator_process::CoordinatorArgs),
    /// The peer of `bench ipc`.
    Pong(crate::bench_ipc::PongArgs),
}

#[derive(Debug, clap::Args)]
pub struct HostArgs {
    /// The Zenoh endpoint to listen on: tcp/ADDR:PORT (e.g. tcp/0.0.0.0:7447), or
    /// quic/ADDR:PORT (encrypted, certificates from --zenoh-config).
    #[arg(long, value_name = "tcp|quic/ADDR:PORT")]
    pub listen: String,
    /// Serve one run, then exit.
    #[arg(long)]
    pub once: bool,
    /// Zenoh's own configuration (JSON5) to start from: certificates for quic/, authentication.
    /// Needed for a quic/ endpoint. See docs/guide/07-hosts.md.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<std::path::PathBuf>,
    /// Listen with tcp/ on an address other than loopback without asking a password (usrpwd in
    /// --zenoh-config). tcp/ is then neither encrypted nor authenticated: anyone who can reach
    /// the port can start hunters here and disturb a run. Use quic/ with mutual TLS, or a
    /// password, where that matters.
    #[arg(long)]
    pub insecure: bool,
    /// Let a program of your own run an agent that a launcher places on this host:
    /// `hunter-2=python3 my_hunter.py` (split as a shell would, run without one, in this
    /// folder). The launcher can only place the agent here; it never sends a command this host
    /// would run. Repeatable.
    #[arg(long = "agent", value_name = "AGENT=COMMAND")]
    pub agents: Vec<String>,
}

/// A failure with the exit code it should end the process with.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: one line naming the file, key and reason (exit 2).
    #[error("{0}")]
    BadInput(String),
    /// The run failed (exit 1).
    #[error(transparent)]
    Failed(#[from] anyhow::Error),
    /// Ctrl-C or SIGTERM cut the run short (exit 130); its folder holds what was done.
    #[error("{0}")]
    Interrupted(String),
}

impl CliError {
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::BadInput(_) => crate::EXIT_BAD_INPUT,
            CliError::Failed(_) => crate::EXIT_FAILED,
            CliError::Interrupted(_) => crate::EXIT_INTERRUPTED,
        }
    }
}

impl From<swarmhunt_shared::ScenarioError> for CliError {
    fn from(e: swarmhunt_shared::ScenarioError) -> Self {
        CliError::BadInput(e.to_string())
    }
}

fn host(args: &HostArgs) -> Result<(), CliError> {
    crate::hosts::parse_host(&format!("listen={}", args.listen))
        .map_err(|e| CliError::BadInput(e.replace("--hosts", "--listen")))?;
    let zenoh = crate::hosts::ZenohBase::from_flag(args.zenoh_config.as_deref())
        .map_err(CliError::BadInput)?;
    crate::hosts::check_certificates(&args.listen, &zenoh, "--listen")
        .map_err(CliError::BadInput)?;
    if let Some(address) = crate::hosts::exposed_tcp_address(&args.listen) {
        if zenoh.requires_password() {
            eprintln!(
                "swarmhunt host: note: tcp/ on {address} asks a password of whoever connects, \
                 but what it carries is not encrypted"
            );
        } else if args.insecure {
            eprintln!(
                "swarmhunt host: WARNING: --insecure: tcp/ on {address} is neither encrypted nor \
                 authenticated; anyone who can reach it can start hunters here and disturb a run"
            );
        } else {
            return Err(CliError::BadInput(format!(
                "--listen: `{}` is tcp/ on {address}, which is not a loopback address: tcp/ is \
                 neither encrypted nor authenticated, so anyone who can reach it can start \
                 hunters here and disturb a run; use quic/ with --zenoh-config (mutual TLS), ask \
                 for a password (usrpwd in --zenoh-config), or say --insecure on a network you \
                 trust",
                args.listen
            )));
        }
    }
    let allowed = allowed_agents(&args.agents)?;
    crate::hosts::host::serve(&args.listen, args.once, &zenoh, &allowed)?;
    Ok(())
}

/// `swarmhunt host --agent AGENT=COMMAND`...: each a coordinator or a hunter, with a program
/// that is there to start (the team's size is the launcher's, so a hunter's index is checked
/// when a run places it).
fn allowed_agents(specs: &[String]) -> Result<crate::hosts::host::Allowed, CliError> {
    let mut allowed = crate::hosts::host::Allowed::new();
    for spec in specs {
        let (agent, command) = run::parse_agent(spec, swarmhunt_shared::MAX_HUNTERS)?;
        let words = swarmhunt_shared::scenario::command_words(&command)
            .map_err(|e| CliError::BadInput(format!("--agent {spec}: {e}")))?;
        crate::agent_process::find_program(&words[0]).map_err(|e| {
            CliError::BadInput(format!("--agent {spec}: cannot start `{}`: {e}", words[0]))
        })?;
        allowed.insert(agent, words);
    }
    Ok(allowed)
}

/// Parses the arguments, runs the command and returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // clap prints help and version to stdout with code 0, usage errors with code 2.
            let _ = e.print();
            return e.exit_code();
        }
    };
    if !matches!(cli.command, Some(Command::Agent(_))) {
        swarmhunt_shared::process::init_tracing();
    }
    let result = match cli.command {
        None => run::run(RunArgs::default_job()),
        Some(Command::Run(args)) => run::run(args),
        Some(Command::Validate(args)) => validate::validate(&args),
        Some(Command::Scenarios) => scenarios::list(),
        Some(Command::Compare(args)) => compare::compare(&args),
        Some(Command::Replay(args)) => replay::replay(&args),
        Some(Command::Report(args)) => report::report(&args),
        Some(Command::Clean) => {
            let removed = swarmhunt_shared::ipc::remove_stale_runs();
            say!(
                "removed {} dead run(s) from {}{}",
                removed.len(),
                swarmhunt_shared::ipc::runtime_dir().display(),
                if removed.is_empty() {
                    String::new()
                } else {
                    let ids: Vec<String> = removed.iter().map(ToString::to_string).collect();
                    format!(": {}", ids.join(" "))
                }
            );
            Ok(())
        }
        Some(Command::Host(args)) => host(&args),
        Some(Command::Bench(args)) => bench::bench(args),
        Some(Command::Batch(args)) => batch::batch(args),
        Some(Command::Sweep(args)) => sweep::sweep(args),
        Some(Command::Soak(args)) => soak::soak(args),
        Some(Command::Wire(args)) => wire::wire(&args),
        Some(Command::Agent(agent)) => {
            return match agent {
                AgentCommand::World(a) => swarmhunt_world::world_process::run_main(a),
                AgentCommand::Hunter(a) => swarmhunt_agents::hunter_process::hunter_main(a),
                AgentCommand::Coordinator(a) => {
                    swarmhunt_agents::coordinator_process::coordinator_main(a)
                }
                AgentCommand::Pong(a) => crate::bench_ipc::pong_main(a),
            };
        }
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            match &e {
                CliError::BadInput(msg) => eprintln!("error: {msg}"),
                CliError::Failed(err) => eprintln!("error: {err:#}"),
                CliError::Interrupted(msg) => eprintln!("interrupted: {msg}"),
            }
            e.exit_code()
        }
    }
}

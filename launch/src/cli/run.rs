use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use swarmhunt_shared::AgentId;
use swarmhunt_shared::scenario::{self, Mode, Override, PlannerKind, Profile, Scenario};

use super::CliError;
use crate::run_dir::{RunOutcome, claim_run_folder, default_run_dir};
use crate::{engine, swarm};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Transport {
    /// Every agent its own process over iceoryx2 shared memory.
    Ipc,
    /// Everything in this process, in a fixed order: the reference for determinism.
    Inproc,
    /// Every agent its own process, a Zenoh client of a router in the launcher on the loopback
    /// (the same topics and trajectory as ipc; what a middleware costs beside shared memory).
    Zenoh,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    Lockstep,
    Realtime,
}

/// What `swarmhunt run --help` ends with.
const EXAMPLES: &str = "\
Examples:
  # fly scenario1 with seed 4 in this process, into runs/s1
  swarmhunt run scenario1 --seed 4 --transport inproc --out runs/s1
  # kill hunter-1 at 5 s of simulated time and restart it 5 s later
  swarmhunt run scenario2 --kill hunter-1@5 --respawn-after 5
  # any scenario key by its dotted path: noisier sensing and a wider formation
  swarmhunt run scenario2 --transport inproc --set sensing.noise_m=0.1 --set formation.radius_m=3
  # hunter-1 flown by a program of your own, here the Python example (quote a command with spaces)
  swarmhunt run scenario2 --agent hunter-1=agents/python/examples/vertex_hunter.py";

#[derive(Debug, Args)]
#[command(after_help = EXAMPLES)]
pub struct RunArgs {
    /// A built-in scenario name (see `swarmhunt scenarios`) or a path to a TOML file.
    #[arg(default_value = "scenario2")]
    pub scenario: String,
    /// How the agents talk.
    #[arg(long, value_enum, default_value_t = Transport::Ipc)]
    pub transport: Transport,
    /// Override the scenario's mode.
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// Override the scenario's seed.
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=i64::MAX as u64))]
    pub seed: Option<u64>,
    /// Override the scenario's duration (s).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Lay a profile over the scenario's defaults: `paper` for the paper's literal choices
    /// (keys the file sets still win), `default` for none. Replaces the file's `profile`.
    #[arg(long, value_name = "NAME")]
    pub profile: Option<String>,
    /// Override `planner.kind`: `pso_star` (the paper's), `pso` (standard PSO, eqs 8–12) or
    /// `leader_follower` (the §7.1 baseline).
    #[arg(long, value_name = "KIND")]
    pub planner: Option<String>,
    /// Set a scenario key by its dotted path, as if the file said it (`sensing.noise_m=0.1`,
    /// `hunters[0].start=[1,2,0]`); VALUE is TOML, a bare word a string. Checked as the file's
    /// keys are; wins over the file and the profile. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Run folder (default: runs/<scenario>-<UTC time>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Clear a non-empty `--out` run folder first (without it, one is refused).
    #[arg(long)]
    pub force: bool,
    /// Kill an agent with SIGKILL at a simulated time: `hunter-1@5`, `coordinator@8`, `world@20`;
    /// or `random:K` for K hunters at seeded random times. Repeatable.
    #[arg(long = "kill", value_name = "AGENT@SECONDS|random:K")]
    pub kills: Vec<String>,
    /// Restart a killed hunter this many simulated seconds after its death (also the hunters
    /// of the scenario's `[[faults]]` without a `respawn_after_s`; the resolved scenario.toml
    /// records it).
    #[arg(long, value_name = "SECONDS")]
    pub respawn_after: Option<f64>,
    /// Lockstep: how long the world waits for one tick's commands before going on without them (ms).
    /// At least 1: with no wait at all, which commands make a tick would depend on timing.
    #[arg(long, default_value_t = swarm::DEFAULT_DEADLINE_MS,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub deadline_ms: u64,
    /// The low-latency wait: every agent's wait spins this long (µs) on its topics before it
    /// sleeps on their wake-up. A spin is bounded and comes only before a sleep, so an idle
    /// swarm does not burn cores; on a machine with fewer cores than agents it may cost more
    /// than it saves (`swarmhunt bench ipc` measures both). Default: the environment's
    /// SWARMHUNT_SPIN_US, else 0 (off).
    #[arg(long, value_name = "US",
          value_parser = clap::value_parser!(u64).range(0..=swarmhunt_shared::ipc::MAX_SPIN_US))]
    pub spin_us: Option<u64>,
    /// Other machines running `swarmhunt host`: NAME=tcp/ADDR:PORT (or quic/ADDR:PORT, with
    /// --zenoh-config), comma-separated. The world and the coordinator stay here unless placed;
    /// hunters are spread evenly unless `--place` names one.
    #[arg(long, value_name = "NAME=tcp|quic/ADDR:PORT", value_delimiter = ',')]
    pub hosts: Vec<String>,
    /// Put an agent on a host of `--hosts`: `world@b`, `coordinator@c`, `hunter-2@b`,
    /// `hunter-0..3@b` (inclusive). Repeatable; once one names a hunter, the hunters not named
    /// stay here.
    #[arg(long = "place", value_name = "AGENT@NAME")]
    pub places: Vec<String>,
    /// Zenoh's own configuration (JSON5) for the links to `--hosts`: certificates for quic/,
    /// authentication. Needed for quic/ endpoints. See docs/guide/07-hosts.md.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<std::path::PathBuf>,
    /// Run a program of your own, in any language, as an agent: `hunter-1=python3 my_hunter.py`
    /// (or `coordinator=...`). COMMAND is split into words as a shell would and run without
    /// one, in this folder; it finds the run through $SWARMHUNT_JOIN. Supervised as the
    /// launcher's own agents are (pids.json, --kill, --respawn-after); its output is kept in
    /// agents/<agent>.log. Wins over the scenario's `[agents]`. Repeatable.
    #[arg(long = "agent", value_name = "AGENT=COMMAND")]
    pub agents: Vec<String>,
    /// Do not print progress.
    #[arg(long, short)]
    pub quiet: bool,
    /// Do not draw the report (pictures and report.md) at the end.
    #[arg(long)]
    pub no_report: bool,
}

impl RunArgs {
    /// What `swarmhunt` with no arguments runs: `swarmhunt run` with clap's defaults.
    pub fn default_job() -> Self {
        use clap::FromArgMatches;
        let matches = Self::augment_args(clap::Command::new("run")).get_matches_from(["run"]);
        Self::from_arg_matches(&matches).unwrap_or_else(|e| e.exit())
    }
}

/// A run as its flags ask for it, every flag checked and combined: what is left is to fly it.
struct RunRequest {
    cfg: Scenario,
    /// The run folder, claimed.
    dir: PathBuf,
    transport: Transport,
    opts: swarm::SwarmOptions,
    quiet: bool,
    /// Draw the report at the end.
    report: bool,
}

pub fn run(args: RunArgs) -> Result<(), CliError> {
    let req = resolve(&args)?;
    fly_and_tell(&req)
}

/// Checks the flags and builds the run they ask for: bad input is refused here, before any
/// agent starts.
fn resolve(args: &RunArgs) -> Result<RunRequest, CliError> {
    let cfg = scenario_from_flags(args)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(&cfg.name));
    claim_run_folder(&dir, args.force).map_err(CliError::BadInput)?;
    let opts = swarm_options(args, &cfg)?;
    Ok(RunRequest {
        cfg,
        dir,
        transport: args.transport,
        opts,
        quiet: args.quiet,
        report: !args.no_report,
    })
}

/// The scenario the flags make of the file: `--profile`, `--set` and the flags that set one key,
/// then the faults of `--kill` and `--respawn-after`; checked whole, and against the transport.
fn scenario_from_flags(args: &RunArgs) -> Result<Scenario, CliError> {
    let profile = parse_profile(args.profile.as_deref())?;
    let set = parse_set(&args.set)?;
    let taken = crate::batch::given_flags(&[
        ("seed", "--seed", args.seed.is_some()),
        ("profile", "--profile", profile.is_some()),
        ("planner.kind", "--planner", args.planner.is_some()),
        ("mode", "--mode", args.mode.is_some()),
        ("duration_s", "--duration", args.duration.is_some()),
    ]);
    scenario::check_set(&set, &taken)?;
    let mut cfg = scenario::load_set(&args.scenario, args.seed, profile, &set)?;
    if let Some(kind) = parse_planner(args.planner.as_deref())? {
        cfg.planner.kind = kind;
    }
    if let Some(mode) = args.mode {
        cfg.mode = match mode {
            ModeArg::Lockstep => Mode::Lockstep,
            ModeArg::Realtime => Mode::Realtime,
        };
    }
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(CliError::BadInput(format!(
                "--duration: must be a positive number of seconds, got {d}"
            )));
        }
        cfg.duration_s = d;
    }
    if let Some(r) = args.respawn_after
        && !(r.is_finite() && r > 0.0)
    {
        return Err(CliError::BadInput(format!(
            "--respawn-after: must be a positive number of seconds, got {r}"
        )));
    }
    for spec in &args.kills {
        crate::faults::add_kills(&mut cfg, spec, args.respawn_after).map_err(CliError::BadInput)?;
    }
    if let Some(r) = args.respawn_after {
        scenario::default_respawns(&mut cfg, r);
    }
    for spec in &args.agents {
        let (agent, command) = parse_agent(spec, cfg.hunters.len())?;
        cfg.agents.insert(agent, command);
    }
    scenario::validate(&cfg, &args.scenario)?;
    if !cfg.agents.is_empty() {
        check_agents(args, &cfg)?;
    }
    if args.transport == Transport::Inproc && !cfg.faults.is_empty() {
        return Err(CliError::BadInput(
            "faults: killing agents needs the multi-process swarm (--transport ipc)".into(),
        ));
    }
    if args.transport == Transport::Inproc && cfg.mode == Mode::Realtime {
        return Err(CliError::BadInput(
            "--mode realtime: real time needs the multi-process swarm (--transport ipc)".into(),
        ));
    }
    Ok(cfg)
}

/// How the swarm runs: the lockstep deadline, respawns, and the hosts of `--hosts` with
/// where `--place` puts each agent.
fn swarm_options(args: &RunArgs, cfg: &Scenario) -> Result<swarm::SwarmOptions, CliError> {
    let hosts = args
        .hosts
        .iter()
        .map(|h| crate::hosts::parse_host(h))
        .collect::<Result<Vec<_>, _>>()
        .map_err(CliError::BadInput)?;
    if !args.places.is_empty() && hosts.is_empty() {
        return Err(CliError::BadInput("--place: needs --hosts".into()));
    }
    if args.zenoh_config.is_some() && hosts.is_empty() {
        return Err(CliError::BadInput("--zenoh-config: needs --hosts".into()));
    }
    let zenoh = crate::hosts::ZenohBase::from_flag(args.zenoh_config.as_deref())
        .map_err(CliError::BadInput)?;
    for h in &hosts {
        crate::hosts::check_certificates(&h.endpoint, &zenoh, "--hosts")
            .map_err(CliError::BadInput)?;
    }
    if !hosts.is_empty() && args.transport == Transport::Zenoh {
        return Err(CliError::BadInput(
            "--hosts: a run across hosts goes over iceoryx2 and the hosts' bridge \
             (--transport ipc); --transport zenoh is one host"
                .into(),
        ));
    }
    if !hosts.is_empty() && args.transport == Transport::Inproc {
        return Err(CliError::BadInput(
            "--hosts: a run across hosts needs the multi-process swarm (--transport ipc)".into(),
        ));
    }
    let placement =
        crate::hosts::place(cfg.hunters.len(), &hosts, &args.places).map_err(CliError::BadInput)?;
    crate::hosts::check_placement(&placement, &hosts).map_err(CliError::BadInput)?;
    let spin_us = match args.spin_us {
        Some(us) => us,
        None => {
            let env = std::env::var(swarmhunt_shared::ipc::SPIN_ENV).ok();
            let spin = swarmhunt_shared::ipc::parse_spin(env.as_deref());
            spin.map_err(CliError::BadInput)?.as_micros() as u64
        }
    };
    Ok(swarm::SwarmOptions {
        deadline_ms: args.deadline_ms,
        spin_us,
        over_zenoh: args.transport == Transport::Zenoh,
        respawn_after_s: args.respawn_after,
        hosts,
        placement,
        zenoh,
    })
}

/// Flies the resolved run, prints its summary and, unless `--no-report`, draws its report.
fn fly_and_tell(req: &RunRequest) -> Result<(), CliError> {
    let outcome = fly(&req.cfg, &req.dir, req.transport, &req.opts, req.quiet)?;
    crate::cli::say!("{}", outcome.summary.table());
    crate::cli::say!("{}", outcome.summary.latency_table().trim_end());
    crate::cli::say!("run folder        {}", outcome.dir.display());
    if outcome.summary.interrupted {
        return Err(CliError::Interrupted(format!(
            "the run did not finish; {} has what was done until then",
            outcome.dir.join("summary.json").display()
        )));
    }
    if req.report {
        super::report::after_run(&outcome.dir, false);
    }
    Ok(())
}

/// Flies `cfg` over `transport` into the claimed run folder `dir`, with a progress bar unless
/// `quiet`.
pub(super) fn fly(
    cfg: &Scenario,
    dir: &Path,
    transport: Transport,
    opts: &swarm::SwarmOptions,
    quiet: bool,
) -> Result<RunOutcome, CliError> {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(cfg.ticks())
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {pos}/{len} ticks ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(cfg.name.clone());
    let mut progress = |k: u64, _n: u64| {
        if k.is_multiple_of(10) {
            bar.set_position(k);
        }
    };
    let outcome = match transport {
        Transport::Inproc => engine::run_inproc(cfg, dir, &mut progress)?,
        // `opts.over_zenoh` says which of the two the swarm flies over.
        Transport::Ipc | Transport::Zenoh => swarm::run_ipc(cfg, dir, opts, &mut progress)?,
    };
    bar.finish_and_clear();
    Ok(outcome)
}

/// `--agent AGENT=COMMAND`, refused with one line naming the flag: an agent the scenario has,
/// not the world, and a command with words in it.
pub(super) fn parse_agent(spec: &str, hunters: usize) -> Result<(AgentId, String), CliError> {
    let bad = |why: String| CliError::BadInput(format!("--agent {spec}: {why}"));
    let (name, command) = spec.split_once('=').ok_or_else(|| {
        bad("expected AGENT=COMMAND, e.g. hunter-1=\"python3 my_hunter.py\"".into())
    })?;
    let agent: AgentId = name.trim().parse().map_err(|e| bad(format!("{e}")))?;
    match agent {
        AgentId::World => {
            return Err(bad(
                "the world is the simulator, not an agent: only the coordinator and the \
                 hunters can be programs of your own"
                    .into(),
            ));
        }
        AgentId::Hunter(i) if i >= hunters => {
            return Err(bad(format!(
                "the scenario has {hunters} hunters (hunter-0..hunter-{})",
                hunters.saturating_sub(1)
            )));
        }
        _ => {}
    }
    scenario::command_words(command).map_err(bad)?;
    Ok((agent, command.to_string()))
}

/// Programs of the user's own run only in the multi-process swarm, on this machine, and must
/// be there to start: each is checked before the run folder is made.
fn check_agents(args: &RunArgs, cfg: &Scenario) -> Result<(), CliError> {
    let from_flag = |agent: &AgentId| {
        let prefix = format!("{agent}=");
        args.agents
            .iter()
            .any(|a| a.trim_start().starts_with(&prefix))
    };
    for (agent, command) in &cfg.agents {
        let what = if from_flag(agent) {
            format!("--agent {agent}")
        } else {
            format!("{}: agents.{agent}", args.scenario)
        };
        if args.transport == Transport::Inproc {
            return Err(CliError::BadInput(format!(
                "{what}: a program of your own needs the multi-process swarm (--transport ipc)"
            )));
        }
        if args.transport == Transport::Zenoh {
            return Err(CliError::BadInput(format!(
                "{what}: a program of your own joins the run over iceoryx2 (--transport ipc)"
            )));
        }
        if !args.hosts.is_empty() {
            return Err(CliError::BadInput(format!(
                "{what}: with --hosts, a program of your own runs on a host whose operator \
                 allows it (`swarmhunt host --agent`) and is placed there with --place"
            )));
        }
        let words = scenario::command_words(command)
            .map_err(|e| CliError::BadInput(format!("{what}: {e}")))?;
        crate::agent_process::find_program(&words[0])
            .map_err(|e| CliError::BadInput(format!("{what}: cannot start `{}`: {e}", words[0])))?;
    }
    Ok(())
}

/// `--profile NAME`, refused with one line naming the flag (not clap's usage block).
pub(crate) fn parse_profile(name: Option<&str>) -> Result<Option<Profile>, CliError> {
    name.map(|n| {
        n.parse::<Profile>()
            .map_err(|e| CliError::BadInput(format!("--profile: {e}")))
    })
    .transpose()
}

/// `--set KEY=VALUE`..., each refused with one line naming the key.
pub(crate) fn parse_set(texts: &[String]) -> Result<Vec<Override>, CliError> {
    texts
        .iter()
        .map(|t| Override::parse(t).map_err(CliError::from))
        .collect()
}

/// `--planner KIND`, refused with one line naming the flag and the kinds there are.
pub(crate) fn parse_planner(name: Option<&str>) -> Result<Option<PlannerKind>, CliError> {
    name.map(|n| {
        n.parse::<PlannerKind>()
            .map_err(|e| CliError::BadInput(format!("--planner: {e}")))
    })
    .transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_job_is_run_with_its_defaults() {
        let job = RunArgs::default_job();
        assert_eq!(job.scenario, "scenario2");
        assert_eq!(job.transport, Transport::Ipc);
        assert_eq!(job.deadline_ms, swarm::DEFAULT_DEADLINE_MS);
        assert!(job.mode.is_none() && job.seed.is_none() && job.duration.is_none());
        assert!(job.profile.is_none() && job.set.is_empty());
        assert!(job.out.is_none() && job.kills.is_empty() && job.respawn_after.is_none());
        assert!(!job.quiet && !job.force);
    }
}

//! `swarmhunt compare`: the paper's method against the leader–follower baseline of its §7 on
//! the same scenario and seed, both flown by the same swarm (multi-process by default), side by
//! side. Each run keeps its own run folder under the comparison's folder, beside
//! `compare.json`.

use std::path::PathBuf;

use clap::Args;
use serde::Serialize;
use swarmhunt_shared::scenario::{self, PlannerKind, Scenario};
use swarmhunt_world::metrics::MetricsSummary;

use super::CliError;
use super::run::{Transport, fly, parse_profile, parse_set};
use crate::run_dir::{claim_run_folder, default_run_dir};
use crate::swarm;
use swarmhunt_shared::runfolder::write_json;

/// The paper's Fig. 21 figures (§7.2): total trajectory length of the four hunters (m).
const PAPER_FIG21_PROPOSED_M: f64 = 53.94;
const PAPER_FIG21_LEADER_FOLLOWER_M: f64 = 65.51;

/// What `swarmhunt compare --help` ends with.
const EXAMPLES: &str = "\
Examples:
  # the paper's Fig. 21: both methods as multi-process swarms, side by side
  swarmhunt compare
  # the paper's literal choices, in this process, as one JSON document
  swarmhunt compare fig21 --profile paper --transport inproc --json";

#[derive(Debug, Args)]
#[command(after_help = EXAMPLES)]
pub struct CompareArgs {
    /// A built-in scenario name (see `swarmhunt scenarios`) or a path to a TOML file. Its
    /// planner flies the paper's method (`pso_star` if the file names `leader_follower`).
    #[arg(default_value = "fig21")]
    pub scenario: String,
    /// Override the scenario's seed.
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=i64::MAX as u64))]
    pub seed: Option<u64>,
    /// How the agents talk.
    #[arg(long, value_enum, default_value_t = Transport::Ipc)]
    pub transport: Transport,
    /// Lay a profile over the scenario for both methods (`paper`: the paper's literal choices,
    /// among them a cruise speed of v_max, which the baseline's reference speed follows too).
    #[arg(long, value_name = "NAME")]
    pub profile: Option<String>,
    /// Set a scenario key for both methods by its dotted path, as `swarmhunt run --set` does
    /// (`planner.kind` picks the method compared with the baseline). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The comparison's folder (default: runs/compare-<scenario>-<UTC time>/); the two run
    /// folders are `paper/` and `leader_follower/` inside it.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Clear a non-empty `--out` first.
    #[arg(long)]
    pub force: bool,
    /// Print one JSON document (compare.json) instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Do not print progress.
    #[arg(long, short)]
    pub quiet: bool,
    /// Do not draw the two runs' reports (pictures and report.md) at the end.
    #[arg(long)]
    pub no_report: bool,
}

/// One method's run.
#[derive(Debug, Serialize)]
struct MethodRun {
    planner: String,
    run_dir: PathBuf,
    metrics: MetricsSummary,
}

/// What the paper reports for the same scenario.
#[derive(Debug, Serialize)]
struct PaperFigures {
    proposed_path_m: f64,
    leader_follower_path_m: f64,
    path_ratio: f64,
}

/// compare.json.
#[derive(Debug, Serialize)]
struct Comparison {
    scenario: String,
    seed: u64,
    transport: String,
    /// `--set`, as given to both methods (absent when none was).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    set: Vec<scenario::Override>,
    proposed: MethodRun,
    leader_follower: MethodRun,
    /// Proposed total path length over the leader–follower's.
    path_ratio: f64,
    /// Only for `fig21`.
    paper: Option<PaperFigures>,
}

pub fn compare(args: &CompareArgs) -> Result<(), CliError> {
    let profile = parse_profile(args.profile.as_deref())?;
    let set = parse_set(&args.set)?;
    let taken = crate::batch::given_flags(&[
        ("seed", "--seed", args.seed.is_some()),
        ("profile", "--profile", profile.is_some()),
    ]);
    scenario::check_set(&set, &taken)?;
    let cfg = scenario::load_set(&args.scenario, args.seed, profile, &set)?;
    scenario::validate(&cfg, &args.scenario)?;
    if !cfg.faults.is_empty() {
        return Err(CliError::BadInput(format!(
            "{}: faults: a comparison flies without faults (use `swarmhunt run` to kill agents)",
            args.scenario
        )));
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(&format!("compare-{}", cfg.name)));
    claim_run_folder(&dir, args.force).map_err(CliError::BadInput)?;
    let proposed = flown_as(&cfg, paper_planner(cfg.planner.kind));
    let baseline = flown_as(&cfg, PlannerKind::LeaderFollower);
    let quiet = args.quiet || args.json;
    let proposed = run_method(&proposed, dir.join("paper"), args.transport, quiet)?;
    let leader_follower = run_method(
        &baseline,
        dir.join("leader_follower"),
        args.transport,
        quiet,
    )?;
    let comparison = Comparison {
        scenario: cfg.name.clone(),
        seed: cfg.seed,
        transport: args.transport_name().to_string(),
        set,
        path_ratio: proposed.metrics.path_length_m.total
            / leader_follower.metrics.path_length_m.total,
        paper: (cfg.name == "fig21").then(|| PaperFigures {
            proposed_path_m: PAPER_FIG21_PROPOSED_M,
            leader_follower_path_m: PAPER_FIG21_LEADER_FOLLOWER_M,
            path_ratio: PAPER_FIG21_PROPOSED_M / PAPER_FIG21_LEADER_FOLLOWER_M,
        }),
        proposed,
        leader_follower,
    };
    write_json(&dir, "compare.json", &comparison).map_err(|e| CliError::Failed(e.into()))?;
    if !args.no_report {
        for run in [&comparison.proposed, &comparison.leader_follower] {
            // Quiet under --json: stdout holds the one JSON document.
            super::report::after_run(&run.run_dir, args.json);
        }
    }
    let json = dir.join("compare.json");
    if args.json {
        let text =
            serde_json::to_string_pretty(&comparison).map_err(|e| CliError::Failed(e.into()))?;
        crate::cli::say!("{text}");
    } else {
        crate::cli::say!("{}", table(&comparison));
        crate::cli::say!("comparison        {}", json.display());
    }
    Ok(())
}

impl CompareArgs {
    fn transport_name(&self) -> &'static str {
        match self.transport {
            Transport::Ipc => "ipc",
            Transport::Inproc => "inproc",
            Transport::Zenoh => "zenoh",
        }
    }
}

/// The planner the paper's method flies with: the scenario's, unless it names the baseline.
fn paper_planner(kind: PlannerKind) -> PlannerKind {
    match kind {
        PlannerKind::LeaderFollower => PlannerKind::PsoStar,
        other => other,
    }
}

fn flown_as(cfg: &Scenario, kind: PlannerKind) -> Scenario {
    let mut c = cfg.clone();
    c.planner.kind = kind;
    c
}

fn run_method(
    cfg: &Scenario,
    dir: PathBuf,
    transport: Transport,
    quiet: bool,
) -> Result<MethodRun, CliError> {
    let opts = swarm::SwarmOptions {
        deadline_ms: swarm::DEFAULT_DEADLINE_MS,
        over_zenoh: transport == Transport::Zenoh,
        ..swarm::SwarmOptions::default()
    };
    let outcome = fly(cfg, &dir, transport, &opts, quiet)?;
    if outcome.summary.interrupted {
        return Err(CliError::Interrupted(format!(
            "the comparison did not finish; {} has what was done until then",
            dir.display()
        )));
    }
    Ok(MethodRun {
        planner: crate::summary::serde_name(&cfg.planner.kind),
        run_dir: outcome.dir,
        metrics: outcome.summary.metrics,
    })
}

/// The side-by-side table.
fn table(c: &Comparison) -> String {
    let (p, l) = (&c.proposed.metrics, &c.leader_follower.metrics);
    let capture = |m: &MetricsSummary| {
        m.capture_time_s
            .map_or("no".to_string(), |t| format!("{t:.1} s"))
    };
    let metres = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2} m"));
    let mut rows = vec![
        format!(
            "{} (seed {}, {} hunters, {})",
            c.scenario,
            c.seed,
            p.path_length_m.per_hunter.len(),
            c.transport
        ),
        format!(
            "{:<22}{:>16}{:>18}",
            "",
            format!("paper ({})", c.proposed.planner),
            "leader–follower"
        ),
        row("captured at", capture(p), capture(l)),
        row(
            "path length (total)",
            format!("{:.2} m", p.path_length_m.total),
            format!("{:.2} m", l.path_length_m.total),
        ),
        row(
            "min separation",
            format!("{:.2} m", p.min_separation_m),
            format!("{:.2} m", l.min_separation_m),
        ),
        row(
            "min obstacle clearance",
            metres(p.min_obstacle_clearance_m),
            metres(l.min_obstacle_clearance_m),
        ),
        row(
            "downwash max",
            format!("{:.2} m/s²", p.downwash.max_mps2),
            format!("{:.2} m/s²", l.downwash.max_mps2),
        ),
        row(
            "downwash exposure",
            format!("{:.2} s", p.downwash.exposure_s),
            format!("{:.2} s", l.downwash.exposure_s),
        ),
        row(
            "collisions",
            p.collisions.to_string(),
            l.collisions.to_string(),
        ),
        format!("path ratio (paper / leader–follower)  {:.3}", c.path_ratio),
    ];
    if let Some(f) = &c.paper {
        rows.push(format!(
            "the paper's Fig. 21: {:.2} m against {:.2} m, ratio {:.3}",
            f.proposed_path_m, f.leader_follower_path_m, f.path_ratio
        ));
    }
    rows.join("\n")
}

fn row(label: &str, paper: String, baseline: String) -> String {
    format!("{label:<22}{paper:>16}{baseline:>18}")
}

//! `swarmhunt soak`: the arguments and the report. The soak itself is [`crate::soak`].

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use swarmhunt_shared::scenario;

use super::CliError;
use crate::run_dir::default_run_dir;
use crate::soak::{self, Rates, Round, SoakPlan, SoakReport};

/// What `swarmhunt soak --help` ends with.
const EXAMPLES: &str = "\
Examples:
  # ten minutes of scenario2 with 30 kills and 12 pauses a minute
  swarmhunt soak scenario2 --minutes 10 --kill-rate 30 --pause-rate 12
  # one minute in rounds of 20 simulated seconds, the report as JSON
  swarmhunt soak --minutes 1 --round-s 20 --json";

#[derive(Debug, Args)]
#[command(after_help = EXAMPLES)]
pub struct SoakArgs {
    /// A built-in scenario name (see `swarmhunt scenarios`) or a path to a TOML file.
    #[arg(default_value = "scenario2")]
    pub scenario: String,
    /// How long to soak (wall time).
    #[arg(long, default_value_t = 10.0, value_parser = positive)]
    pub minutes: f64,
    /// Kills (SIGKILL of a random hunter or the coordinator) a minute, on average; 0: none.
    #[arg(long, default_value_t = 6.0, value_parser = rate)]
    pub kill_rate: f64,
    /// Pauses (SIGSTOP, then SIGCONT) a minute, on average; 0: none.
    #[arg(long, default_value_t = 0.0, value_parser = rate)]
    pub pause_rate: f64,
    /// How long a pause lasts (s).
    #[arg(long, default_value_t = 1.5, value_parser = positive)]
    pub pause_s: f64,
    /// Each round's simulated length (s); default: the scenario's duration.
    #[arg(long, value_parser = positive)]
    pub round_s: Option<f64>,
    /// A killed hunter is restarted this many simulated seconds later.
    #[arg(long, default_value_t = 2.0, value_parser = positive)]
    pub respawn_after: f64,
    /// Seed of the faults' moments and victims.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Set a scenario key of every round by its dotted path, as `swarmhunt run --set` does (not
    /// `mode`: a soak flies in real time). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Soak folder, one run folder per round (default: runs/soak-<scenario>-<UTC time>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the report as JSON (and nothing else).
    #[arg(long)]
    pub json: bool,
}

fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("{s} is not a positive number")),
    }
}

fn rate(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..=600.0).contains(&v) => Ok(v),
        _ => Err(format!("{s} is not a rate in 0..=600 a minute")),
    }
}

pub fn soak(args: SoakArgs) -> Result<(), CliError> {
    let set = super::run::parse_set(&args.set)?;
    let mut taken =
        crate::batch::given_flags(&[("duration_s", "--round-s", args.round_s.is_some())]);
    taken.push(("mode", "a soak flies in real time".into()));
    scenario::check_set(&set, &taken)?;
    let cfg = scenario::load_set(&args.scenario, None, None, &set)?;
    let plan = SoakPlan {
        scenario: args.scenario.clone(),
        total: Duration::from_secs_f64(args.minutes * 60.0),
        round_s: args.round_s,
        rates: Rates {
            kills_per_min: args.kill_rate,
            pauses_per_min: args.pause_rate,
            pause: Duration::from_secs_f64(args.pause_s),
        },
        respawn_after_s: args.respawn_after,
        seed: args.seed,
        set,
        out: args
            .out
            .clone()
            .unwrap_or_else(|| default_run_dir(&format!("soak-{}", cfg.name))),
    };
    let exe = std::env::current_exe().map_err(anyhow::Error::from)?;
    let stop = swarmhunt_shared::process::StopFlag::install().shared();
    let quiet = args.json;
    let mut progress = |r: &Round| {
        if !quiet {
            say!(
                "{}: {} ticks, {} faults, {} stalls, {} lost records",
                r.dir.display(),
                r.audit.ticks,
                r.audit.outcomes.len(),
                r.audit.stalls,
                r.audit.lost_records
            );
        }
    };
    let report = soak::soak(&plan, &exe, cfg.hunters.len(), &stop, &mut progress)?;
    let text = serde_json::to_string_pretty(&report).map_err(anyhow::Error::from)?;
    std::fs::write(plan.out.join("soak.json"), &text).map_err(anyhow::Error::from)?;
    if args.json {
        say!("{text}");
    } else {
        print_report(&report, &plan);
    }
    if report.problems.is_empty() {
        Ok(())
    } else {
        Err(CliError::Failed(anyhow::anyhow!(
            "the soak found {} problem(s): {}",
            report.problems.len(),
            report.problems.join("; ")
        )))
    }
}

fn print_report(r: &SoakReport, plan: &SoakPlan) {
    let ms = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.0} ms"));
    say!("rounds            {} in {:.0} s", r.rounds.len(), r.wall_s);
    say!("ticks             {} ({} stalled)", r.ticks, r.stalls);
    say!("lost records      {}", r.lost_records);
    say!(
        "kills             {} (detection p50 {}, max {})",
        r.kills,
        ms(r.detection_ms_p50),
        ms(r.detection_ms_max)
    );
    say!("pauses            {}", r.pauses);
    say!("undetected        {}", r.undetected.len());
    say!("re-captures       {}", r.recaptures);
    if let (Some(first), Some(last)) = (r.rounds.first(), r.rounds.last()) {
        let shm = |s: &Option<soak::Sample>| s.as_ref().map_or(0, |s| s.shm_files);
        say!(
            "/dev/shm files    {} at the start, {} at the end, {} left after the last round",
            shm(&first.first_sample),
            shm(&last.last_sample),
            last.shm_left
        );
    }
    let worst = r
        .rounds
        .iter()
        .flat_map(|x| &x.growth)
        .max_by_key(|g| (g.fds, g.rss_kb));
    if let Some(g) = worst {
        say!(
            "largest growth    {} +{} files, {:+} kB resident over {:.0} s",
            g.agent,
            g.fds,
            g.rss_kb,
            g.watched_s
        );
    }
    say!("soak folder       {}", plan.out.display());
}

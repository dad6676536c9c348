//! `swarmhunt batch`: the arguments, the progress bar and the table printed at the end. The
//! batch itself is [`crate::batch`].

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use super::CliError;
use crate::batch::{self, BatchError, Plan, Report, Store};
use crate::run_dir::default_run_dir;

#[derive(Debug, Args)]
pub struct BatchArgs {
    /// A built-in scenario name (see `swarmhunt scenarios`) or a path to a TOML file.
    pub scenario: String,
    /// How many seeds to run: `--first-seed` .. `--first-seed + N`.
    #[arg(long, value_name = "N")]
    pub seeds: u64,
    /// The first seed.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub first_seed: u64,
    /// Runs at a time (default: the number of cores).
    #[arg(long, value_name = "J")]
    pub jobs: Option<usize>,
    /// Print batch.json to stdout (and nothing else).
    #[arg(long)]
    pub json: bool,
    /// Batch folder (default: runs/batch-<scenario>-<UTC time>/). A folder holding a batch of
    /// the same arguments is resumed.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Reuse a non-empty --out that is not a batch of these arguments (its batch files are
    /// removed first).
    #[arg(long)]
    pub force: bool,
    /// Keep the run folders of successful seeds too (failing ones are always kept).
    #[arg(long)]
    pub keep_runs: bool,
    /// Override the scenario's duration (s).
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// Lay a profile over every seed's scenario (`paper`, `default`), as `swarmhunt run
    /// --profile` does.
    #[arg(long, value_name = "NAME")]
    pub profile: Option<String>,
    /// Do not print progress.
    #[arg(long, short)]
    pub quiet: bool,
}

impl From<BatchError> for CliError {
    fn from(e: BatchError) -> Self {
        CliError::BadInput(e.to_string())
    }
}

/// Ctrl-C / SIGTERM: the first stops handing out seeds (the running ones finish and are
/// recorded); a second one ends the process at once — the batch resumes from what was recorded.
fn install_interrupt() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&flag));
        let _ = signal_hook::flag::register(sig, Arc::clone(&flag));
    }
    flag
}

pub fn batch(args: BatchArgs) -> Result<(), CliError> {
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let plan = Plan::new(
        &args.scenario,
        args.first_seed,
        args.seeds,
        args.duration,
        jobs,
        args.keep_runs,
        super::run::parse_profile(args.profile.as_deref())?,
    )?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(&format!("batch-{}", plan.name)));
    let mut store = Store::open(&dir, &plan, args.force)?;
    let stop = install_interrupt();
    let quiet = args.quiet || args.json;
    let bar = progress_bar(&plan, quiet);
    show(&bar, &store);
    if store.resumed > 0 && !quiet {
        eprintln!(
            "resuming {}: {} of {} seeds already done",
            dir.display(),
            store.resumed,
            plan.key.seeds
        );
    }
    let ending = batch::run(&plan, &mut store, &stop, &mut |_, store| show(&bar, store))?;
    bar.finish_and_clear();
    let report = &ending.report;
    if args.json {
        let doc = serde_json::to_string_pretty(report).map_err(anyhow::Error::from)?;
        say!("{doc}");
    } else {
        print_report(report, &dir);
    }
    if ending.interrupted {
        return Err(CliError::Failed(anyhow::anyhow!(
            "interrupted: {} of {} seeds done; the same command resumes the batch in {}",
            report.done,
            report.seeds,
            dir.display()
        )));
    }
    if report.errors > 0 {
        return Err(CliError::Failed(anyhow::anyhow!(
            "{} of {} runs errored (their reasons are in {})",
            report.errors,
            report.seeds,
            dir.join(batch::JSON_FILE).display()
        )));
    }
    Ok(())
}

/// The batch's progress bar (hidden when `quiet`).
fn progress_bar(plan: &Plan, quiet: bool) -> ProgressBar {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(plan.key.seeds)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {prefix} [{bar:30}] {pos}/{len} seeds, {msg} ({eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_prefix(plan.name.clone());
    bar
}

/// Seeds done and how many of them succeeded, on the bar.
fn show(bar: &ProgressBar, store: &Store) {
    let done = store.records.len() as u64;
    let ok = store.records.values().filter(|r| r.success).count();
    bar.set_position(done);
    bar.set_message(format!("{ok}/{done} ok"));
}

/// The table, one line per failed seed, and where the batch is.
fn print_report(report: &Report, dir: &Path) {
    say!("{}", table(report));
    for f in &report.failures {
        say!(
            "  seed {:<6} {:<40} {}  ({})",
            f.seed,
            f.reasons.join(", "),
            f.replay,
            f.run_dir
        );
    }
    say!("batch folder  {}", dir.display());
}

/// The one-line result: `seeds 100  success 97/100 = 97.0 % (95 % CI 91.5–99.0)  ...`.
fn table(r: &Report) -> String {
    let c = &r.collisions;
    let capture = r
        .capture_time_s
        .as_ref()
        .map_or("capture -".to_string(), |p| {
            format!("capture p50 {:.1} s p90 {:.1} s", p.p50, p.p90)
        });
    let exposure = r
        .exposure_s_max
        .map_or("-".to_string(), |e| format!("{e:.2} s"));
    let seeds = if r.complete {
        r.seeds.to_string()
    } else {
        format!("{} of {} (interrupted)", r.done, r.seeds)
    };
    format!(
        "seeds {seeds}  success {}/{} = {:.1} % (95 % CI {:.1}–{:.1})  {capture}  collisions hh {} ht {} ho {} hg {} target {}  exposure max {exposure}  wall {:.1} s",
        r.successes,
        r.done,
        100.0 * r.success_rate,
        100.0 * r.wilson_95[0],
        100.0 * r.wilson_95[1],
        c.by_kind.hunter_hunter,
        c.by_kind.hunter_target,
        c.by_kind.hunter_obstacle,
        c.by_kind.hunter_ground,
        c.target,
        r.wall_time_s.elapsed,
    )
}

//! `swarmhunt sweep`: the arguments, the progress and the table printed at the end. The sweep
//! itself is [`crate::sweep`]; each value's batch runs as `swarmhunt batch` runs one.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use clap::Args;

use super::CliError;
use super::batch::{
    OverrideArgs, capture_text, cores, exposure_text, install_interrupt, progress_bar, show,
};
use crate::batch::{self, Store};
use crate::run_dir::default_run_dir;
use crate::sweep::{self, Row, SweepPlan, SweepReport};

/// What `swarmhunt sweep --help` ends with.
const EXAMPLES: &str = "\
Examples:
  # how much sensing noise until the hunt breaks: 100 seeds at each of five values
  swarmhunt sweep clutter-move05 --param sensing.noise_m=0,0.05,0.1,0.2,0.4 --seeds 100 --out runs/noise
  # two planners side by side, 20 s runs, every seed with noisier sensing
  swarmhunt sweep scenario2 --param planner.kind=pso_star,pso --seeds 20 --duration 20 --set sensing.noise_m=0.1";

#[derive(Debug, Args)]
#[command(after_help = EXAMPLES)]
pub struct SweepArgs {
    /// A built-in scenario name (see `swarmhunt scenarios`) or a path to a TOML file.
    pub scenario: String,
    /// The key to sweep and its values: KEY=V1,V2,... (each value as `--set` takes it: TOML or a
    /// bare word; commas inside [..] or {..} belong to the value). One batch per value.
    #[arg(long, value_name = "KEY=V1,V2,...", required = true)]
    pub param: String,
    /// How many seeds each value runs: `--first-seed` .. `--first-seed + N`.
    #[arg(long, value_name = "N", required = true)]
    pub seeds: u64,
    /// The first seed.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub first_seed: u64,
    /// Runs at a time (default: the number of cores).
    #[arg(long, value_name = "J")]
    pub jobs: Option<usize>,
    // --duration, --profile, --planner, --set: as `swarmhunt batch` takes them.
    #[command(flatten)]
    pub overrides: OverrideArgs,
    /// Sweep folder (default: runs/sweep-<scenario>-<UTC time>/). A folder holding a sweep of
    /// the same arguments is resumed: finished runs are kept, values added to the list run.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Reuse a non-empty --out that is not a sweep of these arguments: each value's batch
    /// folder is still resumed if it holds that very batch, and cleared otherwise.
    #[arg(long)]
    pub force: bool,
    /// Keep the run folders of successful seeds too (failing ones are always kept).
    #[arg(long)]
    pub keep_runs: bool,
    /// Print sweep.json to stdout (and nothing else).
    #[arg(long)]
    pub json: bool,
    /// Do not print progress.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn sweep(args: SweepArgs) -> Result<(), CliError> {
    let plan = SweepPlan::new(
        &args.scenario,
        sweep::parse_param(&args.param)?,
        args.first_seed,
        args.seeds,
        args.overrides.parse()?,
        args.jobs.unwrap_or_else(cores),
        args.keep_runs,
    )?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(&format!("sweep-{}", plan.name)));
    let resumed = sweep::claim(&dir, &plan, args.force)?;
    let quiet = args.quiet || args.json;
    // Every batch folder is opened (and so checked) before the first run.
    let mut stores = Vec::with_capacity(plan.values.len());
    for v in &plan.values {
        stores.push(sweep::open_batch(&dir, v, args.force)?);
    }
    if !quiet && resumed {
        let done: usize = stores.iter().map(|s| s.resumed).sum();
        eprintln!(
            "resuming {}: {done} of {} runs already done",
            dir.display(),
            plan.runs()
        );
    }
    let stop = install_interrupt();
    let ran = run_values(&plan, &dir, &mut stores, &stop, quiet)?;
    let report = SweepReport::new(&plan, ran.rows);
    report.write(&dir).map_err(CliError::Failed)?;
    super::report::after_run(&dir, true);
    print_report(&report, &dir, args.json)?;
    outcome(&plan, &report, &dir, ran.errors, ran.interrupted)
}

/// What running the values' batches left: a row per value, errored runs, whether stopped.
struct Ran {
    rows: Vec<Row>,
    errors: u64,
    interrupted: bool,
}

/// Runs each value's batch in turn, rewriting the sweep files after every run so that a
/// stopped sweep leaves them up to date; stops at the first interrupt.
fn run_values(
    plan: &SweepPlan,
    dir: &Path,
    stores: &mut [Store],
    stop: &Arc<AtomicBool>,
    quiet: bool,
) -> Result<Ran, CliError> {
    let mut rows = sweep::read_rows(dir, plan);
    let mut errors = 0;
    let mut interrupted = false;
    for (i, (value, store)) in plan.values.iter().zip(stores).enumerate() {
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        let bar = progress_bar(&value.plan, quiet);
        bar.set_prefix(value.setting.to_string());
        show(&bar, store);
        let ending = batch::run(&value.plan, store, stop, 0.0, &mut |_, store| {
            show(&bar, store);
            rows[i] = Row::new(value, &batch::Report::new(&value.plan, &store.records, 0.0));
            if let Err(e) = SweepReport::new(plan, rows.clone()).write(dir) {
                tracing::warn!(error = %e, "could not rewrite the sweep files");
            }
        })?;
        bar.finish_and_clear();
        rows[i] = Row::new(value, &ending.report);
        errors += ending.report.errors;
        if !quiet {
            say!("{}", line(&rows[i], &value.setting.to_string()));
        }
        if ending.interrupted {
            interrupted = true;
            break;
        }
    }
    Ok(Ran {
        rows,
        errors,
        interrupted,
    })
}

/// sweep.json on stdout with `--json`, else the table and where the sweep folder is.
fn print_report(report: &SweepReport, dir: &Path, json: bool) -> Result<(), CliError> {
    if json {
        let doc = serde_json::to_string_pretty(report).map_err(anyhow::Error::from)?;
        say!("{doc}");
    } else {
        say!("{}", table(report));
        say!("sweep folder  {}", dir.display());
    }
    Ok(())
}

/// The command's result: an error if the sweep was interrupted (it can be resumed) or any
/// run errored.
fn outcome(
    plan: &SweepPlan,
    report: &SweepReport,
    dir: &Path,
    errors: u64,
    interrupted: bool,
) -> Result<(), CliError> {
    let runs: u64 = report.rows.iter().map(|r| r.runs).sum();
    if interrupted {
        return Err(CliError::Failed(anyhow::anyhow!(
            "interrupted: {runs} of {} runs done; the same command resumes the sweep in {}",
            plan.runs(),
            dir.display()
        )));
    }
    if errors > 0 {
        return Err(CliError::Failed(anyhow::anyhow!(
            "{errors} of {runs} runs errored (their reasons are in each value's {})",
            batch::JSON_FILE
        )));
    }
    Ok(())
}

/// One value's result in a line: `sensing.noise_m=0.1  success 97/100 = 97.0 % (95 % CI ...)`.
fn line(r: &Row, label: &str) -> String {
    let capture = capture_text(r.capture_time_s.as_ref());
    let exposure = exposure_text(r.exposure_s_max);
    format!(
        "{label}  success {}/{} = {:.1} % (95 % CI {:.1}–{:.1})  {capture}  hunter collisions {}  exposure max {exposure}",
        r.successes,
        r.runs,
        100.0 * r.success_rate.unwrap_or(0.0),
        100.0 * r.wilson_95[0],
        100.0 * r.wilson_95[1],
        r.collisions_hunter,
    )
}

/// The table at the end: one line per value.
fn table(report: &SweepReport) -> String {
    let width = report
        .values
        .iter()
        .map(String::len)
        .chain([report.param.len()])
        .max()
        .unwrap_or(5);
    let mut text = format!(
        "{:<width$}  {:>9}  {:>7}  {:>13}  {:>10}  {:>11}  {:>8}",
        report.param, "successes", "rate", "95 % CI", "collisions", "capture p50", "exposure"
    );
    for r in &report.rows {
        let pct = |v: f64| format!("{:.1}", 100.0 * v);
        let (rate, ci) = match r.success_rate {
            Some(rate) => (
                format!("{} %", pct(rate)),
                format!("{}–{}", pct(r.wilson_95[0]), pct(r.wilson_95[1])),
            ),
            None => ("-".into(), "-".into()),
        };
        text.push_str(&format!(
            "\n{:<width$}  {:>9}  {rate:>7}  {ci:>13}  {:>10}  {:>11}  {:>8}",
            r.value,
            format!("{}/{}", r.successes, r.runs),
            r.collisions_hunter,
            r.capture_time_s
                .as_ref()
                .map_or("-".into(), |p| format!("{:.1} s", p.p50)),
            exposure_text(r.exposure_s_max),
        ));
    }
    text
}

//! `swarmhunt batch`: the arguments, the progress bar and the table printed at the end. The
//! batch itself is [`crate::batch`].

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::Context as _;
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use super::CliError;
use crate::batch::slurm::{self, SlurmOptions};
use crate::batch::{
    self, BatchError, MergeError, Overrides, Percentiles, Plan, Report, Shard, Store,
};
use crate::run_dir::default_run_dir;

/// What `swarmhunt batch --help` ends with.
const EXAMPLES: &str = "\
Examples:
  # 100 seeds of a scenario family, in this process on every core
  swarmhunt batch clutter-move05 --seeds 100 --out runs/clutter
  # the same with noisier sensing (any scenario key; recorded in batch.json)
  swarmhunt batch clutter-move05 --seeds 100 --set sensing.noise_m=0.1 --out runs/clutter-noisy
  # a Slurm job array of 100 shards and a merge job: writes the scripts, runs nothing
  swarmhunt batch team-12 --seeds 10000 --emit slurm --shards 100 --out runs/team-12-slurm";

/// What `swarmhunt batch merge --help` ends with.
const MERGE_EXAMPLES: &str = "\
Examples:
  # three shards of one batch, run anywhere, into one batch folder
  swarmhunt batch team-12 --seeds 30 --shard 1/3 --out shard-1
  swarmhunt batch merge shard-1 shard-2 shard-3 --out team-12
  # the same with a shard missing: its seeds are run here
  swarmhunt batch merge shard-1 shard-3 --out team-12 --resume";

/// `swarmhunt batch SCENARIO --seeds N ...`, or `swarmhunt batch merge DIR...`.
#[derive(Debug, Args)]
#[command(
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    after_help = EXAMPLES
)]
pub struct BatchArgs {
    #[command(subcommand)]
    pub command: Option<BatchCommand>,
    #[command(flatten)]
    pub run: RunBatchArgs,
}

#[derive(Debug, Subcommand)]
pub enum BatchCommand {
    /// Merge shard folders (`--shard I/K`) into one batch folder, as if one batch had run them
    /// all; a missing or partial shard is named (exit 2), or with `--resume` run here.
    Merge(MergeArgs),
}

#[derive(Debug, Args)]
pub struct RunBatchArgs {
    /// A built-in scenario name (see `swarmhunt scenarios`) or a path to a TOML file.
    #[arg(required = true)]
    pub scenario: Option<String>,
    /// How many seeds to run: `--first-seed` .. `--first-seed + N`.
    #[arg(long, value_name = "N", required = true)]
    pub seeds: Option<u64>,
    /// The first seed.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub first_seed: u64,
    /// Run only slice I of K of the seeds (contiguous, in seed order); `swarmhunt batch merge`
    /// puts the K folders together.
    #[arg(long, value_name = "I/K")]
    pub shard: Option<String>,
    /// Do not run: write the scripts that run this batch elsewhere (`slurm`: a job array of
    /// `--shards` tasks and a merge job, into --out).
    #[arg(long, value_name = "KIND", value_parser = ["slurm"])]
    pub emit: Option<String>,
    /// With `--emit`: how many shards (tasks).
    #[arg(long, value_name = "K", default_value_t = 4, requires = "emit")]
    pub shards: u64,
    /// With `--emit slurm`: the partition to submit to.
    #[arg(long, value_name = "P", requires = "emit")]
    pub partition: Option<String>,
    /// With `--emit slurm`: each task's time limit, as Slurm takes it (`30`, `1:00:00`).
    #[arg(long, value_name = "T", requires = "emit")]
    pub time: Option<String>,
    /// With `--emit slurm`: cores per task (the task's `--jobs`).
    #[arg(long, value_name = "C", default_value_t = 1, requires = "emit")]
    pub cpus_per_task: usize,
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
    #[command(flatten)]
    pub overrides: OverrideArgs,
    /// Do not print progress.
    #[arg(long, short)]
    pub quiet: bool,
}

/// What a batch lays over every seed's scenario ([`Overrides`]): the flags of `swarmhunt batch`
/// and `swarmhunt sweep`.
#[derive(Debug, Args)]
pub struct OverrideArgs {
    /// Override the scenario's duration (s).
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// Lay a profile over every seed's scenario (`paper`, `default`), as `swarmhunt run
    /// --profile` does.
    #[arg(long, value_name = "NAME")]
    pub profile: Option<String>,
    /// Fly every seed with this `planner.kind` (`pso_star`, `pso`, `leader_follower`), as
    /// `swarmhunt run --planner` does.
    #[arg(long, value_name = "KIND")]
    pub planner: Option<String>,
    /// Set a scenario key of every seed by its dotted path, as `swarmhunt run --set` does
    /// (not `seed`: the batch sets it; in a sweep, not the swept key either). Part of the
    /// batch's identity: a folder of other values is not resumed. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl OverrideArgs {
    /// The flags parsed, each refused with one line naming it.
    pub(super) fn parse(&self) -> Result<Overrides, CliError> {
        Ok(Overrides {
            duration_s: self.duration,
            profile: super::run::parse_profile(self.profile.as_deref())?,
            planner: super::run::parse_planner(self.planner.as_deref())?,
            set: super::run::parse_set(&self.set)?,
        })
    }
}

#[derive(Debug, Args)]
#[command(after_help = MERGE_EXAMPLES)]
pub struct MergeArgs {
    /// The shard folders (one per `--shard I/K`).
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// The merged batch folder (a fresh one, or one this merge wrote before).
    #[arg(long)]
    pub out: PathBuf,
    /// Run the seeds of missing or partial shards here instead of refusing.
    #[arg(long)]
    pub resume: bool,
    /// Reuse a non-empty --out that is not this batch.
    #[arg(long)]
    pub force: bool,
    /// Runs at a time for `--resume` (default: the number of cores).
    #[arg(long, value_name = "J")]
    pub jobs: Option<usize>,
    /// Print batch.json to stdout (and nothing else).
    #[arg(long)]
    pub json: bool,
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
pub(super) fn install_interrupt() -> Arc<AtomicBool> {
    swarmhunt_shared::process::StopFlag::exit_on_second_signal().shared()
}

impl From<MergeError> for CliError {
    fn from(e: MergeError) -> Self {
        CliError::BadInput(e.to_string())
    }
}

pub(super) fn cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

pub fn batch(args: BatchArgs) -> Result<(), CliError> {
    match args.command {
        Some(BatchCommand::Merge(m)) => merge(m),
        None => run_batch(args.run),
    }
}

fn run_batch(args: RunBatchArgs) -> Result<(), CliError> {
    let (Some(scenario), Some(seeds)) = (args.scenario.as_deref(), args.seeds) else {
        return Err(CliError::BadInput(
            "batch: a scenario and --seeds N are required".into(),
        ));
    };
    let shard = match &args.shard {
        Some(text) => Some(Shard::parse(text, seeds)?),
        None => None,
    };
    if args.emit.is_some() && shard.is_some() {
        return Err(CliError::BadInput(
            "--emit: writes the scripts of every shard; leave out --shard".into(),
        ));
    }
    let plan = Plan::new(
        scenario,
        args.first_seed,
        seeds,
        args.overrides.parse()?,
        args.jobs.unwrap_or_else(cores),
        args.keep_runs,
    )?
    .sharded(shard);
    if args.emit.is_some() {
        return emit_slurm(&plan, &args);
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(&format!("batch-{}", plan.name)));
    let mut store = Store::open(&dir, &plan, args.force)?;
    let quiet = args.quiet || args.json;
    if store.resumed > 0 && !quiet {
        eprintln!(
            "resuming {}: {} of {} seeds already done",
            dir.display(),
            store.resumed,
            plan.seed_list().count()
        );
    }
    finish(&plan, &mut store, &dir, quiet, args.json, 0.0)
}

/// `swarmhunt batch merge`: the shards into one folder, then (with `--resume`) what is missing.
fn merge(args: MergeArgs) -> Result<(), CliError> {
    let merged = batch::merge(
        &args.dirs,
        &args.out,
        args.resume,
        args.force,
        args.jobs.unwrap_or_else(cores),
    )?;
    let quiet = args.quiet || args.json;
    if !merged.pending.is_empty() && !quiet {
        eprintln!(
            "running the {} seeds no shard has, into {}",
            merged.pending.len(),
            args.out.display()
        );
    }
    let (plan, mut store) = (merged.plan, merged.store);
    finish(
        &plan,
        &mut store,
        &args.out,
        quiet,
        args.json,
        merged.elapsed_s,
    )
}

/// Runs what `store` lacks of `plan` (nothing, if it is complete), prints the result and says
/// how the batch ended. `elapsed_before_s`: wall time spent elsewhere (the shards).
fn finish(
    plan: &Plan,
    store: &mut Store,
    dir: &Path,
    quiet: bool,
    json: bool,
    elapsed_before_s: f64,
) -> Result<(), CliError> {
    let stop = install_interrupt();
    let bar = progress_bar(plan, quiet);
    show(&bar, store);
    let ending = batch::run(plan, store, &stop, elapsed_before_s, &mut |_, store| {
        show(&bar, store)
    })?;
    bar.finish_and_clear();
    let report = &ending.report;
    if json {
        let doc = serde_json::to_string_pretty(report).map_err(anyhow::Error::from)?;
        say!("{doc}");
    } else {
        print_report(report, dir);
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

/// `--emit slurm`: the scripts into --out, and how to submit them.
fn emit_slurm(plan: &Plan, args: &RunBatchArgs) -> Result<(), CliError> {
    let opts = SlurmOptions {
        partition: args.partition.clone(),
        time: args.time.clone(),
        cpus_per_task: args.cpus_per_task.max(1),
        shards: args.shards,
    };
    slurm::check(&plan.key, &opts)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(&format!("slurm-{}", plan.name)));
    let exe = std::env::current_exe().context("finding this binary for the scripts")?;
    let submit = slurm::write(&plan.key, &dir, &exe, &opts)
        .with_context(|| format!("writing the scripts into {}", dir.display()))?;
    say!("wrote {}", submit.display());
    say!("submit with: bash {}", submit.display());
    Ok(())
}

/// The batch's progress bar (hidden when `quiet`).
pub(super) fn progress_bar(plan: &Plan, quiet: bool) -> ProgressBar {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(plan.seed_list().count() as u64)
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
pub(super) fn show(bar: &ProgressBar, store: &Store) {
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
            dir.join(&f.run_dir).display()
        );
    }
    say!("batch folder  {}", dir.display());
}

/// The one-line result: `seeds 100  success 97/100 = 97.0 % (95 % CI 91.5–99.0)  ...`.
fn table(r: &Report) -> String {
    let c = &r.collisions;
    let capture = capture_text(r.capture_time_s.as_ref());
    let exposure = exposure_text(r.exposure_s_max);
    let seeds = if r.complete {
        r.seeds.to_string()
    } else {
        format!("{} of {} (interrupted)", r.done, r.seeds)
    };
    format!(
        "seeds {seeds}  success {}/{} = {:.1} % (95 % CI {:.1}–{:.1})  {capture}  collisions hh {} ht {} ho {} hg {} target {}{}  exposure max {exposure}  wall {:.1} s",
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
        match c.by_kind.downed_obstacle {
            0 => String::new(),
            n => format!(" downed {n}"),
        },
        r.wall_time_s.elapsed,
    )
}

/// The capture times of a one-line result: `capture p50 9.8 s p90 12.1 s`, or `capture -`.
pub(super) fn capture_text(p: Option<&Percentiles>) -> String {
    p.map_or("capture -".to_string(), |p| {
        format!("capture p50 {:.1} s p90 {:.1} s", p.p50, p.p90)
    })
}

/// The largest downwash exposure: `0.25 s`, or `-` when there is none.
pub(super) fn exposure_text(exposure_s_max: Option<f64>) -> String {
    exposure_s_max.map_or("-".to_string(), |e| format!("{e:.2} s"))
}

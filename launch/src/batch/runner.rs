//! The worker threads of a batch: one whole in-process run per seed.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use super::record::SeedRecord;
use super::report::Report;
use super::store::{Store, run_dir};
use super::{Plan, seed_config};

/// Runs one seed into its folder: never panics the batch, an error or a panic is a failed seed.
fn run_seed(plan: &Plan, dir: &Path, seed: u64) -> SeedRecord {
    let start = Instant::now();
    let rdir = run_dir(dir, seed);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let k = &plan.key;
        let cfg = seed_config(&k.scenario, seed, &k.overrides())?;
        // A folder without a recorded result is a run cut short: start it again from nothing.
        if rdir.exists() {
            std::fs::remove_dir_all(&rdir)?;
        }
        crate::engine::run_inproc(&cfg, &rdir, &mut |_, _| {})
    }));
    match result {
        Ok(Ok(outcome)) => SeedRecord::from_summary(seed, &outcome.summary),
        Ok(Err(e)) => SeedRecord::error(seed, &format!("{e:#}"), start.elapsed().as_secs_f64()),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            SeedRecord::error(
                seed,
                &format!("panic: {msg}"),
                start.elapsed().as_secs_f64(),
            )
        }
    }
}

/// How a batch ended.
#[derive(Debug)]
pub struct Ending {
    pub report: Report,
    pub interrupted: bool,
}

/// Runs the seeds of `plan` that `store` has no result for, on `plan.jobs` threads, and
/// persists each as it finishes (`elapsed_before_s`: wall time spent on it elsewhere, added
/// to batch.json's elapsed). `on_result` sees each new record (for a progress bar). Stops
/// handing out seeds once `stop` is set; the running ones finish and are recorded.
///
/// Plain scoped threads with an atomic index into the pending seeds, not a rayon pool: the work
/// items are whole runs (seconds each), so work stealing buys nothing, and a shared counter hands
/// seeds out in ascending order and makes "no new seed after Ctrl-C" a single check.
pub fn run(
    plan: &Plan,
    store: &mut Store,
    stop: &AtomicBool,
    elapsed_before_s: f64,
    on_result: &mut dyn FnMut(&SeedRecord, &Store),
) -> anyhow::Result<Ending> {
    let started = Instant::now();
    let pending: Vec<u64> = plan
        .seed_list()
        .filter(|s| !store.records.contains_key(s))
        .collect();
    let next = AtomicUsize::new(0);
    let dir = store.dir.clone();
    let mut failed: Option<anyhow::Error> = None;
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<SeedRecord>();
        for _ in 0..plan.jobs.min(pending.len()) {
            let tx = tx.clone();
            let (pending, next, dir) = (&pending, &next, &dir);
            scope.spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let Some(&seed) = pending.get(next.fetch_add(1, Ordering::Relaxed)) else {
                        break;
                    };
                    if tx.send(run_seed(plan, dir, seed)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for rec in rx {
            // After a failure to persist, drain (the workers stop at the flag) but record nothing.
            if failed.is_some() {
                continue;
            }
            let step = (|| -> anyhow::Result<()> {
                let rec = store.record(rec)?.clone();
                if rec.success && !plan.keep_runs {
                    let _ = std::fs::remove_dir_all(run_dir(&dir, rec.seed));
                }
                store.write_outputs(plan, elapsed_before_s + started.elapsed().as_secs_f64())?;
                on_result(&rec, store);
                Ok(())
            })();
            if let Err(e) = step {
                failed = Some(e.context(format!("cannot record a result in {}", dir.display())));
                // Stop the other workers too: results we cannot keep are not worth computing.
                stop.store(true, Ordering::Relaxed);
            }
        }
    });
    if let Some(e) = failed {
        return Err(e);
    }
    let report = store.write_outputs(plan, elapsed_before_s + started.elapsed().as_secs_f64())?;
    let interrupted = !report.complete;
    Ok(Ending {
        report,
        interrupted,
    })
}

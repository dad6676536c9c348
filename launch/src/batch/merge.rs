//! `swarmhunt batch merge`: shard folders (`swarmhunt batch … --shard I/K`, run on one machine
//! or many) into one batch folder, as if a single `swarmhunt batch` had run every seed.
//!
//! The shards' progress.jsonl lines are the records; they are taken verbatim (as a resume
//! takes them), so the merged batch.csv and batch.json are those of a single-machine batch of
//! the same arguments — all but the wall times, which differ between any two batches. The
//! failing seeds' run folders are copied beside them. A missing or partial shard is named; with
//! `resume` its seeds are run here instead.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::record::SeedRecord;
use super::store::{read_batch_json, read_progress};
use super::{BatchError, BatchKey, Plan, Shard, Store, run_dir};

/// Why shard folders cannot be merged (bad input: exit 2).
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("batch merge: no shard folder given")]
    Nothing,
    #[error("{}: not a batch folder ({reason})", dir.display())]
    NotABatch { dir: PathBuf, reason: String },
    #[error("{}: a shard of another batch than {} ({what} differs)", dir.display(), first.display())]
    Mismatch {
        dir: PathBuf,
        first: PathBuf,
        what: &'static str,
    },
    #[error("{}: shard {shard} is also {}", dir.display(), other.display())]
    Twice {
        dir: PathBuf,
        other: PathBuf,
        shard: Shard,
    },
    #[error("--out {}: is one of the shard folders", .0.display())]
    OutIsAShard(PathBuf),
    #[error("{0}; `--resume` runs what is missing here")]
    Incomplete(String),
    #[error(
        "{scenario}: the scenario is not the one the shards ran (its fingerprint differs): cannot run their missing seeds"
    )]
    ScenarioChanged { scenario: String },
    #[error(transparent)]
    Batch(#[from] BatchError),
}

/// What a merge leaves: the whole batch's plan and its folder, and the seeds still to run
/// (none unless `resume`).
#[derive(Debug)]
pub struct Merged {
    pub plan: Plan,
    pub store: Store,
    pub pending: Vec<u64>,
    /// The slowest shard's elapsed wall time (s): the batch's, had the shards run at once.
    pub elapsed_s: f64,
}

/// One shard folder as read.
struct ShardDir {
    dir: PathBuf,
    shard: Shard,
    key: BatchKey,
    records: BTreeMap<u64, (String, SeedRecord)>,
    elapsed_s: f64,
}

impl ShardDir {
    fn read(dir: &Path) -> Result<Self, MergeError> {
        let (doc, key) = read_batch_json(dir).map_err(|reason| MergeError::NotABatch {
            dir: dir.to_path_buf(),
            reason,
        })?;
        let shard = key.shard.unwrap_or(Shard { index: 1, count: 1 });
        let records = read_progress(dir, key.seed_list());
        let elapsed_s = doc["wall_time_s"]["elapsed"].as_f64().unwrap_or(0.0);
        Ok(Self {
            dir: dir.to_path_buf(),
            shard,
            key,
            records,
            elapsed_s,
        })
    }

    fn done(&self) -> bool {
        self.records.len() == self.key.seed_list().count()
    }
}

/// Merges the shard folders `dirs` into `out` (a fresh folder, or one this merge wrote before).
/// `jobs` is for the seeds a `resume` runs; `force` as for `swarmhunt batch --out`.
pub fn merge(
    dirs: &[PathBuf],
    out: &Path,
    resume: bool,
    force: bool,
    jobs: usize,
) -> Result<Merged, MergeError> {
    let shards = dirs
        .iter()
        .map(|d| ShardDir::read(d))
        .collect::<Result<Vec<_>, _>>()?;
    let first = shards.first().ok_or(MergeError::Nothing)?;
    let whole = first.key.whole();
    let mut by_index: BTreeMap<u64, &ShardDir> = BTreeMap::new();
    for s in &shards {
        let what = if s.key.whole() != whole {
            Some("its arguments or scenario")
        } else if s.shard.count != first.shard.count {
            Some("the shard count")
        } else {
            None
        };
        if let Some(what) = what {
            return Err(MergeError::Mismatch {
                dir: s.dir.clone(),
                first: first.dir.clone(),
                what,
            });
        }
        if let Some(other) = by_index.insert(s.shard.index, s) {
            return Err(MergeError::Twice {
                dir: s.dir.clone(),
                other: other.dir.clone(),
                shard: s.shard,
            });
        }
        if same_folder(&s.dir, out) {
            return Err(MergeError::OutIsAShard(out.to_path_buf()));
        }
    }
    let gaps = gaps(&whole, first.shard.count, &by_index);
    if !gaps.is_empty() && !resume {
        return Err(MergeError::Incomplete(gaps.join("; ")));
    }
    let mut records = BTreeMap::new();
    for s in &shards {
        records.extend(s.records.clone());
    }
    let pending: Vec<u64> = whole
        .seed_list()
        .filter(|seed| !records.contains_key(seed))
        .collect();
    let plan = whole_plan(&whole, jobs, !pending.is_empty())?;
    let store = Store::open_with(out, &plan, force, records)?;
    copy_failed_runs(&shards, &store);
    Ok(Merged {
        plan,
        store,
        pending,
        elapsed_s: shards.iter().map(|s| s.elapsed_s).fold(0.0, f64::max),
    })
}

/// What of the whole batch no shard has: each missing shard with its seeds, each partial one
/// with its count.
fn gaps(whole: &BatchKey, count: u64, by_index: &BTreeMap<u64, &ShardDir>) -> Vec<String> {
    let mut gaps = Vec::new();
    for index in 1..=count {
        let shard = Shard { index, count };
        match by_index.get(&index) {
            None => {
                let seeds = shard.slice(whole.seed_list());
                gaps.push(format!(
                    "shard {shard} (seeds {}–{}) is missing",
                    seeds.start,
                    seeds.end - 1
                ));
            }
            Some(s) if !s.done() => gaps.push(format!(
                "{} (shard {shard}) is partial: {} of {} seeds done",
                s.dir.display(),
                s.records.len(),
                s.key.seed_list().count()
            )),
            Some(_) => {}
        }
    }
    gaps
}

/// The plan of the whole batch. Seeds still to run need the scenario as the shards had it:
/// loaded again and checked against their fingerprint. Otherwise nothing is loaded, so shards
/// of a scenario file that is not on this machine merge as well.
fn whole_plan(whole: &BatchKey, jobs: usize, will_run: bool) -> Result<Plan, MergeError> {
    if will_run {
        let plan = Plan::new(
            &whole.scenario,
            whole.first_seed,
            whole.seeds,
            whole.overrides(),
            jobs,
            false,
        )?;
        if plan.key != *whole {
            return Err(MergeError::ScenarioChanged {
                scenario: whole.scenario.clone(),
            });
        }
        return Ok(plan);
    }
    Ok(Plan {
        key: whole.clone(),
        name: whole.scenario.clone(),
        jobs,
        keep_runs: false,
    })
}

/// The failing seeds' run folders, beside their records (a shard that ran elsewhere may come
/// without them: then the record links to nothing, as batch.json's `run_dir` then says).
fn copy_failed_runs(shards: &[ShardDir], store: &Store) {
    for s in shards {
        for (seed, (_, rec)) in &s.records {
            let (from, to) = (run_dir(&s.dir, *seed), run_dir(&store.dir, *seed));
            if !rec.success
                && from.is_dir()
                && !to.exists()
                && let Err(e) = copy_dir(&from, &to)
            {
                tracing::warn!(seed, error = %e, "could not copy a failing seed's run folder");
            }
        }
    }
}

/// A plain recursive copy (run folders hold only files; no crate for six lines).
fn copy_dir(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_dir(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), target)?;
        }
    }
    Ok(())
}

/// Are `a` and `b` the same folder (`b` may not exist yet)?
fn same_folder(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_seed_once_in_order() {
        for n in [1u64, 2, 7, 24, 100, 101] {
            for k in 1..=n.min(9) {
                let mut seen = Vec::new();
                for i in 1..=k {
                    let part = Shard { index: i, count: k }.slice(5..5 + n);
                    assert!(part.end - part.start >= n / k, "{i}/{k} of {n}");
                    assert!(part.end - part.start <= n / k + 1, "{i}/{k} of {n}");
                    seen.extend(part);
                }
                assert_eq!(seen, (5..5 + n).collect::<Vec<_>>(), "{k} shards of {n}");
            }
        }
    }

    #[test]
    fn a_shard_is_parsed_and_checked() {
        assert_eq!(
            Shard::parse("2/3", 24).expect("ok"),
            Shard { index: 2, count: 3 }
        );
        for bad in ["0/3", "4/3", "3", "a/b", "1/30"] {
            let e = Shard::parse(bad, 24).expect_err(bad).to_string();
            assert!(e.starts_with(&format!("--shard {bad}: ")), "{e}");
        }
    }
}

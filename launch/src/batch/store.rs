//! The batch folder and its records: what is persisted and what a resume reads back.

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use super::record::{SeedRecord, csv, through_line};
use super::report::Report;
use super::{BatchError, BatchKey, CSV_FILE, JSON_FILE, PROGRESS_FILE, Plan, RUNS_DIR};

/// A seed's run folder inside the batch folder.
pub fn run_dir(dir: &Path, seed: u64) -> PathBuf {
    dir.join(RUNS_DIR).join(format!("seed-{seed}"))
}

/// `name` in `dir`, written whole or not at all.
fn write_atomic(dir: &Path, name: &str, bytes: &[u8]) -> std::io::Result<()> {
    swarmhunt_shared::runfolder::write_atomic(&dir.join(name), bytes)
}

/// The batch folder and its records: what is persisted and what a resume reads back.
#[derive(Debug)]
pub struct Store {
    pub dir: PathBuf,
    pub records: BTreeMap<u64, SeedRecord>,
    progress: std::fs::File,
    /// Seeds already recorded when the batch (re)started.
    pub resumed: usize,
}

impl Store {
    /// Opens `dir` for `plan`: a missing or empty folder starts a batch, a folder with a batch of
    /// the same key resumes it; anything else is refused, or with `force` cleared of a batch's
    /// files (`runs/`, progress.jsonl, batch.csv, batch.json) and started afresh.
    pub fn open(dir: &Path, plan: &Plan, force: bool) -> Result<Self, BatchError> {
        Self::open_with(dir, plan, force, BTreeMap::new())
    }

    /// [`Store::open`], with `given` records (each with its progress.jsonl line, kept verbatim)
    /// added to what the folder holds: how shards are merged.
    pub fn open_with(
        dir: &Path,
        plan: &Plan,
        force: bool,
        given: BTreeMap<u64, (String, SeedRecord)>,
    ) -> Result<Self, BatchError> {
        let out = |reason: String| BatchError::Out {
            dir: dir.to_path_buf(),
            reason,
        };
        let resume = claim(dir, &plan.key, force)?;
        let io = |what: &str, e: std::io::Error| out(format!("cannot {what}: {e}"));
        std::fs::create_dir_all(dir.join(RUNS_DIR)).map_err(|e| io("create runs/", e))?;
        let mut kept = if resume {
            read_progress(dir, plan.seed_list())
        } else {
            BTreeMap::new()
        };
        let range = plan.seed_list();
        for (seed, rec) in given {
            if range.contains(&seed) {
                kept.entry(seed).or_insert(rec);
            }
        }
        // Rewrite the records cleanly (no torn tail) before appending to them.
        let mut text = String::new();
        for (line, _) in kept.values() {
            text.push_str(line);
            text.push('\n');
        }
        write_atomic(dir, PROGRESS_FILE, text.as_bytes()).map_err(|e| io("write", e))?;
        let progress = std::fs::OpenOptions::new()
            .append(true)
            .open(dir.join(PROGRESS_FILE))
            .map_err(|e| io("open progress.jsonl", e))?;
        let records: BTreeMap<u64, SeedRecord> = kept
            .into_iter()
            .map(|(seed, (_, rec))| (seed, rec))
            .collect();
        if !plan.keep_runs {
            // A kill between recording a success and deleting its folder leaves the folder.
            for rec in records.values().filter(|r| r.success) {
                let _ = std::fs::remove_dir_all(run_dir(dir, rec.seed));
            }
        }
        let resumed = records.len();
        let store = Self {
            dir: dir.to_path_buf(),
            records,
            progress,
            resumed,
        };
        // batch.json (with the key) at once: from here on the folder is resumable.
        store
            .write_outputs(plan, 0.0)
            .map_err(|e| out(format!("cannot write the batch files: {e:#}")))?;
        Ok(store)
    }

    /// Persists one finished seed (a flushed line of progress.jsonl) and keeps it.
    pub fn record(&mut self, rec: SeedRecord) -> anyhow::Result<&SeedRecord> {
        let (mut line, rec) = through_line(&rec)?;
        line.push('\n');
        self.progress.write_all(line.as_bytes())?;
        self.progress.flush()?;
        let seed = rec.seed;
        Ok(self.records.entry(seed).or_insert(rec))
    }

    /// Rewrites batch.csv and batch.json from the records; returns the report.
    pub fn write_outputs(&self, plan: &Plan, elapsed_s: f64) -> anyhow::Result<Report> {
        let report = Report::new(plan, &self.records, elapsed_s);
        write_atomic(&self.dir, CSV_FILE, csv(&self.records).as_bytes())?;
        let json = serde_json::to_string_pretty(&report)?;
        write_atomic(&self.dir, JSON_FILE, format!("{json}\n").as_bytes())?;
        Ok(report)
    }
}

/// The batch.json of the batch in `dir`, and its key (`args`); `Err` says why there is none.
pub fn read_batch_json(dir: &Path) -> Result<(serde_json::Value, BatchKey), String> {
    read_json_args(dir, JSON_FILE)
}

/// The JSON file `name` in `dir` (batch.json, sweep.json) and its `args`, the key a resume
/// checks; `Err` says why there is none.
pub fn read_json_args<K: DeserializeOwned>(
    dir: &Path,
    name: &str,
) -> Result<(serde_json::Value, K), String> {
    let text =
        std::fs::read_to_string(dir.join(name)).map_err(|e| format!("cannot read {name}: {e}"))?;
    let doc = serde_json::from_str::<serde_json::Value>(&text)
        .map_err(|e| format!("{name}: not JSON: {e}"))?;
    let key = serde_json::from_value::<K>(doc["args"].clone())
        .map_err(|e| format!("{name}: args: {e}"))?;
    Ok((doc, key))
}

/// Does `dir` hold a batch of `key` (its batch.json's `args`)?
fn same_batch(dir: &Path, key: &BatchKey) -> Result<bool, BatchError> {
    let Ok((_, stored)) = read_batch_json(dir) else {
        return Ok(false);
    };
    // Compare through JSON on both sides, as the stored key went.
    let ours = serde_json::to_value(key)
        .ok()
        .and_then(|v| serde_json::from_value::<BatchKey>(v).ok());
    Ok(ours.as_ref() == Some(&stored))
}

/// Makes `dir` the folder of a batch of `key`: returns whether it already holds one (a resume).
/// A folder holding anything else is refused, or with `force` cleared of a batch's files.
fn claim(dir: &Path, key: &BatchKey, force: bool) -> Result<bool, BatchError> {
    let empty = is_empty_out(dir)?;
    let resume = !empty && same_batch(dir, key)?;
    if !empty && !resume {
        if !force {
            return Err(BatchError::Out {
                dir: dir.to_path_buf(),
                reason: "not empty and not a batch of these arguments (use another folder, or --force to start afresh)"
                    .into(),
            });
        }
        for name in [PROGRESS_FILE, CSV_FILE, JSON_FILE] {
            let _ = std::fs::remove_file(dir.join(name));
        }
        let _ = std::fs::remove_dir_all(dir.join(RUNS_DIR));
    }
    Ok(resume)
}

/// Is the `--out` folder `dir` empty (a missing one is)? A file in its place, or a folder that
/// cannot be read, is refused.
pub fn is_empty_out(dir: &Path) -> Result<bool, BatchError> {
    let out = |reason: String| BatchError::Out {
        dir: dir.to_path_buf(),
        reason,
    };
    if dir.exists() && !dir.is_dir() {
        return Err(out("exists and is not a folder".into()));
    }
    match std::fs::read_dir(dir) {
        Ok(mut entries) => Ok(entries.next().is_none()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(true),
        Err(e) => Err(out(format!("cannot read: {e}"))),
    }
}

/// The records of progress.jsonl in the seed range, each with its line as it was written:
/// a resume rewrites the lines verbatim, not re-serialised, since serde_json's float parsing
/// need not round-trip to the last bit. A SIGKILL can tear the last line: whole lines only, the
/// first record of a seed.
pub fn read_progress(
    dir: &Path,
    range: std::ops::Range<u64>,
) -> BTreeMap<u64, (String, SeedRecord)> {
    let text = std::fs::read_to_string(dir.join(PROGRESS_FILE)).unwrap_or_default();
    let mut kept = BTreeMap::new();
    for line in text.lines() {
        if let Ok(rec) = serde_json::from_str::<SeedRecord>(line)
            && range.contains(&rec.seed)
            && !kept.contains_key(&rec.seed)
        {
            kept.insert(rec.seed, (line.to_string(), rec));
        }
    }
    kept
}

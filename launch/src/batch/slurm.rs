//! `swarmhunt batch … --emit slurm`: the scripts that run a batch on a Slurm cluster as a job
//! array — one task per shard, `SLURM_ARRAY_TASK_ID` → `--shard` — and a merge job that waits
//! for all of them (`afterany`, so that a failed task still gets its shard named by the merge).
//!
//! Folder written (`--out DIR`):
//! - `array.sbatch`, `merge.sbatch`, `submit.sh` (submits both; the merge depends on the array);
//! - at run time: `shard-<I>/` per task, `logs/`, and the merged batch in `batch/`.
//!
//! The scripts call this very binary by its absolute path (a cluster's nodes share the file
//! system that holds it); `SWARMHUNT=/other/path bash submit.sh` overrides it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{BatchKey, Shard, shell_quote};

/// The cluster's side of a job array.
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    /// `--time` as Slurm takes it (`30`, `1:00:00`, `1-00:00:00`).
    pub time: Option<String>,
    pub cpus_per_task: usize,
    pub shards: u64,
}

/// The three scripts, by file name.
pub fn scripts(
    key: &BatchKey,
    dir: &Path,
    swarmhunt: &Path,
    opts: &SlurmOptions,
) -> Vec<(&'static str, String)> {
    let raw = dir.display().to_string();
    let dir = shell_quote(&raw);
    let exe = shell_quote(&swarmhunt.display().to_string());
    let k = opts.shards;
    let mut header = String::new();
    let _ = writeln!(header, "#!/bin/bash");
    let sbatch = |name: String, extra: &[String]| {
        let mut s = header.clone();
        let _ = writeln!(s, "#SBATCH --job-name={name}");
        if let Some(p) = &opts.partition {
            let _ = writeln!(s, "#SBATCH --partition={p}");
        }
        if let Some(t) = &opts.time {
            let _ = writeln!(s, "#SBATCH --time={t}");
        }
        for e in extra {
            let _ = writeln!(s, "#SBATCH {e}");
        }
        let _ = writeln!(s, "set -euo pipefail");
        let _ = writeln!(s, "SWARMHUNT=\"${{SWARMHUNT:-{exe}}}\"");
        s
    };
    let name = job_name(&key.scenario);
    let mut array = sbatch(
        format!("{name}-shards"),
        &[
            format!("--array=1-{k}"),
            format!("--cpus-per-task={}", opts.cpus_per_task),
            format!("--output={raw}/logs/shard-%a.out"),
        ],
    );
    let _ = writeln!(
        array,
        "\"$SWARMHUNT\" batch {} --shard \"${{SLURM_ARRAY_TASK_ID}}/{k}\" --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\" --quiet --out {dir}/shard-\"${{SLURM_ARRAY_TASK_ID}}\"",
        batch_args(key)
    );
    let mut merge = sbatch(
        format!("{name}-merge"),
        &[
            "--cpus-per-task=1".to_string(),
            format!("--output={raw}/logs/merge.out"),
        ],
    );
    let shard_dirs: Vec<String> = (1..=k).map(|i| format!("{dir}/shard-{i}")).collect();
    let _ = writeln!(
        merge,
        "\"$SWARMHUNT\" batch merge {} --out {dir}/batch",
        shard_dirs.join(" ")
    );
    let submit = format!(
        "#!/bin/bash\n\
         # Submits the shards as a job array and the merge as a job that waits for all of them.\n\
         set -euo pipefail\n\
         mkdir -p {dir}/logs\n\
         array=$(sbatch --parsable {dir}/array.sbatch)\n\
         array=${{array%%;*}}\n\
         merge=$(sbatch --parsable --dependency=afterany:\"$array\" {dir}/merge.sbatch)\n\
         merge=${{merge%%;*}}\n\
         echo \"shards: job $array ({k} tasks); merge: job $merge -> {dir}/batch\"\n"
    );
    vec![
        ("array.sbatch", array),
        ("merge.sbatch", merge),
        ("submit.sh", submit),
    ]
}

/// The batch's arguments (without shard and output) as a shell command line.
fn batch_args(key: &BatchKey) -> String {
    let scenario = if Path::new(&key.scenario).exists() {
        std::fs::canonicalize(&key.scenario)
            .map_or_else(|_| key.scenario.clone(), |p| p.display().to_string())
    } else {
        key.scenario.clone()
    };
    let mut s = format!(
        "{} --seeds {} --first-seed {}",
        shell_quote(&scenario),
        key.seeds,
        key.first_seed
    );
    if let Some(d) = key.duration_s {
        let _ = write!(s, " --duration {d}");
    }
    if let Some(p) = key.profile {
        let _ = write!(s, " --profile {p}");
    }
    if let Some(p) = key.planner {
        let _ = write!(s, " --planner {p}");
    }
    for o in &key.set {
        let _ = write!(s, " --set {}", shell_quote(&o.to_string()));
    }
    s
}

/// Writes the scripts into `dir`; returns the path of `submit.sh`.
pub fn write(
    key: &BatchKey,
    dir: &Path,
    swarmhunt: &Path,
    opts: &SlurmOptions,
) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir.join("logs"))?;
    let dir = std::fs::canonicalize(dir)?;
    for (name, text) in scripts(key, &dir, swarmhunt, opts) {
        let path = dir.join(name);
        swarmhunt_shared::runfolder::write_atomic(&path, text.as_bytes())?;
        use std::os::unix::fs::PermissionsExt as _;
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))?;
    }
    Ok(dir.join("submit.sh"))
}

/// A job name Slurm shows: the scenario's file stem or name, `swarmhunt-` before it.
fn job_name(scenario: &str) -> String {
    let stem = Path::new(scenario)
        .file_stem()
        .map_or(scenario.to_string(), |s| s.to_string_lossy().into_owned());
    let clean: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("swarmhunt-{clean}")
}

/// Checks the emit options: a shard count that leaves no shard empty.
pub fn check(key: &BatchKey, opts: &SlurmOptions) -> Result<(), super::BatchError> {
    Shard::parse(&format!("1/{}", opts.shards), key.seeds).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key() -> BatchKey {
        BatchKey {
            scenario: "team-12".into(),
            first_seed: 1,
            seeds: 1000,
            duration_s: Some(30.0),
            scenario_fingerprint: "0".into(),
            profile: None,
            planner: None,
            shard: None,
            set: vec![],
        }
    }

    #[test]
    fn the_array_maps_its_task_id_to_a_shard_and_the_merge_takes_every_shard() {
        let opts = SlurmOptions {
            partition: Some("short".into()),
            time: Some("1:00:00".into()),
            cpus_per_task: 4,
            shards: 10,
        };
        let s = scripts(
            &key(),
            Path::new("/data/my run"),
            Path::new("/opt/swarmhunt"),
            &opts,
        );
        let array = &s[0].1;
        assert!(array.contains("#SBATCH --array=1-10\n"), "{array}");
        assert!(array.contains("#SBATCH --partition=short\n"), "{array}");
        assert!(array.contains("#SBATCH --time=1:00:00\n"), "{array}");
        assert!(array.contains("#SBATCH --cpus-per-task=4\n"), "{array}");
        assert!(
            array.contains(
                "batch team-12 --seeds 1000 --first-seed 1 --duration 30 --shard \"${SLURM_ARRAY_TASK_ID}/10\""
            ),
            "{array}"
        );
        assert!(
            array.contains("--out '/data/my run'/shard-\"${SLURM_ARRAY_TASK_ID}\""),
            "{array}"
        );
        let merge = &s[1].1;
        assert!(merge.contains("'/data/my run'/shard-1 "), "{merge}");
        assert!(
            merge.contains("'/data/my run'/shard-10 --out '/data/my run'/batch"),
            "{merge}"
        );
        assert!(s[2].1.contains("--dependency=afterany:"), "{}", s[2].1);
        assert!(
            array.contains("SWARMHUNT=\"${SWARMHUNT:-/opt/swarmhunt}\""),
            "{array}"
        );
    }

    #[test]
    fn shell_words_are_quoted() {
        assert_eq!(shell_quote("a/b-c.toml"), "a/b-c.toml");
        assert_eq!(shell_quote("it's here"), r"'it'\''s here'");
        assert_eq!(shell_quote(""), "''");
    }
}

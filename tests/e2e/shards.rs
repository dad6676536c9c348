//! Batches in shards: `--shard I/K` slices, `swarmhunt batch merge` into the single-machine
//! batch, a missing or partial shard named, `--resume` running only what is missing, and the
//! Slurm scripts of `--emit slurm`.

use std::path::Path;

use crate::batch::{LIMIT, assert_bad, batch, json, path, progress_lines, without_wall};
use crate::support::{TempDir, run_swarmhunt};

/// The batch the shards slice: short, so that seven seeds take a second or two.
const ARGS: [&str; 5] = ["scenario1", "--seeds", "7", "--duration", "20"];

fn shard(dir: &Path, i: u64, k: u64) {
    let s = format!("{i}/{k}");
    let mut args = ARGS.to_vec();
    args.extend(["--shard", &s]);
    batch(&args, dir);
}

/// `swarmhunt batch merge DIRS --out OUT [extra]`.
fn merge(dirs: &[&Path], out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["batch", "merge"];
    args.extend(dirs.iter().map(|d| path(d)));
    args.extend(["--out", path(out), "--quiet"]);
    args.extend_from_slice(extra);
    run_swarmhunt(&args, LIMIT)
}

/// batch.json without what differs between any two batches (wall times, jobs).
fn report(dir: &Path) -> serde_json::Value {
    let mut doc = json(&std::fs::read_to_string(dir.join("batch.json")).expect("batch.json"));
    let o = doc.as_object_mut().expect("an object");
    o.remove("wall_time_s");
    o.remove("jobs");
    doc
}

fn seeds_of(lines: &[String]) -> Vec<u64> {
    let mut seeds: Vec<u64> = lines
        .iter()
        .map(|l| json(l)["seed"].as_u64().expect("seed"))
        .collect();
    seeds.sort_unstable();
    seeds
}

#[test]
fn three_shards_merged_are_the_single_machine_batch() {
    let tmp = TempDir::new("shards-merge");
    let whole = tmp.join("whole");
    batch(&ARGS, &whole);
    let dirs: Vec<_> = (1..=3).map(|i| tmp.join(&format!("s{i}"))).collect();
    for (i, d) in dirs.iter().enumerate() {
        shard(d, i as u64 + 1, 3);
    }
    // Contiguous slices of 2, 2 and 3 seeds.
    let sliced: Vec<Vec<u64>> = dirs.iter().map(|d| seeds_of(&progress_lines(d))).collect();
    assert_eq!(sliced, [vec![1, 2], vec![3, 4], vec![5, 6, 7]]);
    let merged = tmp.join("merged");
    let refs: Vec<&Path> = dirs.iter().map(|d| d.as_path()).collect();
    let out = merge(&refs, &merged, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(without_wall(&merged), without_wall(&whole));
    assert_eq!(report(&merged), report(&whole));
    // The shards' records are taken as they were written, wall times and all.
    let mut shard_lines: Vec<String> = dirs.iter().flat_map(|d| progress_lines(d)).collect();
    shard_lines.sort();
    let mut merged_lines = progress_lines(&merged);
    merged_lines.sort();
    assert_eq!(merged_lines, shard_lines);
    // Merging again into the same folder is the same merge.
    let again = merge(&refs, &merged, &[]);
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    assert_eq!(without_wall(&merged), without_wall(&whole));
}

#[test]
fn a_missing_or_partial_shard_is_named_and_resume_runs_only_its_seeds() {
    let tmp = TempDir::new("shards-missing");
    let (s1, s2, s3) = (tmp.join("s1"), tmp.join("s2"), tmp.join("s3"));
    for (d, i) in [(&s1, 1), (&s2, 2), (&s3, 3)] {
        shard(d, i, 3);
    }
    let merged = tmp.join("merged");
    let m = path(&merged).to_string();
    let (a, b, c) = (path(&s1), path(&s2), path(&s3));
    assert_bad(
        &["merge", a, c, "--out", &m],
        "shard 2/3 (seeds 3–4) is missing",
    );
    // A partial shard: one of its two records lost (as if its task was killed after one seed).
    let lines = progress_lines(&s2);
    std::fs::write(s2.join("progress.jsonl"), format!("{}\n", lines[0])).expect("cut");
    assert_bad(
        &["merge", a, b, c, "--out", &m],
        &format!("{b} (shard 2/3) is partial: 1 of 2 seeds done"),
    );
    assert!(!merged.exists(), "a refused merge wrote its folder");
    // --resume runs seed 4 here, and only it.
    let out = merge(&[&s1, &s2, &s3], &merged, &["--resume"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let merged_lines = progress_lines(&merged);
    assert_eq!(seeds_of(&merged_lines), (1..=7).collect::<Vec<_>>());
    let kept: Vec<String> = [&s1, &s2, &s3]
        .iter()
        .flat_map(|d| progress_lines(d))
        .collect();
    assert_eq!(kept.len(), 6);
    for line in &kept {
        assert!(
            merged_lines.contains(line),
            "a shard's seed was run again: {line}"
        );
    }
    let whole = tmp.join("whole");
    batch(&ARGS, &whole);
    assert_eq!(without_wall(&merged), without_wall(&whole));
}

#[test]
fn shards_of_other_batches_and_bad_shards_are_refused() {
    let tmp = TempDir::new("shards-bad");
    let (s1, other) = (tmp.join("s1"), tmp.join("other"));
    shard(&s1, 1, 2);
    batch(
        &[
            "scenario1",
            "--seeds",
            "7",
            "--duration",
            "10",
            "--shard",
            "2/2",
        ],
        &other,
    );
    let m = tmp.join("m");
    let m = path(&m);
    assert_bad(
        &["merge", path(&s1), path(&other), "--out", m],
        "a shard of another batch than",
    );
    assert_bad(
        &["merge", path(&s1), path(&s1), "--out", m],
        "shard 1/2 is also",
    );
    assert_bad(
        &["merge", path(&tmp.join("nowhere")), "--out", m],
        "not a batch folder (cannot read batch.json",
    );
    assert_bad(
        &["merge", path(&s1), "--out", path(&s1)],
        "is one of the shard folders",
    );
    for (bad, why) in [
        ("0/3", "I must be between 1 and K"),
        ("8/8", "8 shards of 7 seeds leave some empty"),
        ("x", "expected I/K"),
    ] {
        assert_bad(
            &["scenario1", "--seeds", "7", "--shard", bad, "--out", m],
            &format!("--shard {bad}: {why}"),
        );
    }
}

#[test]
fn emit_slurm_writes_a_job_array_and_a_merge_that_waits_for_it() {
    let tmp = TempDir::new("shards-emit");
    let dir = tmp.join("cluster");
    let out = run_swarmhunt(
        &[
            "batch",
            "team-12",
            "--seeds",
            "1000",
            "--emit",
            "slurm",
            "--shards",
            "10",
            "--partition",
            "short",
            "--time",
            "2:00:00",
            "--cpus-per-task",
            "8",
            "--out",
            path(&dir),
        ],
        LIMIT,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dir = dir.canonicalize().expect("written");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(&format!("bash {}", dir.join("submit.sh").display())),
        "{stdout}"
    );
    let array = std::fs::read_to_string(dir.join("array.sbatch")).expect("array");
    for want in [
        "#SBATCH --array=1-10\n",
        "#SBATCH --partition=short\n",
        "#SBATCH --time=2:00:00\n",
        "#SBATCH --cpus-per-task=8\n",
        "batch team-12 --seeds 1000 --first-seed 1 --shard \"${SLURM_ARRAY_TASK_ID}/10\"",
    ] {
        assert!(array.contains(want), "{want} not in:\n{array}");
    }
    let merge = std::fs::read_to_string(dir.join("merge.sbatch")).expect("merge");
    assert!(merge.contains("shard-10 --out"), "{merge}");
    // The scripts are shell: bash can parse them.
    for name in ["array.sbatch", "merge.sbatch", "submit.sh"] {
        let ok = std::process::Command::new("bash")
            .arg("-n")
            .arg(dir.join(name))
            .status()
            .expect("bash");
        assert!(ok.success(), "{name} does not parse");
    }
    // Nothing is run by --emit.
    assert!(!dir.join("shard-1").exists());
}

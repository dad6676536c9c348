//! `swarmhunt batch` end to end: the report, the kept and deleted run folders, resume after a
//! SIGKILL, a batch seed against its replay command, and bad input.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::support::{TempDir, finish, run_swarmhunt, summary};

pub(crate) const LIMIT: Duration = Duration::from_secs(180);

pub(crate) fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// `swarmhunt batch ARGS --out DIR`, expected to succeed.
pub(crate) fn batch(args: &[&str], dir: &Path) -> Output {
    let mut all = vec!["batch"];
    all.extend_from_slice(args);
    all.extend(["--quiet", "--out", path(dir)]);
    let out = run_swarmhunt(&all, LIMIT);
    assert!(
        out.status.success(),
        "swarmhunt {} failed ({:?}):\n{}",
        all.join(" "),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// batch.csv's rows (header dropped), each split into its columns.
fn rows(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("batch.csv")).expect("batch.csv");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("seed,success,captured,"), "{header}");
    assert!(header.ends_with(",wall_time_s"), "{header}");
    lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

pub(crate) fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

#[test]
fn batch_reports_every_seed_and_keeps_only_failures() {
    let tmp = TempDir::new("batch");
    let dir = tmp.join("b");
    let out = batch(
        &[
            "scenario1",
            "--seeds",
            "6",
            "--duration",
            "20",
            "--jobs",
            "2",
            "--json",
        ],
        &dir,
    );
    let doc = json(&String::from_utf8_lossy(&out.stdout));
    assert_eq!(
        doc,
        json(&std::fs::read_to_string(dir.join("batch.json")).unwrap())
    );
    assert_eq!(doc["seeds"], 6);
    assert_eq!(doc["jobs"], 2);
    assert_eq!(doc["complete"], true);

    let rows = rows(&dir);
    let seeds: Vec<u64> = rows.iter().map(|r| r[0].parse().expect("seed")).collect();
    assert_eq!(seeds, (1..=6).collect::<Vec<_>>());
    let ok: Vec<bool> = rows.iter().map(|r| r[1] == "true").collect();
    assert_eq!(
        doc["successes"].as_u64(),
        Some(ok.iter().filter(|&&s| s).count() as u64)
    );
    let lo = doc["wilson_95"][0].as_f64().expect("lo");
    let hi = doc["wilson_95"][1].as_f64().expect("hi");
    let rate = doc["success_rate"].as_f64().expect("rate");
    assert!(lo <= rate && rate <= hi, "{lo} {rate} {hi}");

    let failures: Vec<u64> = doc["failures"]
        .as_array()
        .expect("failures")
        .iter()
        .map(|f| f["seed"].as_u64().expect("seed"))
        .collect();
    for (seed, success) in seeds.iter().zip(&ok) {
        let run = dir.join(format!("runs/seed-{seed}"));
        assert_eq!(
            run.exists(),
            !success,
            "seed {seed}: success {success} but run folder exists: {}",
            run.exists()
        );
        assert_eq!(failures.contains(seed), !success, "seed {seed} in failures");
        if !success {
            assert!(run.join("summary.json").exists(), "seed {seed}: no summary");
        }
    }
}

/// The progress file's complete lines.
pub(crate) fn progress_lines(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("progress.jsonl")).unwrap_or_default();
    let complete = text.rfind('\n').map_or("", |i| &text[..i]);
    complete
        .lines()
        .filter(|l| !l.is_empty())
        .map(str::to_string)
        .collect()
}

/// batch.csv without the wall-time column (the only one that differs between two batches).
pub(crate) fn without_wall(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("batch.csv")).expect("batch.csv");
    text.lines()
        .map(|l| l.rsplit_once(',').expect("columns").0)
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn killed_batch_resumes_to_the_same_result() {
    let tmp = TempDir::new("batch-resume");
    // One job and many seeds of full length (a run takes tens of ms): the batch lasts long enough
    // to be killed in the middle even when the kill comes late.
    const SEEDS: u64 = 24;
    let args = ["scenario2", "--seeds", "24", "--jobs", "1"];
    let (a, b) = (tmp.join("a"), tmp.join("b"));
    batch(&args, &a);

    let mut child = Command::new(crate::support::swarmhunt())
        .arg("batch")
        .args(args)
        .args(["--quiet", "--out", path(&b)])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn swarmhunt batch");
    let start = Instant::now();
    while progress_lines(&b).len() < 2 {
        assert!(
            child.try_wait().expect("wait").is_none(),
            "the batch ended before it could be killed"
        );
        assert!(start.elapsed() < LIMIT, "watchdog: no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().expect("SIGKILL");
    finish(&mut child, LIMIT);
    let before = progress_lines(&b);
    assert!(
        (before.len() as u64) < SEEDS,
        "all seeds were done before the kill: nothing to resume"
    );

    batch(&args, &b);
    assert_eq!(without_wall(&b), without_wall(&a));
    let after = progress_lines(&b);
    let mut seeds: Vec<u64> = after
        .iter()
        .map(|l| json(l)["seed"].as_u64().expect("seed"))
        .collect();
    seeds.sort_unstable();
    assert_eq!(
        seeds,
        (1..=SEEDS).collect::<Vec<_>>(),
        "each seed exactly once"
    );
    for line in &before {
        assert!(
            after.contains(line),
            "a seed finished before the kill was run again: {line}"
        );
    }
}

/// summary.json without what differs between two runs of the same seed (timing).
fn deterministic(mut s: serde_json::Value) -> serde_json::Value {
    let o = s.as_object_mut().expect("an object");
    for k in ["wall_time_s", "real_time_factor", "latency_us"] {
        o.remove(k);
    }
    s
}

#[test]
fn batch_seed_is_its_replay_command() {
    let tmp = TempDir::new("batch-replay");
    let dir = tmp.join("b");
    batch(
        &[
            "scenario2",
            "--seeds",
            "2",
            "--first-seed",
            "41",
            "--duration",
            "10",
            "--keep-runs",
        ],
        &dir,
    );
    let replay = tmp.join("replay");
    let out = run_swarmhunt(
        &[
            "run",
            "scenario2",
            "--transport",
            "inproc",
            "--seed",
            "42",
            "--duration",
            "10",
            "--quiet",
            "--out",
            path(&replay),
        ],
        LIMIT,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let seed = dir.join("runs/seed-42");
    let s = summary(&seed);
    assert_eq!(s["seed"], 42);
    assert_eq!(deterministic(s), deterministic(summary(&replay)));
    let traj = |d: &Path| std::fs::read(d.join("trajectory.csv")).expect("trajectory.csv");
    assert!(traj(&seed) == traj(&replay), "trajectory.csv differs");
}

/// Exit 2 with exactly one line on stderr.
pub(crate) fn assert_bad(args: &[&str], needle: &str) {
    let mut all = vec!["batch"];
    all.extend_from_slice(args);
    let out = run_swarmhunt(&all, LIMIT);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{}: {err}", all.join(" "));
    assert_eq!(
        err.lines().count(),
        1,
        "{}: not one line: {err}",
        all.join(" ")
    );
    assert!(err.contains(needle), "{}: {err}", all.join(" "));
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn batch_rejects_bad_input() {
    let tmp = TempDir::new("batch-bad");
    let out = tmp.join("out");
    let o = path(&out);
    assert_bad(&["scenario1", "--seeds", "0", "--out", o], "--seeds");
    assert_bad(
        &["scenario1", "--seeds", "2", "--jobs", "0", "--out", o],
        "--jobs",
    );
    assert_bad(
        &["no-such-scenario", "--seeds", "2", "--out", o],
        "no-such-scenario",
    );
    assert_bad(
        &["scenario1", "--seeds", "2", "--duration", "0", "--out", o],
        "--duration",
    );
    assert!(!out.exists(), "a rejected batch created its folder");

    std::fs::create_dir_all(&out).expect("mkdir");
    std::fs::write(out.join("notes.txt"), "mine").expect("write");
    assert_bad(&["scenario1", "--seeds", "2", "--out", o], "--out");
    assert_eq!(
        std::fs::read_dir(&out).expect("ls").count(),
        1,
        "the folder was touched"
    );

    // A batch of other arguments is not resumed either.
    let other = tmp.join("other");
    batch(&["scenario1", "--seeds", "1", "--duration", "2"], &other);
    assert_bad(
        &[
            "scenario1",
            "--seeds",
            "2",
            "--duration",
            "2",
            "--out",
            path(&other),
        ],
        "--out",
    );
    // ... unless forced.
    batch(
        &["scenario1", "--seeds", "2", "--duration", "2", "--force"],
        &other,
    );
    assert_eq!(rows(&other).len(), 2);
}

#[test]
fn failing_seeds_keep_their_run_folders_and_replay_commands() {
    let tmp = TempDir::new("batch-fail");
    let dir = tmp.join("b");
    // Two simulated seconds are too short for any capture: every seed fails, and exit is 0.
    let out = batch(
        &[
            "scenario1",
            "--seeds",
            "2",
            "--first-seed",
            "5",
            "--duration",
            "2",
        ],
        &dir,
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("success 0/2"), "{text}");
    let doc = json(&std::fs::read_to_string(dir.join("batch.json")).expect("batch.json"));
    assert_eq!(doc["successes"], 0);
    assert_eq!(doc["capture_time_s"], serde_json::Value::Null);
    for (f, seed) in doc["failures"]
        .as_array()
        .expect("failures")
        .iter()
        .zip([5, 6])
    {
        assert_eq!(f["seed"], seed);
        assert_eq!(f["reasons"][0], "not captured");
        assert_eq!(
            f["replay"],
            format!("swarmhunt run scenario1 --transport inproc --seed {seed} --duration 2")
        );
        assert!(
            text.contains(f["replay"].as_str().expect("replay")),
            "{text}"
        );
        assert!(dir.join(format!("runs/seed-{seed}/summary.json")).exists());
    }
}

/// `--planner` flies every seed with another planner, and the replay command says so.
#[test]
fn a_batch_flies_the_planner_it_is_given() {
    let tmp = TempDir::new("batch-planner");
    let dir = tmp.join("b");
    // Too short to capture: both seeds fail and keep their folders.
    batch(
        &[
            "scenario1",
            "--seeds",
            "2",
            "--duration",
            "2",
            "--planner",
            "pso",
        ],
        &dir,
    );
    let doc = json(&std::fs::read_to_string(dir.join("batch.json")).expect("batch.json"));
    assert_eq!(doc["args"]["planner"], "pso", "{doc:#}");
    let f = &doc["failures"][0];
    assert_eq!(
        f["replay"],
        "swarmhunt run scenario1 --transport inproc --seed 1 --duration 2 --planner pso"
    );
    assert_eq!(f["run_dir"], "runs/seed-1");
    let resolved: toml::Value = toml::from_str(
        &std::fs::read_to_string(dir.join("runs/seed-1/scenario.toml")).expect("scenario.toml"),
    )
    .expect("TOML");
    assert_eq!(resolved["planner"]["kind"].as_str(), Some("pso"));
    let o = tmp.join("o");
    assert_bad(
        &[
            "scenario1",
            "--seeds",
            "2",
            "--planner",
            "pso*",
            "--out",
            path(&o),
        ],
        "--planner: unknown planner \"pso*\" (one of pso_star, pso, leader_follower)",
    );
    let out = run_swarmhunt(&["run", "scenario1", "--planner", "rrt"], LIMIT);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--planner: unknown planner \"rrt\""), "{err}");
}

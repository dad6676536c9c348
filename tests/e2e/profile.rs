//! `--profile paper` end to end: scenario1 flown with the paper's literal choices captures, the
//! run folder's scenario.toml shows the profile's values, a batch seed under the profile is its
//! replay command, and an unknown profile is refused with one line.

use std::path::Path;
use std::time::Duration;

use crate::support::{TempDir, run_ok, run_swarmhunt, summary};

const LIMIT: Duration = Duration::from_secs(180);

fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn succeed(args: &[&str]) {
    run_ok(args, LIMIT);
}

#[test]
fn paper_profile_flies_scenario1_to_capture() {
    let tmp = TempDir::new("profile-paper");
    let dir = tmp.join("run");
    succeed(&[
        "run",
        "scenario1",
        "--profile",
        "paper",
        "--transport",
        "inproc",
        "--quiet",
        "--out",
        path(&dir),
    ]);
    let s = summary(&dir);
    assert_eq!(s["captured"], true, "not captured: {s:#}");
    assert_eq!(s["collisions"], 0, "collisions: {s:#}");
    let resolved = std::fs::read_to_string(dir.join("scenario.toml")).expect("scenario.toml");
    for line in [
        "profile = \"paper\"",
        "kpx = [0.95, 0.95, 1.0]",
        "kpv = [0.08, 0.08, 0.3]",
        "kiv = [0.02, 0.02, 0.02]",
        "ranking = \"cost\"",
        "shortcut = false",
        "cruise_speed_mps = 5.0",
        "accel_limit = \"per_axis\"",
        "filter_gain = 1.0",
        "staging = false",
    ] {
        assert!(
            resolved.lines().any(|l| l == line),
            "scenario.toml lacks `{line}`:\n{resolved}"
        );
    }
    // A hunter flies faster than the default cruise speed (1.5 m/s) lets it.
    let trajectory = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory");
    let fastest = trajectory
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(3) == Some("hunter"))
        .map(|l| {
            let c: Vec<f64> = l
                .split(',')
                .skip(7)
                .take(3)
                .map(|v| v.parse().expect("number"))
                .collect();
            (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
        })
        .fold(0.0, f64::max);
    assert!(fastest > 3.0, "fastest hunter {fastest:.2} m/s");
}

#[test]
fn a_batch_seed_under_a_profile_is_its_replay_command() {
    let tmp = TempDir::new("profile-batch");
    let dir = tmp.join("b");
    succeed(&[
        "batch",
        "scenario1",
        "--seeds",
        "1",
        "--first-seed",
        "3",
        "--duration",
        "15",
        "--profile",
        "paper",
        "--keep-runs",
        "--quiet",
        "--out",
        path(&dir),
    ]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("batch.json")).expect("batch.json"))
            .expect("JSON");
    assert_eq!(report["args"]["profile"], "paper", "{report:#}");
    let replay = tmp.join("replay");
    succeed(&[
        "run",
        "scenario1",
        "--transport",
        "inproc",
        "--seed",
        "3",
        "--duration",
        "15",
        "--profile",
        "paper",
        "--quiet",
        "--out",
        path(&replay),
    ]);
    let traj = |d: &Path| std::fs::read(d.join("trajectory.csv")).expect("trajectory.csv");
    assert!(
        traj(&dir.join("runs/seed-3")) == traj(&replay),
        "trajectory.csv differs"
    );
    assert_eq!(summary(&replay)["seed"], 3);
}

#[test]
fn an_unknown_profile_is_refused_with_one_line() {
    let tmp = TempDir::new("profile-bad");
    let out_dir = tmp.join("run");
    for cmd in [
        &["run", "scenario1", "--transport", "inproc"][..],
        &["batch", "scenario1", "--seeds", "1"][..],
    ] {
        let mut args = cmd.to_vec();
        args.extend(["--profile", "fast", "--quiet", "--out", path(&out_dir)]);
        let out = run_swarmhunt(&args, LIMIT);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{cmd:?}: {err}");
        assert_eq!(
            err.trim_end(),
            "error: --profile: unknown profile `fast` (known: default, paper)",
            "{cmd:?}"
        );
        assert!(!out_dir.exists(), "{cmd:?}: a folder was made");
    }
}

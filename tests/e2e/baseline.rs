//! The paper's §7 baseline, leader–follower, flown by the real multi-process swarm, and
//! `swarmhunt compare` setting it beside the paper's method.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::support::{
    RunGuard, TempDir, assert_nothing_left, events, run_ok, run_swarmhunt, summary,
};

const LIMIT: Duration = Duration::from_secs(180);

/// fig21 (a target hovering behind a cylinder) flown by the leader–follower baseline.
fn fig21_leader_follower(tmp: &TempDir) -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch/scenarios/fig21.toml");
    let text = std::fs::read_to_string(&path).expect("fig21.toml");
    let file = tmp.join("fig21-lf.toml");
    std::fs::write(
        &file,
        format!("{text}\n[planner]\nkind = \"leader_follower\"\n"),
    )
    .expect("write scenario");
    file
}

fn run(args: &[&str]) {
    run_ok(args, LIMIT);
}

#[test]
fn the_leader_follower_swarm_captures_a_hovering_target() {
    let tmp = TempDir::new("lf-capture");
    let scenario = fig21_leader_follower(&tmp);
    let scenario = scenario.to_str().expect("utf-8");
    let (ipc, inproc) = (tmp.join("ipc"), tmp.join("inproc"));
    {
        let _guard = RunGuard::new(&ipc);
        run(&["run", scenario, "-q", "--out", ipc.to_str().expect("utf-8")]);
    }
    let s = summary(&ipc);
    assert_eq!(s["planner"], "leader_follower");
    assert_eq!(s["captured"], true, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    assert_eq!(s["rejected_messages"], 0, "{s:#}");
    assert_nothing_left(&ipc);
    // Deterministic like the paper's method: in process, byte for byte the same flight.
    run(&[
        "run",
        scenario,
        "-q",
        "--transport",
        "inproc",
        "--out",
        inproc.to_str().expect("utf-8"),
    ]);
    assert!(
        std::fs::read(ipc.join("trajectory.csv")).expect("ipc")
            == std::fs::read(inproc.join("trajectory.csv")).expect("inproc"),
        "ipc and inproc trajectories differ"
    );
}

/// The leader dies: the next live hunter leads, the others re-form and capture.
#[test]
fn a_killed_leader_hands_over_and_the_others_capture() {
    let tmp = TempDir::new("lf-kill");
    let scenario = fig21_leader_follower(&tmp);
    let dir = tmp.join("run");
    {
        let _guard = RunGuard::new(&dir);
        run(&[
            "run",
            scenario.to_str().expect("utf-8"),
            "-q",
            "--kill",
            "hunter-0@2",
            "--out",
            dir.to_str().expect("utf-8"),
        ]);
    }
    let log = events(&dir);
    let capture = log
        .iter()
        .find(|e| e["event"] == "capture")
        .unwrap_or_else(|| panic!("no capture: {log:#?}"));
    assert_eq!(capture["hunters"], 3, "{capture}");
    assert!(capture["capture_time_s"].as_f64().expect("a time") > 2.0);
    assert!(
        log.iter()
            .any(|e| e["event"] == "detection" && e["agent"] == "hunter-0"),
        "the leader's death went unnoticed"
    );
    assert_eq!(summary(&dir)["collisions"], 0);
    assert_nothing_left(&dir);
}

#[test]
fn compare_flies_both_methods_side_by_side() {
    let tmp = TempDir::new("compare");
    let dir = tmp.join("cmp");
    let out = {
        let _paper = RunGuard::new(&dir.join("paper"));
        let _baseline = RunGuard::new(&dir.join("leader_follower"));
        run_swarmhunt(
            &[
                "compare",
                "fig21",
                "--json",
                "--out",
                dir.to_str().expect("utf-8"),
            ],
            LIMIT,
        )
    };
    assert!(
        out.status.success(),
        "compare failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    let stored: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("compare.json")).expect("compare.json"),
    )
    .expect("compare.json is JSON");
    assert_eq!(printed, stored);
    let (p, l) = (&printed["proposed"], &printed["leader_follower"]);
    assert_eq!(p["planner"], "pso_star");
    assert_eq!(l["planner"], "leader_follower");
    for m in [p, l] {
        assert_eq!(m["metrics"]["captured"], true, "{m:#}");
        assert_eq!(m["metrics"]["collisions"], 0, "{m:#}");
        let run_dir = Path::new(m["run_dir"].as_str().expect("a run folder"));
        // Each method's run folder is a run of its own, with the summary the table was made of.
        assert_eq!(
            summary(run_dir)["path_length_m"],
            m["metrics"]["path_length_m"]
        );
        assert_nothing_left(run_dir);
    }
    let ratio = printed["path_ratio"].as_f64().expect("a ratio");
    let total = |m: &serde_json::Value| m["metrics"]["path_length_m"]["total"].as_f64().expect("m");
    assert!((ratio - total(p) / total(l)).abs() < 1e-12);
    assert_eq!(printed["paper"]["proposed_path_m"], 53.94);
}

#[test]
fn compare_refuses_a_scenario_with_faults() {
    let tmp = TempDir::new("compare-faults");
    let file = tmp.join("faulty.toml");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch/scenarios/fig21.toml");
    let text = std::fs::read_to_string(&path).expect("fig21.toml");
    std::fs::write(
        &file,
        format!("{text}\n[[faults]]\nagent = \"hunter-1\"\nat_s = 3.0\n"),
    )
    .expect("write");
    let out = run_swarmhunt(
        &[
            "compare",
            file.to_str().expect("utf-8"),
            "--out",
            tmp.join("c").to_str().expect("utf-8"),
        ],
        LIMIT,
    );
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("faults"), "{err}");
}

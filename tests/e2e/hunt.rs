//! The paper's scenarios flown end to end through the `swarmhunt` binary (in-process transport):
//! capture, no collisions, separation, downwash exposure, and byte-identical replays.

use std::path::Path;
use std::time::Duration;

use crate::support::{TempDir, run_swarmhunt, summary};

const LIMIT: Duration = Duration::from_secs(120);

fn scenario_file(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("launch/scenarios")
        .join(format!("{name}.toml"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs a scenario (name or path) in process into `dir`; returns summary.json.
fn fly(scenario: &str, dir: &Path) -> serde_json::Value {
    let out = run_swarmhunt(
        &[
            "run",
            scenario,
            "--transport",
            "inproc",
            "--quiet",
            "--out",
            dir.to_str().expect("utf-8 path"),
        ],
        LIMIT,
    );
    assert!(
        out.status.success(),
        "swarmhunt run {scenario} failed ({:?}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    summary(dir)
}

fn f(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = &x[*p];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{} is not a number in {v}", path.join(".")))
}

fn assert_clean_capture(name: &str) {
    let tmp = TempDir::new(name);
    let dir = tmp.join("run");
    let s = fly(name, &dir);
    assert_eq!(s["captured"], true, "{name}: not captured: {s:#}");
    assert_eq!(s["collisions"], 0, "{name}: collisions: {s:#}");
    assert!(
        f(&s, &["min_separation_m"]) >= 0.5,
        "{name}: min separation {}",
        s["min_separation_m"]
    );
    assert!(
        f(&s, &["downwash", "exposure_s"]) <= 0.5,
        "{name}: exposure {}",
        s["downwash"]["exposure_s"]
    );
    for file in [
        "scenario.toml",
        "trajectory.csv",
        "events.jsonl",
        "summary.json",
    ] {
        assert!(dir.join(file).exists(), "{name}: {file} missing");
    }
    let events = std::fs::read_to_string(dir.join("events.jsonl")).expect("events");
    assert!(
        events.lines().any(|l| l.contains("\"event\":\"capture\"")),
        "{name}: no capture event"
    );
    assert!(
        events
            .lines()
            .any(|l| l.contains("\"event\":\"assignment\"")),
        "{name}: no assignment event"
    );
}

#[test]
fn scenario1_captures_cleanly() {
    assert_clean_capture("scenario1");
}

#[test]
fn scenario2_captures_cleanly() {
    assert_clean_capture("scenario2");
}

#[test]
fn fig21_captures_cleanly() {
    assert_clean_capture("fig21");
}

/// z of `agent` at every tick of a run's trajectory.csv.
fn altitudes(dir: &Path, agent: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect("column");
    let (a, z) = (col("agent"), col("z"));
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|c| c[a] == agent)
        .map(|c| c[z].parse().expect("z"))
        .collect()
}

#[test]
fn crossing_shows_downwash_bite_only_without_avoidance() {
    let tmp = TempDir::new("crossing");
    let base = scenario_file("crossing");
    let variant = |tag: &str, extra: &str| {
        let path = tmp.join(&format!("{tag}.toml"));
        std::fs::write(&path, format!("{base}\n{extra}\n")).expect("write variant");
        path.to_str().expect("utf-8").to_string()
    };

    let on = fly("crossing", &tmp.join("on"));
    assert!(
        f(&on, &["downwash", "exposure_s"]) <= 0.5,
        "avoidance on: exposure {}",
        on["downwash"]["exposure_s"]
    );

    let off_dir = tmp.join("off");
    let off = fly(&variant("off", "[avoidance]\nenabled = false"), &off_dir);
    let exposure_off = f(&off, &["downwash", "exposure_s"]);
    assert!(
        exposure_off >= 1.5,
        "avoidance off: exposure only {exposure_off} s"
    );

    // The same flight with downwash switched off shows where hunter-1 would have been.
    let calm_dir = tmp.join("calm");
    fly(
        &variant(
            "calm",
            "[avoidance]\nenabled = false\n[downwash]\nmodel = \"off\"",
        ),
        &calm_dir,
    );
    let pushed = altitudes(&off_dir, "hunter-1");
    let calm = altitudes(&calm_dir, "hunter-1");
    assert_eq!(pushed.len(), calm.len());
    let deepest = calm
        .iter()
        .zip(&pushed)
        .map(|(c, p)| c - p)
        .fold(f64::MIN, f64::max);
    assert!(
        deepest >= 0.3,
        "hunter-1 pushed down by only {deepest:.3} m"
    );
}

#[test]
fn same_scenario_and_seed_give_identical_trajectories() {
    let tmp = TempDir::new("determinism");
    fly("scenario2", &tmp.join("a"));
    fly("scenario2", &tmp.join("b"));
    let a = std::fs::read(tmp.join("a/trajectory.csv")).expect("a");
    let b = std::fs::read(tmp.join("b/trajectory.csv")).expect("b");
    assert!(a.len() > 1000);
    assert!(a == b, "two runs of scenario2 differ");

    // The resolved scenario.toml replays the run exactly (random obstacles included).
    let resolved = tmp.join("a/scenario.toml");
    fly(resolved.to_str().expect("utf-8"), &tmp.join("replay"));
    let replay = std::fs::read(tmp.join("replay/trajectory.csv")).expect("replay");
    assert!(a == replay, "replaying the resolved scenario differs");

    // And the seed matters: another one moves the obstacles and the particles.
    let out = run_swarmhunt(
        &[
            "run",
            "scenario2",
            "--transport",
            "inproc",
            "-q",
            "--seed",
            "12",
            "--out",
            tmp.join("c").to_str().expect("utf-8"),
        ],
        LIMIT,
    );
    assert!(out.status.success());
    let c = std::fs::read(tmp.join("c/trajectory.csv")).expect("c");
    assert!(a != c, "another seed gave the same trajectory");
}

#[test]
fn trajectory_has_one_complete_row_per_tick_per_uav() {
    let tmp = TempDir::new("rows");
    let dir = tmp.join("run");
    fly("fig21", &dir);
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert_eq!(
        header,
        "t,tick,agent,role,x,y,z,vx,vy,vz,roll,pitch,yaw,thrust,downwash_az,status"
    );
    let rows: Vec<&str> = lines.collect();
    // fig21: 40 s at 0.2 s → 200 ticks + the final state, 5 UAVs each.
    assert_eq!(rows.len(), 201 * 5);
    assert!(rows.iter().all(|r| r.split(',').count() == 16));
    assert!(text.ends_with('\n'));
}

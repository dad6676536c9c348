//! Hardening with real processes and real signals: a pause (SIGSTOP/SIGCONT, as a debugger
//! attach or `strace -p` does) is a pause and not a death, in lockstep and in real time; in
//! real time a hunter silent for longer than `failsafe.silent_ticks` is taken for hung and rejoins.

use std::path::Path;
use std::time::Duration;

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use serde_json::Value;

use crate::support::{
    RunGuard, TempDir, assert_complete_lines, assert_nothing_left, finish, pids, start, summary,
    wait_for,
};

const LIMIT: Duration = Duration::from_secs(180);

fn events(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("events.jsonl"))
        .expect("events.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("an event per line"))
        .collect()
}

fn pid_of(dir: &Path, agent: &str) -> Pid {
    let pid = pids(dir)
        .into_iter()
        .find(|(n, _)| n == agent)
        .unwrap_or_else(|| panic!("{agent} in pids.json"))
        .1;
    Pid::from_raw(pid as i32)
}

/// Stops `agent` for `pause`, then lets it go on.
fn pause(dir: &Path, agent: &str, pause: Duration) {
    let pid = pid_of(dir, agent);
    kill(pid, Signal::SIGSTOP).expect("SIGSTOP");
    std::thread::sleep(pause);
    kill(pid, Signal::SIGCONT).expect("SIGCONT");
}

/// A run long enough in wall time to pause its processes: lockstep runs ~100× faster than real
/// time here, so a lockstep run gets a long simulated duration.
fn start_long(dir: &Path, mode: &str) -> std::process::Child {
    let duration = if mode == "lockstep" { "600" } else { "12" };
    start(&[
        "run",
        "scenario2",
        "--mode",
        mode,
        "--duration",
        duration,
        "-q",
        "--out",
        dir.to_str().expect("utf-8"),
    ])
}

/// Nobody died, nobody was lost: the pause left no fault behind.
fn assert_no_deaths(dir: &Path) {
    let ev = events(dir);
    let deaths: Vec<&Value> = ev
        .iter()
        .filter(|e| {
            ["exit", "lost", "detection", "respawn"].contains(&e["event"].as_str().unwrap_or(""))
        })
        .collect();
    assert!(deaths.is_empty(), "a pause caused {deaths:?}");
    assert!(
        summary(dir)["faults"]
            .as_array()
            .is_none_or(|f| f.is_empty()),
        "faults after a pause: {}",
        summary(dir)["faults"]
    );
}

fn a_pause_is_not_a_death(mode: &str, agent: &str) {
    let tmp = TempDir::new(&format!("pause-{mode}-{agent}"));
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let mut child = start_long(&dir, mode);
    wait_for(&dir.join("pids.json"), Duration::from_secs(20));
    std::thread::sleep(Duration::from_millis(500));
    for _ in 0..3 {
        pause(&dir, agent, Duration::from_millis(500));
        std::thread::sleep(Duration::from_millis(300));
    }
    let status = finish(&mut child, LIMIT);
    assert!(status.success(), "{status:?}");
    assert_no_deaths(&dir);
    assert_complete_lines(&dir);
    assert_nothing_left(&dir);
}

#[test]
fn a_paused_hunter_in_lockstep_is_a_pause_not_a_death() {
    a_pause_is_not_a_death("lockstep", "hunter-1");
}

#[test]
fn a_paused_coordinator_in_lockstep_is_a_pause_not_a_death() {
    a_pause_is_not_a_death("lockstep", "coordinator");
}

#[test]
fn a_paused_world_in_lockstep_is_a_pause_not_a_death() {
    a_pause_is_not_a_death("lockstep", "world");
}

/// In real time a hunter paused for longer than `failsafe.silent_ticks` periods is hung, and is
/// handled like a lost one (failsafe, re-formation); it rejoins when it goes on, and no process
/// dies or is restarted.
#[test]
fn a_paused_hunter_in_real_time_is_hung_then_rejoins() {
    let tmp = TempDir::new("pause-realtime-hunter");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let mut child = start_long(&dir, "realtime");
    wait_for(&dir.join("pids.json"), Duration::from_secs(20));
    std::thread::sleep(Duration::from_millis(1500));
    pause(&dir, "hunter-1", Duration::from_millis(1000));
    let status = finish(&mut child, LIMIT);
    assert!(status.success(), "{status:?}");
    let ev = events(&dir);
    let of = |kind: &str| {
        ev.iter()
            .filter(|e| e["event"] == kind && e["agent"] == "hunter-1")
            .map(|e| e["t"].as_f64().expect("t"))
            .collect::<Vec<f64>>()
    };
    assert!(of("exit").is_empty() && of("respawn").is_empty(), "{ev:?}");
    let detected = of("detection");
    let rejoined = of("rejoin");
    assert!(
        !detected.is_empty(),
        "a hunter silent for 1 s was not taken for hung"
    );
    assert!(
        rejoined.last() > detected.last(),
        "no rejoin after the last detection: {detected:?} {rejoined:?}"
    );
    assert_complete_lines(&dir);
    assert_nothing_left(&dir);
}

#[test]
fn a_paused_coordinator_in_real_time_is_a_pause_not_a_death() {
    a_pause_is_not_a_death("realtime", "coordinator");
}

#[test]
fn a_paused_world_in_real_time_is_a_pause_not_a_death() {
    a_pause_is_not_a_death("realtime", "world");
}

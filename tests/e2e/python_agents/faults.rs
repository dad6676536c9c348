//! Programs of the user's own that go wrong, or that are the coordinator: each handled as the
//! launcher's own agent would be.

use super::{faulty, fly, ok, python, repo};
use crate::support::{RunGuard, TempDir, assert_nothing_left, events, first_event};

/// Three Python hunters that go wrong in one lockstep run, each handled as a Rust hunter would
/// be: hunter-1 exits (an `exit`, its drone to failsafe, a fault in the summary), hunter-2
/// stops answering while alive (deadline misses, lost as silent, failsafe), hunter-3 sends NaN
/// (every such command rejected and counted, then lost as silent).
#[test]
fn python_hunters_that_crash_hang_or_send_nan_are_handled_as_rust_ones() {
    let Some(py) = python() else { return };
    let tmp = TempDir::new("py-faulty");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let crash = format!("hunter-1={}", faulty(&py, "crash", 50));
    let hang = format!("hunter-2={}", faulty(&py, "hang", 80));
    let nan = format!("hunter-3={}", faulty(&py, "nan", 110));
    let (out, s) = fly(
        &[
            "run",
            "scenario2",
            "--duration",
            "20",
            "--deadline-ms",
            "300",
            "--agent",
            &crash,
            "--agent",
            &hang,
            "--agent",
            &nan,
        ],
        &dir,
    );
    ok(&out);
    let ev = events(&dir);
    let exit = first_event(&ev, "exit", "hunter-1").expect("hunter-1's exit");
    assert!(exit["status"].to_string().contains('3'), "{exit}");
    let fault = s["faults"]
        .as_array()
        .expect("faults")
        .iter()
        .find(|f| f["agent"] == "hunter-1")
        .unwrap_or_else(|| panic!("no fault of hunter-1: {s:#}"));
    assert_eq!(fault["kind"], "died", "{fault:#}");
    assert!(fault["reformation"].is_object(), "{fault:#}");
    // The world may see the node dead before the launcher reaps the process: the failsafe can
    // come before the `exit` the fault record starts from, so it is looked for in the events.
    assert!(first_event(&ev, "failsafe", "hunter-1").is_some(), "{ev:?}");
    for agent in ["hunter-2", "hunter-3"] {
        let lost = first_event(&ev, "lost", agent).unwrap_or_else(|| panic!("{agent} not lost"));
        assert_eq!(lost["via"], "silent", "{lost}");
        assert!(
            first_event(&ev, "failsafe", agent).is_some(),
            "{agent}: {ev:?}"
        );
    }
    assert!(
        s["latency_us"]["deadline_misses"].as_u64() > Some(0),
        "{s:#}"
    );
    assert!(s["rejected_messages"].as_u64() >= Some(1), "{s:#}");
    assert_nothing_left(&dir);
}

/// A Python hunter that dies each time just after it starts (real time, restarted half a
/// second after each death) is restarted later each time, and the run fails after 8 such
/// deaths with one line: the crash-loop brake of the launcher's own agents.
#[test]
fn a_python_hunter_in_a_crash_loop_is_restarted_later_each_time_then_the_run_fails() {
    let Some(py) = python() else { return };
    let tmp = TempDir::new("py-crash-loop");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let agent = format!("hunter-1={}", faulty(&py, "crash", 10));
    let (out, _) = fly(
        &[
            "run",
            "scenario2",
            "--mode",
            "realtime",
            "--respawn-after",
            "0.5",
            "--agent",
            &agent,
        ],
        &dir,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("hunter-1 died 8 times in a row within 2 s of starting"),
        "{err}"
    );
    let ev = events(&dir);
    let respawns = ev
        .iter()
        .filter(|e| e["event"] == "respawn" && e["agent"] == "hunter-1")
        .count();
    assert_eq!(respawns, 7, "{ev:#?}");
    assert_nothing_left(&dir);
}

/// `--agent coordinator=...`: a Python coordinator (a fixed ring, tests/e2e/python) in the
/// coordinator's slot; the hunters fly to its vertices, and after `--kill coordinator@5` the
/// launcher starts the same program again, told to resume.
#[test]
fn a_python_coordinator_runs_the_formation_and_is_restarted_to_resume() {
    let Some(py) = python() else { return };
    let tmp = TempDir::new("py-coordinator");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let ring = repo().join("tests/e2e/python/ring_coordinator.py");
    let agent = format!("coordinator={} {}", py.display(), ring.display());
    let (out, s) = fly(
        &[
            "run",
            "scenario2",
            "--kill",
            "coordinator@5",
            "--agent",
            &agent,
        ],
        &dir,
    );
    ok(&out);
    assert_eq!(s["rejected_messages"], 0, "{s:#}");
    let ev = events(&dir);
    assert!(
        first_event(&ev, "respawn", "coordinator").is_some(),
        "{ev:?}"
    );
    let log = std::fs::read_to_string(dir.join("agents/coordinator.log")).expect("its log");
    assert!(
        log.contains("(resume: False)") && log.contains("(resume: True)"),
        "{log}"
    );
    // On the last tick every hunter is within 0.3 m of the ring vertex it was given.
    let vertices = std::fs::read_to_string(dir.join("vertices.csv")).expect("vertices.csv");
    let last: Vec<&str> = vertices.lines().rev().take(4).collect();
    for row in last {
        let distance: f64 = row
            .rsplit(',')
            .next()
            .expect("distance")
            .parse()
            .expect("number");
        assert!(distance < 0.3, "{row}");
    }
    assert_nothing_left(&dir);
}

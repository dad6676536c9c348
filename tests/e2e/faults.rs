//! Fault injection with real processes and real SIGKILL: detection, failsafe, re-formation,
//! respawn, a coordinator restart, the world's death, kill storms, a drone that crashed while
//! its hunter was dead — and nothing left behind after each.

use std::path::Path;
use std::time::Duration;

use nix::sys::signal::Signal;
use serde_json::Value;

use crate::support::{
    RunGuard, TempDir, assert_complete_lines, assert_nothing_left, events, finish, first_event,
    last_assignment, ok, pids, run_with_summary, start, summary, wait_for, wait_for_trajectory,
};

const LIMIT: Duration = Duration::from_secs(180);

fn fly(args: &[&str], dir: &Path) -> (std::process::Output, Value) {
    run_with_summary(args, &["--quiet"], dir, LIMIT)
}

fn t(e: &Value) -> f64 {
    e["t"].as_f64().expect("t")
}

/// The last row of each agent: (x, y, z, status).
fn final_rows(dir: &Path) -> std::collections::BTreeMap<String, ([f64; 3], String)> {
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory");
    let mut last = std::collections::BTreeMap::new();
    for line in text.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        let p = [4, 5, 6].map(|k| c[k].parse::<f64>().expect("coordinate"));
        last.insert(c[2].to_string(), (p, c[15].to_string()));
    }
    last
}

/// Sends `signal` to `agent` of the run in `dir` once it is under way (its trajectory holds
/// `bytes`); returns the pid it went to.
fn signal_once_under_way(dir: &Path, agent: &str, bytes: u64, signal: Signal) -> u32 {
    wait_for(&dir.join("pids.json"), Duration::from_secs(20));
    wait_for_trajectory(dir, bytes, Duration::from_secs(60));
    let pid = pids(dir)
        .into_iter()
        .find(|(n, _)| n == agent)
        .unwrap_or_else(|| panic!("no {agent} in pids.json"))
        .1;
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid as i32), signal)
        .unwrap_or_else(|e| panic!("{signal} to {agent}: {e}"));
    pid
}

/// Waits for the launcher started with `start` and fails the test, with its stderr, unless it
/// succeeded.
fn finish_ok(child: &mut std::process::Child) {
    let status = finish(child, LIMIT);
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut stderr);
    }
    assert!(status.success(), "{status:?}: {stderr}");
}

#[test]
fn a_killed_hunter_is_detected_and_the_others_reform() {
    let tmp = TempDir::new("kill-hunter");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let (out, s) = fly(&["run", "scenario2", "--kill", "hunter-1@5"], &dir);
    ok(&out);
    let fault = &s["faults"][0];
    assert_eq!(fault["agent"], "hunter-1");
    let latency = fault["detection_latency"]["sim_s"]
        .as_f64()
        .expect("detected");
    assert!(
        latency <= 2.0 * 0.1 + 1e-9,
        "detected {latency} s after the kill"
    );
    assert!(fault["failsafe"].is_object(), "{fault:#}");
    let ev = events(&dir);
    let (live, offsets) = last_assignment(&ev);
    assert_eq!(live, ["hunter-0", "hunter-2", "hunter-3"]);
    // By the end the three are on their new vertices.
    let rows = final_rows(&dir);
    let (target, _) = &rows["target"];
    for (name, off) in live.iter().zip(&offsets) {
        let (p, status) = &rows[name];
        let err = ((0..3)
            .map(|k| (p[k] - target[k] - off[k]).powi(2))
            .sum::<f64>())
        .sqrt();
        assert!(err <= 0.5, "{name} is {err:.2} m from its vertex");
        assert_eq!(status, "alive");
    }
    assert_eq!(rows["hunter-1"].1, "landed", "the lost drone lands");
    assert_eq!(s["collisions"], 0);
    assert_nothing_left(&dir);
}

#[test]
fn six_hunters_one_killed_five_reform_and_capture() {
    let tmp = TempDir::new("kill-ring6");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let (out, s) = fly(&["run", "ring6", "--kill", "hunter-2@10"], &dir);
    ok(&out);
    let ev = events(&dir);
    let (live, _) = last_assignment(&ev);
    assert_eq!(live.len(), 5);
    assert!(!live.contains(&"hunter-2".to_string()));
    // Captured again by the five (the capture rule includes the convex hull for 4 or more).
    let again = ev
        .iter()
        .find(|e| (e["event"] == "recapture" || e["event"] == "capture") && t(e) > 10.0);
    let again = again.expect("recaptured after the kill");
    assert_eq!(again["hunters"], 5);
    assert_eq!(s["collisions"], 0);
    assert_nothing_left(&dir);
}

#[test]
fn a_respawned_hunter_rejoins_and_the_formation_grows_back() {
    let tmp = TempDir::new("respawn");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let (out, s) = fly(
        &[
            "run",
            "scenario2",
            "--kill",
            "hunter-1@5",
            "--respawn-after",
            "5",
        ],
        &dir,
    );
    ok(&out);
    let ev = events(&dir);
    let rejoin = first_event(&ev, "rejoin", "hunter-1").expect("rejoined");
    assert!(t(rejoin) >= 10.0 - 1e-9);
    let (live, _) = last_assignment(&ev);
    assert_eq!(live.len(), 4, "formation back to four: {live:?}");
    let capture = ev
        .iter()
        .find(|e| (e["event"] == "capture" || e["event"] == "recapture") && t(e) > t(rejoin));
    assert_eq!(capture.expect("captured after the rejoin")["hunters"], 4);
    assert!(s["faults"][0]["respawn"].is_object());
    assert_nothing_left(&dir);
}

#[test]
fn a_hunter_killed_by_pid_is_detected_the_same_way() {
    let tmp = TempDir::new("kill-pid");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    // A long lockstep run, so there is time to kill by hand.
    let mut child = start(&[
        "run",
        "scenario2",
        "--duration",
        "600",
        "-q",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    // Killed only once the hunt is under way: a hunter killed before the coordinator has seen
    // it (a slow start on a loaded machine) is never "detected", it was never there.
    signal_once_under_way(&dir, "hunter-1", 64 * 1024, Signal::SIGKILL);
    finish_ok(&mut child);
    let ev = events(&dir);
    let died = first_event(&ev, "exit", "hunter-1").expect("the launcher saw it die");
    let detection = first_event(&ev, "detection", "hunter-1").expect("detected");
    assert!(t(detection) >= t(died) - 0.5, "{detection} vs {died}");
    let (live, _) = last_assignment(&ev);
    assert_eq!(live, ["hunter-0", "hunter-2", "hunter-3"]);
    assert!(
        summary(&dir)["faults"]
            .as_array()
            .expect("faults")
            .iter()
            .any(|f| f["agent"] == "hunter-1")
    );
    assert_nothing_left(&dir);
}

#[test]
fn a_killed_coordinator_is_restarted_and_the_hunt_completes() {
    let tmp = TempDir::new("kill-coordinator");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let (out, s) = fly(&["run", "scenario2", "--kill", "coordinator@5"], &dir);
    ok(&out);
    let ev = events(&dir);
    assert!(
        ev.iter()
            .any(|e| e["event"] == "respawn" && e["agent"] == "coordinator")
    );
    assert!(
        ev.iter().any(|e| e["event"] == "resume"),
        "the new coordinator resumed"
    );
    assert_eq!(s["captured"], true);
    assert!(s["capture_time_s"].as_f64().expect("time") > 5.0);
    assert_nothing_left(&dir);
}

#[test]
fn killing_the_world_fails_the_run_fast_and_cleanly() {
    let tmp = TempDir::new("kill-world");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let (out, _) = fly(&["run", "scenario2", "--kill", "world@5"], &dir);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("error: the world process was killed"),
        "{stderr}"
    );
    let ev = events(&dir);
    let kill = first_event(&ev, "kill", "world").expect("kill event");
    // Fast without a stopwatch (a loaded machine is slow at everything): the run ends on the
    // tick the world died on, and every other agent saw the world go and exited by itself
    // (code 1), none was left for the launcher to kill after its grace (no code).
    let end = ev.iter().find(|e| e["event"] == "end").expect("end event");
    let (died, ended) = (
        kill["t"].as_f64().expect("t"),
        end["t"].as_f64().expect("t"),
    );
    assert!(
        ended <= died + 0.1 + 1e-9,
        "ticks after the world died: {end}"
    );
    assert_eq!(end["interrupted"], false);
    let codes = stderr
        .split("(exit codes: ")
        .nth(1)
        .expect("exit codes on stderr");
    let codes = codes
        .trim_end()
        .strip_suffix(')')
        .expect("closing parenthesis");
    for part in codes.split(", ") {
        let (agent, code) = part.split_once('=').expect("agent=code");
        let expected = if agent == "world" { "None" } else { "Some(1)" };
        assert_eq!(code, expected, "{agent} in {codes}");
    }
    assert_complete_lines(&dir);
    assert_nothing_left(&dir);
}

/// The faults of summary.json by agent, each with the time of that agent's next fault.
fn faults_with_next(s: &Value) -> Vec<(Value, Option<f64>)> {
    let faults = s["faults"].as_array().expect("faults").clone();
    faults
        .iter()
        .map(|f| {
            let next = faults
                .iter()
                .filter(|g| g["agent"] == f["agent"] && t(g) > t(f) + 1e-9)
                .map(t)
                .reduce(f64::min);
            (f.clone(), next)
        })
        .collect()
}

/// Each fault's detection, failsafe, re-formation, respawn and rejoin lie between its kill and
/// the next fault of the same agent.
fn assert_each_fault_keeps_to_its_window(s: &Value) {
    for (f, next) in faults_with_next(s) {
        for key in ["detection", "failsafe", "reformation", "respawn", "rejoin"] {
            let Some(at) = f[key]["t"].as_f64() else {
                continue;
            };
            assert!(
                at >= t(&f) - 1e-9 && next.is_none_or(|n| at < n - 1e-9),
                "{}'s fault at {} has a {key} at {at}, after its next fault at {next:?}: {f:#}",
                f["agent"],
                t(&f)
            );
        }
    }
}

/// A lockstep kill storm: a hunter killed again while it is still dead (that kill does
/// nothing, nor its respawn), another killed twice with a respawn between, the coordinator
/// killed twice in a row, its first successor before it could resume. Every kill has a record,
/// each record takes only what followed it up to its agent's next fault, and the kills of the
/// dead stall nothing (the world used to wait 10 s for each of their respawns).
#[test]
fn a_kill_storm_keeps_each_faults_events_to_itself() {
    let tmp = TempDir::new("kill-storm");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let kills = [
        "hunter-1@3",
        "hunter-1@3.5",
        "hunter-1@4.2",
        "hunter-2@3",
        "hunter-2@3.5",
        "hunter-2@5",
        "coordinator@6",
        "coordinator@6.1",
    ];
    let mut args = vec!["run", "scenario2", "--duration", "12"];
    for k in &kills {
        args.extend(["--kill", k]);
    }
    args.extend(["--respawn-after", "1"]);
    let (out, s) = fly(&args, &dir);
    ok(&out);
    let ev = events(&dir);
    let kills_done: Vec<(String, f64)> = ev
        .iter()
        .filter(|e| e["event"] == "kill")
        .map(|e| (e["agent"].as_str().expect("agent").to_string(), t(e)))
        .collect();
    // hunter-1 and hunter-2 are dead at 3.5 (back at 4): those two kills do nothing.
    assert_eq!(kills_done.len(), kills.len() - 2, "{kills_done:?}");
    let faults = s["faults"].as_array().expect("faults");
    assert_eq!(faults.len(), kills_done.len(), "{faults:#?}");
    assert_each_fault_keeps_to_its_window(&s);
    for f in faults {
        assert!(f["detection"].is_object(), "undetected: {f:#}");
        if f["agent"] != "coordinator" {
            assert!(f["failsafe"].is_object(), "no failsafe: {f:#}");
            assert!(f["respawn"].is_object() && f["rejoin"].is_object(), "{f:#}");
        }
    }
    // The first coordinator died again before it resumed: no re-formation of its own.
    let coordinator: Vec<&Value> = faults
        .iter()
        .filter(|f| f["agent"] == "coordinator")
        .collect();
    assert!(
        coordinator[0]["reformation"].is_null(),
        "{:#}",
        coordinator[0]
    );
    assert!(
        coordinator[1]["reformation"].is_object(),
        "{:#}",
        coordinator[1]
    );
    let waited: Vec<_> = ev
        .iter()
        .filter(|e| e["event"] == "hello_timeout")
        .collect();
    assert!(
        waited.is_empty(),
        "the world waited for a respawn that never came: {waited:?}"
    );
    assert_nothing_left(&dir);
}

/// In real time a killed coordinator is back within a period, before any node-state sweep can
/// see it dead: the world knows from its successor's hello, and records the loss as in lockstep.
#[test]
fn a_coordinator_killed_in_real_time_is_detected() {
    let tmp = TempDir::new("kill-coordinator-realtime");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let (out, s) = fly(
        &[
            "run",
            "scenario2",
            "--mode",
            "realtime",
            "--duration",
            "6",
            "--kill",
            "coordinator@2",
            "--kill",
            "coordinator@4",
        ],
        &dir,
    );
    ok(&out);
    let faults = s["faults"].as_array().expect("faults");
    assert_eq!(faults.len(), 2, "{faults:#?}");
    for f in faults {
        let latency = f["detection_latency"]["sim_s"]
            .as_f64()
            .unwrap_or_else(|| panic!("a coordinator's death went undetected: {f:#}"));
        assert!((0.0..=1.5).contains(&latency), "detected after {latency} s");
    }
    assert_each_fault_keeps_to_its_window(&s);
    let ev = events(&dir);
    let lost = ev
        .iter()
        .filter(|e| e["event"] == "lost" && e["agent"] == "coordinator")
        .count();
    assert_eq!(lost, 2, "one loss per death");
    assert_nothing_left(&dir);
}

/// A hunter killed above a low obstacle: its drone's failsafe descent ends on the obstacle, so
/// when the hunter is due back there is nothing to fly. The launcher does not restart it, says
/// so in events.jsonl and in the fault's record, the world does not wait for it, and the others
/// go on without it.
#[test]
fn a_hunter_whose_drone_crashed_is_not_respawned() {
    let tmp = TempDir::new("crashed-not-respawned");
    let scenario = tmp.join("crash.toml");
    std::fs::write(
        &scenario,
        r#"
name = "crash-while-dead"
seed = 3
duration_s = 8.0
[[hunters]]
start = [6.0, 6.0, 3.0]
[[hunters]]
start = [-6.0, 6.0, 5.0]
[[hunters]]
start = [6.0, -6.0, 5.0]
[[hunters]]
start = [-6.0, -6.0, 5.0]
[target]
start = [0.0, 0.0, 5.0]
behaviour = { kind = "hover" }
[[obstacles]]
kind = "cylinder"
center = [6.0, 6.0]
radius_m = 1.5
height_m = 2.0
[failsafe]
hover_s = 0.2
descend_mps = 1.0
"#,
    )
    .expect("scenario");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let (out, s) = fly(
        &[
            "run",
            scenario.to_str().expect("utf-8"),
            "--kill",
            "hunter-0@0.3",
            "--respawn-after",
            "3",
        ],
        &dir,
    );
    ok(&out);
    let ev = events(&dir);
    let of = |kind: &str| {
        ev.iter()
            .filter(|e| e["event"] == kind && e["agent"] == "hunter-0")
            .collect::<Vec<_>>()
    };
    let crash =
        first_event(&ev, "collision", "hunter-0").expect("the drone crashed on the obstacle");
    assert!(t(crash) < 3.3, "{crash}");
    assert!(
        of("respawn").is_empty(),
        "restarted anyway: {:?}",
        of("respawn")
    );
    let not = of("not_respawned");
    assert_eq!(not.len(), 1, "{ev:?}");
    assert_eq!(not[0]["reason"], "drone crashed");
    let fault = &s["faults"][0];
    assert_eq!(fault["agent"], "hunter-0");
    assert!(fault["respawn"].is_null());
    assert_eq!(fault["not_respawned"]["reason"], "drone crashed");
    let (live, _) = last_assignment(&ev);
    assert_eq!(live, ["hunter-1", "hunter-2", "hunter-3"]);
    let waited: Vec<_> = ev
        .iter()
        .filter(|e| e["event"] == "hello_timeout")
        .collect();
    assert!(
        waited.is_empty(),
        "the world waited for a hello that never came: {waited:?}"
    );
    assert_nothing_left(&dir);
}

/// A `[[faults]]` entry without its own respawn delay, run with `--respawn-after`, is one plan
/// for the world and the launcher: the run is the same, byte for byte, as `--kill` with the same
/// `--respawn-after`, and the resolved scenario.toml says when the hunter came back. (Before,
/// only the launcher knew the respawn, the world did not hold its tick, and it landed on wall
/// time.)
#[test]
fn a_scenario_fault_takes_the_default_respawn_into_the_one_plan() {
    let tmp = TempDir::new("fault-default-respawn");
    let file = tmp.join("with-fault.toml");
    std::fs::write(
        &file,
        format!(
            "{}\n[[faults]]\nagent = \"hunter-1\"\nat_s = 5.0\n",
            include_str!("../../launch/scenarios/scenario2.toml")
        ),
    )
    .expect("write the scenario");
    let (from_file, by_flag) = (tmp.join("from-file"), tmp.join("by-flag"));
    let _guards = (RunGuard::new(&from_file), RunGuard::new(&by_flag));
    let common = ["--duration", "16", "--respawn-after", "3"];
    let mut a = vec!["run", file.to_str().expect("utf-8")];
    a.extend(common);
    let (out, _) = fly(&a, &from_file);
    ok(&out);
    let mut b = vec!["run", "scenario2", "--kill", "hunter-1@5"];
    b.extend(common);
    let (out, _) = fly(&b, &by_flag);
    ok(&out);
    let resolved: toml::Table = std::fs::read_to_string(from_file.join("scenario.toml"))
        .expect("scenario.toml")
        .parse()
        .expect("TOML");
    assert_eq!(
        resolved["faults"][0]["respawn_after_s"].as_float(),
        Some(3.0),
        "{resolved}"
    );
    let rejoin = |dir: &Path| t(first_event(&events(dir), "rejoin", "hunter-1").expect("rejoin"));
    assert_eq!(rejoin(&from_file), rejoin(&by_flag));
    let trajectory = |dir: &Path| std::fs::read(dir.join("trajectory.csv")).expect("trajectory");
    assert!(
        trajectory(&from_file) == trajectory(&by_flag),
        "a fault from the file and one from --kill flew differently"
    );
    assert_nothing_left(&from_file);
    assert_nothing_left(&by_flag);
}

/// The launcher and the agents' binaries in `dir`, with a `swarmhunt-hunter` that starts the
/// real hunter, except hunter-1 started a second time: that one never says hello (it sleeps),
/// so the world holds its planned respawn until its wait runs out.
fn stage_a_hunter_that_never_comes_back(dir: &Path) -> std::path::PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let built = crate::support::swarmhunt();
    let built = built.parent().expect("target folder");
    for bin in ["swarmhunt", "swarmhunt-world", "swarmhunt-coordinator"] {
        std::fs::copy(built.join(bin), dir.join(bin)).expect("copy a binary");
    }
    std::fs::copy(built.join("swarmhunt-hunter"), dir.join("real-hunter")).expect("copy");
    let script = dir.join("swarmhunt-hunter");
    std::fs::write(
        &script,
        "#!/bin/sh\ndir=$(dirname \"$0\")\ncase \" $* \" in\n  *\" --id 1 \"*) \
         if [ -e \"$dir/started-1\" ]; then exec sleep 120; fi; touch \"$dir/started-1\";;\nesac\n\
         exec \"$dir/real-hunter\" \"$@\"\n",
    )
    .expect("write the hunter script");
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).expect("chmod");
    dir.join("swarmhunt")
}

/// Ctrl-C while the world holds a tick for a respawned hunter's hello ends the run at once, as
/// interrupted (exit 130), and the summary is honest: no hello timed out, no deadline was missed
/// (before, the tick after the hold was flown with every hunter gone, and the run recorded a
/// deadline miss of hunter-0, hunter-2 and hunter-3).
#[test]
fn ctrl_c_during_a_hold_ends_the_run_at_once_with_an_honest_summary() {
    let tmp = TempDir::new("ctrl-c-hold");
    let launcher = stage_a_hunter_that_never_comes_back(tmp.path());
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let mut child = std::process::Command::new(&launcher)
        .args([
            "run",
            "scenario2",
            "--kill",
            "hunter-1@3",
            "--respawn-after",
            "1",
        ])
        .args(["--duration", "30", "--quiet", "--no-report", "--out"])
        .arg(&dir)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start the staged launcher");
    // The respawn is started; the world now holds its tick for a hello that never comes.
    let start = std::time::Instant::now();
    while first_event(
        &std::fs::read_to_string(dir.join("events.jsonl"))
            .unwrap_or_default()
            .lines()
            .filter_map(|l| serde_json::from_str(l).ok())
            .collect::<Vec<Value>>(),
        "respawn",
        "hunter-1",
    )
    .is_none()
    {
        assert!(
            start.elapsed() < LIMIT,
            "watchdog: hunter-1 was never respawned"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .expect("SIGINT");
    let status = finish(&mut child, LIMIT);
    assert_eq!(status.code(), Some(130), "{status:?}");
    let ev = events(&dir);
    for kind in ["hello_timeout", "deadline_miss"] {
        assert!(
            ev.iter().all(|e| e["event"] != kind),
            "a {kind} on record though Ctrl-C cut the hold short: {ev:?}"
        );
    }
    assert!(first_event(&ev, "rejoin", "hunter-1").is_none());
    let s = summary(&dir);
    assert_eq!(s["interrupted"], true);
    assert_eq!(s["latency_us"]["deadline_misses"], 0, "{s}");
    assert_nothing_left(&dir);
}

/// A planned kill of a hunter that the world gave up as silent (stopped, alive): the plan is
/// the one truth for both sides, so the launcher kills it and brings it back at the planned
/// tick, and the world holds that tick for its hello. Before, the world dropped the respawn it
/// took for a kill of the dead while the launcher respawned it anyway: the hunter rejoined
/// whenever its hello happened to come (12 s and more in place of 32 s).
#[test]
fn a_planned_kill_of_a_hunter_given_up_as_silent_follows_the_plan() {
    // ring6: its obstacles stand, so no walker strikes the drone while it is down.
    let tmp = TempDir::new("kill-the-silent");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let mut child = start(&[
        "run",
        "ring6",
        "--kill",
        "hunter-1@30",
        "--respawn-after",
        "2",
        "--duration",
        "45",
        "--deadline-ms",
        "200",
        "-q",
        "--no-report",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    let stopped = signal_once_under_way(&dir, "hunter-1", 32 * 1024, Signal::SIGSTOP);
    finish_ok(&mut child);
    let ev = events(&dir);
    let lost = first_event(&ev, "lost", "hunter-1").expect("given up");
    assert_eq!(lost["via"], "silent", "{lost}");
    assert!(t(lost) < 30.0, "given up before the kill: {lost}");
    let kill = first_event(&ev, "kill", "hunter-1").expect("killed by the plan");
    assert_eq!(kill["pid"], stopped);
    let rejoin =
        first_event(&ev, "rejoin", "hunter-1").unwrap_or_else(|| panic!("never back: {ev:?}"));
    assert!(
        t(rejoin) >= 32.0 - 1e-9 && t(rejoin) <= 32.1 + 1e-9,
        "rejoined at {} s, not at the planned 32 s",
        t(rejoin)
    );
    assert!(ev.iter().all(|e| e["event"] != "hello_timeout"), "{ev:?}");
    assert_nothing_left(&dir);
}

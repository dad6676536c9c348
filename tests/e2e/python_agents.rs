//! Agents in another language: hunters written in Python (agents/python, with the real
//! `iceoryx2` from PyPI in a venv the tests make) flown in slots of a real run by
//! `swarmhunt run --agent`, supervised as the launcher's own; and the Python messages checked
//! against the layout the Rust code describes of itself.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::Duration;

use serde_json::Value;

use crate::needs::{Tool, have};

mod faults;
use crate::support::{
    RunGuard, TempDir, assert_nothing_left, events, first_event, last_assignment, ok, pids,
    run_swarmhunt, run_with_summary, swarmhunt,
};

const LIMIT: Duration = Duration::from_secs(240);

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The venv's python, once per test run: made under target/tmp (kept between runs), with
/// iceoryx2 0.10 from PyPI and this repository's package installed fresh. `None` (the test is
/// skipped, said) without Python.
pub(crate) fn python() -> Option<PathBuf> {
    if !have(Tool::Python) {
        return None;
    }
    static VENV: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    match VENV.get_or_init(make_venv) {
        Ok(p) => Some(p.clone()),
        Err(e) => panic!("{e}"),
    }
}

fn make_venv() -> Result<PathBuf, String> {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("python-venv");
    let py = dir.join("bin").join("python");
    let run = |cmd: &mut Command, what: &str| -> Result<(), String> {
        let out = cmd
            .stdin(Stdio::null())
            .output()
            .map_err(|e| format!("{what}: {e}"))?;
        if out.status.success() {
            Ok(())
        } else {
            Err(format!(
                "{what} failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ))
        }
    };
    if !py.exists() {
        run(
            Command::new("python3").args(["-m", "venv"]).arg(&dir),
            "python3 -m venv",
        )?;
    }
    let pip = |args: &[&str]| {
        let mut c = Command::new(&py);
        c.args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ])
        .args(args);
        c
    };
    run(&mut pip(&["iceoryx2==0.10.*"]), "pip install iceoryx2")?;
    let package = repo().join("agents/python");
    let package = package.to_str().expect("utf-8 path");
    run(
        &mut pip(&["--no-deps", "--force-reinstall", package]),
        "pip install agents/python",
    )?;
    Ok(py)
}

/// The example hunter, run by the venv's python.
pub(crate) fn example(py: &Path) -> String {
    format!(
        "{} {}",
        py.display(),
        repo()
            .join("agents/python/examples/vertex_hunter.py")
            .display()
    )
}

/// The misbehaving hunter of the tests, `mode` (`crash`, `hang`, `nan`) from tick `at`.
fn faulty(py: &Path, mode: &str, at: u64) -> String {
    format!(
        "{} {} {mode} {at}",
        py.display(),
        repo().join("tests/e2e/python/faulty_hunter.py").display()
    )
}

/// `swarmhunt run ARGS --out DIR -q --no-report` under the watchdog: its output and summary.
fn fly(args: &[&str], dir: &Path) -> (std::process::Output, Value) {
    run_with_summary(args, &["-q", "--no-report"], dir, LIMIT)
}

fn pid_of(dir: &Path, agent: &str) -> u32 {
    pids(dir)
        .into_iter()
        .find(|(n, _)| n == agent)
        .unwrap_or_else(|| panic!("no {agent} in pids.json"))
        .1
}

/// The Python messages agree with `swarmhunt wire --json`, and the check catches a field added
/// to a message or moved in it (the Rust description is made from the structs themselves, so a
/// change of a Rust message changes it exactly so).
#[test]
fn the_python_messages_match_the_rust_layout_and_a_changed_field_is_caught() {
    let Some(py) = python() else { return };
    let tmp = TempDir::new("py-wire");
    let out = Command::new(swarmhunt())
        .args(["wire", "--json"])
        .output()
        .expect("swarmhunt wire");
    assert!(out.status.success());
    let contract: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let check = |c: &Value| {
        let path = tmp.join("contract.json");
        std::fs::write(&path, c.to_string()).expect("write");
        Command::new(&py)
            .args(["-m", "swarmhunt.wire"])
            .arg(&path)
            .output()
            .expect("python -m swarmhunt.wire")
    };
    let agree = check(&contract);
    assert!(
        agree.status.success(),
        "{}",
        String::from_utf8_lossy(&agree.stdout)
    );
    let message = |c: &mut Value, name: &str| -> usize {
        let all = c["messages"].as_array().expect("messages");
        all.iter()
            .position(|m| m["rust"] == name)
            .expect("the message")
    };
    // A field added at the end of TickMsg.
    let mut added = contract.clone();
    let i = message(&mut added, "TickMsg");
    added["messages"][i]["size"] = 48.into();
    let extra = serde_json::json!({"name": "extra", "offset": 40, "size": 8, "type": "u64"});
    added["messages"][i]["fields"]
        .as_array_mut()
        .expect("fields")
        .push(extra);
    // Two fields of Command swapped.
    let mut moved = contract.clone();
    let i = message(&mut moved, "Command");
    let fields = moved["messages"][i]["fields"]
        .as_array_mut()
        .expect("fields");
    let (roll, pitch) = (fields[4]["offset"].clone(), fields[5]["offset"].clone());
    (fields[4]["offset"], fields[5]["offset"]) = (pitch, roll);
    fields.swap(4, 5);
    for (what, c, names) in [
        ("added", added, "TickMsg: size 40 here, 48"),
        ("moved", moved, "Command: field 4: roll"),
    ] {
        let out = check(&c);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            !out.status.success() && text.contains(names),
            "a field {what}: {text}"
        );
    }
}

/// The example Python hunter as hunter-1 of scenario2 in lockstep, beside three Rust hunters:
/// the run captures, two runs of the seed give the same trajectory.csv byte for byte, and the
/// Python hunter is in pids.json, latency.json and agents/ as a Rust one is.
#[test]
fn a_python_hunter_in_lockstep_captures_and_repeats_byte_for_byte() {
    let Some(py) = python() else { return };
    let tmp = TempDir::new("py-lockstep");
    let agent = format!("hunter-1={}", example(&py));
    let mut trajectories = Vec::new();
    for run in ["a", "b"] {
        let dir = tmp.join(run);
        let _guard = RunGuard::new(&dir);
        let (out, s) = fly(&["run", "scenario2", "--agent", &agent], &dir);
        ok(&out);
        assert_eq!(s["captured"], true, "{s:#}");
        assert_eq!(s["rejected_messages"], 0, "{s:#}");
        assert_eq!(s["collisions"], 0, "{s:#}");
        trajectories.push(std::fs::read(dir.join("trajectory.csv")).expect("trajectory"));
        if run == "a" {
            the_python_hunter_is_an_agent_like_the_others(&dir);
        }
        assert_nothing_left(&dir);
    }
    assert!(
        trajectories[0] == trajectories[1],
        "two lockstep runs of the seed differ"
    );
}

/// pids.json has its pid, agents/ its statistics and output, latency.json its hops.
fn the_python_hunter_is_an_agent_like_the_others(dir: &Path) {
    let pid = pid_of(dir, "hunter-1");
    let log = std::fs::read_to_string(dir.join("agents/hunter-1.log")).expect("its log");
    assert!(
        log.contains("hunter-1 joined run") && log.contains(&format!("pid {pid}")),
        "{log}"
    );
    let stats: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("agents/hunter-1.json")).expect("its statistics"),
    )
    .expect("JSON");
    assert!(stats["ticks"].as_u64().expect("ticks") > 500, "{stats}");
    let join: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("join.json")).expect("join.json"))
            .expect("JSON");
    assert_eq!(join["hunters"], 4);
    let latency: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("latency.json")).expect("latency.json"),
    )
    .expect("JSON");
    for hop in [
        "tick_delivery",
        "obs_delivery",
        "hunter_compute",
        "command_delivery",
    ] {
        for agent in ["hunter-0", "hunter-1"] {
            let count = latency["hops"][hop]["per_agent"][agent]["count"].as_u64();
            assert!(
                count.is_some_and(|c| c > 500),
                "{hop} of {agent}: {count:?}"
            );
        }
    }
}

/// `--kill hunter-1@5 --respawn-after 3` with a Python hunter-1: the launcher starts the same
/// Python command again, and it rejoins the formation.
#[test]
fn a_killed_python_hunter_is_started_again_and_rejoins() {
    let Some(py) = python() else { return };
    let tmp = TempDir::new("py-respawn");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let agent = format!("hunter-1={}", example(&py));
    let args = ["run", "scenario2", "--agent", &agent];
    let (out, s) = fly(
        &[&args[..], &["--kill", "hunter-1@5", "--respawn-after", "3"]].concat(),
        &dir,
    );
    ok(&out);
    let ev = events(&dir);
    let kill = first_event(&ev, "kill", "hunter-1").expect("killed");
    let respawn = first_event(&ev, "respawn", "hunter-1").expect("started again");
    assert_ne!(kill["pid"], respawn["pid"]);
    let rejoin = first_event(&ev, "rejoin", "hunter-1").expect("rejoined");
    assert!(rejoin["t"].as_f64().expect("t") >= 8.0 - 1e-9, "{rejoin}");
    let (live, _) = last_assignment(&ev);
    assert_eq!(live.len(), 4, "formation back to four: {live:?}");
    assert!(s["faults"][0]["respawn"].is_object(), "{s:#}");
    // The second process is the same Python program: it said so in the same log.
    let log = std::fs::read_to_string(dir.join("agents/hunter-1.log")).expect("its log");
    assert_eq!(log.matches("hunter-1 joined run").count(), 2, "{log}");
    assert_nothing_left(&dir);
}

/// Two Rust and two Python hunters capture scenario2 together.
#[test]
fn a_team_of_two_rust_and_two_python_hunters_captures() {
    let Some(py) = python() else { return };
    let tmp = TempDir::new("py-mixed");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let (one, three) = (
        format!("hunter-1={}", example(&py)),
        format!("hunter-3={}", example(&py)),
    );
    let (out, s) = fly(
        &["run", "scenario2", "--agent", &one, "--agent", &three],
        &dir,
    );
    ok(&out);
    assert_eq!(s["captured"], true, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    assert_nothing_left(&dir);
}

/// Bad `--agent`s: each exits 2 with one line, before any run folder is made.
#[test]
fn a_bad_agent_is_refused_with_one_line_and_no_run_folder() {
    let tmp = TempDir::new("py-bad");
    let dir = tmp.join("run");
    for (agent, says) in [
        ("hunter-9=python3 x.py", "the scenario has 4 hunters"),
        ("hunter-1=", "the command is empty"),
        ("hunter-1=  ", "the command is empty"),
        ("world=python3 x.py", "the world is the simulator"),
        (
            "hunter-1=/nonexistent/hunter",
            "cannot start `/nonexistent/hunter`",
        ),
        ("hunter-1=no-such-program-here --x", "not found on PATH"),
        ("hunter-1", "expected AGENT=COMMAND"),
    ] {
        let out = run_swarmhunt(
            &[
                "run",
                "scenario2",
                "--agent",
                agent,
                "--out",
                dir.to_str().expect("utf-8"),
            ],
            Duration::from_secs(30),
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--agent {agent}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "--agent {agent}: {err}");
        assert!(err.contains(says), "--agent {agent}: {err}");
        assert!(!dir.exists(), "--agent {agent} made a run folder");
    }
    // The scenario's own key is checked the same way, and named by its file and key.
    let file = tmp.join("s.toml");
    let text = swarmhunt_shared::scenario::load("scenario2")
        .expect("scenario2")
        .to_toml();
    std::fs::write(
        &file,
        format!("{text}\n[agents]\n\"hunter-7\" = \"python3 x.py\"\n"),
    )
    .expect("write");
    let out = run_swarmhunt(
        &[
            "run",
            file.to_str().expect("utf-8"),
            "--out",
            dir.to_str().expect("utf-8"),
        ],
        Duration::from_secs(30),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("agents.hunter-7"), "{err}");
    assert!(!dir.exists());
    // A batch runs in process, where a program of your own has no slot: refused, not flown
    // with the built-in hunter in its place.
    std::fs::write(
        &file,
        format!("{text}\n[agents]\n\"hunter-1\" = \"python3 x.py\"\n"),
    )
    .expect("write");
    let out = run_swarmhunt(
        &[
            "batch",
            file.to_str().expect("utf-8"),
            "--seeds",
            "1",
            "--out",
            dir.to_str().expect("utf-8"),
        ],
        Duration::from_secs(30),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("agents.hunter-1") && err.contains("in process"),
        "{err}"
    );
    assert!(!dir.exists());
}

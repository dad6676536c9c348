//! The multi-process swarm: real processes over real iceoryx2, each test its own run (own
//! prefix and root), a watchdog on every process, and a check that nothing is left behind.

use std::path::Path;
use std::time::{Duration, Instant};

use swarmhunt_shared::ipc::{Probe, RunIpc};
use swarmhunt_shared::messages::{Assignment, Command as Cmd, HunterState, RUN_RUNNING};

use crate::support::{
    RunGuard, TempDir, alive, assert_complete_lines, assert_nothing_left, finish, pids, run_id,
    run_swarmhunt, start, summary, wait_for,
};

const LIMIT: Duration = Duration::from_secs(180);

fn fly(scenario: &str, transport: &str, dir: &Path, extra: &[&str]) -> serde_json::Value {
    let _guard = RunGuard::new(dir);
    let mut args = vec![
        "run",
        scenario,
        "--transport",
        transport,
        "--quiet",
        "--out",
        dir.to_str().expect("utf-8"),
    ];
    args.extend_from_slice(extra);
    let out = run_swarmhunt(&args, LIMIT);
    assert!(
        out.status.success(),
        "swarmhunt {} failed ({:?}):\n{}",
        args.join(" "),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    summary(dir)
}

fn same_file(a: &Path, b: &Path) -> bool {
    std::fs::read(a).expect("a") == std::fs::read(b).expect("b")
}

#[test]
fn ipc_lockstep_is_byte_identical_to_inproc() {
    for scenario in ["scenario2", "fig21", "ring6"] {
        let tmp = TempDir::new(&format!("twin-{scenario}"));
        let ipc = fly(scenario, "ipc", &tmp.join("ipc"), &[]);
        fly(scenario, "inproc", &tmp.join("inproc"), &[]);
        assert_eq!(ipc["transport"], "ipc");
        assert_eq!(ipc["captured"], true, "{scenario}");
        assert!(
            same_file(
                &tmp.join("ipc/trajectory.csv"),
                &tmp.join("inproc/trajectory.csv")
            ),
            "{scenario}: ipc and inproc trajectories differ"
        );
        assert!(
            same_file(
                &tmp.join("ipc/obstacles.csv"),
                &tmp.join("inproc/obstacles.csv")
            ),
            "{scenario}: ipc and inproc obstacles differ"
        );
        assert!(
            same_file(
                &tmp.join("ipc/vertices.csv"),
                &tmp.join("inproc/vertices.csv")
            ),
            "{scenario}: ipc and inproc judged vertices differ"
        );
        assert_eq!(ipc["rejected_messages"], 0, "{scenario}");
        assert_nothing_left(&tmp.join("ipc"));
    }
}

/// The low-latency wait changes when a process looks at its topics, never what it computes:
/// with every wait spinning 50 µs before it sleeps, scenario2 flies byte-identical to in
/// process, and leaves nothing behind.
#[test]
fn the_low_latency_wait_flies_byte_identical_to_inproc() {
    let tmp = TempDir::new("spin");
    let spun = fly("scenario2", "ipc", &tmp.join("spin"), &["--spin-us", "50"]);
    fly("scenario2", "inproc", &tmp.join("inproc"), &[]);
    assert_eq!(spun["captured"], true);
    assert_eq!(spun["rejected_messages"], 0);
    for file in ["trajectory.csv", "obstacles.csv", "vertices.csv"] {
        assert!(
            same_file(&tmp.join("spin").join(file), &tmp.join("inproc").join(file)),
            "{file}: the spinning swarm and in process differ"
        );
    }
    assert_nothing_left(&tmp.join("spin"));
}

#[test]
fn every_agent_is_its_own_process() {
    let tmp = TempDir::new("pids");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let mut child = start(&[
        "run",
        "scenario1",
        "--mode",
        "realtime",
        "--duration",
        "3",
        "-q",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    wait_for(&dir.join("pids.json"), Duration::from_secs(20));
    std::thread::sleep(Duration::from_millis(500));
    let pids = pids(&dir);
    let mut seen = std::collections::BTreeSet::new();
    for (name, pid) in &pids {
        assert!(seen.insert(*pid), "{name} shares pid {pid}");
        assert!(alive(*pid), "{name} (pid {pid}) is not running mid-run");
        if name == "launcher" {
            continue;
        }
        let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).expect("cmdline");
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        let binary = if name.starts_with("hunter-") {
            "swarmhunt-hunter"
        } else {
            &format!("swarmhunt-{name}")
        };
        assert!(cmdline.contains(binary), "{name}: {cmdline}");
        if let Some(id) = name.strip_prefix("hunter-") {
            assert!(cmdline.contains(&format!("--id {id}")), "{name}: {cmdline}");
        }
    }
    assert_eq!(
        pids.len(),
        1 + 2 + 4,
        "launcher, world, coordinator, 4 hunters: {pids:?}"
    );
    let status = finish(&mut child, Duration::from_secs(60));
    assert!(status.success());
    assert_nothing_left(&dir);
}

#[test]
fn realtime_scenario1_captures_and_reports_jitter() {
    let tmp = TempDir::new("realtime");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let s = fly(
        "scenario1",
        "ipc",
        &dir,
        &["--mode", "realtime", "--duration", "20"],
    );
    assert_eq!(s["mode"], "realtime");
    assert_eq!(s["captured"], true, "{s:#}");
    assert_eq!(s["collisions"], 0);
    let jitter = &s["latency_us"]["tick_jitter"];
    assert_eq!(jitter["count"], 200, "{s:#}");
    for k in ["p50", "p99", "max"] {
        let v = jitter[k].as_f64().expect("number");
        assert!(v.is_finite() && v >= 0.0, "{k} = {v}");
    }
    // Real time really took its time: 20 simulated seconds are about 20 wall seconds.
    let rtf = s["real_time_factor"].as_f64().expect("rtf");
    assert!(rtf < 1.2, "real-time factor {rtf}");
    assert_nothing_left(&dir);
}

#[test]
fn two_runs_at_once_do_not_interfere() {
    let tmp = TempDir::new("parallel");
    let a = tmp.join("a");
    let b = tmp.join("b");
    let (_ga, _gb) = (RunGuard::new(&a), RunGuard::new(&b));
    let mut ca = start(&[
        "run",
        "scenario2",
        "-q",
        "--out",
        a.to_str().expect("utf-8"),
    ]);
    let mut cb = start(&["run", "ring6", "-q", "--out", b.to_str().expect("utf-8")]);
    assert!(finish(&mut ca, LIMIT).success());
    assert!(finish(&mut cb, LIMIT).success());
    fly("scenario2", "inproc", &tmp.join("a-twin"), &[]);
    fly("ring6", "inproc", &tmp.join("b-twin"), &[]);
    assert!(same_file(
        &a.join("trajectory.csv"),
        &tmp.join("a-twin/trajectory.csv")
    ));
    assert!(same_file(
        &b.join("trajectory.csv"),
        &tmp.join("b-twin/trajectory.csv")
    ));
    assert_ne!(run_id(&a), run_id(&b));
    assert_nothing_left(&a);
    assert_nothing_left(&b);
}

#[test]
fn sigint_stops_the_run_cleanly() {
    let tmp = TempDir::new("sigint");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let mut child = start(&[
        "run",
        "scenario1",
        "--mode",
        "realtime",
        "-q",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    wait_for(&dir.join("pids.json"), Duration::from_secs(20));
    std::thread::sleep(Duration::from_millis(1500));
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .expect("signal the launcher");
    // A watchdog, not a stopwatch: how soon it stops shows in the record below (it stopped
    // in real time long before the scenario's end), not in this loaded machine's wall time.
    let status = finish(&mut child, Duration::from_secs(30));
    // The exit code says the run did not finish (130, as for any Ctrl-C'd command).
    assert_eq!(status.code(), Some(130), "{status:?}");
    let s = summary(&dir);
    assert_eq!(s["interrupted"], true, "{s:#}");
    assert!(s["sim_time_s"].as_f64().expect("sim time") < 60.0);
    assert_complete_lines(&dir);
    assert_nothing_left(&dir);
}

#[test]
fn a_rogue_publisher_changes_nothing() {
    let tmp = TempDir::new("rogue");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let twin = tmp.join("twin");
    fly("scenario2", "inproc", &twin, &[]);
    let mut child = start(&[
        "run",
        "scenario2",
        "-q",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    // The run id is in the first event, written before the agents start.
    let start_at = Instant::now();
    let id = loop {
        if let Some(id) = run_id(&dir) {
            break id;
        }
        assert!(
            start_at.elapsed() < Duration::from_secs(20),
            "watchdog: no run id"
        );
        std::thread::sleep(Duration::from_millis(2));
    };
    let run = RunIpc::new(&id, 4);
    let probe = loop {
        match Probe::open(&run, "rogue") {
            Ok(p) => break p,
            Err(e) => {
                assert!(
                    start_at.elapsed() < Duration::from_secs(20),
                    "watchdog: cannot open the run: {e}"
                );
                std::thread::sleep(Duration::from_millis(5));
            }
        }
    };
    let mut sent = 0u64;
    let mut last_tick = None;
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            assert!(status.success(), "{status:?}");
            break;
        }
        assert!(start_at.elapsed() < LIMIT, "watchdog: run never ended");
        let Ok(Some(t)) = probe.wait_tick(Duration::from_millis(20)) else {
            continue;
        };
        if last_tick == Some(t.tick) || t.run_state != RUN_RUNNING {
            continue;
        }
        last_tick = Some(t.tick);
        // NaN, a wrong id, and a tick from the past: one of each per tick.
        let k = t.tick;
        let nan = Cmd {
            id: 0,
            tick: k,
            roll: f64::NAN,
            thrust_n: 14.7,
            ..Cmd::default()
        };
        sent += probe.command(0, nan).unwrap_or(0) as u64;
        let wrong = HunterState {
            id: 99,
            tick: k,
            ..HunterState::default()
        };
        sent += probe.state(1, wrong).unwrap_or(0) as u64;
        let stale = Assignment {
            tick: 0,
            n_hunters: 4,
            ..Assignment::default()
        };
        if k > 2 {
            sent += probe.assignment(stale).unwrap_or(0) as u64;
        }
    }
    drop(probe);
    assert!(
        same_file(&dir.join("trajectory.csv"), &twin.join("trajectory.csv")),
        "the rogue changed the trajectory"
    );
    let rejected = summary(&dir)["rejected_messages"]
        .as_u64()
        .expect("rejected");
    assert!(sent > 0, "the rogue reached nobody");
    // Whatever reached a reader before it stopped was dropped and counted; at most the last
    // two ticks' messages (10 deliveries a tick) can be left unread when the readers stop.
    assert!(
        rejected <= sent && rejected + 20 >= sent,
        "sent {sent}, rejected {rejected}"
    );
    assert_nothing_left(&dir);
    // The rogue's own node is gone too; its files went with the run's cleanup or its drop.
    let (files, _) = run.leftovers();
    assert!(files.is_empty(), "{files:?}");
}

/// An agent binary beside the launcher that is not of its build (as `cargo run --release` leaves
/// the ones an earlier `cargo build --workspace` made: it relinks only `swarmhunt`) is not
/// started: the launcher says so and runs its own agent code, and the hunt flies as in process.
#[test]
fn an_agent_binary_of_another_build_is_not_flown() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = TempDir::new("stale-agent");
    let built = crate::support::swarmhunt();
    let built = built.parent().expect("target folder");
    for bin in ["swarmhunt", "swarmhunt-world", "swarmhunt-coordinator"] {
        std::fs::copy(built.join(bin), tmp.join(bin)).expect("copy a binary");
    }
    // Says another build's version; were it started to hunt, it would leave a mark.
    let stale = tmp.join("swarmhunt-hunter");
    std::fs::write(
        &stale,
        "#!/bin/sh\nif [ \"$1\" = --version ]; then echo 'swarmhunt-hunter 0.0.1 (build 0123456789abcdef)'; \
         exit 0; fi\ntouch \"$(dirname \"$0\")/stale-hunter-ran\"\nexit 1\n",
    )
    .expect("write the stale hunter");
    std::fs::set_permissions(&stale, std::fs::Permissions::from_mode(0o755)).expect("chmod");
    let (dir, inproc) = (tmp.join("run"), tmp.join("inproc"));
    let _guard = RunGuard::new(&dir);
    let stderr = std::fs::File::create(tmp.join("stderr")).expect("stderr file");
    let mut child = std::process::Command::new(tmp.join("swarmhunt"))
        .args(["run", "scenario2", "--duration", "20", "--quiet", "--out"])
        .arg(&dir)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(stderr)
        .spawn()
        .expect("start the staged launcher");
    let status = finish(&mut child, LIMIT);
    let said = std::fs::read_to_string(tmp.join("stderr")).expect("stderr");
    assert!(status.success(), "{status:?}:\n{said}");
    assert!(
        !tmp.join("stale-hunter-ran").exists(),
        "the stale hunter was started"
    );
    let warnings: Vec<&str> = said
        .lines()
        .filter(|l| l.contains("is not of this build"))
        .collect();
    assert_eq!(warnings.len(), 1, "said once, for the hunter only:\n{said}");
    assert!(
        warnings[0].contains("swarmhunt-hunter") && warnings[0].contains("swarmhunt agent hunter"),
        "{}",
        warnings[0]
    );
    fly("scenario2", "inproc", &inproc, &["--duration", "20"]);
    assert!(
        same_file(&dir.join("trajectory.csv"), &inproc.join("trajectory.csv")),
        "the launcher's own hunters flew otherwise than in process"
    );
    assert_nothing_left(&dir);
}

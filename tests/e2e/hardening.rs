//! Hardening with real processes and real signals: a pause (SIGSTOP/SIGCONT, as a debugger
//! attach or `strace -p` does) is a pause and not a death, in lockstep and in real time; in
//! real time a hunter silent for longer than `failsafe.silent_ticks` is taken for hung and rejoins.

use std::path::Path;
use std::time::{Duration, Instant};

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use serde_json::Value;

use crate::support::{
    RunGuard, TempDir, assert_complete_lines, assert_nothing_left, events, finish, pids, start,
    summary, wait_for, wait_for_trajectory,
};

const LIMIT: Duration = Duration::from_secs(180);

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

/// Pauses `agent` three times for 0.5 s; returns the events.
fn a_pause_is_not_a_death(mode: &str, agent: &str) -> Vec<Value> {
    let tmp = TempDir::new(&format!("pause-{mode}-{agent}"));
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let mut child = start_long(&dir, mode);
    wait_for(&dir.join("pids.json"), Duration::from_secs(20));
    wait_for_trajectory(&dir, 16 * 1024, Duration::from_secs(60));
    for _ in 0..3 {
        pause(&dir, agent, Duration::from_millis(500));
        std::thread::sleep(Duration::from_millis(300));
    }
    let status = finish(&mut child, LIMIT);
    assert!(status.success(), "{status:?}");
    assert_no_deaths(&dir);
    assert_complete_lines(&dir);
    assert_nothing_left(&dir);
    events(&dir)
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
    let ev = a_pause_is_not_a_death("realtime", "coordinator");
    // Silent for more than `failsafe.silent_ticks` periods: noticed, not lost.
    let hangs = ev
        .iter()
        .filter(|e| e["event"] == "hang" && e["agent"] == "coordinator")
        .count();
    assert!(hangs >= 1, "the paused coordinator was never noticed");
}

#[test]
fn a_paused_world_in_real_time_is_a_pause_not_a_death() {
    a_pause_is_not_a_death("realtime", "world");
}

/// Lockstep: a hunter stopped for seconds costs at most `failsafe.silent_ticks` deadlines; then
/// it is lost as silent (failsafe, re-formation) and the run goes on without waiting for it,
/// and it rejoins when it goes on.
#[test]
fn a_hunter_stopped_in_lockstep_costs_a_few_deadlines_then_rejoins() {
    let ev = stop_in_lockstep("hunter-1");
    let lost = ev
        .iter()
        .position(|e| e["event"] == "lost" && e["agent"] == "hunter-1" && e["via"] == "silent")
        .expect("hunter-1 lost as silent");
    assert!(
        ev[lost..]
            .iter()
            .any(|e| e["event"] == "rejoin" && e["agent"] == "hunter-1"),
        "hunter-1 never rejoined"
    );
}

/// The same for the coordinator: lost as silent, the hunters keep their last assignment, and
/// the run goes on.
#[test]
fn a_coordinator_stopped_in_lockstep_costs_a_few_deadlines() {
    let ev = stop_in_lockstep("coordinator");
    assert!(
        ev.iter()
            .any(|e| e["event"] == "lost" && e["agent"] == "coordinator" && e["via"] == "silent"),
        "the coordinator was not lost as silent"
    );
}

/// Stops `agent` for 2 s in a long lockstep run of scenario1 with 300 ms deadlines (standing
/// obstacles only: the run goes on without a stopped hunter, whose drone lands meanwhile, and a
/// walking obstacle could hit it there, which is final); checks that it cost at most
/// `failsafe.silent_ticks` (3) deadlines and killed no one; returns the events.
fn stop_in_lockstep(agent: &str) -> Vec<Value> {
    let tmp = TempDir::new(&format!("stopped-{agent}-lockstep"));
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let mut child = start(&[
        "run",
        "scenario1",
        "--duration",
        "600",
        "--deadline-ms",
        "300",
        "-q",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    wait_for(&dir.join("pids.json"), Duration::from_secs(20));
    // Paused once the run ticks: a pause during the start barrier only delays the start.
    wait_for_trajectory(&dir, 16 * 1024, Duration::from_secs(60));
    pause(&dir, agent, Duration::from_secs(2));
    let status = finish(&mut child, LIMIT);
    assert!(status.success(), "{status:?}");
    let ev = events(&dir);
    let misses: Vec<&Value> = ev
        .iter()
        .filter(|e| e["event"] == "deadline_miss")
        .collect();
    assert!(
        !misses.is_empty() && misses.len() <= 3,
        "{} deadline misses: {misses:?}",
        misses.len()
    );
    assert!(
        !ev.iter()
            .any(|e| e["event"] == "exit" || e["event"] == "respawn"),
        "a pause killed someone"
    );
    assert_complete_lines(&dir);
    assert_nothing_left(&dir);
    ev
}

/// No file of a run — shared memory, sockets, the runtime folder — is open to other users.
#[test]
fn no_file_of_a_run_is_open_to_others() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = TempDir::new("permissions");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let mut child = start_long(&dir, "realtime");
    wait_for(&dir.join("pids.json"), Duration::from_secs(20));
    std::thread::sleep(Duration::from_millis(1500));
    let id = crate::support::run_id(&dir).expect("run id");
    let run = swarmhunt_shared::ipc::RunIpc::new(&id, 4);
    let shared_memory: Vec<std::path::PathBuf> = run
        .leftovers()
        .0
        .iter()
        .map(|n| Path::new("/dev/shm").join(n))
        .collect();
    let mut paths = shared_memory.clone();
    let mut stack = vec![swarmhunt_shared::ipc::runtime_dir()];
    while let Some(p) = stack.pop() {
        if p.is_dir() && (p == swarmhunt_shared::ipc::runtime_dir() || p.starts_with(run.root())) {
            stack.extend(
                std::fs::read_dir(&p)
                    .expect("read")
                    .flatten()
                    .map(|e| e.path()),
            );
        }
        paths.push(p);
    }
    assert!(paths.len() > 10, "{paths:?}");
    let reached = reachable_by_nobody(&paths);
    let open: Vec<String> = paths
        .iter()
        .filter_map(|p| {
            let mode = std::fs::symlink_metadata(p).ok()?.permissions().mode();
            // Shared memory is the run's own: not even readable by others. The runtime
            // folder (which may be in /dev/shm too) is closed (0700), so what is inside may
            // keep iceoryx2's group-readable modes but nothing writable by others.
            (mode & 0o077 != 0 && shared_memory.contains(p) || mode & 0o022 != 0)
                .then(|| format!("{} {:o}", p.display(), mode & 0o7777))
        })
        .collect();
    let _ = finish(&mut child, LIMIT);
    assert!(open.is_empty(), "open to others: {open:?}");
    assert!(reached.is_empty(), "another user can open: {reached:?}");
}

/// The paths that user `nobody` can read or write, or, for a folder, create files in, as it
/// tries for itself (`setpriv` to uid 65534). Empty, with a note, when the tests do not run as
/// root and so cannot become another user.
fn reachable_by_nobody(paths: &[std::path::PathBuf]) -> Vec<String> {
    use std::os::unix::fs::MetadataExt;
    // /proc/self belongs to this process's effective user.
    if std::fs::metadata("/proc/self").map_or(true, |m| m.uid() != 0) {
        eprintln!("not root: another user's access is not tried");
        return Vec::new();
    }
    let script = r#"for f in "$@"; do
        if [ -r "$f" ] || [ -w "$f" ]; then echo "$f"; fi
        if [ -d "$f" ] && touch "$f/intruder" 2>/dev/null; then echo "$f (created a file)"; fi
    done"#;
    let out = std::process::Command::new("setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"])
        .args(["sh", "-c", script, "sh"])
        .args(paths)
        .output()
        .expect("setpriv");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect()
}

/// A coordinator that dies again and again just after it starts (here the test kills every new
/// one at once) is restarted later each time, and after 8 such deaths the run fails with one
/// line: it is not restarted as fast as the launcher watches, forever.
#[test]
fn a_restart_loop_backs_off_then_fails_the_run() {
    let tmp = TempDir::new("restart-loop");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let mut child = start(&[
        "run",
        "scenario2",
        "--mode",
        "realtime",
        "--duration",
        "60",
        "-q",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    wait_for(&dir.join("pids.json"), Duration::from_secs(20));
    let started = Instant::now();
    let mut killed = Vec::new();
    // Each new coordinator is killed 0.3 s after it appears: well within the 2 s that make a
    // quick death, and after it has opened the run's services. Killed at once, it could die
    // while creating one of them, which iceoryx2 then keeps "in creation" for good: every later
    // open fails (`HangsInCreation`). That is a gap of its own, not what this test is about.
    let mut appeared: Option<(u32, Instant)> = None;
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        assert!(started.elapsed() < LIMIT, "watchdog: the run never gave up");
        let coordinator = pids(&dir).into_iter().find(|(n, _)| n == "coordinator");
        if let Some((_, pid)) = coordinator
            && !killed.contains(&pid)
        {
            match appeared {
                Some((seen, at)) if seen == pid && at.elapsed() >= Duration::from_millis(300) => {
                    let _ = kill(Pid::from_raw(pid as i32), Signal::SIGKILL);
                    killed.push(pid);
                }
                Some((seen, _)) if seen == pid => {}
                _ => appeared = Some((pid, Instant::now())),
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().expect("stderr"), &mut stderr)
        .expect("stderr");
    assert_eq!(status.code(), Some(1), "{status:?}\n{stderr}");
    assert!(
        stderr.contains("coordinator died 8 times in a row within 2 s of starting"),
        "{stderr}"
    );
    let ev = events(&dir);
    let walls = |kind: &str| -> Vec<f64> {
        ev.iter()
            .filter(|e| e["event"] == kind && e["agent"] == "coordinator")
            .map(|e| e["wall_s"].as_f64().expect("wall_s"))
            .collect()
    };
    let (exits, respawns) = (walls("exit"), walls("respawn"));
    assert_eq!((exits.len(), respawns.len()), (8, 7), "{ev:#?}");
    // Each restart waits twice as long as the one before, 0.1 s after the first death up to 5 s.
    let waits: Vec<f64> = respawns.iter().zip(&exits).map(|(r, e)| r - e).collect();
    for (k, w) in waits.iter().enumerate() {
        let planned = (0.1 * f64::from(1u32 << k)).min(5.0);
        assert!(
            *w >= planned - 0.02,
            "restart {k} after {w:.2} s: {waits:?}"
        );
    }
    assert_nothing_left(&dir);
}

/// A world that stops for good ends the run with exit 1 and a clear line, in bounded time.
#[test]
fn a_stopped_world_ends_the_run() {
    let tmp = TempDir::new("stopped-world");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let mut child = start_long(&dir, "lockstep");
    wait_for(&dir.join("pids.json"), Duration::from_secs(20));
    // Stopped once it ticks: before its first tick the world is given 60 s (the hello wait).
    wait_for_trajectory(&dir, 16 * 1024, Duration::from_secs(60));
    let world = pid_of(&dir, "world");
    kill(world, Signal::SIGSTOP).expect("SIGSTOP");
    let stopped = Instant::now();
    let status = finish(&mut child, LIMIT);
    let _ = kill(world, Signal::SIGCONT);
    assert_eq!(status.code(), Some(1), "{status:?}");
    assert!(
        stopped.elapsed() < Duration::from_secs(30),
        "took {:?}",
        stopped.elapsed()
    );
    let ev = events(&dir);
    assert!(
        ev.iter()
            .any(|e| e["event"] == "hang" && e["agent"] == "world"),
        "no hang event for the world"
    );
    assert_complete_lines(&dir);
    assert_nothing_left(&dir);
}

/// SIGTERM to the launcher at any moment: summary.json still agrees with events.jsonl on the
/// capture, says the run was interrupted, and the exit code says it did not finish.
#[test]
fn after_a_sigterm_the_summary_agrees_with_the_events() {
    let tmp = TempDir::new("sigterm");
    // Moments spread over the run's life, from start-up to the end (fixed, not random, so a
    // failure replays).
    for (i, after_ms) in (0..20).map(|i| (i, 100 + i * 97)) {
        let dir = tmp.join(&format!("run-{i}"));
        let _guard = RunGuard::new(&dir);
        let mut child = start_long(&dir, "lockstep");
        wait_for(&dir.join("pids.json"), Duration::from_secs(20));
        std::thread::sleep(Duration::from_millis(after_ms));
        kill(Pid::from_raw(child.id() as i32), Signal::SIGTERM).expect("SIGTERM");
        let status = finish(&mut child, LIMIT);
        let s = summary(&dir);
        let captured_in_events = events(&dir).iter().any(|e| e["event"] == "capture");
        assert_eq!(
            s["captured"].as_bool(),
            Some(captured_in_events),
            "run {i} (SIGTERM after {after_ms} ms): summary says captured={}, events say {captured_in_events}",
            s["captured"]
        );
        if s["interrupted"] == true {
            assert_ne!(status.code(), Some(0), "run {i}: interrupted but exit 0");
        }
        if captured_in_events {
            assert!(
                s["capture_time_s"].as_f64().is_some_and(|t| t > 0.0),
                "run {i}: {s}"
            );
            assert!(
                s["min_separation_m"].as_f64().is_some_and(|m| m > 0.0),
                "run {i}: {s}"
            );
        }
        assert_complete_lines(&dir);
        assert_nothing_left(&dir);
    }
}

/// `kill -9` of the launcher: its agents do not outlive it, and the next run removes what the
/// first left in shared memory and the runtime root.
#[test]
fn a_killed_launcher_leaves_nothing_after_the_next_run() {
    let tmp = TempDir::new("kill-launcher");
    let first = tmp.join("first");
    let _guard = RunGuard::new(&first);
    let mut child = start_long(&first, "lockstep");
    wait_for(&first.join("pids.json"), Duration::from_secs(20));
    std::thread::sleep(Duration::from_millis(300));
    kill(Pid::from_raw(child.id() as i32), Signal::SIGKILL).expect("kill -9");
    let _ = child.wait();
    let agents: Vec<(String, u32)> = pids(&first)
        .into_iter()
        .filter(|(n, _)| n != "launcher")
        .collect();
    let gone = Instant::now();
    while agents.iter().any(|&(_, p)| crate::support::alive(p)) {
        assert!(
            gone.elapsed() < Duration::from_secs(10),
            "agents outlived the launcher: {agents:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let second = tmp.join("second");
    let _guard2 = RunGuard::new(&second);
    let out = crate::support::run_swarmhunt(
        &[
            "run",
            "scenario2",
            "--duration",
            "5",
            "-q",
            "--out",
            second.to_str().expect("utf-8"),
        ],
        LIMIT,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_nothing_left(&first);
    assert_nothing_left(&second);
}

/// A run folder is one run: a reused `--out` is refused (exit 2, nothing touched) unless
/// `--force`, which starts it afresh.
#[test]
fn a_reused_out_is_refused_unless_forced() {
    let tmp = TempDir::new("reuse-out");
    let dir = tmp.join("run");
    let out_arg = dir.to_str().expect("utf-8").to_string();
    let args = [
        "run",
        "scenario2",
        "--transport",
        "inproc",
        "--duration",
        "3",
        "-q",
        "--out",
        &out_arg,
    ];
    let kinds = |dir: &Path| -> Vec<String> {
        events(dir)
            .iter()
            .map(|e| e["event"].as_str().unwrap_or("").to_string())
            .collect()
    };
    let first = crate::support::run_swarmhunt(&args, LIMIT);
    assert!(first.status.success());
    let before = std::fs::read(dir.join("events.jsonl")).expect("events");
    let first_kinds = kinds(&dir);
    let again = crate::support::run_swarmhunt(&args, LIMIT);
    assert_eq!(again.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(stderr.contains("--force"), "{stderr}");
    assert_eq!(
        std::fs::read(dir.join("events.jsonl")).expect("events"),
        before
    );
    let mut forced = args.to_vec();
    forced.push("--force");
    let third = crate::support::run_swarmhunt(&forced, LIMIT);
    assert!(third.status.success());
    assert_eq!(
        kinds(&dir),
        first_kinds,
        "forced: a fresh run, not appended"
    );
}

/// A planned coordinator kill in lockstep is part of the scenario: every run is the same.
#[test]
fn planned_coordinator_kills_are_deterministic() {
    let tmp = TempDir::new("coordinator-det");
    let mut first: Option<(Vec<u8>, Vec<String>)> = None;
    for i in 0..8 {
        let dir = tmp.join(&format!("run-{i}"));
        let _guard = RunGuard::new(&dir);
        let out = crate::support::run_swarmhunt(
            &[
                "run",
                "ring6",
                "--kill",
                "coordinator@5",
                "--duration",
                "20",
                "-q",
                "--out",
                dir.to_str().expect("utf-8"),
            ],
            LIMIT,
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let traj = std::fs::read(dir.join("trajectory.csv")).expect("trajectory");
        // What happened, and when in simulated time: the same in every run, wall times aside.
        let mut story: Vec<String> = events(&dir)
            .iter()
            .filter(|e| e["event"] != "end")
            .map(|e| {
                let text = |k: &str| e[k].as_str().unwrap_or("-").to_string();
                format!("{} {} {}", e["t"], text("event"), text("agent"))
            })
            .collect();
        for kind in ["kill", "lost", "respawn"] {
            assert!(
                story.contains(&format!("5.0 {kind} coordinator")),
                "no {kind} of the coordinator at 5 s: {story:#?}"
            );
        }
        assert!(story.iter().any(|l| l.contains(" resume ")), "{story:#?}");
        // Two processes write events.jsonl: lines of one moment may come in either order.
        story.sort();
        match &first {
            None => first = Some((traj, story)),
            Some((t, s)) => {
                assert!(t == &traj, "run {i}: the trajectory differs from run 0");
                assert_eq!(s, &story, "run {i}: the events differ from run 0");
            }
        }
        assert_nothing_left(&dir);
    }
}

/// A full disk (here a file-size limit, which fails a write the same way: short, then an
/// error) ends the run with exit 1 and one line, and leaves whole lines and no `.tmp` behind.
#[test]
fn a_full_disk_leaves_whole_lines_and_no_tmp_file() {
    let tmp = TempDir::new("full-disk");
    let dir = tmp.join("run");
    // bash's `ulimit -f` counts KiB; SIGXFSZ ignored, an oversized write fails with EFBIG.
    let script = format!(
        "trap '' XFSZ; ulimit -f 100; exec '{}' run scenario2 --transport inproc -q --out '{}'",
        crate::support::swarmhunt().display(),
        dir.display()
    );
    let out = std::process::Command::new("bash")
        .args(["-c", &script])
        .output()
        .expect("bash");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("trajectory.csv"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    let len = std::fs::metadata(dir.join("trajectory.csv"))
        .expect("trajectory")
        .len();
    assert!(len > 50 * 1024 && len <= 100 * 1024, "{len} bytes");
    assert_complete_lines(&dir);
    let strays: Vec<_> = std::fs::read_dir(&dir)
        .expect("run folder")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(strays.is_empty(), "{strays:?}");
}

//! What the end-to-end tests share: where the binaries are, a temporary folder per test, and a
//! watchdog so a wedged process fails the test instead of hanging CI.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The `swarmhunt` binary of this build (beside the test binary's `deps/` folder).
pub fn swarmhunt() -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target profile folder");
    let bin = dir.join("swarmhunt");
    assert!(
        bin.exists(),
        "{} is missing: build the binaries first (`cargo build --workspace --all-targets`), as README's test command does",
        bin.display()
    );
    bin
}

/// A fresh folder under the system temp dir, removed when dropped.
#[derive(Debug)]
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        static COUNTER: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("swarmhunt-test-{}-{tag}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        Self(dir)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    pub fn join(&self, p: &str) -> PathBuf {
        self.0.join(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Fails the test, with swarmhunt's stderr, unless `out` is a success.
pub fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "swarmhunt failed ({:?}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `swarmhunt ARGS FLAGS --out DIR` under the watchdog `limit`: its output, and its summary
/// (`null` when it wrote none).
pub fn run_with_summary(
    args: &[&str],
    flags: &[&str],
    dir: &Path,
    limit: Duration,
) -> (Output, serde_json::Value) {
    let mut all = args.to_vec();
    all.extend_from_slice(flags);
    all.extend_from_slice(&["--out", dir.to_str().expect("utf-8")]);
    let out = run_swarmhunt(&all, limit);
    let s = if dir.join("summary.json").exists() {
        summary(dir)
    } else {
        serde_json::Value::Null
    };
    (out, s)
}

/// Runs `swarmhunt ARGS`, killing it if it outlives `limit` (then the test fails).
pub fn run_swarmhunt(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(swarmhunt())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn swarmhunt");
    let start = Instant::now();
    loop {
        match child.try_wait().expect("wait") {
            Some(_) => break,
            None if start.elapsed() > limit => {
                let _ = child.kill();
                let out = child.wait_with_output().expect("collect output");
                panic!(
                    "watchdog: `swarmhunt {}` still running after {limit:?}; stderr:\n{}",
                    args.join(" "),
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            None => std::thread::sleep(Duration::from_millis(20)),
        }
    }
    child.wait_with_output().expect("collect output")
}

/// Runs `swarmhunt ARGS` under the watchdog and fails the test, with its stderr, unless it
/// succeeds; returns what it printed.
pub fn run_ok(args: &[&str], limit: Duration) -> Output {
    let out = run_swarmhunt(args, limit);
    assert!(
        out.status.success(),
        "swarmhunt {} failed ({:?}):\n{}",
        args.join(" "),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The parsed summary.json of a run folder.
pub fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary.json is JSON")
}

/// events.jsonl of a run folder, one JSON value per line.
pub fn events(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("events.jsonl"))
        .expect("events.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("an event per line"))
        .collect()
}

/// The first event of kind `event` about `agent`.
pub fn first_event<'a>(
    events: &'a [serde_json::Value],
    event: &str,
    agent: &str,
) -> Option<&'a serde_json::Value> {
    events
        .iter()
        .find(|e| e["event"] == event && e["agent"] == agent)
}

/// The run id a multi-process run recorded in its first event.
pub fn run_id(dir: &Path) -> Option<swarmhunt_shared::RunId> {
    let text = std::fs::read_to_string(dir.join("events.jsonl")).ok()?;
    text.lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .find(|v| v["event"] == "start")
        .and_then(|v| v["run_id"].as_str()?.parse().ok())
}

/// The agents' pids from pids.json.
pub fn pids(dir: &Path) -> Vec<(String, u32)> {
    let text = std::fs::read_to_string(dir.join("pids.json")).expect("pids.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("pids.json is JSON");
    v.as_object()
        .expect("an object")
        .iter()
        .map(|(k, p)| (k.clone(), p.as_u64().expect("a pid") as u32))
        .collect()
}

/// Is `pid` a live (not zombie) process?
pub fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => !stat
            .rsplit(')')
            .next()
            .unwrap_or("")
            .trim_start()
            .starts_with('Z'),
        Err(_) => false,
    }
}

/// After a run: none of its processes lives and none of its iceoryx2 files is left.
pub fn assert_nothing_left(dir: &Path) {
    for (name, pid) in pids(dir) {
        if name != "launcher" {
            assert!(!alive(pid), "{name} (pid {pid}) is still running");
        }
    }
    let id = run_id(dir).expect("run id in events.jsonl");
    let run = swarmhunt_shared::ipc::RunIpc::new(&id, 1);
    let (files, root) = run.leftovers();
    assert!(files.is_empty(), "shared-memory files left: {files:?}");
    assert!(!root, "root folder {} left", run.root().display());
}

/// Every line of trajectory.csv is complete (16 fields, newline-terminated).
pub fn assert_complete_lines(dir: &Path) {
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory.csv");
    assert!(
        text.is_empty() || text.ends_with('\n'),
        "trajectory.csv ends mid-line"
    );
    for (i, line) in text.lines().enumerate() {
        assert_eq!(
            line.split(',').count(),
            16,
            "line {} is incomplete: {line:?}",
            i + 1
        );
    }
}

/// Cleans up after a multi-process run whatever the test's outcome: on drop it kills every
/// agent of the run that still lives and removes the run's iceoryx2 files. On a passing test
/// there is nothing left to do; on a failing one (a watchdog fired) nothing leaks.
#[derive(Debug)]
pub struct RunGuard(PathBuf);

impl RunGuard {
    pub fn new(dir: &Path) -> Self {
        Self(dir.to_path_buf())
    }
}

impl Drop for RunGuard {
    fn drop(&mut self) {
        if self.0.join("pids.json").exists() {
            for (name, pid) in pids(&self.0) {
                if name != "launcher" && alive(pid) {
                    let _ = nix::sys::signal::kill(
                        nix::unistd::Pid::from_raw(pid as i32),
                        nix::sys::signal::Signal::SIGKILL,
                    );
                }
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        if let Some(id) = run_id(&self.0) {
            let _ = swarmhunt_shared::ipc::RunIpc::new(&id, 1).remove_all();
        }
    }
}

/// Starts `swarmhunt run ARGS` in the background.
pub fn start(args: &[&str]) -> std::process::Child {
    Command::new(swarmhunt())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn swarmhunt")
}

/// Waits until the trajectory holds `bytes` (the world writes it as it goes, in buffered
/// chunks), failing after `limit`.
pub fn wait_for_trajectory(dir: &Path, bytes: u64, limit: Duration) {
    let start = Instant::now();
    let path = dir.join("trajectory.csv");
    while std::fs::metadata(&path).map_or(0, |m| m.len()) < bytes {
        assert!(start.elapsed() < limit, "watchdog: the run never got going");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Waits for `path` to exist (the watchdog fails the test after `limit`).
pub fn wait_for(path: &Path, limit: Duration) {
    let start = Instant::now();
    while !path.exists() {
        assert!(
            start.elapsed() < limit,
            "watchdog: {} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Waits for the child with a watchdog; kills it and fails if it outlives `limit`.
pub fn finish(child: &mut std::process::Child, limit: Duration) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().expect("wait") {
            return s;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("watchdog: swarmhunt still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The last assignment event: (live hunter names, their offsets).
pub fn last_assignment(events: &[serde_json::Value]) -> (Vec<String>, Vec<[f64; 3]>) {
    let a = events
        .iter()
        .rev()
        .find(|e| e["event"] == "assignment")
        .expect("an assignment");
    let live = a["live"]
        .as_array()
        .expect("live")
        .iter()
        .map(|v| v.as_str().expect("name").to_string())
        .collect();
    let offsets = a["offsets"]
        .as_array()
        .expect("offsets")
        .iter()
        .map(|o| {
            let o = o.as_array().expect("offset");
            [0, 1, 2].map(|k| o[k].as_f64().expect("number"))
        })
        .collect();
    (live, offsets)
}

//! replay.html (issue 12): written from real run folders, opened in headless Chromium, whose
//! self-test mode (`replay.html#selftest`) steps the timeline and reports from the page whether
//! WebGL rendered, the agents and the moving obstacles moved, and no script error occurred.
//! Without Chromium the browser half of each test is skipped, and said (crate::needs).

use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::support::{RunGuard, TempDir, assert_nothing_left, run_ok, run_swarmhunt, swarmhunt};

const RUN_LIMIT: Duration = Duration::from_secs(240);
const BROWSER_LIMIT: Duration = Duration::from_secs(180);

/// Chromium, if it is here (the browser half of a test is skipped, and said, if not).
fn chromium() -> Option<PathBuf> {
    crate::needs::have(crate::needs::Tool::Chromium)
        .then(crate::needs::chromium)
        .flatten()
}

/// The processes of process group `pgid` still alive (Chromium forks a zygote, a GPU and a
/// renderer process; all stay in the group of the one the test started).
fn group_members(pgid: u32) -> Vec<u32> {
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    dir.filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .filter(|pid| {
            std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
                // After "(comm)": state ppid pgrp ...
                let rest: Vec<&str> = stat
                    .rsplit(')')
                    .next()
                    .unwrap_or("")
                    .split_whitespace()
                    .collect();
                rest.first() != Some(&"Z") && rest.get(2).and_then(|g| g.parse().ok()) == Some(pgid)
            })
        })
        .collect()
}

/// Runs headless Chromium on `page` (a file URL with fragment) with `extra` flags, in its own
/// process group and profile folder, under a watchdog; afterwards no process of it is left.
fn run_chromium(browser: &Path, profile: &Path, page: &str, extra: &[&str]) -> Output {
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-extensions",
            "--disable-background-networking",
            "--window-size=1280,800",
            "--virtual-time-budget=30000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(page)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .expect("spawn chromium");
    let pgid = child.id();
    let kill_group = || {
        let _ = nix::sys::signal::killpg(
            nix::unistd::Pid::from_raw(pgid as i32),
            nix::sys::signal::Signal::SIGKILL,
        );
    };
    // Read the pipes while waiting: a full pipe would wedge the browser.
    let mut stdout = child.stdout.take().expect("stdout");
    let mut stderr = child.stderr.take().expect("stderr");
    let out_reader = std::thread::spawn(move || {
        let mut b = Vec::new();
        let _ = std::io::Read::read_to_end(&mut stdout, &mut b);
        b
    });
    let err_reader = std::thread::spawn(move || {
        let mut b = Vec::new();
        let _ = std::io::Read::read_to_end(&mut stderr, &mut b);
        b
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if start.elapsed() > BROWSER_LIMIT {
            kill_group();
            let _ = child.wait();
            panic!("watchdog: chromium still running after {BROWSER_LIMIT:?} on {page}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    // Its helpers end with it; give them a moment, then make sure.
    let deadline = Instant::now() + Duration::from_secs(5);
    while !group_members(pgid).is_empty() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    let left = group_members(pgid);
    kill_group();
    let output = Output {
        status,
        stdout: out_reader.join().unwrap_or_default(),
        stderr: err_reader.join().unwrap_or_default(),
    };
    assert!(
        left.is_empty(),
        "chromium left processes {left:?} (killed now); stderr:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

/// Writes the replay of `run`, opens it in self-test mode and returns the page's verdict;
/// also saves a screenshot as `target/test-artifacts/<shot>`.
fn open_replay(browser: &Path, run: &Path, shot: &str) -> Value {
    let out = run_swarmhunt(&["replay", run.to_str().expect("utf-8")], RUN_LIMIT);
    assert!(
        out.status.success(),
        "swarmhunt replay failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let html = run.join("replay.html");
    let page = format!("file://{}#selftest", html.display());
    let profile = TempDir::new("chromium-profile");
    let dom = run_chromium(browser, profile.path(), &page, &["--dump-dom"]);
    let dom = String::from_utf8_lossy(&dom.stdout);
    let verdict = dom
        .split("<pre id=\"selftest\">")
        .nth(1)
        .and_then(|rest| rest.split("</pre>").next())
        .filter(|v| !v.is_empty())
        .unwrap_or_else(|| {
            panic!(
                "no self-test verdict in the page; DOM starts:\n{:.2000}",
                dom
            )
        });
    let verdict: Value = serde_json::from_str(
        &verdict
            .replace("&amp;", "&")
            .replace("&lt;", "<")
            .replace("&gt;", ">"),
    )
    .unwrap_or_else(|e| panic!("verdict is not JSON ({e}): {verdict}"));

    // The screenshot goes where a CI reader finds it: target/test-artifacts/.
    let artifacts = swarmhunt()
        .parent()
        .and_then(Path::parent)
        .expect("target folder")
        .join("test-artifacts");
    std::fs::create_dir_all(&artifacts).expect("create target/test-artifacts");
    let png = artifacts.join(shot);
    let _ = std::fs::remove_file(&png);
    let profile = TempDir::new("chromium-profile");
    run_chromium(
        browser,
        profile.path(),
        &page,
        &[&format!("--screenshot={}", png.display())],
    );
    let bytes = std::fs::read(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
    assert!(
        bytes.starts_with(b"\x89PNG"),
        "{} is not a PNG",
        png.display()
    );
    println!("replay screenshot: {}", png.display());
    println!("replay verdict: {verdict}");
    verdict
}

fn assert_clean_render(v: &Value) {
    assert_eq!(
        v["errors"],
        serde_json::json!([]),
        "script errors in the page: {v}"
    );
    assert!(v["webgl"].is_string(), "no WebGL context: {v}");
    assert!(
        v["distinct_colours"].as_u64().unwrap_or(0) > 8,
        "the canvas is (nearly) one colour, WebGL did not draw: {v}"
    );
    assert!(v["frames"].as_u64().unwrap_or(0) > 100, "{v}");
    assert!(
        v["hover"]
            .as_str()
            .unwrap_or("")
            .starts_with("hunter-0 (hunter)"),
        "pointing at hunter-0 does not name it: {v}"
    );
}

#[test]
fn replay_of_scenario2_plays_in_headless_chromium() {
    let browser = chromium();
    let dir = TempDir::new("replay-s2");
    let run = dir.join("run");
    let run_s = run.to_str().expect("utf-8");
    run_ok(
        &[
            "run",
            "scenario2",
            "--transport",
            "inproc",
            "--duration",
            "30",
            "--quiet",
            "--out",
            run_s,
        ],
        RUN_LIMIT,
    );
    assert!(
        run.join("obstacles.csv").exists(),
        "the run folder has no obstacles.csv: the moving obstacles cannot be replayed"
    );
    let Some(browser) = browser else {
        run_ok(&["replay", run_s], RUN_LIMIT);
        return;
    };
    let v = open_replay(&browser, &run, "replay.png");
    assert_clean_render(&v);
    assert_eq!(v["hunters"], 4, "{v}");
    assert_eq!(v["obstacles"], 6, "{v}");
    assert_eq!(v["obstacles_per_tick"], true, "{v}");
    assert!(
        v["agents_moved_m"].as_f64().unwrap_or(0.0) > 2.0,
        "the agents did not move: {v}"
    );
    // Six cylinders at 0.3 m/s for 30 s.
    assert!(
        v["obstacles_moved_m"].as_f64().unwrap_or(0.0) > 2.0,
        "the obstacles did not move: {v}"
    );
    assert!(v["epochs"].as_u64().unwrap_or(0) >= 1, "no formation: {v}");
}

#[test]
fn replay_of_a_run_with_a_kill_marks_its_events() {
    let browser = chromium();
    let dir = TempDir::new("replay-kill");
    let run = dir.join("run");
    let run_s = run.to_str().expect("utf-8");
    let _guard = RunGuard::new(&run);
    run_ok(
        &[
            "run",
            "scenario2",
            "--duration",
            "10",
            "--kill",
            "hunter-1@2",
            "--quiet",
            "--out",
            run_s,
        ],
        RUN_LIMIT,
    );
    assert_nothing_left(&run);
    let Some(browser) = browser else {
        run_ok(&["replay", run_s], RUN_LIMIT);
        return;
    };
    let v = open_replay(&browser, &run, "replay-kill.png");
    assert_clean_render(&v);
    let kinds = &v["mark_kinds"];
    assert!(
        kinds["kill"].as_u64().unwrap_or(0) >= 1,
        "no kill on the timeline: {v}"
    );
    assert!(
        kinds["lost"].as_u64().unwrap_or(0) >= 1,
        "no loss on the timeline: {v}"
    );
    // The first formation and the one without hunter-1.
    assert!(
        v["epochs"].as_u64().unwrap_or(0) >= 2,
        "no re-formation: {v}"
    );
}

#[test]
fn replay_refuses_what_is_not_a_run_folder_and_takes_a_cut_off_trajectory() {
    let dir = TempDir::new("replay-bad");
    let out = run_swarmhunt(
        &["replay", dir.join("missing").to_str().expect("utf-8")],
        RUN_LIMIT,
    );
    assert_eq!(out.status.code(), Some(2));
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).expect("mkdir");
    let out = run_swarmhunt(&["replay", empty.to_str().expect("utf-8")], RUN_LIMIT);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(
        err.contains("scenario.toml") && err.contains("missing"),
        "{err}"
    );

    let run = dir.join("run");
    let run_s = run.to_str().expect("utf-8");
    run_ok(
        &[
            "run",
            "scenario1",
            "--transport",
            "inproc",
            "--duration",
            "3",
            "--quiet",
            "--out",
            run_s,
        ],
        RUN_LIMIT,
    );
    // A killed world leaves a cut-off last line.
    let trajectory = run.join("trajectory.csv");
    let text = std::fs::read_to_string(&trajectory).expect("trajectory.csv");
    std::fs::write(&trajectory, &text[..text.len() - 20]).expect("cut");
    run_ok(&["replay", run_s], RUN_LIMIT);
    assert!(run.join("replay.html").exists());

    std::fs::remove_file(&trajectory).expect("rm");
    let out = run_swarmhunt(&["replay", run_s], RUN_LIMIT);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("trajectory.csv: missing"), "{err}");
}

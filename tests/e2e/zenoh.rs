//! `--transport zenoh`: the same swarm, every agent a Zenoh client of the launcher's router on
//! the loopback. Lockstep flies the same bytes as in process and as iceoryx2, a killed agent is
//! found dead through its liveliness token and brought back as over iceoryx2, real time keeps
//! time, and what a stranger on the router sends is refused and counted.

use std::path::Path;
use std::time::{Duration, Instant};

use swarmhunt_shared::ipc::{Channel, names, push_frame};
use swarmhunt_shared::messages::{Command as Cmd, HunterState};
use zenoh::Wait;
use zerocopy::IntoBytes;

use crate::support::{
    RunGuard, TempDir, assert_nothing_left, events, first_event, last_assignment, ok, pids, run_id,
    run_with_summary, start,
};

const LIMIT: Duration = Duration::from_secs(180);

fn fly(args: &[&str], transport: &str, dir: &Path) -> (std::process::Output, serde_json::Value) {
    let _guard = RunGuard::new(dir);
    let (out, s) = run_with_summary(args, &["--transport", transport, "--quiet"], dir, LIMIT);
    ok(&out);
    (out, s)
}

fn same_file(a: &Path, b: &Path) -> bool {
    std::fs::read(a).expect("a") == std::fs::read(b).expect("b")
}

#[test]
fn zenoh_lockstep_is_byte_identical_to_inproc() {
    for scenario in ["scenario2", "fig21", "ring6"] {
        let tmp = TempDir::new(&format!("zenoh-twin-{scenario}"));
        let (_, z) = fly(&["run", scenario], "zenoh", &tmp.join("zenoh"));
        fly(&["run", scenario], "inproc", &tmp.join("inproc"));
        assert_eq!(z["transport"], "zenoh", "{scenario}");
        assert_eq!(z["captured"], true, "{scenario}");
        assert_eq!(z["rejected_messages"], 0, "{scenario}");
        for file in ["trajectory.csv", "obstacles.csv", "vertices.csv"] {
            assert!(
                same_file(
                    &tmp.join("zenoh").join(file),
                    &tmp.join("inproc").join(file)
                ),
                "{scenario}: {file} over zenoh and in process differ"
            );
        }
        assert_nothing_left(&tmp.join("zenoh"));
    }
}

/// hunter-1 killed with SIGKILL at 5 s and restarted 5 s later: the world finds it gone (its
/// liveliness token went with its process), the others re-form, the new process rejoins — and
/// the run is the same, byte for byte, as over iceoryx2.
#[test]
fn a_killed_zenoh_hunter_is_detected_and_respawned_like_an_iceoryx2_one() {
    let tmp = TempDir::new("zenoh-respawn");
    let args: Vec<&str> = "run scenario2 --kill hunter-1@5 --respawn-after 5"
        .split(' ')
        .collect();
    let (_, s) = fly(&args, "zenoh", &tmp.join("zenoh"));
    let ev = events(&tmp.join("zenoh"));
    let lost = ev
        .iter()
        .find(|e| e["event"] == "lost" && e["agent"] == "hunter-1")
        .expect("the world lost hunter-1");
    let rejoin = first_event(&ev, "rejoin", "hunter-1").expect("rejoined");
    assert!(rejoin["t"].as_f64() >= lost["t"].as_f64());
    let (live, _) = last_assignment(&ev);
    assert_eq!(live.len(), 4, "formation back to four: {live:?}");
    assert!(s["faults"][0]["respawn"].is_object());
    assert_eq!(s["transport"], "zenoh");
    fly(&args, "ipc", &tmp.join("ipc"));
    assert!(
        same_file(
            &tmp.join("zenoh/trajectory.csv"),
            &tmp.join("ipc/trajectory.csv")
        ),
        "the kill and respawn flew differently over zenoh and iceoryx2"
    );
    assert_nothing_left(&tmp.join("zenoh"));
}

/// `bench transports --json`: a row per transport, in order, each with its wall time, round
/// trips, hops, real-time factor, identity to in process and ratios to iceoryx2; bad input is
/// one line and exit 2.
#[test]
fn bench_transports_has_a_row_per_transport_with_its_figures() {
    let tmp = TempDir::new("bench-transports");
    let out = tmp.join("bench");
    let _guards: Vec<RunGuard> = ["ipc", "ipc-spin", "zenoh"]
        .iter()
        .map(|w| RunGuard::new(&out.join(format!("ring3-{w}-0"))))
        .collect();
    let run = crate::support::run_ok(
        &[
            "bench",
            "transports",
            "--hunters",
            "3",
            "--duration",
            "3",
            "--runs",
            "1",
            "--json",
            "--out",
            out.to_str().expect("utf-8"),
        ],
        LIMIT,
    );
    let doc: serde_json::Value = serde_json::from_slice(&run.stdout).expect("one JSON document");
    assert_eq!(doc["bench"], "transports");
    assert_eq!(doc["scenario"], "ring3");
    let rows = doc["rows"].as_array().expect("rows");
    let names: Vec<&str> = rows
        .iter()
        .filter_map(|r| r["transport"].as_str())
        .collect();
    assert_eq!(names, ["inproc", "ipc", "ipc-spin", "zenoh"]);
    for r in rows {
        let t = r["transport"].as_str().unwrap_or("?");
        assert_eq!(r["identical_to_inproc"], true, "{t}");
        assert_eq!(r["runs"], 1, "{t}");
        for k in ["wall_s", "real_time_factor", "wall_over_ipc"] {
            assert!(r[k].as_f64().is_some_and(|v| v > 0.0), "{t} {k}: {r}");
        }
        if t == "inproc" {
            continue;
        }
        for k in [
            "tick_loop_s",
            "tick_round_trip_p50_us",
            "tick_round_trip_p99_us",
            "tick_loop_over_ipc",
            "round_trip_p50_over_ipc",
            "round_trip_p99_over_ipc",
        ] {
            assert!(r[k].as_f64().is_some_and(|v| v > 0.0), "{t} {k}: {r}");
        }
        let hops = r["hops_us"].as_object().expect("hops");
        for h in ["tick_delivery", "command_delivery", "tick_round_trip"] {
            assert!(hops.contains_key(h), "{t}: no {h} in {hops:?}");
        }
    }
    assert_eq!(rows[1]["wall_over_ipc"], 1.0);
    assert_eq!(rows[2]["spin_us"], 50);
    let bad = crate::support::run_swarmhunt(
        &["bench", "transports", "--hunters", "0"],
        Duration::from_secs(30),
    );
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

/// Real time over Zenoh keeps time as over iceoryx2: scenario1 for 20 s captures, with a tick
/// jitter for every tick and the run taking about as long as it simulates.
#[test]
fn zenoh_realtime_captures_and_reports_jitter() {
    let tmp = TempDir::new("zenoh-realtime");
    let dir = tmp.join("run");
    let args = ["run", "scenario1", "--mode", "realtime", "--duration", "20"];
    let (_, s) = fly(&args, "zenoh", &dir);
    assert_eq!(s["transport"], "zenoh");
    assert_eq!(s["mode"], "realtime");
    assert_eq!(s["captured"], true, "{s:#}");
    assert_eq!(s["collisions"], 0);
    assert_eq!(s["rejected_messages"], 0);
    let jitter = &s["latency_us"]["tick_jitter"];
    assert_eq!(jitter["count"], 200, "{s:#}");
    for k in ["p50", "p99", "max"] {
        let v = jitter[k].as_f64().expect("number");
        assert!(v.is_finite() && v >= 0.0, "{k} = {v}");
    }
    for hop in ["tick_delivery", "command_delivery", "assignment_delivery"] {
        assert!(
            s["latency_us"][hop]["count"]
                .as_u64()
                .is_some_and(|n| n > 0),
            "no {hop} over zenoh: {s:#}"
        );
    }
    let rtf = s["real_time_factor"].as_f64().expect("rtf");
    assert!((0.5..1.2).contains(&rtf), "real-time factor {rtf}");
    assert_nothing_left(&dir);
}

/// The `--zenoh LOCATOR` a run's hunter was started with: the run's router.
fn router_of(dir: &Path, start_at: Instant) -> String {
    loop {
        assert!(
            start_at.elapsed() < Duration::from_secs(20),
            "watchdog: no hunter with a locator"
        );
        if dir.join("pids.json").exists()
            && let Some((_, pid)) = pids(dir).into_iter().find(|(n, _)| n == "hunter-0")
            && let Ok(cmdline) = std::fs::read(format!("/proc/{pid}/cmdline"))
        {
            let args: Vec<String> = cmdline
                .split(|b| *b == 0)
                .map(|a| String::from_utf8_lossy(a).into_owned())
                .collect();
            if let Some(at) = args.iter().position(|a| a == "--zenoh") {
                return args[at + 1].clone();
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A rogue Zenoh client of the run's router, on the world's command key of hunter 0, once a
/// millisecond: bytes that are no frame, a frame of another channel (a hunter state), and a
/// well-formed command frame holding NaN. The run flies the same bytes as in process and counts
/// what it refused.
#[test]
fn a_rogue_zenoh_client_changes_nothing() {
    let tmp = TempDir::new("zenoh-rogue");
    let dir = tmp.join("run");
    let twin = tmp.join("twin");
    let args = ["run", "scenario2", "--duration", "120"];
    fly(&args, "inproc", &twin);
    let _guard = RunGuard::new(&dir);
    let mut all = args.to_vec();
    all.extend([
        "--transport",
        "zenoh",
        "-q",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    let mut child = start(&all);
    let start_at = Instant::now();
    let locator = router_of(&dir, start_at);
    let id = run_id(&dir).expect("the run id is in the first event");
    let mut c = zenoh::Config::default();
    for (key, value) in [
        ("mode", "\"client\"".to_string()),
        ("scouting/multicast/enabled", "false".into()),
        ("connect/endpoints", format!("[\"{locator}\"]")),
    ] {
        c.insert_json5(key, &value).expect("rogue config");
    }
    let session = zenoh::open(c).wait().expect("the rogue connects");
    let key = format!("swarmhunt/local/{id}/{}", names::cmd(0));
    let publisher = session
        .declare_publisher(key)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
        .expect("the rogue's publisher");
    let frame = |ch: Channel, bytes: &[u8]| {
        let mut f = Vec::new();
        push_frame(&mut f, ch, bytes);
        f
    };
    let nan = Cmd {
        id: 0,
        roll: f64::NAN,
        thrust_n: 14.7,
        ..Cmd::default()
    };
    let rogue = [
        vec![0xde, 0xad, 0xbe, 0xef],
        frame(Channel::State(0), HunterState::default().as_bytes()),
        frame(Channel::Cmd(0), nan.as_bytes()),
    ];
    let mut sent = 0u64;
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            assert!(status.success(), "{status:?}");
            break;
        }
        assert!(start_at.elapsed() < LIMIT, "watchdog: run never ended");
        // Only what the world's subscriber was there to take counts as sent.
        if publisher
            .matching_status()
            .wait()
            .is_ok_and(|m| m.matching())
        {
            for body in &rogue {
                publisher.put(body.clone()).wait().expect("the rogue puts");
                sent += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    drop(publisher);
    drop(session);
    assert!(
        same_file(&dir.join("trajectory.csv"), &twin.join("trajectory.csv")),
        "the rogue changed the trajectory"
    );
    let s = crate::support::summary(&dir);
    let rejected = s["rejected_messages"].as_u64().expect("rejected");
    assert!(sent >= 30, "the rogue reached nobody: {sent} sent");
    // What reached the world before it stopped was dropped and counted; what was on its way
    // when it stopped, or went out before its subscriber was known everywhere, was not.
    assert!(
        rejected <= sent && 2 * rejected >= sent,
        "sent {sent}, rejected {rejected}"
    );
    assert_eq!(s["captured"], true);
    assert_nothing_left(&dir);
}

//! `--transport zenoh`: the same swarm, every agent a Zenoh client of the launcher's router on
//! the loopback. Lockstep flies the same bytes as in process and as iceoryx2, and a killed
//! agent is found dead through its liveliness token and brought back as over iceoryx2.

use std::path::Path;
use std::time::Duration;

use crate::support::{
    RunGuard, TempDir, assert_nothing_left, events, first_event, last_assignment, ok,
    run_with_summary,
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

//! latency.json: every hop and agent, counts that match the ticks and messages, plausible
//! values on one clock — and a hunter made slow by a known amount shows up by that amount.

use std::path::Path;
use std::time::Duration;

use serde_json::Value;

use crate::support::{RunGuard, TempDir, run_swarmhunt};

fn fly(scenario: &str, transport: &str, dir: &Path) -> Value {
    fly_in(scenario, transport, "lockstep", dir)
}

fn fly_in(scenario: &str, transport: &str, mode: &str, dir: &Path) -> Value {
    let _guard = RunGuard::new(dir);
    let out = run_swarmhunt(
        &[
            "run",
            scenario,
            "--transport",
            transport,
            "--mode",
            mode,
            "-q",
            "--out",
            dir.to_str().expect("utf-8"),
        ],
        Duration::from_secs(180),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text =
        std::fs::read_to_string(dir.join("latency.json")).expect("latency.json in the run folder");
    serde_json::from_str(&text).expect("latency.json is JSON")
}

fn hop<'a>(l: &'a Value, name: &str) -> &'a Value {
    let h = &l["hops"][name];
    assert!(h.is_object(), "hop {name} missing: {}", l["hops"]);
    h
}

fn check_percentiles(p: &Value, what: &str) {
    let keys = ["p50", "p90", "p99", "p999", "max"];
    let vals: Vec<f64> = keys
        .iter()
        .map(|k| p[*k].as_f64().unwrap_or(f64::NAN))
        .collect();
    assert!(
        vals.iter().all(|v| v.is_finite() && *v > 0.0),
        "{what}: {p}"
    );
    assert!(
        vals.windows(2).all(|w| w[0] <= w[1] + 1e-9),
        "{what}: percentiles out of order: {p}"
    );
}

const HUNTERS: [&str; 4] = ["hunter-0", "hunter-1", "hunter-2", "hunter-3"];

#[test]
fn latency_json_has_every_hop_and_agent_with_matching_counts() {
    let tmp = TempDir::new("latency");
    for transport in ["ipc", "inproc"] {
        let l = fly("scenario2", transport, &tmp.join(transport));
        assert_eq!(l["clock"], "CLOCK_MONOTONIC");
        let ticks = l["ticks"].as_u64().expect("ticks");
        assert_eq!(ticks, 600);
        let rtt = hop(&l, "tick_round_trip");
        assert_eq!(
            rtt["aggregate"]["count"], ticks,
            "{transport}: one round trip per tick"
        );
        check_percentiles(&rtt["aggregate"], "tick_round_trip");
        let mut per_hunter = vec![
            "sensing",
            "planning",
            "avoidance",
            "control",
            "hunter_compute",
        ];
        if transport == "ipc" {
            per_hunter.extend(["tick_delivery", "obs_delivery", "command_delivery"]);
            let compute = hop(&l, "coordinator_compute");
            assert_eq!(compute["aggregate"]["count"], ticks);
            let assign = hop(&l, "assignment_delivery");
            assert_eq!(
                assign["per_agent"]["world"]["count"], ticks,
                "the world gets one assignment per tick"
            );
            assert_eq!(
                assign["per_agent"].as_object().map(|a| a.len()),
                Some(1),
                "only the world is woken by an assignment: {assign}"
            );
            // The hunters tell the age of the orders they fly: from the second tick on.
            let age = hop(&l, "assignment_age");
            for h in HUNTERS {
                let n = age["per_agent"][h]["count"].as_u64().expect("count");
                assert!(n > 0 && n < ticks, "{h} flew orders on {n} ticks");
            }
        }
        for name in per_hunter {
            let h = hop(&l, name);
            assert_eq!(h["aggregate"]["count"], 4 * ticks, "{transport} {name}");
            for agent in HUNTERS {
                let p = &h["per_agent"][agent];
                assert_eq!(
                    p["count"], ticks,
                    "{transport} {name} {agent}: one per tick"
                );
                check_percentiles(p, &format!("{transport} {name} {agent}"));
            }
        }
        if transport == "ipc" {
            // One clock for all processes: one-way times are positive (checked) and small; with
            // unrelated clocks they would be negative (dropped) or absurd.
            for name in [
                "tick_delivery",
                "obs_delivery",
                "command_delivery",
                "assignment_delivery",
                "assignment_age",
            ] {
                let max = hop(&l, name)["aggregate"]["max"].as_f64().expect("max");
                assert!(max < 1_000_000.0, "{name}: max {max} µs");
            }
        }
    }
}

#[test]
fn a_slow_hunter_shows_up_in_its_compute_and_the_round_trip() {
    let tmp = TempDir::new("slow");
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("launch/scenarios/fig21.toml"),
    )
    .expect("fig21");
    let short = base.replace("duration_s = 40.0", "duration_s = 8.0");
    let fast_file = tmp.join("fast.toml");
    std::fs::write(&fast_file, &short).expect("write");
    // hunter-2 sleeps 20 ms in its planning stage each tick.
    let slow = short.replacen(
        "start = [-4.0, 4.0, 3.0]",
        "start = [-4.0, 4.0, 3.0]\ncompute_delay_ms = 20.0",
        1,
    );
    assert_ne!(slow, short);
    let slow_file = tmp.join("slow.toml");
    std::fs::write(&slow_file, &slow).expect("write");
    let fast = fly(fast_file.to_str().expect("utf-8"), "ipc", &tmp.join("fast"));
    let slow = fly(slow_file.to_str().expect("utf-8"), "ipc", &tmp.join("slow"));
    let ms = |l: &Value, h: &str, agent: &str| {
        l["hops"][h]["per_agent"][agent]["p50"]
            .as_f64()
            .expect("p50")
            / 1000.0
    };
    let planning = ms(&slow, "planning", "hunter-2");
    assert!(
        (20.0..35.0).contains(&planning),
        "hunter-2 planning p50 {planning:.1} ms"
    );
    assert!(
        ms(&slow, "planning", "hunter-1") < 10.0,
        "only hunter-2 is slow"
    );
    let extra = ms(&slow, "tick_round_trip", "world") - ms(&fast, "tick_round_trip", "world");
    assert!(
        (15.0..35.0).contains(&extra),
        "round trip grew by {extra:.1} ms, expected about 20"
    );
}

/// Each `*_delivery` is measured where the message reaches its reader — on the wake-up it
/// brings, or the one it comes with — not where the reader gets round to it: hunter-2, made to
/// wait 50 ms after each tick wakes it before it reads its inputs, moves none of them by
/// anything like 50 ms, in lockstep or in real time. What it reads is older: its
/// `assignment_age` grows by at least the wait.
#[test]
fn a_hunter_that_reads_its_inputs_late_moves_no_delivery_figure() {
    let tmp = TempDir::new("late");
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("launch/scenarios/fig21.toml"),
    )
    .expect("fig21");
    let short = base.replace("duration_s = 40.0", "duration_s = 6.0");
    let late = short.replacen(
        "start = [-4.0, 4.0, 3.0]",
        "start = [-4.0, 4.0, 3.0]\ninput_delay_ms = 50.0",
        1,
    );
    assert_ne!(late, short);
    let (on_time_file, late_file) = (tmp.join("on-time.toml"), tmp.join("late.toml"));
    std::fs::write(&on_time_file, &short).expect("write");
    std::fs::write(&late_file, &late).expect("write");
    let ms = |l: &Value, h: &str, agent: &str, q: &str| {
        l["hops"][h]["per_agent"][agent][q]
            .as_f64()
            .unwrap_or_else(|| panic!("{h} {agent} {q}: {}", l["hops"][h]))
            / 1000.0
    };
    for mode in ["lockstep", "realtime"] {
        let file = |f: &Path| f.to_str().expect("utf-8").to_string();
        let on_time = fly_in(&file(&on_time_file), "ipc", mode, &tmp.join(mode));
        let late = fly_in(
            &file(&late_file),
            "ipc",
            mode,
            &tmp.join(&format!("{mode}-late")),
        );
        let hops = late["hops"].as_object().expect("hops");
        let deliveries: Vec<&String> = hops.keys().filter(|h| h.ends_with("_delivery")).collect();
        assert_eq!(deliveries.len(), 4, "{mode}: {deliveries:?}");
        for name in deliveries {
            let agents = hops[name]["per_agent"].as_object().expect("per_agent");
            for agent in agents.keys() {
                for q in ["p50", "p90"] {
                    let moved = ms(&late, name, agent, q) - ms(&on_time, name, agent, q);
                    assert!(
                        moved < 25.0,
                        "{mode}: {name} of {agent} ({q}) moved by {moved:.1} ms"
                    );
                }
            }
        }
        let aged = ms(&late, "assignment_age", "hunter-2", "p50")
            - ms(&on_time, "assignment_age", "hunter-2", "p50");
        assert!(
            aged >= 40.0,
            "{mode}: hunter-2's orders are only {aged:.1} ms older when it reads 50 ms late"
        );
    }
}

/// `bench realtime --json`: a row per scenario with its tick jitter, one per tick, and the load
/// average around the run; bad input is one line and exit 2.
#[test]
fn bench_realtime_reports_the_jitter_of_each_scenario() {
    let tmp = TempDir::new("bench-rt");
    let out = tmp.join("bench");
    let _guard = RunGuard::new(&out.join("0-scenario1"));
    let run = run_swarmhunt(
        &[
            "bench",
            "realtime",
            "--scenarios",
            "scenario1",
            "--duration",
            "2",
            "--json",
            "--out",
            out.to_str().expect("utf-8"),
        ],
        Duration::from_secs(120),
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let doc: Value = serde_json::from_slice(&run.stdout).expect("one JSON document");
    assert_eq!(doc["bench"], "realtime");
    let rows = doc["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 1);
    let row = &rows[0];
    assert_eq!(row["scenario"], "scenario1");
    let jitter = &row["tick_jitter_us"];
    assert_eq!(jitter["count"], 20, "one per tick: {jitter}");
    for k in ["p50", "p90", "p99", "max"] {
        let v = jitter[k].as_f64().unwrap_or(f64::NAN);
        assert!(v.is_finite() && v >= 0.0, "{k}: {jitter}");
    }
    for k in ["load_before", "load_after"] {
        assert_eq!(row[k].as_array().map(Vec::len), Some(3), "{k}: {row}");
    }
    let bad = run_swarmhunt(
        &["bench", "realtime", "--duration", "0"],
        Duration::from_secs(30),
    );
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

//! latency.json: every hop and agent, counts that match the ticks and messages, plausible
//! values on one clock — and a hunter made slow by a known amount shows up by that amount.

use std::path::Path;
use std::time::Duration;

use serde_json::Value;

use crate::support::{RunGuard, TempDir, run_swarmhunt};

fn fly(scenario: &str, transport: &str, dir: &Path) -> Value {
    let _guard = RunGuard::new(dir);
    let out = run_swarmhunt(
        &[
            "run",
            scenario,
            "--transport",
            transport,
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
            for h in HUNTERS {
                let n = assign["per_agent"][h]["count"].as_u64().expect("count");
                assert!(n > 0 && n <= ticks, "{h} took in {n} assignments");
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

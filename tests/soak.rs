//! The soak of issue 10 in CI: one minute of a real-time swarm, a kill every 2 s and a pause
//! every 5 s on average. Its own test binary, so it runs after the end-to-end tests and not
//! beside them: a real-time world starved of CPU by other tests would stall for that reason.

#[allow(dead_code)]
#[path = "e2e/support.rs"]
mod support;

use std::time::Duration;

use serde_json::Value;
use support::{TempDir, run_swarmhunt};

#[test]
fn a_minute_of_kills_and_pauses_loses_nothing_and_leaks_nothing() {
    let tmp = TempDir::new("soak");
    let out = tmp.join("soak");
    let run = run_swarmhunt(
        &[
            "soak",
            "scenario2",
            "--minutes",
            "1",
            "--round-s",
            "30",
            "--kill-rate",
            "30",
            "--pause-rate",
            "12",
            "--json",
            "--out",
            out.to_str().expect("utf-8"),
        ],
        Duration::from_secs(240),
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    let report: Value = serde_json::from_str(&stdout).unwrap_or_else(|e| {
        panic!(
            "no report ({e}); stderr:\n{}",
            String::from_utf8_lossy(&run.stderr)
        )
    });
    assert_eq!(
        report["problems"],
        Value::Array(Vec::new()),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(run.status.success(), "{:?}", run.status);
    let count = |k: &str| report[k].as_u64().expect(k);
    // A minute at these rates: ~30 kills and ~12 pauses (Poisson, seeded).
    assert!(count("kills") >= 15, "{} kills", count("kills"));
    assert!(count("pauses") >= 5, "{} pauses", count("pauses"));
    assert!(count("ticks") >= 400, "{} ticks", count("ticks"));
    let rounds = report["rounds"].as_array().expect("rounds");
    assert!(rounds.len() >= 2, "the scenario was not started again");
    for r in rounds {
        assert!(
            !r["growth"].as_array().expect("growth").is_empty(),
            "no long-lived process was watched in {}",
            r["dir"]
        );
        // A hunter killed early enough is back 2 s later (the launcher restarts it).
        let watched_until = r["last_sample"]["at_s"].as_f64().expect("last sample");
        for o in r["outcomes"].as_array().expect("outcomes") {
            let early = o["at_s"].as_f64().expect("at_s") < watched_until - 5.0;
            if o["kind"] == "kill" && o["agent"] != "coordinator" && early {
                assert_eq!(o["respawned"], true, "a killed hunter never came back: {o}");
            }
        }
    }
}

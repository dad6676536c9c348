//! `swarmhunt bench pso` end to end: the JSON document's shape (the numbers are reported, never
//! asserted) and bad input.

use std::time::Duration;

use crate::support::run_swarmhunt;

const LIMIT: Duration = Duration::from_secs(120);

#[test]
fn bench_pso_json_has_the_table_and_the_sweep() {
    let out = run_swarmhunt(
        &[
            "bench", "pso", "--json", "--seeds", "2", "--step", "1", "--sweep", "1,0.5",
        ],
        LIMIT,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    assert_eq!(doc["bench"], "pso");
    let r = &doc["result"];
    assert_eq!(r["step_m"].as_f64(), Some(1.0));
    assert_eq!(r["seeds"].as_u64(), Some(2));
    assert_eq!(r["goal"], serde_json::json!([10.0, 10.0, 5.0]));
    assert_eq!(r["rows"].as_array().map(Vec::len), Some(5));
    let sweep = r["sweep"].as_array().expect("sweep");
    assert_eq!(sweep.len(), 10);
    let steps: Vec<f64> = sweep
        .iter()
        .filter_map(|row| row["step_m"].as_f64())
        .collect();
    assert_eq!(
        &steps[..],
        &[1.0, 1.0, 1.0, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5, 0.5]
    );
    for row in r["rows"].as_array().into_iter().flatten().chain(sweep) {
        assert!(row["wall_time_ratio"].is_number() && row["length_ratio"].is_number());
        assert!(row["standard"]["collision_free_rate"].is_number());
        assert!(row["case"]["paper_wall_time_ratio"].is_number());
    }
}

#[test]
fn bench_pso_refuses_a_bad_step() {
    for args in [
        &["--step", "0"][..],
        &["--sweep", "1,-1"],
        &["--seeds", "0"],
    ] {
        let mut all = vec!["bench", "pso"];
        all.extend_from_slice(args);
        let out = run_swarmhunt(&all, LIMIT);
        assert_eq!(out.status.code(), Some(2), "{all:?}");
    }
}

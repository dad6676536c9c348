//! Robustness in clutter, end to end: a batch of the moving-clutter family, and a formation
//! around a target that flies 1 m above the ground.

use std::path::Path;
use std::time::Duration;

use crate::support::{TempDir, run_swarmhunt, summary};

const LIMIT: Duration = Duration::from_secs(300);

/// Eight seeds of the 0.3 m/s moving-clutter family all succeed: captured, no hunter collision,
/// at most 0.5 s of downwash exposure (the batch's success rule).
#[test]
fn eight_seeds_of_moving_clutter_all_succeed() {
    let tmp = TempDir::new("clutter-batch");
    let dir = tmp.join("batch");
    let out = run_swarmhunt(
        &[
            "batch",
            "clutter-move03",
            "--seeds",
            "8",
            "--json",
            "--out",
            dir.to_str().expect("utf-8 path"),
        ],
        LIMIT,
    );
    assert!(
        out.status.success(),
        "batch failed ({:?}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("batch.json on stdout");
    assert_eq!(report["successes"], 8, "failures: {:#}", report["failures"]);
}

/// A target hovering 1 m above the ground: the tetrahedron's lower vertices would lie below the
/// floor. They are lifted to the ground margin, the hunters hold them there, and the capture
/// still counts.
#[test]
fn a_formation_around_a_low_target_stays_above_the_ground_margin() {
    let tmp = TempDir::new("low-target");
    let file = tmp.join("low.toml");
    std::fs::write(
        &file,
        "name = \"low\"\nduration_s = 40.0\n\
         [[hunters]]\nstart = [6.0, 6.0, 0.0]\n[[hunters]]\nstart = [-6.0, 6.0, 0.0]\n\
         [[hunters]]\nstart = [6.0, -6.0, 0.0]\n[[hunters]]\nstart = [-6.0, -6.0, 0.0]\n\
         [target]\nstart = [0.0, 0.0, 1.0]\n",
    )
    .expect("write scenario");
    let dir = tmp.join("run");
    let out = run_swarmhunt(
        &[
            "run",
            file.to_str().expect("utf-8"),
            "--transport",
            "inproc",
            "--quiet",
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
    let s = summary(&dir);
    assert_eq!(s["captured"], true, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    let capture = s["capture_time_s"].as_f64().expect("capture time");
    // After the capture every hunter stays at or above the ground margin (1 m, less the
    // capture tolerance it may sit off its vertex).
    let lowest = lowest_hunter_after(&dir.join("trajectory.csv"), capture);
    assert!(lowest >= 1.0 - 0.5, "a hunter flew down to {lowest:.2} m");
}

fn lowest_hunter_after(trajectory: &Path, t0: f64) -> f64 {
    let text = std::fs::read_to_string(trajectory).expect("trajectory.csv");
    let mut lowest = f64::INFINITY;
    for line in text.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        let t: f64 = c[0].parse().expect("t");
        if c[3] == "hunter" && t >= t0 {
            lowest = lowest.min(c[6].parse::<f64>().expect("z"));
        }
    }
    lowest
}

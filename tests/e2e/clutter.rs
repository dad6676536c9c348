//! Robustness in clutter, end to end: batches of the clutter families, and a formation
//! around a target that flies 1 m above the ground.

use std::path::Path;
use std::time::Duration;

use crate::support::{TempDir, run_swarmhunt, summary};

const LIMIT: Duration = Duration::from_secs(300);

/// The batch's report of `seeds` seeds of `family` from `first_seed`, which must have run.
fn batch_report(family: &str, first_seed: u64, seeds: u64) -> serde_json::Value {
    batch_report_with(family, first_seed, seeds, &[])
}

/// [`batch_report`] with more arguments for `swarmhunt batch` (`--set KEY=VALUE`, ...).
fn batch_report_with(
    family: &str,
    first_seed: u64,
    seeds: u64,
    extra: &[&str],
) -> serde_json::Value {
    let tmp = TempDir::new(&format!("{family}-batch"));
    let dir = tmp.join("batch");
    let (first, count) = (first_seed.to_string(), seeds.to_string());
    let mut args = vec![
        "batch",
        family,
        "--first-seed",
        &first,
        "--seeds",
        &count,
        "--json",
        "--out",
        dir.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    let out = run_swarmhunt(&args, LIMIT);
    assert!(
        out.status.success(),
        "batch failed ({:?}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("batch.json on stdout")
}

/// Eight seeds of the 0.3 m/s moving-clutter family all succeed: captured, no hunter collision,
/// at most 0.5 s of downwash exposure (the batch's success rule).
#[test]
fn eight_seeds_of_moving_clutter_all_succeed() {
    let report = batch_report("clutter-move03", 1, 8);
    assert_eq!(report["successes"], 8, "failures: {:#}", report["failures"]);
}

/// A picket fence of standing posts with 1.2 m gaps across the whole field: every hunter must
/// fly through a gap only 0.35 m wider than itself on each side. A repulsion that pushes from its
/// whole range whatever the speed makes such a gap a wall (both posts push back at its mouth).
#[test]
fn hunters_pass_a_picket_fence() {
    let report = batch_report("clutter-fence", 1, 4);
    assert_eq!(report["successes"], 4, "failures: {:#}", report["failures"]);
}

/// Cylinders walking at 0.8 m/s that squeeze a hunter between two or three of them: seeds 163
/// and 170 of `clutter-move08` each ended in a hunter–obstacle collision while the repulsions
/// alone cancelled in the squeeze (`avoidance.dodge = false`). The dodge flies out by the side
/// that opens. The squeezes were found with a plan every tick, and plans kept while they hold
/// (the default) fly other paths past other squeezes (seed 167 then ends in one), so these seeds
/// are flown with `planner.replan = "every_tick"`: the test is of the dodge in those squeezes.
#[test]
fn hunters_slip_out_of_squeezes_by_walking_cylinders() {
    let report = batch_report_with(
        "clutter-move08",
        163,
        8,
        &["--set", "planner.replan=every_tick"],
    );
    assert_eq!(report["successes"], 8, "failures: {:#}", report["failures"]);
}

/// A target hovering 1 m above the ground: the lower vertices of the formation would lie below
/// the floor. The formation is lifted (as one, then vertex by vertex) to the ground margin, and
/// the hunters hold there around the target without touching the ground. (No capture is asked
/// for: with the floor 1 m below, no vertex can lie below the target, so it cannot be inside the
/// hull.)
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
    assert_eq!(s["collisions"], 0, "{s:#}");
    // Once they have arrived (20 s), every hunter stays at the ground margin (1 m) or above,
    // less what it may sit off its vertex.
    let trajectory = dir.join("trajectory.csv");
    let lowest = lowest_hunter_after(&trajectory, 20.0);
    assert!(lowest >= 1.0 - 0.3, "a hunter flew down to {lowest:.2} m");
    // And they are around the target, not parked somewhere: within the formation's reach.
    let farthest = farthest_hunter_after(&trajectory, 20.0);
    assert!(
        farthest < 4.0,
        "a hunter stayed {farthest:.2} m from the target"
    );
}

/// The largest hunter–target distance (m) from `t0` on.
fn farthest_hunter_after(trajectory: &Path, t0: f64) -> f64 {
    let text = std::fs::read_to_string(trajectory).expect("trajectory.csv");
    let mut target = [0.0f64; 3];
    let mut hunters: Vec<(f64, [f64; 3])> = Vec::new();
    for line in text.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        let t: f64 = c[0].parse().expect("t");
        let p = [4, 5, 6].map(|i| c[i].parse::<f64>().expect("position"));
        if c[3] == "target" && (t - 0.0).abs() < 1e-9 {
            target = p;
        } else if c[3] == "hunter" && t >= t0 {
            hunters.push((t, p));
        }
    }
    hunters
        .iter()
        .map(|(_, p)| {
            (0..3)
                .map(|i| (p[i] - target[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max)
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

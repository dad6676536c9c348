//! Bad input (SPEC §7, §8): every malformed scenario makes `swarmhunt validate` and `swarmhunt run`
//! exit 2 with exactly one line on stderr, `error: <file>: <key>: <reason>`, and never a panic.
//! `run` must also not create its run folder.
//!
//! Each case of [`CASES`] breaks one rule of a valid base scenario (a copy of `scenario1`); adding
//! a case is one line.

use std::path::Path;
use std::process::Output;
use std::time::Duration;

use crate::support::{self, TempDir};

/// Far above what a rejected scenario needs: the limit only turns a hang into a failure.
const LIMIT: Duration = Duration::from_secs(30);

/// A valid scenario (the built-in `scenario1`, copied so edits to it do not move these cases).
const BASE: &str = r#"name = "base"
seed = 7
duration_s = 60.0

[[hunters]]
start = [6.0, 6.0, 5.0]

[[hunters]]
start = [-6.0, 6.0, 5.0]

[[hunters]]
start = [-6.0, -6.0, 5.0]

[[hunters]]
start = [6.0, -6.0, 5.0]

[target]
start = [2.0, 0.0, 5.0]
behaviour = { kind = "circle", center = [0.0, 0.0, 5.0], radius_m = 2.0, speed_mps = 0.1 }

[[obstacles]]
kind = "cylinder"
center = [2.5, 2.5]
radius_m = 0.5
height_m = 10.0
"#;

/// How a case breaks [`BASE`].
#[derive(Debug, Clone, Copy)]
enum Edit {
    /// Top-level keys put before the first table (not `name`, `seed`, `duration_s`: BASE has them).
    Top(&'static str),
    /// Tables appended after the last one.
    Append(&'static str),
    /// Replace the only occurrence of the first text with the second.
    Replace(&'static str, &'static str),
    /// The whole file, BASE unused.
    Whole(&'static str),
}
use Edit::{Append, Replace, Top, Whole};

#[derive(Debug, Clone, Copy)]
struct Case {
    name: &'static str,
    edit: Edit,
    /// A substring of the key the error must name (the part between the file and the reason).
    key: &'static str,
    /// A substring of the reason, compared case-insensitively.
    reason: &'static str,
}

const fn case(name: &'static str, edit: Edit, key: &'static str, reason: &'static str) -> Case {
    Case {
        name,
        edit,
        key,
        reason,
    }
}

#[rustfmt::skip]
const CASES: &[Case] = &[
    // Non-finite numbers: top level, inside arrays, inline tables, nested tables.
    case("nan_physics_dt", Top("physics_dt_s = nan"), "physics_dt_s", "finite"),
    case("inf_duration", Replace("duration_s = 60.0", "duration_s = inf"), "duration_s", "finite"),
    case("neg_inf_in_start_array", Replace("start = [-6.0, 6.0, 5.0]", "start = [-6.0, -inf, 5.0]"), "hunters[1].start[1]", "finite"),
    case("nan_in_bounds_array", Top("bounds = { min = [-10.0, -10.0, 0.0], max = [10.0, nan, 12.0] }"), "bounds.max[1]", "finite"),
    case("nan_in_inline_behaviour", Replace("speed_mps = 0.1", "speed_mps = nan"), "target.behaviour.speed_mps", "finite"),
    case("plus_inf_obstacle_radius", Replace("radius_m = 0.5", "radius_m = +inf"), "obstacles[0].radius_m", "finite"),
    case("neg_nan_vehicle_mass", Append("[vehicle]\nmass_kg = -nan"), "vehicle.mass_kg", "finite"),
    case("inf_in_fault_time", Append("[[faults]]\nagent = \"hunter-1\"\nat_s = inf"), "faults[0].at_s", "finite"),
    case("float_overflow", Replace("duration_s = 60.0", "duration_s = 1e400"), "line 3", "overflow"),
    // Zero or negative sizes and periods.
    case("zero_duration", Replace("duration_s = 60.0", "duration_s = 0.0"), "duration_s", "> 0"),
    case("negative_control_dt", Top("control_dt_s = -0.1"), "control_dt_s", "> 0"),
    case("huge_control_dt", Replace("duration_s = 60.0", "duration_s = 1e20\ncontrol_dt_s = 1e20\nphysics_dt_s = 1e20"), "control_dt_s", "at most"),
    case("zero_physics_dt", Top("physics_dt_s = 0.0"), "physics_dt_s", "> 0"),
    case("zero_obstacle_radius", Replace("radius_m = 0.5", "radius_m = 0.0"), "obstacles[0].radius_m", "> 0"),
    case("negative_obstacle_height", Replace("height_m = 10.0", "height_m = -1.0"), "obstacles[0].height_m", "> 0"),
    case("zero_vehicle_mass", Append("[vehicle]\nmass_kg = 0.0"), "vehicle.mass_kg", "> 0"),
    case("negative_body_radius", Append("[vehicle]\nbody_radius_m = -0.25"), "vehicle.body_radius_m", "> 0"),
    case("zero_formation_radius", Append("[formation]\nradius_m = 0.0"), "formation.radius_m", "> 0"),
    case("negative_target_speed", Replace("speed_mps = 0.1", "speed_mps = -0.1"), "target.behaviour.speed_mps", "> 0"),
    case("zero_sensing_range", Append("[sensing]\nrange_m = 0.0"), "sensing.range_m", "> 0"),
    case("negative_respawn", Append("[[faults]]\nagent = \"hunter-1\"\nat_s = 5.0\nrespawn_after_s = -1.0"), "faults[0].respawn_after_s", "> 0"),
    // Other ranges and relations.
    case("physics_dt_not_dividing", Top("physics_dt_s = 0.003"), "physics_dt_s", "divide"),
    case("physics_dt_above_control_dt", Top("physics_dt_s = 0.2"), "physics_dt_s", "divide"),
    case("physics_dt_absurdly_small", Top("physics_dt_s = 1e-12"), "physics_dt_s", "million"),
    case("too_many_control_periods", Replace("duration_s = 60.0", "duration_s = 1e9"), "duration_s", "10 million"),
    case("gate_range_not_above_radius", Append("[formation]\nradius_m = 3.0\ngate_range_m = 2.0"), "formation.gate_range_m", "exceed"),
    case("negative_input_delay", Replace("start = [6.0, 6.0, 5.0]", "start = [6.0, 6.0, 5.0]\ninput_delay_ms = -1.0"), "hunters[0].input_delay_ms", "within 0..10000 ms"),
    case("zero_particles", Append("[planner]\nparticles = 0"), "planner.particles", "at least 1"),
    // Valid but absurd: refused rather than run (nearly) forever (`scenario::MAX_*`).
    case("duration_over_a_day", Replace("duration_s = 60.0", "duration_s = 100000.0"), "duration_s", "at most 86400 s"),
    case("too_many_physics_steps", Replace("duration_s = 60.0", "duration_s = 86400.0\nphysics_dt_s = 0.0005"), "physics_dt_s", "physics steps in the run"),
    case("too_many_random_obstacles", Append("[random_obstacles]\ncount = 150000\nkind = \"cylinder\"\nradius_m = 0.4"), "random_obstacles.count", "at most 10000 obstacles"),
    case("planner_at_its_limits", Append("[planner]\nparticles = 1000\niterations = 1000\nsegments = 1000\nn_inter = 32"), "planner", "particles × planner.iterations × planner.segments must be at most 1000000"),
    case("planner_particles_over_limit", Append("[planner]\nparticles = 1001"), "planner.particles", "at most 1000"),
    case("endless_dodge_horizon", Append("[avoidance]\ndodge_horizon_s = 1e300"), "avoidance.dodge_horizon_s", "at most 60 s"),
    case("observer_alpha_beyond_one", Append("[leader_follower]\nobserver_alpha = 1.5"), "leader_follower.observer_alpha", "within (0, 1)"),
    case("unknown_leader_follower_key", Append("[leader_follower]\nobserver_gamma = 1.0"), "leader_follower", "unknown field"),
    case("filter_gain_above_one", Append("[sensing]\nfilter_gain = 1.5"), "sensing.filter_gain", "(0, 1]"),
    case("empty_name", Replace("name = \"base\"", "name = \"  \""), "name", "empty"),
    // Bounds.
    case("bounds_min_equals_max", Top("bounds = { min = [-10.0, -10.0, 5.0], max = [10.0, 10.0, 5.0] }"), "bounds.max[2]", "greater"),
    case("bounds_min_above_max", Top("bounds = { min = [10.0, -10.0, 0.0], max = [-10.0, 10.0, 12.0] }"), "bounds.max[0]", "greater"),
    case("bounds_missing_max", Top("bounds = { min = [-10.0, -10.0, 0.0] }"), "bounds.max", "missing"),
    // Starts.
    case("hunter_outside_bounds", Replace("start = [6.0, -6.0, 5.0]", "start = [6.0, -16.0, 5.0]"), "hunters[3].start", "outside"),
    case("bounds_under_a_start", Top("bounds = { min = [-10.0, -10.0, 0.0], max = [5.0, 10.0, 12.0] }"), "hunters[0].start", "outside the bounds (bounds.min"),
    case("body_radius_puts_start_in_obstacle", Append("[vehicle]\nbody_radius_m = 5.0"), "hunters[0].start", "vehicle.body_radius_m"),
    case("target_below_ground", Replace("start = [2.0, 0.0, 5.0]", "start = [2.0, 0.0, -1.0]"), "target.start", "outside"),
    case("hunter_inside_obstacle", Replace("start = [6.0, 6.0, 5.0]", "start = [2.6, 2.4, 5.0]"), "hunters[0].start", "inside obstacles[0]"),
    case("two_hunters_too_close", Replace("start = [-6.0, 6.0, 5.0]", "start = [6.3, 6.0, 5.0]"), "hunters[1].start", "two body radii"),
    case("hunter_and_target_too_close", Replace("start = [2.0, 0.0, 5.0]", "start = [6.0, 6.2, 5.0]"), "target.start", "two body radii"),
    case("waypoint_outside_bounds", Replace("{ kind = \"circle\", center = [0.0, 0.0, 5.0], radius_m = 2.0, speed_mps = 0.1 }", "{ kind = \"waypoints\", points = [[0.0, 0.0, 5.0], [0.0, 30.0, 5.0]], speed_mps = 0.5 }"), "target.behaviour.points[1]", "outside"),
    // Hunter count (more than the capacity needs a generated file: see `more_hunters_than_capacity`).
    case("zero_hunters", Whole("name = \"none\"\nhunters = []\n[target]\nstart = [0.0, 0.0, 5.0]\n"), "hunters", "at least one"),
    // Unknown kinds and keys.
    case("unknown_obstacle_kind", Replace("kind = \"cylinder\"", "kind = \"cube\""), "obstacles[0].kind", "unknown variant `cube`"),
    case("unknown_behaviour_kind", Replace("kind = \"circle\"", "kind = \"spiral\""), "target.behaviour.kind", "unknown variant `spiral`"),
    case("unknown_mode", Top("mode = \"turbo\""), "mode", "unknown variant `turbo`"),
    case("unknown_downwash_model", Append("[downwash]\nmodel = \"strong\""), "downwash.model", "unknown variant `strong`"),
    case("unknown_top_level_key", Top("colour = \"red\""), "colour", "unknown field `colour`"),
    case("unknown_nested_key", Append("[planner]\nparticels = 3"), "planner.particels", "unknown field `particels`"),
    case("unknown_key_in_hunter", Replace("start = [6.0, 6.0, 5.0]", "start = [6.0, 6.0, 5.0]\nspeed = 1.0"), "hunters[0].speed", "unknown field `speed`"),
    case("unknown_key_in_behaviour", Replace("speed_mps = 0.1", "speed_mps = 0.1, spin = 1.0"), "target.behaviour.spin", "unknown field `spin`"),
    case("height_on_a_sphere", Replace("kind = \"cylinder\"\ncenter = [2.5, 2.5]", "kind = \"sphere\"\ncenter = [2.5, 2.5, 5.0]"), "obstacles[0].height_m", "unknown field `height_m`"),
    // Wrong types and shapes.
    case("string_for_number", Append("[vehicle]\nmass_kg = \"1.5\""), "vehicle.mass_kg", "invalid type"),
    case("string_for_integer", Replace("seed = 7", "seed = \"seven\""), "seed", "invalid type"),
    case("negative_seed", Replace("seed = 7", "seed = -7"), "seed", "invalid value"),
    case("integer_overflows_u32", Append("[vehicle]\nrotors = 5000000000"), "vehicle.rotors", "invalid value"),
    case("table_for_array", Replace("start = [6.0, 6.0, 5.0]", "start = { x = 6.0 }"), "hunters[0].start", "invalid type"),
    case("short_start_array", Replace("start = [6.0, 6.0, 5.0]", "start = [6.0, 6.0]"), "hunters[0].start", "length"),
    // Inside a `kind` table (an obstacle, the target's behaviour) the field is named too.
    case("xyz_for_cylinder_center", Replace("center = [2.5, 2.5]", "center = [2.5, 2.5, 0.0]"), "obstacles[0].center", "length"),
    case("string_for_obstacle_radius", Replace("radius_m = 0.5", "radius_m = \"big\""), "obstacles[0].radius_m", "invalid type"),
    case("xy_for_circle_center", Replace("center = [0.0, 0.0, 5.0]", "center = [0.0, 0.0]"), "target.behaviour.center", "length"),
    case("kind_not_a_string", Replace("kind = \"cylinder\"", "kind = 3"), "obstacles[0].kind", "string"),
    // Missing required keys.
    case("missing_target_start", Replace("start = [2.0, 0.0, 5.0]\n", ""), "target.start", "missing field"),
    case("missing_target", Replace("[target]\nstart = [2.0, 0.0, 5.0]\nbehaviour = { kind = \"circle\", center = [0.0, 0.0, 5.0], radius_m = 2.0, speed_mps = 0.1 }\n", ""), "target", "missing field `target`"),
    case("missing_hunters", Whole("name = \"t\"\n[target]\nstart = [0.0, 0.0, 5.0]\n"), "hunters", "missing field"),
    case("missing_behaviour_radius", Replace("radius_m = 2.0, ", ""), "target.behaviour.radius_m", "missing field"),
    case("missing_obstacle_kind", Replace("kind = \"cylinder\"\n", ""), "obstacles[0].kind", "missing field"),
    case("empty_file", Whole(""), "name", "missing field"),
    case("comment_only_file", Whole("# nothing here\n\n"), "name", "missing field"),
    // Faults.
    case("fault_unknown_hunter", Append("[[faults]]\nagent = \"hunter-4\"\nat_s = 1.0"), "faults[0].agent", "hunter-4"),
    case("fault_unknown_agent", Append("[[faults]]\nagent = \"world\"\nat_s = 1.0\n[[faults]]\nagent = \"drone-1\"\nat_s = 2.0"), "faults[1].agent", "drone-1"),
    case("fault_zero_padded_hunter", Append("[[faults]]\nagent = \"hunter-01\"\nat_s = 1.0"), "faults[0].agent", "hunter-01"),
    case("fault_signed_hunter", Append("[[faults]]\nagent = \"hunter-+1\"\nat_s = 1.0"), "faults[0].agent", "hunter-+1"),
    case("fault_after_the_end", Append("[[faults]]\nagent = \"coordinator\"\nat_s = 61.0"), "faults[0].at_s", "duration_s"),
    case("fault_at_the_start", Append("[[faults]]\nagent = \"hunter-1\"\nat_s = 0.0"), "faults[0].at_s", "duration_s"),
    case("fault_at_the_end", Append("[[faults]]\nagent = \"hunter-1\"\nat_s = 60.0"), "faults[0].at_s", "duration_s"),
    // Random obstacles (resolved before validation).
    case("random_obstacles_unknown_kind", Append("[random_obstacles]\ncount = 2\nkind = \"cone\"\nradius_m = 0.4"), "random_obstacles.kind", "unknown variant `cone`"),
    case("random_obstacles_zero_radius", Append("[random_obstacles]\ncount = 2\nkind = \"cylinder\"\nradius_m = 0.0"), "random_obstacles.radius_m", "> 0"),
    case("random_obstacles_negative_clearance", Append("[random_obstacles]\ncount = 2\nkind = \"cylinder\"\nradius_m = 0.4\nclearance_m = -1.0"), "random_obstacles.clearance_m", ">= 0"),
    case("random_obstacles_huge_radius", Append("[random_obstacles]\ncount = 2\nkind = \"sphere\"\nradius_m = 1e308"), "random_obstacles.radius_m", "do not fit"),
    case("random_obstacles_huge_bounds", Whole("name = \"t\"\nbounds = { min = [-1e308, -1e308, 0.0], max = [1e308, 1e308, 12.0] }\n[[hunters]]\nstart = [6.0, 6.0, 5.0]\n[target]\nstart = [2.0, 0.0, 5.0]\n[random_obstacles]\ncount = 2\nkind = \"cylinder\"\nradius_m = 0.4\n"), "bounds", "too large"),
    case("random_obstacles_too_many", Append("[random_obstacles]\ncount = 500\nkind = \"cylinder\"\nradius_m = 0.4"), "random_obstacles.count", "fit"),
    // TOML syntax: the key is the line.
    case("syntax_double_equals", Replace("seed = 7", "seed = = 7"), "line 2", "expected"),
    case("syntax_unclosed_table_header", Replace("[target]", "[target"), "line 17", "unclosed table"),
    case("syntax_unclosed_array", Whole("name = \"t\"\nseed = 1\nduration_s = [1.0\n"), "line 3", "unclosed array"),
    case("syntax_error_at_line_start", Whole("name = \"t\"\n= 3\n"), "line 2", "keys cannot be empty"),
    case("syntax_duplicate_key", Replace("seed = 7", "seed = 7\nseed = 8"), "line 3", "duplicate key"),
    case("syntax_duplicate_table", Append("[target]\nstart = [0.0, 0.0, 5.0]"), "line 27", "duplicate key"),
    case("syntax_unterminated_string", Replace("name = \"base\"", "name = \"base"), "line 1", "string"),
];

/// The text of a case: BASE with its edit applied.
fn text(case: &Case) -> String {
    match case.edit {
        Top(top) => format!("{top}\n{BASE}"),
        Append(tail) => format!("{BASE}\n{tail}\n"),
        Replace(from, to) => {
            assert_eq!(
                BASE.matches(from).count(),
                1,
                "case {}: {from:?} must occur once in BASE",
                case.name
            );
            BASE.replacen(from, to, 1)
        }
        Whole(text) => text.to_string(),
    }
}

/// Everything wrong with the output of a command that should have rejected `file` for `key`.
fn check_rejected(out: &Output, file: &str, key: &str, reason: &str) -> Vec<String> {
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let mut problems = Vec::new();
    if out.status.code() != Some(2) {
        problems.push(format!("exit status {:?}, want 2", out.status));
    }
    if stderr.contains("panicked")
        || stderr.contains("RUST_BACKTRACE")
        || stderr.contains("stack backtrace")
    {
        problems.push("stderr shows a panic".into());
    }
    if !stdout.trim().is_empty() {
        problems.push(format!("stdout is not empty: {:?}", stdout.trim()));
    }
    let line = stderr.trim();
    if line.lines().count() != 1 {
        problems.push(format!("stderr has {} lines, want 1", line.lines().count()));
    }
    // `error: <file>: <key>: <reason>`
    match line
        .strip_prefix("error: ")
        .and_then(|l| l.strip_prefix(file))
        .and_then(|l| l.strip_prefix(": "))
    {
        None => problems.push(format!("stderr does not start with `error: {file}: `")),
        Some(rest) => match rest.split_once(": ") {
            None => problems.push("no `<key>: <reason>` after the file".into()),
            Some((got_key, got_reason)) => {
                if !got_key.contains(key) {
                    problems.push(format!("key {got_key:?} does not name {key:?}"));
                }
                if !got_reason.to_lowercase().contains(&reason.to_lowercase()) {
                    problems.push(format!("reason {got_reason:?} does not say {reason:?}"));
                }
            }
        },
    }
    if !problems.is_empty() {
        problems.push(format!("stderr was: {stderr:?}"));
    }
    problems
}

/// `swarmhunt validate FILE` and `swarmhunt run FILE --out DIR` both reject `file` for `key`;
/// `run` leaves no run folder. Returns what went wrong.
fn both_reject(file: &Path, key: &str, reason: &str, out_dir: &Path) -> Vec<String> {
    let f = file.to_str().expect("temp paths are UTF-8");
    let mut problems: Vec<String> = check_rejected(
        &support::run_swarmhunt(&["validate", f], LIMIT),
        f,
        key,
        reason,
    )
    .into_iter()
    .map(|p| format!("validate: {p}"))
    .collect();
    let o = out_dir.to_str().expect("temp paths are UTF-8");
    let run = support::run_swarmhunt(&["run", f, "--out", o, "--quiet"], LIMIT);
    problems.extend(
        check_rejected(&run, f, key, reason)
            .into_iter()
            .map(|p| format!("run: {p}")),
    );
    if out_dir.exists() {
        problems.push(format!("run: created the run folder {o}"));
    }
    problems
}

fn assert_no_problems(problems: &[String]) {
    assert!(
        problems.is_empty(),
        "{} problem(s):\n{}",
        problems.len(),
        problems.join("\n")
    );
}

#[test]
fn base_scenario_is_valid() {
    let tmp = TempDir::new("bad-input-base");
    let file = tmp.join("base.toml");
    std::fs::write(&file, BASE).expect("write base");
    let out = support::run_swarmhunt(&["validate", file.to_str().unwrap()], LIMIT);
    assert_eq!(
        out.status.code(),
        Some(0),
        "the base of the bad-input cases must be valid; stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn every_malformed_scenario_is_rejected_with_one_line() {
    let tmp = TempDir::new("bad-input");
    let mut problems = Vec::new();
    for (i, case) in CASES.iter().enumerate() {
        assert!(
            CASES[..i].iter().all(|c| c.name != case.name),
            "two cases named {}",
            case.name
        );
        let file = tmp.join(&format!("{}.toml", case.name));
        std::fs::write(&file, text(case)).expect("write case");
        let out_dir = tmp.join(&format!("{}-run", case.name));
        problems.extend(
            both_reject(&file, case.key, case.reason, &out_dir)
                .into_iter()
                .map(|p| format!("{}: {p}", case.name)),
        );
    }
    assert_no_problems(&problems);
}

#[test]
fn more_hunters_than_capacity() {
    // Hunters on a 1 m grid in the lower left quarter: clear of each other, the target and the
    // obstacle, so only the count is wrong.
    let scenario = |n: usize| {
        assert!(n <= 16 * 8, "the grid holds 128 hunters");
        let mut s = String::from("name = \"crowd\"\n");
        for i in 0..n {
            let (x, y) = (-9.0 + (i % 16) as f64, -9.0 + (i / 16) as f64);
            s += &format!("[[hunters]]\nstart = [{x:.1}, {y:.1}, 5.0]\n");
        }
        s + "[target]\nstart = [2.0, 0.0, 5.0]\n"
    };
    let max = swarmhunt_shared::MAX_HUNTERS;
    let tmp = TempDir::new("bad-input-crowd");

    let full = tmp.join("full.toml");
    std::fs::write(&full, scenario(max)).expect("write");
    let out = support::run_swarmhunt(&["validate", full.to_str().unwrap()], LIMIT);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{max} hunters fit; stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );

    let over = tmp.join("over.toml");
    std::fs::write(&over, scenario(max + 1)).expect("write");
    assert_no_problems(&both_reject(
        &over,
        "hunters",
        &format!("at most {max}"),
        &tmp.join("run"),
    ));
}

#[test]
fn missing_file() {
    let tmp = TempDir::new("bad-input-missing");
    let file = tmp.join("does-not-exist.toml");
    assert_no_problems(&both_reject(
        &file,
        "scenario",
        "no such file",
        &tmp.join("run"),
    ));
}

#[test]
fn unknown_builtin_name() {
    let tmp = TempDir::new("bad-input-name");
    let out = support::run_swarmhunt(&["validate", "scenario9"], LIMIT);
    let mut problems = check_rejected(&out, "scenario9", "scenario", "not a built-in");
    let run_dir = tmp.join("run");
    let run = support::run_swarmhunt(
        &["run", "scenario9", "--out", run_dir.to_str().unwrap()],
        LIMIT,
    );
    problems.extend(check_rejected(
        &run,
        "scenario9",
        "scenario",
        "not a built-in",
    ));
    if run_dir.exists() {
        problems.push("run created its folder".into());
    }
    assert_no_problems(&problems);
}

#[test]
fn directory_instead_of_file() {
    let tmp = TempDir::new("bad-input-dir");
    assert_no_problems(&both_reject(
        tmp.path(),
        "file",
        "cannot read",
        &tmp.join("run"),
    ));
}

#[test]
fn file_that_is_not_utf8() {
    let tmp = TempDir::new("bad-input-utf8");
    let file = tmp.join("latin1.toml");
    std::fs::write(&file, b"name = \"caf\xe9\"\n").expect("write");
    assert_no_problems(&both_reject(&file, "file", "UTF-8", &tmp.join("run")));
}

#[test]
fn deeply_nested_arrays() {
    // The parser's recursion limit, not the stack, must end this.
    let tmp = TempDir::new("bad-input-deep");
    let file = tmp.join("deep.toml");
    let depth = 100_000;
    std::fs::write(
        &file,
        format!(
            "name = \"deep\"\nx = {}{}\n",
            "[".repeat(depth),
            "]".repeat(depth)
        ),
    )
    .expect("write");
    assert_no_problems(&both_reject(&file, "line 2", "recursion", &tmp.join("run")));
}

#[test]
fn every_builtin_and_shipped_scenario_is_valid() {
    let mut problems = Vec::new();
    let mut check = |what: &str| {
        let out = support::run_swarmhunt(&["validate", what], LIMIT);
        let stdout = String::from_utf8_lossy(&out.stdout);
        if out.status.code() != Some(0) || !stdout.starts_with("ok: ") {
            problems.push(format!(
                "{what}: exit {:?}, stdout {:?}, stderr {:?}",
                out.status,
                stdout.trim(),
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
    };
    for (name, _) in swarmhunt_shared::scenario::BUILTIN {
        check(name);
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch/scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no scenario files in {}", dir.display());
    for file in &files {
        check(file.to_str().expect("UTF-8 path"));
    }
    assert_no_problems(&problems);
}

/// `swarmhunt run` flags that cannot do what they say are refused with one line and exit 2,
/// before anything runs.
#[test]
fn impossible_run_flags_are_refused() {
    let tmp = TempDir::new("bad-flags");
    for (flags, expect) in [
        (
            &["--kill", "random:1000"][..],
            "each hunter dies once at most",
        ),
        (
            &["--kill", "hunter-1@0.04"][..],
            "before the first control period ends",
        ),
        (&["--deadline-ms", "0"][..], "--deadline-ms"),
        // Placements across hosts, refused before any host is asked (none answers here).
        (
            &["--hosts", "b=tcp/127.0.0.1:9", "--place", "worlds@b"][..],
            "--place: `worlds@b` is not world@HOST",
        ),
        (
            &["--hosts", "b=tcp/127.0.0.1:9", "--place", "world@c"][..],
            "no host `c` in --hosts",
        ),
        (
            &[
                "--hosts",
                "b=tcp/127.0.0.1:9,c=tcp/127.0.0.1:10",
                "--place",
                "hunter-0..3@b",
            ][..],
            "host `c` has no agent placed on it",
        ),
        (&["--place", "world@b"][..], "--place: needs --hosts"),
    ] {
        let out_dir = tmp.join("run");
        let out_arg = out_dir.to_str().expect("utf-8").to_string();
        let mut args = vec!["run", "scenario2", "-q", "--out", &out_arg];
        args.extend_from_slice(flags);
        let out = support::run_swarmhunt(&args, Duration::from_secs(60));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flags:?}: {stderr}");
        assert!(stderr.contains(expect), "{flags:?}: {stderr}");
        assert!(!out_dir.exists(), "{flags:?}: a run folder was made");
    }
}

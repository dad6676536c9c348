//! The uncertainty models of issue 29 flown for real: sensing noise, missed detections, latency,
//! an own-state bias, lossy and late links, and wind, all at once, still give the same run as
//! processes over iceoryx2 as in one process; every new key refuses a bad value with one line
//! naming it; and a team holds its formation in a steady wind.

use std::path::Path;
use std::time::Duration;

use crate::support::{RunGuard, TempDir, assert_nothing_left, run_ok, run_swarmhunt, summary};

const LIMIT: Duration = Duration::from_secs(240);

/// Every source of uncertainty on, on top of scenario2.
const EVERYTHING: &str = r#"
[sensing]
noise_m = 0.05
velocity_noise_mps = 0.05
dropout = 0.1
delay_s = 0.1
own_noise_m = 0.03
own_bias_m = 0.05
own_bias_tau_s = 10.0

[links]
state_loss = 0.2
state_delay_s = 0.3
assign_loss = 0.1
assign_delay_s = 0.2

[wind]
mean_mps = [1.5, 0.5, 0.0]
gust_mps = 0.8
gust_tau_s = 2.0
"#;

/// scenario2 with `extra` appended, written to `dir/name.toml`.
fn scenario2_with(dir: &Path, name: &str, extra: &str) -> String {
    let text = swarmhunt_shared::scenario::builtin("scenario2").expect("scenario2");
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, format!("{text}\n{extra}")).expect("scenario file");
    path.to_str().expect("utf-8").to_string()
}

fn fly(scenario: &str, transport: &str, out: &Path) {
    run_ok(
        &[
            "run",
            scenario,
            "--transport",
            transport,
            "--mode",
            "lockstep",
            "--quiet",
            "--no-report",
            "--out",
            out.to_str().expect("utf-8"),
        ],
        LIMIT,
    );
}

#[test]
fn with_every_uncertainty_on_the_swarm_flies_byte_identical_to_in_process_and_to_itself() {
    let tmp = TempDir::new("uncertainty-identical");
    let file = scenario2_with(tmp.path(), "everything", EVERYTHING);
    let (ipc, inproc, again) = (tmp.join("ipc"), tmp.join("inproc"), tmp.join("again"));
    let _guard = RunGuard::new(&ipc);
    fly(&file, "ipc", &ipc);
    fly(&file, "inproc", &inproc);
    fly(&file, "inproc", &again);
    for f in ["trajectory.csv", "vertices.csv", "obstacles.csv"] {
        let read = |d: &Path| std::fs::read(d.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(
            read(&ipc) == read(&inproc),
            "{f} differs between ipc and in process"
        );
        assert!(
            read(&inproc) == read(&again),
            "{f} differs between two runs"
        );
    }
    // The links did lose messages, and each hunter process counted its own.
    let lost: u64 = (0..4)
        .map(|i| {
            let text = std::fs::read(ipc.join(format!("agents/hunter-{i}.json"))).expect("stats");
            let v: serde_json::Value = serde_json::from_slice(&text).expect("json");
            v["lost_by_link"]["states"].as_u64().unwrap_or(0)
        })
        .sum();
    // 4 hunters × 3 neighbours × 600 ticks, a fifth of it lost.
    assert!((1000..2000).contains(&lost), "{lost} states lost");
    // And the run still differs from the ideal one: the models act.
    let ideal = tmp.join("ideal");
    fly("scenario2", "inproc", &ideal);
    let t = |d: &Path| std::fs::read(d.join("trajectory.csv")).expect("trajectory");
    assert!(t(&ideal) != t(&inproc));
    assert_nothing_left(&ipc);
}

#[test]
fn a_bad_value_of_any_uncertainty_key_exits_2_naming_it() {
    let tmp = TempDir::new("uncertainty-bad");
    for (n, (section, line, key)) in [
        ("sensing", "dropout = 1.5", "sensing.dropout"),
        ("sensing", "dropout = -0.1", "sensing.dropout"),
        ("sensing", "delay_s = -1.0", "sensing.delay_s"),
        ("sensing", "delay_s = 60.0", "sensing.delay_s"),
        ("sensing", "own_noise_m = -0.1", "sensing.own_noise_m"),
        (
            "sensing",
            "own_velocity_noise_mps = -1.0",
            "sensing.own_velocity_noise_mps",
        ),
        ("sensing", "own_bias_m = -0.1", "sensing.own_bias_m"),
        ("sensing", "own_bias_tau_s = 0.0", "sensing.own_bias_tau_s"),
        ("links", "state_loss = 2.0", "links.state_loss"),
        ("links", "state_delay_s = -0.1", "links.state_delay_s"),
        ("links", "assign_loss = -0.5", "links.assign_loss"),
        ("links", "assign_delay_s = 9.0", "links.assign_delay_s"),
        ("links", "lossy = 0.1", "lossy"),
        ("wind", "mean_mps = [1.0, nan, 0.0]", "wind.mean_mps[1]"),
        ("wind", "mean_mps = [1.0, 0.0]", "wind.mean_mps"),
        ("wind", "gust_mps = -1.0", "wind.gust_mps"),
        ("wind", "gust_tau_s = 0.0", "wind.gust_tau_s"),
    ]
    .into_iter()
    .enumerate()
    {
        let file = scenario2_with(
            tmp.path(),
            &format!("bad{n}"),
            &format!("[{section}]\n{line}\n"),
        );
        let out = run_swarmhunt(&["validate", &file], Duration::from_secs(30));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{line}: {err}");
        assert_eq!(err.lines().count(), 1, "{line}: {err}");
        assert!(err.contains(key), "{line}: {err}");
    }
}

#[test]
fn a_team_in_a_steady_wind_holds_its_formation_within_the_capture_tolerance() {
    let tmp = TempDir::new("uncertainty-wind");
    // A stiff wind and a drag that makes it bite: 4 m/s at 0.5 N·s/m is 2 N, an eighth of
    // the weight, steady, which the velocity loop's integrator has to carry.
    let file = scenario2_with(
        tmp.path(),
        "windy",
        "[wind]\nmean_mps = [4.0, -2.0, 0.0]\n\n[vehicle]\ndrag_coeff = 0.5\n",
    );
    let dir = tmp.join("run");
    run_ok(
        &[
            "run",
            &file,
            "--transport",
            "inproc",
            "--quiet",
            "--no-report",
            "--out",
            dir.to_str().expect("utf-8"),
        ],
        LIMIT,
    );
    let s = summary(&dir);
    assert_eq!(s["captured"], true, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    let tolerance = swarmhunt_shared::scenario::FormationCfg::default().capture_tolerance_m;
    let worst = s["encirclement_error_m"]["max"]
        .as_f64()
        .expect("max error");
    assert!(
        worst <= tolerance,
        "{worst} m off its vertex, tolerance {tolerance} m"
    );
}

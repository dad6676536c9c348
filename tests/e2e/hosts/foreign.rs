//! A program of a host operator's own as an agent placed on that host: `swarmhunt host --agent
//! hunter-3=COMMAND` allows it, the launcher's `--place hunter-3@b` only names the place.

use std::time::Duration;

use super::{NetHost, assert_host_clean, fly, ok};
use crate::python_agents::{example, python};
use crate::support::{RunGuard, TempDir, assert_nothing_left, summary};

/// Host b runs hunter-3 with the example Python hunter its operator allowed; the run captures,
/// and the Python hunter's log and statistics come back as a Rust hunter's do.
#[test]
fn a_host_runs_a_python_hunter_its_operator_allowed() {
    if !super::netns_available() {
        return;
    }
    let Some(py) = python() else { return };
    let tmp = TempDir::new("hosts-python");
    let dir = tmp.join("run");
    let net = NetHost::new();
    let allowed = format!("hunter-3={}", example(&py));
    let mut host = net.serve_with(
        &tmp.join("host.log"),
        &net.endpoint(),
        &["--agent", &allowed],
    );
    let _guard = RunGuard::new(&dir);
    let hosts = format!("b={}", net.endpoint());
    let out = fly(
        &[
            "run",
            "scenario2",
            "--hosts",
            &hosts,
            "--place",
            "hunter-3@b",
        ],
        &dir,
    );
    ok(&out);
    let s = summary(&dir);
    assert_eq!(s["captured"], true, "{s:#}");
    assert_eq!(s["rejected_messages"], 0, "{s:#}");
    let log = std::fs::read_to_string(dir.join("agents/hunter-3.log")).expect("its log");
    // The Python hunter says its pid as it joins (a Rust hunter does not).
    assert!(
        log.contains("hunter-3 joined run") && log.contains("ticks, pid "),
        "{log}"
    );
    let stats: serde_json::Value = serde_json::from_slice(
        &std::fs::read(dir.join("agents/hunter-3.json")).expect("its statistics"),
    )
    .expect("JSON");
    assert!(stats["ticks"].as_u64() > Some(500), "{stats}");
    assert!(
        host.ended_within(Duration::from_secs(10)),
        "the host did not end"
    );
    assert_nothing_left(&dir);
    assert_host_clean(&net, &dir, 0);
}

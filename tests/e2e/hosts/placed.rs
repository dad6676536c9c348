//! The world and the coordinator placed on hosts (`--place world@b`, `coordinator@c`): the hub
//! passes on between hosts what one writes and another reads, the launcher watches a world it
//! does not run, and the run folder is whole.

use std::time::{Duration, Instant};

use serde_json::Value;

use super::{
    NetHost, TRAJECTORY_FILES, assert_host_clean, assert_scenario2_as_in_process, finish_run, fly,
    ok, serve_b_and_c, start_run,
};
use crate::support::{
    RunGuard, TempDir, assert_nothing_left, events, first_event, last_assignment, pids, summary,
};

#[test]
fn the_world_on_one_host_and_the_coordinator_on_another_fly_byte_identical_to_inproc() {
    if !super::netns_available() {
        return;
    }
    let tmp = TempDir::new("hosts-placed");
    let (ipc, inproc) = (tmp.join("across"), tmp.join("inproc"));
    let ((b, mut hb), (c, mut hc), hosts) = serve_b_and_c(&tmp);
    let _guard = RunGuard::new(&ipc);
    // Most messages cross a link, and the hub passes many on: the tick from b to c and here,
    // c's hunters' observations from b to c, their commands from c to b, c's assignment to b.
    let out = fly(
        &[
            "run",
            "scenario2",
            "--mode",
            "lockstep",
            "--hosts",
            &hosts,
            "--place",
            "world@b",
            "--place",
            "coordinator@c",
            "--place",
            "hunter-1@b",
            "--place",
            "hunter-2..3@c",
        ],
        &ipc,
    );
    ok(&out);
    // The world's files came back from b.
    assert_scenario2_as_in_process(&ipc, &inproc, &TRAJECTORY_FILES);
    // Its events and the coordinator's came as they were written: the summary, made from
    // them here, tells the hunt the in-process run tells.
    let (across, alone) = (summary(&ipc), summary(&inproc));
    assert_eq!(across["captured"], true, "{across:#}");
    for key in ["capture_time_s", "collisions", "min_separation_m"] {
        assert_eq!(across[key], alone[key], "{key}");
    }
    let ev = events(&ipc);
    let count = |kind: &str| ev.iter().filter(|e| e["event"] == kind).count();
    let alone_ev = events(&inproc);
    let alone_count = |kind: &str| alone_ev.iter().filter(|e| e["event"] == kind).count();
    for kind in ["assignment", "capture"] {
        assert!(count(kind) > 0, "no `{kind}` event came back");
        assert_eq!(count(kind), alone_count(kind), "`{kind}` events");
    }
    assert_eq!(
        count("start"),
        1,
        "the launcher's own events are there, once"
    );
    // pids.json names the remote world and coordinator; their statistics came back.
    let started: Vec<String> = pids(&ipc).into_iter().map(|(n, _)| n).collect();
    assert!(started.contains(&"world".to_string()) && started.contains(&"coordinator".to_string()));
    for agent in ["world", "coordinator", "hunter-1", "hunter-3"] {
        // Statistics, and the output a host keeps of the agents it ran (the launcher keeps none).
        for file in [format!("{agent}.json"), format!("{agent}.log")] {
            assert!(
                ipc.join("agents").join(&file).is_file(),
                "agents/{file} was not gathered"
            );
        }
    }
    assert!(
        !ipc.join("agents/hunter-0.log").exists(),
        "hunter-0 ran here"
    );
    // latency.json is the world's, with the bridge hop in every direction added.
    let latency: Value =
        serde_json::from_slice(&std::fs::read(ipc.join("latency.json")).expect("latency.json"))
            .expect("json");
    let hops = &latency["hops"];
    assert!(hops["tick_round_trip"].is_object(), "{latency:#}");
    for dir in ["b->launcher", "launcher->b", "c->launcher", "launcher->c"] {
        let count = &hops["bridge_delivery"]["per_agent"][dir]["count"];
        assert!(
            count.as_u64().unwrap_or(0) > 100,
            "bridge_delivery {dir}: {latency:#}"
        );
    }
    for (h, host) in [(&b, &mut hb), (&c, &mut hc)] {
        assert!(
            host.ended_within(Duration::from_secs(10)),
            "{} did not end",
            h.name
        );
    }
    assert_nothing_left(&ipc);
    assert_host_clean(&b, &ipc, 0);
    assert_host_clean(&c, &ipc, 1);
}

/// A death on one host seen by the world on another (its token goes from c through the hub to
/// b), and a remote coordinator killed and restarted on its host.
#[test]
fn with_the_world_remote_a_hunter_and_the_coordinator_killed_on_a_third_host_are_handled() {
    if !super::netns_available() {
        return;
    }
    let tmp = TempDir::new("hosts-placed-kill");
    let dir = tmp.join("run");
    let ((b, _hb), (c, _hc), hosts) = serve_b_and_c(&tmp);
    let _guard = RunGuard::new(&dir);
    let out = fly(
        &[
            "run",
            "scenario2",
            "--hosts",
            &hosts,
            "--place",
            "world@b",
            "--place",
            "coordinator@c",
            "--place",
            "hunter-2..3@c",
            "--kill",
            "hunter-3@5",
            "--kill",
            "coordinator@8",
            "--respawn-after",
            "3",
        ],
        &dir,
    );
    ok(&out);
    let s = summary(&dir);
    let fault = s["faults"]
        .as_array()
        .and_then(|f| f.iter().find(|f| f["agent"] == "hunter-3"))
        .unwrap_or_else(|| panic!("no fault of hunter-3: {s:#}"));
    let latency = fault["detection_latency"]["sim_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("undetected: {fault:#}"));
    assert!(
        latency <= 3.0 * 0.1 + 1e-9,
        "detected {latency} s after the kill"
    );
    assert!(fault["reformation"].is_object(), "{fault:#}");
    let ev = events(&dir);
    let at = |e: &Value| e["t"].as_f64().expect("t");
    let lost = first_event(&ev, "lost", "hunter-3").expect("lost");
    let without = ev
        .iter()
        .find(|e| e["event"] == "assignment" && at(e) >= at(lost))
        .expect("an assignment after the loss");
    assert_eq!(
        without["live"],
        serde_json::json!(["hunter-0", "hunter-1", "hunter-2"])
    );
    let back = first_event(&ev, "respawn", "coordinator").expect("the coordinator restarted");
    assert!(
        ev.iter()
            .any(|e| e["event"] == "resume" && at(e) >= at(back)),
        "the restarted coordinator resumed on c"
    );
    let (live, _) = last_assignment(&ev);
    assert_eq!(live, ["hunter-0", "hunter-1", "hunter-2", "hunter-3"]);
    assert_eq!(s["captured"], true, "{s:#}");
    assert_eq!(s["collisions"], 0);
    assert_nothing_left(&dir);
    assert_host_clean(&b, &dir, 0);
    assert_host_clean(&c, &dir, 1);
}

/// The world's host cut off in real time: the run cannot go on without its world, so it ends
/// at once with a line that names the host; nothing is left here, and the host, which no
/// longer sees the launcher, stops and cleans up by itself.
#[test]
fn the_worlds_host_cut_off_ends_the_run_with_a_line_that_names_it() {
    if !super::netns_available() {
        return;
    }
    let tmp = TempDir::new("hosts-placed-cut");
    let dir = tmp.join("run");
    let net = NetHost::new();
    let mut host = net.serve(&tmp.join("host.log"));
    let _guard = RunGuard::new(&dir);
    let hosts = format!("b={}", net.endpoint());
    let args = [
        "run",
        "scenario2",
        "--mode",
        "realtime",
        "--hosts",
        &hosts,
        "--place",
        "world@b",
    ];
    let mut launcher = start_run(&args, &dir);
    // The world's events come from b as it writes them: once it has started, fly a while.
    let start = Instant::now();
    let world_started = || {
        std::fs::read_to_string(dir.join("events.jsonl")).is_ok_and(|t| t.contains("world_start"))
    };
    while !world_started() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the world never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_secs(2));
    net.cut();
    let cut = Instant::now();
    let (status, stderr) = finish_run(&mut launcher);
    let ended_after = cut.elapsed();
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("host `b`, which ran the world, is gone"),
        "{stderr}"
    );
    // Seen within the lease (1 s) and the stopping of the local agents (their grace, 1.5 s).
    assert!(
        ended_after < Duration::from_secs(10),
        "ended {ended_after:?} after the cut"
    );
    assert!(
        host.ended_within(Duration::from_secs(20)),
        "the cut-off host did not stop:\n{}",
        host.log_text()
    );
    assert_nothing_left(&dir);
    assert_host_clean(&net, &dir, 0);
}

/// Every agent on one host: the launcher runs none and still supervises, from the ticks its
/// bridge writes into its own shared memory, and writes the whole run folder.
#[test]
fn with_every_agent_on_a_host_the_launcher_supervises_a_run_byte_identical_to_inproc() {
    if !super::netns_available() {
        return;
    }
    let tmp = TempDir::new("hosts-placed-all");
    let (ipc, inproc) = (tmp.join("across"), tmp.join("inproc"));
    let net = NetHost::new();
    let mut host = net.serve(&tmp.join("b.log"));
    let _guard = RunGuard::new(&ipc);
    let hosts = format!("b={}", net.endpoint());
    let places = ["world@b", "coordinator@b", "hunter-0..3@b"];
    let mut args = vec!["run", "scenario2", "--mode", "lockstep", "--hosts", &hosts];
    for p in &places {
        args.extend(["--place", p]);
    }
    ok(&fly(&args, &ipc));
    assert_scenario2_as_in_process(&ipc, &inproc, &TRAJECTORY_FILES);
    assert_eq!(summary(&ipc)["captured"], true);
    assert!(
        host.ended_within(Duration::from_secs(10)),
        "the host did not end"
    );
    assert_nothing_left(&ipc);
    assert_host_clean(&net, &ipc, 0);
}

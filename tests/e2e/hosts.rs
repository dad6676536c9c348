//! One swarm across hosts: `swarmhunt host` runs in network namespaces joined to the test's own
//! by veth pairs (`ip netns`, as root), so everything between the launcher and a host crosses a
//! real TCP link through Zenoh. Each host gets its own shared-memory namespace (its own run id),
//! so nothing goes around the bridge. Every test removes its namespaces, links and processes,
//! pass or fail. Needs root and iproute2 (without them these tests are skipped, and said; the
//! attacks in `attacks` need neither: they use loopback).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::support::{
    RunGuard, TempDir, assert_nothing_left, events, first_event, last_assignment, ok, pids, run_id,
    run_swarmhunt, summary, swarmhunt,
};

mod attacks;
mod foreign;
mod placed;
mod quic;

const LIMIT: Duration = Duration::from_secs(180);

/// Whether these tests can run here: root and `ip` (crate::needs: a skip is said, or a
/// failure with `SWARMHUNT_REQUIRE_ALL=1`).
fn netns_available() -> bool {
    crate::needs::have(crate::needs::Tool::NetworkNamespaces)
}

fn ip(args: &[&str]) -> bool {
    Command::new("ip")
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// A network namespace with a veth link to this one: its end is `10.<a>.<b>.2`, ours `.1`.
struct NetHost {
    name: String,
    veth: String,
    addr: String,
}

impl NetHost {
    fn new() -> Self {
        static N: AtomicU32 = AtomicU32::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let pid = std::process::id();
        let tag = format!("{}{n}", pid % 100_000);
        let (name, veth, peer) = (format!("sh{tag}"), format!("shv{tag}"), format!("shp{tag}"));
        // A /24 per namespace from the test's pid and counter; 10.200.0.0/13 is left to tests.
        let k = (pid * 7 + n) % 2040;
        let subnet = format!("10.{}.{}", 200 + k / 255, k % 255);
        let addr = format!("{subnet}.2");
        let host = Self {
            name: name.clone(),
            veth: veth.clone(),
            addr: addr.clone(),
        };
        let steps: [&[&str]; 8] = [
            &["netns", "add", &name],
            &["link", "add", &veth, "type", "veth", "peer", "name", &peer],
            &["link", "set", &peer, "netns", &name],
            &["addr", "add", &format!("{subnet}.1/24"), "dev", &veth],
            &["link", "set", &veth, "up"],
            &[
                "-n",
                &name,
                "addr",
                "add",
                &format!("{addr}/24"),
                "dev",
                &peer,
            ],
            &["-n", &name, "link", "set", &peer, "up"],
            &["-n", &name, "link", "set", "lo", "up"],
        ];
        for step in steps {
            assert!(ip(step), "ip {} failed", step.join(" "));
        }
        host
    }

    fn endpoint(&self) -> String {
        format!("tcp/{}:7447", self.addr)
    }

    /// The processes inside the namespace.
    fn pids(&self) -> Vec<u32> {
        let out = Command::new("ip")
            .args(["netns", "pids", &self.name])
            .output()
            .expect("ip netns pids");
        String::from_utf8_lossy(&out.stdout)
            .split_whitespace()
            .filter_map(|p| p.parse().ok())
            .collect()
    }

    /// Deletes the link to the namespace: the host is cut off.
    fn cut(&self) {
        assert!(
            ip(&["link", "del", &self.veth]),
            "ip link del {}",
            self.veth
        );
    }

    /// Starts `swarmhunt host --once` inside; returns once it listens.
    fn serve(&self, log: &Path) -> HostProcess {
        self.serve_with(log, &self.endpoint(), &[])
    }

    /// Starts `swarmhunt host --once --listen ENDPOINT EXTRA…` inside; returns once it listens.
    fn serve_with(&self, log: &Path, endpoint: &str, extra: &[&str]) -> HostProcess {
        let mut command = Command::new("ip");
        command
            .args(["netns", "exec", &self.name])
            .arg(swarmhunt())
            .args(["host", "--once", "--listen", endpoint])
            // The namespace's address is no loopback one: tcp/ there must be asked for.
            .args(endpoint.starts_with("tcp/").then_some("--insecure"))
            .args(extra);
        HostProcess::start(command, log)
    }
}

impl Drop for NetHost {
    /// Nothing of the namespace is left: its processes are killed, then it and its link go.
    fn drop(&mut self) {
        for pid in self.pids() {
            let _ = nix::sys::signal::kill(
                nix::unistd::Pid::from_raw(pid as i32),
                nix::sys::signal::Signal::SIGKILL,
            );
        }
        let _ = ip(&["link", "del", &self.veth]);
        let _ = ip(&["netns", "del", &self.name]);
    }
}

/// A `swarmhunt host` process (killed on drop if it is still there).
struct HostProcess {
    child: Child,
    log: PathBuf,
}

impl HostProcess {
    /// Starts `command` (a `swarmhunt host`), its stderr into `log`; returns once it listens.
    fn start(mut command: Command, log: &Path) -> Self {
        let file = std::fs::File::create(log).expect("host log");
        let child = command
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(file)
            .spawn()
            .expect("start swarmhunt host");
        let proc = HostProcess {
            child,
            log: log.to_path_buf(),
        };
        let start = Instant::now();
        while !proc.log_text().contains("listening on") {
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "the host never listened:\n{}",
                proc.log_text()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        proc
    }

    fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Waits for it to end by itself (it serves one run).
    fn ended_within(&mut self, limit: Duration) -> bool {
        let start = Instant::now();
        while start.elapsed() < limit {
            if self.child.try_wait().ok().flatten().is_some() {
                return true;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        false
    }
}

impl Drop for HostProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn fly(args: &[&str], dir: &Path) -> std::process::Output {
    let mut all = args.to_vec();
    all.extend_from_slice(&[
        "--quiet",
        "--no-report",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    run_swarmhunt(&all, LIMIT)
}

/// Two hosts, `b` and `c`, each serving one run (their logs in `tmp`), and the `--hosts` value
/// that names them.
fn serve_b_and_c(tmp: &TempDir) -> ((NetHost, HostProcess), (NetHost, HostProcess), String) {
    let (b, c) = (NetHost::new(), NetHost::new());
    let (hb, hc) = (b.serve(&tmp.join("b.log")), c.serve(&tmp.join("c.log")));
    let hosts = format!("b={},c={}", b.endpoint(), c.endpoint());
    ((b, hb), (c, hc), hosts)
}

/// Starts `swarmhunt ARGS --quiet --no-report --out DIR` and goes on, its stderr kept for
/// [`finish_run`].
fn start_run(args: &[&str], dir: &Path) -> Child {
    let dir = dir.to_str().expect("utf-8");
    let mut all = args.to_vec();
    all.extend_from_slice(&["--quiet", "--no-report", "--out", dir]);
    crate::support::start(&all)
}

/// Waits for a run [`start_run`] started (killed after [`LIMIT`]): how it ended, and its stderr.
fn finish_run(launcher: &mut Child) -> (std::process::ExitStatus, String) {
    let status = crate::support::finish(launcher, LIMIT);
    let mut stderr = String::new();
    if let Some(mut e) = launcher.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut stderr);
    }
    (status, stderr)
}

/// The files of a run's trajectories: the UAVs', the obstacles', the formation's vertices.
const TRAJECTORY_FILES: [&str; 3] = ["trajectory.csv", "vertices.csv", "obstacles.csv"];

/// `scenario2` flown in process into `inproc` writes `files` byte for byte as the run in
/// `across` did.
fn assert_scenario2_as_in_process(across: &Path, inproc: &Path, files: &[&str]) {
    ok(&fly(&["run", "scenario2", "--transport", "inproc"], inproc));
    for f in files {
        let (a, b) = (across, inproc);
        let (x, y) = (std::fs::read(a.join(f)), std::fs::read(b.join(f)));
        let (x, y) = (x.expect(f), y.expect(f));
        assert!(
            x == y,
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// Host b's bridge statistics came back, and it moved the run's messages without a fault.
fn assert_host_bridge_moved_the_run(dir: &Path) {
    let bridge: Value = serde_json::from_slice(
        &std::fs::read(dir.join("agents/bridge-b.json")).expect("host bridge stats"),
    )
    .expect("json");
    assert!(
        bridge["frames_received"].as_u64().unwrap_or(0) > 1000,
        "{bridge}"
    );
    assert_eq!(bridge["batches_rejected"], 0);
    assert_eq!(bridge["write_errors"], 0);
}

/// Nothing of the run is left on the host: no process in its namespace (but none was left
/// there by the test itself), no shared memory under its own run id, no files folder.
fn assert_host_clean(net: &NetHost, dir: &Path, slot: usize) {
    let start = Instant::now();
    while !net.pids().is_empty() && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(
        net.pids(),
        Vec::<u32>::new(),
        "processes left in {}",
        net.name
    );
    let id = run_id(dir)
        .expect("run id")
        .with_suffix(&format!("h{slot}"))
        .expect("a host's run id");
    let run = swarmhunt_shared::ipc::RunIpc::new(&id, 1);
    let (files, root) = run.leftovers();
    assert!(
        files.is_empty(),
        "host's shared-memory files left: {files:?}"
    );
    assert!(!root, "host's root folder {} left", run.root().display());
    let folder = run.scratch_dir();
    assert!(!folder.exists(), "{} left", folder.display());
}

#[test]
fn two_hunters_on_another_host_fly_byte_identical_to_inproc() {
    if !netns_available() {
        return;
    }
    let tmp = TempDir::new("hosts-identical");
    let (ipc, inproc) = (tmp.join("across"), tmp.join("inproc"));
    let net = NetHost::new();
    let mut host = net.serve(&tmp.join("host.log"));
    let _guard = RunGuard::new(&ipc);
    let hosts = format!("b={}", net.endpoint());
    let out = fly(
        &[
            "run",
            "scenario2",
            "--mode",
            "lockstep",
            "--hosts",
            &hosts,
            "--place",
            "hunter-2..3@b",
        ],
        &ipc,
    );
    ok(&out);
    assert_scenario2_as_in_process(&ipc, &inproc, &TRAJECTORY_FILES);
    // The two remote hunters ran on the host: their statistics came back, and the bridge on
    // each end moved their messages.
    for agent in ["hunter-2", "hunter-3"] {
        // Their output, which stayed on the host's stderr, came back as a log.
        assert!(
            ipc.join(format!("agents/{agent}.log")).is_file(),
            "{agent}.log was not gathered"
        );
        let stats: Value = serde_json::from_slice(
            &std::fs::read(ipc.join(format!("agents/{agent}.json"))).expect("gathered stats"),
        )
        .expect("json");
        assert!(
            stats["ticks"].as_u64().unwrap_or(0) > 500,
            "{agent}: {stats}"
        );
    }
    assert_host_bridge_moved_the_run(&ipc);
    assert!(
        host.ended_within(Duration::from_secs(10)),
        "the host did not end"
    );
    assert_nothing_left(&ipc);
    assert_host_clean(&net, &ipc, 0);
}

#[test]
fn twelve_hunters_across_three_hosts_capture() {
    if !netns_available() {
        return;
    }
    let tmp = TempDir::new("hosts-twelve");
    let dir = tmp.join("run");
    let ((b, _hb), (c, _hc), hosts) = serve_b_and_c(&tmp);
    let _guard = RunGuard::new(&dir);
    let out = fly(
        &[
            "run", "team-12", "--seed", "1", "--mode", "lockstep", "--hosts", &hosts,
        ],
        &dir,
    );
    ok(&out);
    let s = summary(&dir);
    assert_eq!(s["captured"], true, "{s:#}");
    assert_eq!(s["collisions"], 0);
    // Spread evenly: four here, four on each host.
    let started: Vec<String> = pids(&dir).into_iter().map(|(n, _)| n).collect();
    assert_eq!(
        started.iter().filter(|n| n.starts_with("hunter-")).count(),
        12
    );
    for (net, slot) in [(&b, 0), (&c, 1)] {
        assert_host_clean(net, &dir, slot);
    }
    assert_nothing_left(&dir);
}

#[test]
fn a_remote_hunter_killed_is_detected_the_others_reform_and_it_respawns_on_its_host() {
    if !netns_available() {
        return;
    }
    let tmp = TempDir::new("hosts-kill");
    let dir = tmp.join("run");
    let net = NetHost::new();
    let _host = net.serve(&tmp.join("host.log"));
    let _guard = RunGuard::new(&dir);
    let hosts = format!("b={}", net.endpoint());
    let out = fly(
        &[
            "run",
            "scenario2",
            "--hosts",
            &hosts,
            "--place",
            "hunter-1..2@b",
            "--kill",
            "hunter-1@5",
            "--respawn-after",
            "3",
        ],
        &dir,
    );
    ok(&out);
    let s = summary(&dir);
    let fault = &s["faults"][0];
    assert_eq!(fault["agent"], "hunter-1");
    let latency = fault["detection_latency"]["sim_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("undetected: {fault:#}"));
    assert!(
        latency <= 3.0 * 0.1 + 1e-9,
        "detected {latency} s after the kill"
    );
    assert!(fault["reformation"].is_object(), "{fault:#}");
    assert!(fault["rejoin"].is_object(), "not back: {fault:#}");
    let ev = events(&dir);
    let at = |e: &Value| e["t"].as_f64().expect("t");
    let lost = first_event(&ev, "lost", "hunter-1").expect("lost");
    let respawn = first_event(&ev, "respawn", "hunter-1").expect("respawned");
    // Between the loss and the respawn the three others form without it; after, all four.
    let without = ev
        .iter()
        .find(|e| e["event"] == "assignment" && at(e) >= at(lost) && at(e) < at(respawn))
        .expect("an assignment between loss and respawn");
    assert_eq!(
        without["live"],
        serde_json::json!(["hunter-0", "hunter-2", "hunter-3"])
    );
    let (live, _) = last_assignment(&ev);
    assert_eq!(live, ["hunter-0", "hunter-1", "hunter-2", "hunter-3"]);
    assert_eq!(s["collisions"], 0);
    assert_nothing_left(&dir);
    assert_host_clean(&net, &dir, 0);
}

#[test]
fn a_host_cut_off_is_detected_like_a_death_and_leaves_nothing() {
    if !netns_available() {
        return;
    }
    let ev = cut_off_hunter_3("lockstep", "600", 200_000);
    // In lockstep the world holds the tick it waits on: the loss is noticed within it, and the
    // three others carry on to the end.
    let lost = first_event(&ev, "lost", "hunter-3")
        .unwrap_or_else(|| panic!("hunter-3 was never lost: {ev:#?}"));
    let end = ev.iter().find(|e| e["event"] == "end").expect("end");
    assert!(end["t"].as_f64() > lost["t"].as_f64(), "{end} {lost}");
}

/// In real time the world does not wait: the cut hunter's commands stop, and the world's
/// silence rule (`failsafe.silent_ticks` = 3 control periods) and the coordinator's heartbeat
/// see it, well before the Zenoh lease (1 s = 10 periods) takes its stand-in away.
#[test]
fn a_host_cut_off_in_real_time_is_detected_within_three_control_periods() {
    if !netns_available() {
        return;
    }
    let ev = cut_off_hunter_3("realtime", "12", 30_000);
    let failsafe = first_event(&ev, "failsafe", "hunter-3")
        .unwrap_or_else(|| panic!("hunter-3's drone never went to failsafe: {ev:#?}"));
    assert_eq!(failsafe["reason"], "silent for 3 ticks", "{failsafe}");
    let at = failsafe["t"].as_f64().expect("t");
    let reformed = ev
        .iter()
        .find(|e| {
            e["event"] == "assignment"
                && e["live"]
                    .as_array()
                    .is_some_and(|l| !l.contains(&"hunter-3".into()))
        })
        .expect("a formation without hunter-3");
    let control_dt_s = 0.1;
    assert!(
        reformed["t"].as_f64().expect("t") <= at + 3.0 * control_dt_s + 1e-9,
        "re-formed at {reformed} after the failsafe at {at}"
    );
}

/// Runs `scenario2` with hunter-3 on a host in a namespace, deletes the host's link once the
/// trajectory has `cut_at_bytes`, and checks what every mode must show: the run ends well, the three others
/// fly the last formation, the host stops by itself and nothing is left. Returns the events.
fn cut_off_hunter_3(mode: &str, duration_s: &str, cut_at_bytes: u64) -> Vec<Value> {
    let tmp = TempDir::new("hosts-cut");
    let dir = tmp.join("run");
    let net = NetHost::new();
    let mut host = net.serve(&tmp.join("host.log"));
    let _guard = RunGuard::new(&dir);
    let hosts = format!("b={}", net.endpoint());
    let args = [
        "run",
        "scenario2",
        "--mode",
        mode,
        "--duration",
        duration_s,
        "--hosts",
        &hosts,
        "--place",
        "hunter-3@b",
    ];
    let mut launcher = start_run(&args, &dir);
    crate::support::wait_for_trajectory(&dir, cut_at_bytes, Duration::from_secs(60));
    net.cut();
    let (status, stderr) = finish_run(&mut launcher);
    assert!(status.success(), "the run failed ({status:?}):\n{stderr}");
    let ev = events(&dir);
    let (live, _) = last_assignment(&ev);
    assert_eq!(live, ["hunter-0", "hunter-1", "hunter-2"]);
    // The host notices the launcher is gone, stops its hunter and cleans up by itself.
    assert!(
        host.ended_within(Duration::from_secs(20)),
        "the cut-off host did not stop:\n{}",
        host.log_text()
    );
    assert_nothing_left(&dir);
    assert_host_clean(&net, &dir, 0);
    ev
}

/// What a user reads when a host cannot be reached, or cannot listen: one line, in our words,
/// without a source path inside Zenoh or a Zenoh log line (before: a `WARN zenoh::net::…` line,
/// then the error ending `at /root/.cargo/registry/…/orchestrator.rs:388.`).
#[test]
fn an_unreachable_host_or_a_bad_listen_address_is_one_line_in_our_words() {
    let tmp = TempDir::new("zenoh-words");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let lines = |out: &std::process::Output| -> Vec<String> {
        String::from_utf8_lossy(&out.stderr)
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(str::to_string)
            .collect()
    };
    let clean = |lines: &[String]| {
        for l in lines {
            assert!(!l.contains(".rs:") && !l.contains("zenoh::"), "{l}");
        }
    };
    let out = run_swarmhunt(
        &[
            "run",
            "scenario2",
            "--hosts",
            "b=tcp/127.0.0.1:1",
            "--place",
            "hunter-1@b",
            "--quiet",
            "--out",
            dir.to_str().expect("utf-8"),
        ],
        LIMIT,
    );
    let said = lines(&out);
    assert_eq!(out.status.code(), Some(1), "{said:?}");
    clean(&said);
    assert_eq!(said.len(), 1, "{said:?}");
    assert!(
        said[0]
            .starts_with("error: host `b` (tcp/127.0.0.1:1): cannot be reached: nothing answered"),
        "{said:?}"
    );
    // A port that is no port is bad input, named, before anything listens.
    let out = run_swarmhunt(&["host", "--listen", "tcp/127.0.0.1:99999"], LIMIT);
    let said = lines(&out);
    assert_eq!(out.status.code(), Some(2), "{said:?}");
    assert_eq!(
        said,
        [
            "error: --listen: endpoint `tcp/127.0.0.1:99999` of `listen`: `99999` is not a port (0 to 65535)"
        ]
    );
    // An address that does not resolve: the reason, and only it.
    let out = run_swarmhunt(
        &["host", "--listen", "tcp/999.1.1.1:7447", "--insecure"],
        LIMIT,
    );
    let said = lines(&out);
    assert_eq!(out.status.code(), Some(1), "{said:?}");
    clean(&said);
    assert_eq!(
        said.len(),
        2,
        "the --insecure warning and the error: {said:?}"
    );
    assert!(
        said[1].starts_with("error: cannot listen on tcp/999.1.1.1:7447: "),
        "{said:?}"
    );
}

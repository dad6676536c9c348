//! Attacks on `swarmhunt host` by a rogue Zenoh peer that can reach its port: a session of
//! the project's own Zenoh, connected to a host that listens on loopback TCP, idle and during a
//! run. Each attack here once worked (issue 27); each test shows the host or the launcher holds.
//! No root needed: the host listens on 127.0.0.1, on a port of its own.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use swarmhunt_launch::hosts::wire;
use swarmhunt_shared::RunId;
use swarmhunt_shared::ipc::{Channel, RunIpc};
use zenoh::Wait;

use super::{HostProcess, finish_run, start_run};
use crate::support::{
    RunGuard, TempDir, assert_nothing_left, events, first_event, run_id, summary, swarmhunt,
    wait_for_trajectory,
};

/// A `swarmhunt host` on loopback (serving run after run), killed when dropped.
struct LoopbackHost {
    proc: HostProcess,
    endpoint: String,
}

/// A port no one listens on now (the kernel's pick).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port()
}

impl LoopbackHost {
    fn start(log: &Path) -> Self {
        Self::start_with(log, &[])
    }

    /// Starts `swarmhunt host --listen tcp/127.0.0.1:PORT EXTRA…`; returns once it listens.
    fn start_with(log: &Path, extra: &[&str]) -> Self {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let mut command = Command::new(swarmhunt());
        command.args(["host", "--listen", &endpoint]).args(extra);
        Self {
            proc: HostProcess::start(command, log),
            endpoint,
        }
    }

    fn log_text(&self) -> String {
        self.proc.log_text()
    }

    fn hosts_flag(&self) -> String {
        format!("b={}", self.endpoint)
    }

    /// The host's peak resident memory (VmHWM, bytes).
    fn peak_memory(&self) -> u64 {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.proc.child.id()))
            .expect("the host's /proc status");
        let kb: u64 = status
            .lines()
            .find_map(|l| l.strip_prefix("VmHWM:"))
            .and_then(|v| v.split_whitespace().next()?.parse().ok())
            .expect("VmHWM");
        kb * 1024
    }

    /// Waits until the host's log holds `text`, for up to `limit`.
    fn logs_within(&self, text: &str, limit: Duration) -> bool {
        let start = Instant::now();
        while start.elapsed() < limit {
            if self.log_text().contains(text) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        false
    }

    /// Flies `scenario2` with hunter 3 on this host (`extra`: more flags) into `dir`: how the
    /// launcher ended, and its stderr.
    fn fly_hunter_3(&self, dir: &Path, extra: &[&str]) -> (std::process::ExitStatus, String) {
        let flag = self.hosts_flag();
        let mut args = vec![
            "run",
            "scenario2",
            "--hosts",
            &flag,
            "--place",
            "hunter-3@b",
        ];
        args.extend_from_slice(extra);
        let mut launcher = start_run(&args, dir);
        finish_run(&mut launcher)
    }
}

/// A rogue peer: a plain Zenoh session connected to the host, saying what it likes.
struct Rogue {
    session: zenoh::Session,
}

impl Rogue {
    fn connect(endpoint: &str) -> Self {
        let mut c = zenoh::Config::default();
        for (key, value) in [
            ("mode", "\"peer\"".to_string()),
            ("scouting/multicast/enabled", "false".into()),
            ("listen/endpoints", "[]".into()),
            ("connect/endpoints", format!("[\"{endpoint}\"]")),
            // It may send what a host should refuse.
            (
                "transport/link/rx/max_message_size",
                (1u64 << 31).to_string(),
            ),
        ] {
            c.insert_json5(key, &value).expect("rogue config");
        }
        Self {
            session: zenoh::open(c).wait().expect("the rogue connects"),
        }
    }

    /// Sends a start request; the host's answer (a [`wire::StartReply`] as JSON), or why none.
    fn ask_to_start(&self, body: Vec<u8>) -> Result<Value, String> {
        let replies = self
            .session
            .get(wire::START_KEY)
            .payload(body)
            .timeout(Duration::from_secs(15))
            .wait()
            .map_err(|e| e.to_string())?;
        let reply = replies.recv().map_err(|_| "no answer".to_string())?;
        let sample = reply
            .result()
            .map_err(|e| String::from_utf8_lossy(&e.payload().to_bytes()).into_owned())?;
        serde_json::from_slice(&sample.payload().to_bytes()).map_err(|e| e.to_string())
    }

    /// The refusal's reason of a start request that must be refused.
    fn refused(&self, body: Vec<u8>) -> String {
        let answer = self.ask_to_start(body).expect("an answer");
        answer["Refused"]["reason"]
            .as_str()
            .unwrap_or_else(|| panic!("not refused: {answer}"))
            .to_string()
    }

    /// A publisher on `key`, once the host's subscriber there is known to this session: a put
    /// from a session that has only just connected would otherwise go nowhere.
    fn publisher(&self, key: &str) -> zenoh::pubsub::Publisher<'_> {
        let publisher = self
            .session
            .declare_publisher(key.to_string())
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .wait()
            .expect("the rogue's publisher");
        let start = Instant::now();
        while !publisher
            .matching_status()
            .wait()
            .is_ok_and(|m| m.matching())
        {
            assert!(
                start.elapsed() < Duration::from_secs(10),
                "nothing subscribes to {key}"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        publisher
    }

    /// Puts `body` on `key`, where the host subscribes.
    fn put(&self, key: &str, body: Vec<u8>) {
        self.publisher(key)
            .put(body)
            .wait()
            .expect("the rogue puts");
    }

    /// Puts `body` on `key`, whether or not anyone it can reach subscribes there.
    fn put_blind(&self, key: &str, body: Vec<u8>) {
        self.session.put(key, body).wait().expect("the rogue puts");
    }
}

/// A start request a host of this build takes: `run` with hunters 2 and 3 on slot 0, as
/// JSON, with `edit` applied.
fn start_request(run: &str, edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut v = serde_json::json!({
        "protocol": wire::PROTOCOL,
        "fingerprint": swarmhunt_shared::ipc::wire_fingerprint(),
        "version": env!("CARGO_PKG_VERSION"),
        "run_id": run,
        "host": "b",
        "slot": 0,
        "placement": { "world": null, "coordinator": null, "hunters": [null, null, 0, 0] },
        "deadline_ms": 5000,
        "origin_ns": 0,
        "scenario": swarmhunt_shared::scenario::load("scenario2").expect("scenario2").to_toml(),
        "clock_offset_ns": 0,
    });
    edit(&mut v);
    serde_json::to_vec(&v).expect("json")
}

/// A run id of this test process's own, for request `n`.
fn rogue_id(tag: &str, n: usize) -> String {
    format!("atk{}{tag}{n}", std::process::id())
}

/// What this process's rogue requests left behind: /dev/shm files, runtime-folder entries and
/// temporary folders whose names hold `mark`.
fn left_by(mark: &str) -> Vec<String> {
    let runtime = swarmhunt_shared::ipc::runtime_dir();
    let mut left = Vec::new();
    for dir in [Path::new("/dev/shm"), &runtime, &std::env::temp_dir()] {
        if let Ok(entries) = std::fs::read_dir(dir) {
            left.extend(
                entries
                    .flatten()
                    .map(|e| e.path().display().to_string())
                    .filter(|p| p.contains(mark)),
            );
        }
    }
    left.sort();
    left
}

#[test]
fn a_path_in_the_run_id_or_the_host_name_is_refused_and_a_folder_outside_survives() {
    let tmp = TempDir::new("attack-traversal");
    let host = LoopbackHost::start(&tmp.join("host.log"));
    // What one start request with a path for a run id once removed, emptied or created.
    let canary = tmp.join("canary");
    for d in ["h0", "batch3"] {
        std::fs::create_dir_all(canary.join(d)).expect("canary");
        std::fs::write(canary.join(d).join("keep"), b"keep").expect("canary file");
    }
    std::fs::write(canary.join("h5.lock"), b"keep").expect("canary lock");
    let rogue = Rogue::connect(&host.endpoint);
    let absolute = format!("{}/", canary.display());
    let relative = format!("../../../../../..{}/", canary.display());
    let bad_ids = [
        absolute.as_str(),
        relative.as_str(),
        "../batch3",
        "x/../../y",
        "r*",
    ];
    for (slot, bad) in bad_ids.iter().enumerate() {
        for s in [0, 5, slot] {
            let reason = rogue.refused(start_request(bad, |v| v["slot"] = s.into()));
            assert!(reason.contains("run id"), "{bad}: {reason}");
        }
    }
    for bad in ["../x", "a/b", "", "launcher", "b*"] {
        let reason = rogue.refused(start_request(&rogue_id("h", 0), |v| v["host"] = bad.into()));
        assert!(reason.contains("host name"), "{bad:?}: {reason}");
    }
    for d in ["h0", "batch3"] {
        assert_eq!(
            std::fs::read(canary.join(d).join("keep")).ok().as_deref(),
            Some(&b"keep"[..]),
            "{d} was touched"
        );
    }
    assert_eq!(
        std::fs::read(canary.join("h5.lock")).expect("lock"),
        b"keep"
    );
    let log = host.log_text();
    assert!(
        log.contains("refused a run") && log.contains("run id"),
        "{log}"
    );
}

#[test]
fn starts_that_fail_leave_nothing_and_a_live_runs_files_are_never_removed() {
    let tmp = TempDir::new("attack-leaks");
    let host = LoopbackHost::start(&tmp.join("host.log"));
    let rogue = Rogue::connect(&host.endpoint);
    // This test's own ids: the others of this process run at the same time.
    let mark = format!("atk{}L", std::process::id());
    let mut n = 0;
    let mut next = |tag: &str| {
        n += 1;
        rogue_id(tag, n)
    };
    let scenario6 = swarmhunt_shared::scenario::load("team-6")
        .expect("team-6")
        .to_toml();
    for _ in 0..20 {
        let attempts: Vec<Vec<u8>> = vec![
            // Names a key expression cannot hold, or a folder.
            start_request(&format!("{}*", next("Lk")), |_| {}),
            start_request(&format!("{}$x", next("Lk")), |_| {}),
            start_request(&format!("{}/", next("Lk")), |_| {}),
            // A scenario that is not one, or is not the placement's.
            start_request(&next("Ls"), |v| v["scenario"] = "name = 3".into()),
            start_request(&next("Ls"), |v| v["scenario"] = scenario6.clone().into()),
            start_request(&next("Lp"), |v| {
                v["placement"]["hunters"] = serde_json::json!([])
            }),
            start_request(&next("Lp"), |v| v["slot"] = 7.into()),
            start_request(&next("Lf"), |v| v["fingerprint"] = "other".into()),
            b"{\"not\":\"a start\"}".to_vec(),
            vec![0xff; 64],
        ];
        for body in attempts {
            let answer = rogue.ask_to_start(body).expect("an answer");
            assert!(answer.get("Refused").is_some(), "{answer}");
        }
    }
    assert_eq!(
        left_by(&mark),
        Vec::<String>::new(),
        "refused starts left these"
    );
    // A live run holds its id's lock on this machine: a start under that id is refused and
    // its files stay.
    let id = next("Llive");
    let live = RunIpc::new(&format!("{id}h0").parse::<RunId>().expect("run id"), 4);
    let lock = live.lock().expect("the live run's lock");
    live.create_root().expect("its root");
    let reason = rogue.refused(start_request(&id, |_| {}));
    assert!(reason.contains("in use"), "{reason}");
    assert!(live.root().exists(), "the live run's root was removed");
    drop(lock);
    live.remove_all().expect("cleanup");
    assert_eq!(left_by(&mark), Vec::<String>::new());
}

#[test]
fn an_oversized_request_is_dropped_and_the_host_stays_small_and_serves() {
    let tmp = TempDir::new("attack-size");
    let host = LoopbackHost::start(&tmp.join("host.log"));
    let rogue = Rogue::connect(&host.endpoint);
    let before = host.peak_memory();
    // 256 MiB of a start request: more than any real one by far.
    let huge = start_request(&rogue_id("big", 0), |v| {
        v["scenario"] = "#".repeat(256 << 20).into();
    });
    let answer = rogue.ask_to_start(huge);
    assert!(
        answer.as_ref().is_err() || answer.as_ref().is_ok_and(|a| a.get("Refused").is_some()),
        "{answer:?}"
    );
    drop(rogue);
    let grew = host.peak_memory().saturating_sub(before);
    assert!(
        grew < 64 << 20,
        "the host's peak memory grew by {} MiB",
        grew >> 20
    );
    // And it still serves a launcher.
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let (status, stderr) = host.fly_hunter_3(&dir, &[]);
    assert!(status.success(), "{status:?}:\n{stderr}");
    assert_nothing_left(&dir);
}

#[test]
fn idle_connections_do_not_lock_the_launcher_out() {
    let tmp = TempDir::new("attack-idle");
    let host = LoopbackHost::start(&tmp.join("host.log"));
    let address = host.endpoint.trim_start_matches("tcp/").to_string();
    // Sockets that connect and never say a word, more than Zenoh's default of 100 pending.
    let idle: Vec<std::net::TcpStream> = (0..150)
        .map(|_| std::net::TcpStream::connect(&address).expect("connect"))
        .collect();
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let (status, stderr) = host.fly_hunter_3(&dir, &[]);
    assert!(status.success(), "{status:?}:\n{stderr}");
    assert_eq!(summary(&dir)["captured"], true);
    drop(idle);
    assert_nothing_left(&dir);
}

#[test]
fn a_host_taken_by_someone_else_tells_the_launcher_so_and_a_ghost_run_ends() {
    let tmp = TempDir::new("attack-occupy");
    let host = LoopbackHost::start(&tmp.join("host.log"));
    let rogue = Rogue::connect(&host.endpoint);
    let ghost = rogue_id("ghost", 0);
    let answer = rogue.ask_to_start(start_request(&ghost, |_| {}));
    assert!(answer.as_ref().is_ok_and(|a| a == "Ready"), "{answer:?}");
    let ghost_id: RunId = ghost.parse().expect("run id");
    let _token = rogue
        .session
        .liveliness()
        .declare_token(wire::alive_key(&ghost_id, wire::LAUNCHER))
        .wait()
        .expect("a forged launcher token");
    let dir = tmp.join("run");
    let flag = host.hosts_flag();
    let out = crate::support::run_swarmhunt(
        &[
            "run",
            "scenario2",
            "--quiet",
            "--no-report",
            "--hosts",
            &flag,
            "--place",
            "hunter-3@b",
            "--out",
            dir.to_str().expect("utf-8"),
        ],
        super::LIMIT,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("busy: it is serving run {ghost}")),
        "{stderr}"
    );
    assert!(!stderr.contains("[84, 105"), "an error as bytes: {stderr}");
    // No launcher ever orders an agent: the host lets the run go by itself.
    assert!(
        host.logs_within(
            &format!("no launcher took up run {ghost}"),
            Duration::from_secs(40)
        ) && host.logs_within(&format!("run {ghost} finished"), Duration::from_secs(20)),
        "{}",
        host.log_text()
    );
    assert!(left_by(&ghost).is_empty(), "{:?}", left_by(&ghost));
}

/// Starts scenario2 in lockstep with hunters 2 and 3 on `host`, and waits until it flies;
/// the launcher, the run folder's guard and the run's id.
fn fly_two_on(host: &LoopbackHost, dir: &Path, extra: &[&str]) -> (Child, RunGuard, RunId) {
    let flag = host.hosts_flag();
    let mut args = vec![
        "run",
        "scenario2",
        "--mode",
        "lockstep",
        "--hosts",
        &flag,
        "--place",
        "hunter-2..3@b",
    ];
    args.extend_from_slice(extra);
    let launcher = start_run(&args, dir);
    let guard = RunGuard::new(dir);
    wait_for_trajectory(dir, 20_000, Duration::from_secs(60));
    let id = run_id(dir).expect("run id");
    (launcher, guard, id)
}

/// The processes whose command line names `needle`.
fn processes_naming(needle: &str) -> Vec<u32> {
    let mut found = Vec::new();
    for e in std::fs::read_dir("/proc").expect("/proc").flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()) else {
            continue;
        };
        let cmdline = std::fs::read(e.path().join("cmdline")).unwrap_or_default();
        if String::from_utf8_lossy(&cmdline).contains(needle) && crate::support::alive(pid) {
            found.push(pid);
        }
    }
    found
}

#[test]
fn repeated_spawns_start_no_second_hunter_and_garbage_is_counted_and_logged_a_few_times() {
    let tmp = TempDir::new("attack-spawn");
    let host = LoopbackHost::start(&tmp.join("host.log"));
    let (ipc, inproc) = (tmp.join("across"), tmp.join("inproc"));
    // Long enough (in simulated time) that the rogue's orders come while it flies.
    let duration = ["--duration", "300"];
    let (mut launcher, _guard, id) = fly_two_on(&host, &ipc, &duration);
    let rogue = Rogue::connect(&host.endpoint);
    let b: swarmhunt_launch::hosts::HostName = "b".parse().expect("host name");
    let spawn = wire::Control::Spawn {
        agent: swarmhunt_shared::AgentId::Hunter(2),
        resume: false,
    };
    for _ in 0..5 {
        rogue.put(
            &wire::control_key(&id, &b),
            serde_json::to_vec(&spawn).expect("json"),
        );
    }
    assert!(
        host.logs_within("hunter-2 is already running here", Duration::from_secs(20)),
        "{}",
        host.log_text()
    );
    // What the rogue says to the launcher through the host does not reach it: a peer passes
    // on no other peer's messages (Zenoh's peer-to-peer routing), so the launcher hears only
    // the hosts it named.
    let forged = wire::Report::Files {
        files: vec![("agents/forged.txt".into(), b"x".to_vec())],
    };
    rogue.put_blind(
        &wire::report_key(&id, &b),
        serde_json::to_vec(&forged).expect("json"),
    );
    rogue.put_blind(&wire::frames_key(&id, wire::LAUNCHER), vec![99; 7]);
    // Batches that are no batches, on the host's frames key.
    let frames = wire::frames_key(&id, "b");
    let garbage = rogue.publisher(&frames);
    for i in 0..2000u32 {
        let bad = vec![99, (i % 251) as u8, 0, 0, 0, 0, 0];
        garbage.put(bad).wait().expect("the rogue puts");
    }
    let (status, stderr) = finish_run(&mut launcher);
    assert!(status.success(), "{status:?}:\n{stderr}");
    // The world never lost a hunter, and the run is the one it would have been.
    let ev = events(&ipc);
    assert!(first_event(&ev, "lost", "hunter-2").is_none(), "{ev:#?}");
    let mut alone = vec!["run", "scenario2", "--transport", "inproc"];
    alone.extend_from_slice(&duration);
    super::ok(&super::fly(&alone, &inproc));
    for f in super::TRAJECTORY_FILES {
        let same = std::fs::read(ipc.join(f)).ok() == std::fs::read(inproc.join(f)).ok();
        assert!(same, "{f} differs from the run in process");
    }
    // No hunter of the host's part of the run outlives it.
    let local = format!("{id}h0");
    assert!(
        host.logs_within(&format!("run {id} finished"), Duration::from_secs(20)),
        "{}",
        host.log_text()
    );
    assert_eq!(processes_naming(&local), Vec::<u32>::new());
    assert!(!ipc.join("agents/forged.txt").exists());
    let hub: Value = serde_json::from_slice(
        &std::fs::read(ipc.join("agents/bridge-launcher.json")).expect("hub bridge stats"),
    )
    .expect("json");
    assert_eq!(hub["batches_rejected"], 0, "{hub}");
    let log = host.log_text();
    let bridge: Value = serde_json::from_slice(
        &std::fs::read(ipc.join("agents/bridge-b.json")).expect("host bridge stats"),
    )
    .expect("json");
    assert_eq!(bridge["batches_rejected"], 2000, "{bridge}");
    let refusals = log.matches("refused").count();
    assert!(
        (1..=60).contains(&refusals),
        "{refusals} lines of refusals for 2000 bad batches:\n{log}"
    );
    assert!(log.contains(&format!("`{frames}`")), "{log}");
    assert_nothing_left(&ipc);
}

#[test]
fn a_forged_stopping_tick_fails_the_run() {
    use zerocopy::IntoBytes;
    let tmp = TempDir::new("attack-stop");
    let host = LoopbackHost::start(&tmp.join("host.log"));
    let dir = tmp.join("run");
    let (mut launcher, _guard, id) = fly_two_on(&host, &dir, &["--duration", "300"]);
    let rogue = Rogue::connect(&host.endpoint);
    let stop = swarmhunt_shared::messages::TickMsg {
        tick: 3000,
        sim_time_s: 300.0,
        run_state: swarmhunt_shared::messages::RUN_STOPPING,
        ..Default::default()
    };
    let mut batch = Vec::new();
    wire::push_frame(&mut batch, Channel::Tick, stop.as_bytes());
    // A hunter reads the newest tick: one forged tick overtaken by a real one before the hunter
    // woke is never seen. A few, a moment apart.
    let forger = rogue.publisher(&wire::frames_key(&id, "b"));
    for _ in 0..20 {
        forger.put(batch.clone()).wait().expect("the rogue puts");
        std::thread::sleep(Duration::from_millis(20));
    }
    let (status, stderr) = finish_run(&mut launcher);
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("before the world ended the run"),
        "{stderr}"
    );
    assert_nothing_left(&dir);
}

#[test]
fn tcp_beyond_loopback_needs_a_password_or_insecure_said_out_loud() {
    let tmp = TempDir::new("attack-insecure");
    let port = free_port();
    let listen = format!("tcp/0.0.0.0:{port}");
    let out = crate::support::run_swarmhunt(
        &["host", "--once", "--listen", &listen],
        Duration::from_secs(20),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("--listen") && stderr.contains("--insecure") && stderr.contains("0.0.0.0"),
        "{stderr}"
    );
    // Said out loud, it listens, and warns.
    let log = tmp.join("host.log");
    let mut host = Command::new(swarmhunt())
        .args(["host", "--once", "--listen", &listen, "--insecure"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).expect("log"))
        .spawn()
        .expect("start swarmhunt host");
    let start = Instant::now();
    let text = || std::fs::read_to_string(&log).unwrap_or_default();
    while !text().contains("listening on") && start.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = host.kill();
    let _ = host.wait();
    assert!(text().contains("WARNING: --insecure"), "{}", text());
    assert!(text().contains("listening on"), "{}", text());
}

#[test]
fn a_host_that_asks_a_password_serves_a_launcher_that_knows_it_and_no_one_else() {
    let tmp = TempDir::new("attack-password");
    let users = tmp.join("users.txt");
    std::fs::write(&users, "launcher:correct-horse\n").expect("dictionary");
    let host_cfg = tmp.join("host.json5");
    std::fs::write(
        &host_cfg,
        format!(
            "{{ transport: {{ auth: {{ usrpwd: {{ dictionary_file: \"{}\" }} }} }} }}",
            users.display()
        ),
    )
    .expect("host config");
    let launcher_cfg = |password: &str| {
        let path = tmp.join(&format!("launcher-{password}.json5"));
        std::fs::write(
            &path,
            format!(
                "{{ transport: {{ auth: {{ usrpwd: {{ user: \"launcher\", password: \"{password}\" }} }} }} }}"
            ),
        )
        .expect("launcher config");
        path
    };
    let host = LoopbackHost::start_with(
        &tmp.join("host.log"),
        &["--zenoh-config", &host_cfg.display().to_string()],
    );
    // A peer without the password reaches no queryable.
    let rogue = Rogue::connect(&host.endpoint);
    assert!(
        rogue
            .ask_to_start(start_request(&rogue_id("pw", 0), |_| {}))
            .is_err()
    );
    drop(rogue);
    let fly_with = |password: &str, dir: &Path| {
        let cfg = launcher_cfg(password).display().to_string();
        host.fly_hunter_3(dir, &["--zenoh-config", &cfg])
    };
    let wrong = tmp.join("wrong");
    let (status, stderr) = fly_with("wrong-horse", &wrong);
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot be reached"), "{stderr}");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    let (status, stderr) = fly_with("correct-horse", &dir);
    assert!(status.success(), "{status:?}:\n{stderr}");
    assert_eq!(summary(&dir)["captured"], true);
    assert_nothing_left(&dir);
}

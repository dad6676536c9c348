//! `swarmhunt host`: the per-host agent. It listens on a Zenoh endpoint and serves one run at a
//! time: it checks that the launcher's build can talk to it, opens the run's iceoryx2 namespace
//! on this machine, starts and supervises the agents placed here (the same binaries the
//! launcher uses: hunters, and the world or the coordinator if placed here), bridges their
//! topics, reports every start and exit and every line they add to events.jsonl, and at the end
//! sends the files its agents wrote back to the launcher and leaves nothing of the run behind.
//!
//! The agents here get their own run id (`<run id>h<slot>`), so hosts that share one machine
//! (network namespaces in the tests) never share a shared-memory namespace: everything between
//! them goes through the bridge.

use std::collections::BTreeMap;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Context;
use nix::sys::signal::Signal;
use swarmhunt_shared::clock::RunClock;
use swarmhunt_shared::ipc::{RunIpc, RunLock, wire_fingerprint};
use swarmhunt_shared::process::StopFlag;
use swarmhunt_shared::{AgentId, RunId, Scenario, codec};
use zenoh::Wait;
use zenoh::qos::CongestionControl;
use zenoh::query::Query;
use zenoh::sample::SampleKind;

use super::bridge::{Bridge, Link, Plan};
use super::wire::{self, Control, Report, Start, StartReply};
use super::{Throttle, ZenohBase, host_config, open_session, z};
use crate::agent_process::{Running, Spawner, reap, stop_all};

/// How long a host waits, after its last report, for the launcher to take it and leave.
const LAUNCHER_TAKES_FILES_WITHIN: Duration = Duration::from_secs(10);

/// How long a hosted run outlives a launcher that vanished without saying so: the lease.
const LAUNCHER_GONE_AFTER: Duration = Duration::from_millis(super::LEASE_MS);

/// How long a run the host has taken waits for its launcher's token and its first order to
/// start an agent: a start request that is never followed up does not hold the host.
const FIRST_ORDER_WITHIN: Duration = Duration::from_secs(20);

/// What the host is doing, as a start request that arrives meanwhile is told.
#[derive(Debug, Clone)]
enum Busy {
    /// A start request is being checked.
    Starting,
    Serving {
        run: RunId,
        since: Instant,
    },
}

/// Serves runs on `listen` until SIGINT/SIGTERM (or after one run with `once`).
pub fn serve(listen: &str, once: bool, zenoh: &ZenohBase) -> anyhow::Result<()> {
    let stop = StopFlag::install();
    let session = open_session(host_config(zenoh, listen)?)
        .with_context(|| format!("cannot listen on {listen}"))?;
    let busy: Arc<Mutex<Option<Busy>>> = Arc::new(Mutex::new(None));
    let (queries, requests) = std::sync::mpsc::sync_channel::<Query>(1);
    let _start = z(session
        .declare_queryable(wire::START_KEY)
        .callback({
            let busy = Arc::clone(&busy);
            move |q| take_or_turn_away(q, &busy, &queries)
        })
        .wait())?;
    let _clock = z(session
        .declare_queryable(wire::CLOCK_KEY)
        .callback(|q| {
            let now = swarmhunt_shared::clock::monotonic_ns().to_le_bytes();
            let _ = q.reply(q.key_expr().clone(), now.to_vec()).wait();
        })
        .wait())?;
    tracing::info!("swarmhunt host: listening on {listen}");
    eprintln!("swarmhunt host: listening on {listen}");
    let set_busy = |b: Option<Busy>| *busy.lock().unwrap_or_else(|p| p.into_inner()) = b;
    while !stop.stopped() {
        let Ok(query) = requests.recv_timeout(Duration::from_millis(200)) else {
            continue;
        };
        let body = query.payload().map(|p| p.to_bytes().into_owned());
        let opened = parse_start(body.as_deref())
            .and_then(|(s, cfg)| Hosted::open(&session, s, &cfg).map_err(|e| format!("{e:#}")));
        // The host's state first, then the answer: a launcher that asks again at once must
        // find the host as the answer left it.
        match opened {
            Ok(hosted) => {
                let id = hosted.start.run_id.clone();
                set_busy(Some(Busy::Serving {
                    run: id.clone(),
                    since: Instant::now(),
                }));
                answer(query, &StartReply::Ready);
                eprintln!("swarmhunt host: run {id} started");
                if let Err(e) = hosted.serve(&stop) {
                    eprintln!("swarmhunt host: run {id}: {e:#}");
                }
                eprintln!("swarmhunt host: run {id} finished");
                set_busy(None);
                if once {
                    break;
                }
            }
            Err(reason) => {
                set_busy(None);
                answer(query, &refused(&reason));
                eprintln!("swarmhunt host: refused a run: {reason}");
            }
        }
    }
    let _ = z(session.close().wait());
    Ok(())
}

/// Takes a start request if the host is idle (the serve loop then has it, and the host is
/// busy until the loop says otherwise); answers any other at once that the host is busy, and
/// with what: a host serves one run at a time.
fn take_or_turn_away(q: Query, busy: &Mutex<Option<Busy>>, queries: &SyncSender<Query>) {
    let mut state = busy.lock().unwrap_or_else(|p| p.into_inner());
    let reason = match &*state {
        Some(Busy::Starting) => "busy: it is checking another start request".to_string(),
        Some(Busy::Serving { run, since }) => format!(
            "busy: it is serving run {run} (for {:.0} s)",
            since.elapsed().as_secs_f64()
        ),
        // Idle, the channel is empty: a send fails only once the loop has stopped.
        None => match queries.try_send(q) {
            Ok(()) => {
                *state = Some(Busy::Starting);
                return;
            }
            Err(TrySendError::Full(q) | TrySendError::Disconnected(q)) => {
                drop(state);
                answer(q, &refused("the host is stopping"));
                return;
            }
        },
    };
    drop(state);
    answer(q, &refused(&reason));
}

fn refused(reason: &str) -> StartReply {
    StartReply::Refused {
        reason: reason.to_string(),
    }
}

/// Answers a start request; the query ends when it is dropped, and only then does the
/// launcher's request complete.
fn answer(query: Query, reply: &StartReply) {
    let body = serde_json::to_vec(reply).unwrap_or_default();
    if let Err(e) = query.reply(query.key_expr().clone(), body).wait() {
        tracing::warn!("cannot answer a start request: {e}");
    }
}

/// A start request as it came, and its scenario: checked whole (its form, the build, the
/// placement and the scenario) before anything is made of it; the reason, in one line, if it
/// is refused.
fn parse_start(body: Option<&[u8]>) -> Result<(Start, Scenario), String> {
    let body = body.ok_or("a start request without a body")?;
    if body.len() > super::MAX_HOST_MESSAGE_BYTES {
        return Err(format!("a start request of {} bytes", body.len()));
    }
    let start: Start = serde_json::from_slice(body)
        .map_err(|e| format!("a start request that does not parse: {e}"))?;
    if let Some(reason) = refusal(&start) {
        return Err(reason);
    }
    if start.scenario.len() > super::MAX_SCENARIO_BYTES {
        return Err(format!("a scenario of {} bytes", start.scenario.len()));
    }
    let cfg = swarmhunt_shared::scenario::parse(&start.scenario, "<scenario from launcher>")
        .map_err(|e| format!("the scenario: {}", super::printable(&e.to_string(), 300)))?;
    let placed = start.placement.hunters.len();
    if cfg.hunters.len() != placed {
        return Err(format!(
            "the scenario has {} hunters, the placement {placed}",
            cfg.hunters.len()
        ));
    }
    Ok((start, cfg))
}

/// Why this host cannot take `s`, if it cannot.
fn refusal(s: &Start) -> Option<String> {
    let here = wire_fingerprint();
    if s.protocol != wire::PROTOCOL {
        return Some(format!(
            "protocol {} from the launcher, {} here",
            s.protocol,
            wire::PROTOCOL
        ));
    }
    if s.fingerprint != here {
        return Some(format!(
            "message layout differs: launcher `{}`, host `{here}` (architecture, byte order or build)",
            super::printable(&s.fingerprint, 120)
        ));
    }
    if s.version != env!("CARGO_PKG_VERSION") {
        return Some(format!(
            "swarmhunt {} on the launcher, {} here",
            super::printable(&s.version, 40),
            env!("CARGO_PKG_VERSION")
        ));
    }
    if let Err(e) = local_run_id(s) {
        return Some(e.to_string());
    }
    let p = &s.placement;
    let n = p.hunters.len();
    if n == 0 || n > swarmhunt_shared::scenario::MAX_HUNTERS {
        return Some(format!("a run of {n} hunters"));
    }
    p.on(Some(s.slot)).is_empty().then(|| {
        format!(
            "no agent of the run is placed on this host (slot {})",
            s.slot
        )
    })
}

/// This host's own id for its part of the run: `<run id>h<slot>`, so hosts that share one
/// machine (network namespaces in the tests) never share a shared-memory namespace.
fn local_run_id(s: &Start) -> Result<RunId, swarmhunt_shared::name::NameError> {
    s.run_id.with_suffix(&format!("h{}", s.slot))
}

/// A run's files on this host, owned: the shared memory, root and scratch folder under its
/// own run id, and its lock. Taking the lock comes first; whatever the run made goes when this
/// is dropped, on every path out of a start or a run.
#[derive(Debug)]
struct Claim {
    local: RunIpc,
    _lock: RunLock,
}

impl Claim {
    /// Takes the lock of `local` (refused if another process holds it: a live run), then
    /// clears what a dead run of that id left.
    fn take(local: RunIpc) -> anyhow::Result<Self> {
        let lock = local
            .lock()
            .context("the run's id is in use on this host by a live run")?;
        let claim = Self { local, _lock: lock };
        claim
            .local
            .remove_resources()
            .context("cannot clear a dead run's files")?;
        Ok(claim)
    }
}

impl Drop for Claim {
    fn drop(&mut self) {
        // Every process of the run is gone by now: the bridge is stopped, the children reaped.
        let _ = self.local.remove_all();
    }
}

/// One run served on this host. Fields drop in order: the bridge stops before the claim
/// removes the run's files.
struct Hosted {
    bridge: Option<Bridge>,
    /// This host's token for the run: while it is there, the launcher expects reports.
    _alive: zenoh::liveliness::LivelinessToken,
    start: Start,
    session: zenoh::Session,
    /// The resolved scenario as the agents take it on their stdin.
    scenario: Vec<u8>,
    dir: PathBuf,
    claim: Claim,
}

impl Hosted {
    fn open(session: &zenoh::Session, start: Start, cfg: &Scenario) -> anyhow::Result<Self> {
        let hunters = start.placement.hunters.len();
        let claim = Claim::take(RunIpc::new(&local_run_id(&start)?, hunters))?;
        let dir = claim
            .local
            .create_scratch_dir()
            .context("cannot create the run's folder")?;
        let scenario = codec::encode_scenario(cfg)?;
        let (p, here) = (&start.placement, Some(start.slot));
        let plan = Plan {
            local: claim.local.clone(),
            run_id: start.run_id.clone(),
            me: start.host.to_string(),
            reads: p.reads_at(here),
            writes: p.writes_at(here),
            last: p.sends_last(here),
            agents: p.agents().map(|a| a.to_string()).collect(),
            links: vec![Link {
                peer: wire::LAUNCHER.to_string(),
                session: session.clone(),
                // What this end reads out, the hub takes: it passes on what another host reads.
                wants: p.reads_at(here).into_iter().collect(),
                // What the launcher's own processes wrote (and it reads out) carries its clock;
                // what it passes on from another host, that host's.
                timed: p.reads_at(None).into_iter().collect(),
                theirs: p
                    .agents()
                    .filter(|&a| p.of(a) != here)
                    .map(|a| a.to_string())
                    .collect(),
                clock_offset_ns: -start.clock_offset_ns,
            }],
        };
        let bridge = Bridge::start(plan)?;
        let alive = z(session
            .liveliness()
            .declare_token(wire::alive_key(
                &start.run_id,
                &wire::host_agent(&start.host),
            ))
            .wait())?;
        Ok(Self {
            bridge: Some(bridge),
            _alive: alive,
            start,
            session: session.clone(),
            scenario,
            dir,
            claim,
        })
    }

    /// Runs the placed agents as the launcher orders until it says the run is over (or is
    /// gone); then sends the files back and cleans up.
    fn serve(mut self, stop: &StopFlag) -> anyhow::Result<()> {
        let s = &self.session;
        let run_id = self.start.run_id.clone();
        let report_pub = z(s
            .declare_publisher(wire::report_key(&run_id, &self.start.host))
            .congestion_control(CongestionControl::Block)
            .wait())?;
        let report = |r: &Report| {
            let body = serde_json::to_vec(r).unwrap_or_default();
            if let Err(e) = report_pub.put(body).wait() {
                tracing::warn!("cannot report to the launcher: {e}");
            }
        };
        let control_key = wire::control_key(&run_id, &self.start.host);
        let control = z(s.declare_subscriber(&control_key).wait())?;
        let launcher = z(s
            .liveliness()
            .declare_subscriber(wire::alive_key(&run_id, wire::LAUNCHER))
            .history(true)
            .wait())?;
        let logs = self.dir.join("agents");
        std::fs::create_dir_all(&logs).context("cannot create the run's agents folder")?;
        // The launcher's origin in this host's clock: event wall times count from it.
        let origin = self.start.origin_ns as i64 + self.start.clock_offset_ns;
        let spawner = Spawner {
            run_id: self.claim.local.run_id.clone(),
            run_dir: &self.dir,
            scenario: self.scenario.clone(),
            deadline_ms: self.start.deadline_ms,
            clock: RunClock::from_origin(origin.max(0) as u64),
            log_dir: Some(&logs),
        };
        let placed = self.start.placement.on(Some(self.start.slot));
        // Only the world and the coordinator write events.
        let events_path = self.dir.join(swarmhunt_shared::runfolder::EVENTS_FILE);
        let mut events = placed
            .iter()
            .any(|a| !a.is_hunter())
            .then(|| EventTail::new(events_path));
        let mut children: BTreeMap<AgentId, Running> = BTreeMap::new();
        let (mut launcher_seen, mut ordered) = (false, false);
        let mut launcher_gone: Option<Instant> = None;
        let mut odd_orders = Throttle::default();
        let opened = Instant::now();
        loop {
            if stop.stopped() {
                break;
            }
            while let Ok(Some(sample)) = launcher.try_recv() {
                match sample.kind() {
                    SampleKind::Put => (launcher_seen, launcher_gone) = (true, None),
                    SampleKind::Delete => launcher_gone = Some(Instant::now()),
                }
            }
            if !(launcher_seen && ordered) && opened.elapsed() > FIRST_ORDER_WITHIN {
                eprintln!(
                    "swarmhunt host: no launcher took up run {run_id} within {} s; stopping",
                    FIRST_ORDER_WITHIN.as_secs()
                );
                break;
            }
            if launcher_gone.is_some_and(|t| t.elapsed() >= LAUNCHER_GONE_AFTER) {
                eprintln!("swarmhunt host: the launcher of run {run_id} is gone; stopping");
                break;
            }
            let mut finish = false;
            while let Ok(Some(sample)) = control.try_recv() {
                let order: Result<Control, _> =
                    serde_json::from_slice(&sample.payload().to_bytes());
                match order {
                    Ok(Control::Finish) => finish = true,
                    Ok(Control::Spawn { agent, resume }) if placed.contains(&agent) => {
                        ordered = true;
                        if let Some(pid) = still_running(&mut children, agent, &report) {
                            let reason = format!("{agent} is already running here (pid {pid})");
                            odd_orders
                                .warn(|| format!("refused an order on `{control_key}`: {reason}"));
                            report(&Report::Failed { agent, reason });
                            continue;
                        }
                        match spawner.spawn(agent, resume) {
                            Ok(r) => {
                                report(&Report::Started {
                                    agent,
                                    pid: r.pid(),
                                });
                                children.insert(agent, r);
                            }
                            Err(e) => report(&Report::Failed {
                                agent,
                                reason: format!("{e:#}"),
                            }),
                        }
                    }
                    Ok(Control::Kill { agent }) => {
                        if let Some(r) = children.get_mut(&agent) {
                            r.kill_now();
                        }
                    }
                    Ok(Control::Terminate { agent }) => {
                        if let Some(r) = children.get(&agent) {
                            r.signal(Signal::SIGTERM);
                        }
                    }
                    Ok(other) => odd_orders.warn(|| {
                        format!("ignored {other:?} on `{control_key}`: not an agent of this host")
                    }),
                    Err(e) => odd_orders.warn(|| {
                        format!("ignored an order on `{control_key}` that does not parse: {e}")
                    }),
                }
            }
            if let Some(tail) = &mut events {
                tail.send_new(&report);
            }
            report_exits(&mut children, &report);
            if finish {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let mut all: Vec<Running> = std::mem::take(&mut children).into_values().collect();
        stop_all(&mut all);
        let mut left: BTreeMap<AgentId, Running> = all.into_iter().map(|r| (r.agent, r)).collect();
        if let Some(tail) = &mut events {
            tail.send_new(&report);
        }
        report_exits(&mut left, &report);
        if let Some(b) = self.bridge.take() {
            let stats = b.stop();
            let text = serde_json::to_vec_pretty(&stats).unwrap_or_default();
            let _ = std::fs::create_dir_all(self.dir.join("agents"));
            let _ = std::fs::write(
                self.dir
                    .join("agents")
                    .join(format!("bridge-{}.json", self.start.host)),
                text,
            );
        }
        // events.jsonl went line by line.
        let mut files = gather(&self.dir);
        files.retain(|(rel, _)| rel != swarmhunt_shared::runfolder::EVENTS_FILE);
        report(&Report::Files { files });
        let _ = self.claim.local.remove_resources();
        report(&Report::Finished);
        // Closing the session now could drop what is still queued (the files are large and go
        // out in fragments, slowly over TLS): stay until the launcher has them and leaves.
        if launcher_gone.is_none() {
            let until = Instant::now() + LAUNCHER_TAKES_FILES_WITHIN;
            while Instant::now() < until && !stop.stopped() {
                match launcher.recv_timeout(Duration::from_millis(50)) {
                    Ok(Some(sample)) if sample.kind() == SampleKind::Delete => break,
                    _ => {}
                }
            }
        }
        Ok(())
    }
}

/// The pid of `agent`'s process if it still runs; a process that has ended is reaped and its
/// end reported first (so a new one can take its place and the launcher hears of both).
fn still_running(
    children: &mut BTreeMap<AgentId, Running>,
    agent: AgentId,
    report: &impl Fn(&Report),
) -> Option<u32> {
    let r = children.get_mut(&agent)?;
    reap(std::slice::from_mut(r));
    if r.status.is_none() {
        return Some(r.pid());
    }
    report_exit(r, report);
    None
}

/// Reports each child that has ended and not been reported.
fn report_exits(children: &mut BTreeMap<AgentId, Running>, report: &impl Fn(&Report)) {
    for r in children.values_mut() {
        reap(std::slice::from_mut(r));
        report_exit(r, report);
    }
}

/// Reports how `r` ended, once, if it has.
fn report_exit(r: &mut Running, report: &impl Fn(&Report)) {
    if let (Some(status), false) = (r.status, r.handled) {
        r.handled = true;
        report(&Report::Exited {
            agent: r.agent,
            pid: r.pid(),
            wait_status: status.into_raw(),
        });
    }
}

/// The lines the agents here append to events.jsonl, read as they come.
struct EventTail {
    path: PathBuf,
    /// Bytes of the file already sent (whole lines only).
    sent: u64,
}

impl EventTail {
    fn new(path: PathBuf) -> Self {
        Self { path, sent: 0 }
    }

    /// The whole lines added since the last call; a line still being written waits.
    fn new_lines(&mut self) -> Option<String> {
        use std::io::{Read, Seek, SeekFrom};
        let mut f = std::fs::File::open(&self.path).ok()?;
        f.seek(SeekFrom::Start(self.sent)).ok()?;
        let mut bytes = Vec::new();
        f.read_to_end(&mut bytes).ok()?;
        let whole = bytes.iter().rposition(|&b| b == b'\n')? + 1;
        bytes.truncate(whole);
        self.sent += whole as u64;
        Some(String::from_utf8_lossy(&bytes).into_owned())
    }

    fn send_new(&mut self, report: &impl Fn(&Report)) {
        if let Some(lines) = self.new_lines() {
            report(&Report::Events { lines });
        }
    }
}

/// Every file under `dir`, as paths relative to it.
fn gather(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                stack.push(p);
            } else if let (Ok(rel), Ok(bytes)) = (p.strip_prefix(dir), std::fs::read(&p)) {
                out.push((rel.to_string_lossy().into_owned(), bytes));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hosts::Placement;

    fn start() -> Start {
        Start {
            protocol: wire::PROTOCOL,
            fingerprint: wire_fingerprint(),
            version: env!("CARGO_PKG_VERSION").into(),
            run_id: "r1".parse().unwrap(),
            host: "b".parse().unwrap(),
            slot: 0,
            placement: Placement {
                world: None,
                coordinator: None,
                hunters: vec![None, None, Some(0), Some(0)],
            },
            deadline_ms: 5000,
            origin_ns: 0,
            scenario: swarmhunt_shared::scenario::load("scenario2")
                .unwrap()
                .to_toml(),
            clock_offset_ns: 0,
        }
    }

    /// A valid start request as JSON, with `edit` applied to its fields.
    fn start_json(edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
        let mut v = serde_json::to_value(start()).unwrap();
        edit(&mut v);
        serde_json::to_vec(&v).unwrap()
    }

    #[test]
    fn a_launcher_of_the_same_build_is_taken() {
        assert_eq!(refusal(&start()), None);
    }

    #[test]
    fn a_different_layout_version_protocol_or_placement_is_refused_with_a_reason() {
        let s = Start {
            fingerprint: "sparc-be-32bit tick32".into(),
            ..start()
        };
        let why = refusal(&s).expect("refused");
        assert!(why.contains("layout") && why.contains("sparc-be"), "{why}");
        let s = Start {
            version: "0.0.1".into(),
            ..start()
        };
        assert!(refusal(&s).expect("refused").contains("0.0.1"));
        let s = Start {
            protocol: wire::PROTOCOL + 1,
            ..start()
        };
        assert!(refusal(&s).expect("refused").contains("protocol"));
        let s = Start { slot: 1, ..start() };
        assert!(refusal(&s).expect("refused").contains("no agent"));
        let s = Start {
            placement: Placement::local(0),
            ..start()
        };
        assert!(refusal(&s).expect("refused").contains("0 hunters"));
    }

    #[test]
    fn names_that_leave_their_folder_or_widen_a_key_are_refused_before_anything_is_made() {
        for bad in [
            "/tmp/x/", "../../h", "a/b", "..", "r*", "r$x", "", "a b", "r\u{0}",
        ] {
            for field in ["run_id", "host"] {
                let body = start_json(|v| v[field] = bad.into());
                let e = parse_start(Some(&body)).expect_err(bad);
                let kind = if field == "run_id" {
                    "run id"
                } else {
                    "host name"
                };
                assert!(e.contains(kind), "{field}={bad:?}: {e}");
                assert!(!e.contains('\n'), "{e}");
            }
        }
        let e = parse_start(Some(&start_json(|v| v["host"] = "launcher".into()))).unwrap_err();
        assert!(e.contains("launcher"), "{e}");
        // A run id that is fine alone but too long once this host's slot is added.
        let long = "r".repeat(swarmhunt_shared::name::MAX_NAME_LEN);
        let e = parse_start(Some(&start_json(|v| v["run_id"] = long.into()))).unwrap_err();
        assert!(e.contains("run id"), "{e}");
        assert!(parse_start(Some(&start_json(|_| {}))).is_ok());
    }

    #[test]
    fn a_start_that_is_not_one_is_refused_in_one_line() {
        assert!(parse_start(None).unwrap_err().contains("without a body"));
        for body in [
            &b"garbage"[..],
            b"{}",
            b"[1,2]",
            b"{\"protocol\":3}",
            b"\xff\xfe",
        ] {
            let e = parse_start(Some(body)).expect_err("refused");
            assert!(e.contains("does not parse") && !e.contains('\n'), "{e}");
        }
        let limit = crate::hosts::MAX_HOST_MESSAGE_BYTES;
        assert!(
            parse_start(Some(&vec![b' '; limit + 1]))
                .unwrap_err()
                .contains("bytes")
        );
        let at_limit = parse_start(Some(&vec![b' '; limit])).unwrap_err();
        assert!(at_limit.contains("does not parse"), "{at_limit}");
        let e = parse_start(Some(&start_json(|v| v["scenario"] = "name = 3".into()))).unwrap_err();
        assert!(e.starts_with("the scenario:") && !e.contains('\n'), "{e}");
        let e = parse_start(Some(&start_json(|v| {
            v["placement"]["hunters"] = serde_json::json!([null, null, 0]);
        })))
        .unwrap_err();
        assert!(e.contains("4 hunters, the placement 3"), "{e}");
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]

        /// Whatever arrives, a start request and an order are decoded or refused in one line,
        /// never a panic.
        #[test]
        fn any_bytes_as_a_start_or_an_order_are_refused_in_one_line(
            bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..512),
        ) {
            if let Err(e) = parse_start(Some(&bytes)) {
                proptest::prop_assert!(!e.contains('\n'), "{}", e);
            }
            let _ = serde_json::from_slice::<Control>(&bytes);
        }

        #[test]
        fn a_valid_start_with_bytes_changed_is_taken_or_refused_in_one_line(
            flips in proptest::collection::vec((0usize..100_000, proptest::prelude::any::<u8>()), 1..8),
        ) {
            let mut body = start_json(|_| {});
            for (at, byte) in flips {
                let n = body.len();
                body[at % n] = byte;
            }
            if let Err(e) = parse_start(Some(&body)) {
                proptest::prop_assert!(!e.contains('\n'), "{}", e);
            }
        }
    }

    #[test]
    fn a_claim_is_refused_while_a_live_run_holds_its_id_and_leaves_that_run_alone() {
        let id: RunId = format!("t{}claim", std::process::id()).parse().unwrap();
        let live = RunIpc::new(&id, 1);
        let held = live.lock().expect("the live run's lock");
        live.create_root().expect("root");
        let scratch = live.create_scratch_dir().expect("scratch");
        std::fs::write(scratch.join("keep"), b"x").unwrap();
        let e = Claim::take(live.clone()).expect_err("refused");
        assert!(format!("{e:#}").contains("in use"), "{e:#}");
        assert!(live.root().exists() && scratch.join("keep").exists());
        drop(held);
        // Its launcher died: the next claim clears it, and dropping that claim leaves nothing.
        let claim = Claim::take(live.clone()).expect("taken");
        assert!(!live.root().exists() && !scratch.exists());
        live.create_scratch_dir().expect("scratch");
        drop(claim);
        assert_eq!(live.leftovers(), (Vec::new(), false));
        assert!(!live.scratch_dir().exists());
    }

    #[test]
    fn the_event_tail_sends_whole_lines_once_each() {
        use std::io::Write;
        let path =
            std::env::temp_dir().join(format!("swarmhunt-tail-{}.jsonl", std::process::id()));
        let _ = std::fs::remove_file(&path);
        let mut tail = EventTail::new(path.clone());
        assert_eq!(tail.new_lines(), None, "no file yet");
        let mut f = std::fs::File::create(&path).unwrap();
        f.write_all(b"{\"a\":1}\n{\"b\":").unwrap();
        assert_eq!(tail.new_lines().as_deref(), Some("{\"a\":1}\n"));
        assert_eq!(tail.new_lines(), None, "half a line waits");
        f.write_all(b"2}\n{\"c\":3}\n").unwrap();
        assert_eq!(tail.new_lines().as_deref(), Some("{\"b\":2}\n{\"c\":3}\n"));
        assert_eq!(tail.new_lines(), None, "nothing new");
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn gather_finds_every_file_with_its_relative_path() {
        let dir = std::env::temp_dir().join(format!("swarmhunt-gather-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("agents")).unwrap();
        std::fs::write(dir.join("agents/hunter-2.json"), b"{}").unwrap();
        std::fs::write(dir.join("top.txt"), b"x").unwrap();
        let mut got: Vec<(String, Vec<u8>)> = gather(&dir);
        got.sort();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(
            got,
            vec![
                ("agents/hunter-2.json".to_string(), b"{}".to_vec()),
                ("top.txt".to_string(), b"x".to_vec())
            ]
        );
    }
}

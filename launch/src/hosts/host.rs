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
use std::time::{Duration, Instant};

use anyhow::Context;
use nix::sys::signal::Signal;
use swarmhunt_shared::AgentId;
use swarmhunt_shared::clock::RunClock;
use swarmhunt_shared::ipc::{RunIpc, RunLock, wire_fingerprint};
use swarmhunt_shared::process::StopFlag;
use zenoh::Wait;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;

use super::bridge::{Bridge, Link, Plan};
use super::wire::{self, Control, Report, Start, StartReply};
use super::{ZenohBase, open_session, z, zenoh_config};
use crate::swarm::SwarmOptions;
use crate::swarm::child::{Running, Spawner, reap, stop_all};

/// How long a host waits, after its last report, for the launcher to take it and leave.
const LAUNCHER_TAKES_FILES_WITHIN: Duration = Duration::from_secs(10);

/// How long a hosted run outlives a launcher that vanished without saying so: the lease.
const LAUNCHER_GONE_AFTER: Duration = Duration::from_millis(super::LEASE_MS);

/// Serves runs on `listen` until SIGINT/SIGTERM (or after one run with `once`).
pub fn serve(listen: &str, once: bool, zenoh: &ZenohBase) -> anyhow::Result<()> {
    let stop = StopFlag::install();
    let session = open_session(zenoh_config(zenoh, Some(listen), &[])?)
        .with_context(|| format!("cannot listen on {listen}"))?;
    let queryable = z(session.declare_queryable(wire::START_KEY).wait())?;
    let _clock = z(session
        .declare_queryable(wire::CLOCK_KEY)
        .callback(|q| {
            let now = swarmhunt_shared::clock::monotonic_ns().to_le_bytes();
            let _ = q.reply(q.key_expr().clone(), now.to_vec()).wait();
        })
        .wait())?;
    tracing::info!("swarmhunt host: listening on {listen}");
    eprintln!("swarmhunt host: listening on {listen}");
    while !stop.stopped() {
        let Ok(Some(query)) = queryable.recv_timeout(Duration::from_millis(200)) else {
            continue;
        };
        let start: Result<Start, String> = query
            .payload()
            .ok_or_else(|| "a start request without a body".to_string())
            .and_then(|p| serde_json::from_slice(&p.to_bytes()).map_err(|e| e.to_string()));
        let opened = start
            .and_then(|s| refusal(&s).map_or(Ok(s), Err))
            .and_then(|s| Hosted::open(&session, s).map_err(|e| format!("{e:#}")));
        let reply = match &opened {
            Ok(_) => StartReply::Ready,
            Err(reason) => StartReply::Refused {
                reason: reason.clone(),
            },
        };
        let body = serde_json::to_vec(&reply)?;
        if let Err(e) = query.reply(query.key_expr().clone(), body).wait() {
            tracing::warn!("cannot answer a start request: {e}");
        }
        // The query ends when it is dropped: only then does the launcher's request complete.
        drop(query);
        match opened {
            Ok(hosted) => {
                let id = hosted.start.run_id.clone();
                eprintln!("swarmhunt host: run {id} started");
                if let Err(e) = hosted.serve(&stop) {
                    eprintln!("swarmhunt host: run {id}: {e:#}");
                }
                eprintln!("swarmhunt host: run {id} finished");
                if once {
                    break;
                }
            }
            Err(reason) => eprintln!("swarmhunt host: refused a run: {reason}"),
        }
    }
    let _ = z(session.close().wait());
    Ok(())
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
            s.fingerprint
        ));
    }
    if s.version != env!("CARGO_PKG_VERSION") {
        return Some(format!(
            "swarmhunt {} on the launcher, {} here",
            s.version,
            env!("CARGO_PKG_VERSION")
        ));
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

/// One run served on this host.
struct Hosted {
    start: Start,
    session: zenoh::Session,
    local: RunIpc,
    dir: PathBuf,
    bridge: Option<Bridge>,
    /// This host's token for the run: while it is there, the launcher expects reports.
    _alive: zenoh::liveliness::LivelinessToken,
    _lock: RunLock,
}

impl Hosted {
    fn open(session: &zenoh::Session, start: Start) -> anyhow::Result<Self> {
        let hunters = start.placement.hunters.len();
        let local = RunIpc::new(&format!("{}h{}", start.run_id, start.slot), hunters);
        let _ = local.remove_all();
        let lock = local.lock().context("cannot take the run's lock")?;
        let dir = std::env::temp_dir().join(format!("swarmhunt-host-{}", local.run_id));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let (p, here) = (&start.placement, Some(start.slot));
        let plan = Plan {
            local: local.clone(),
            run_id: start.run_id.clone(),
            me: start.host.clone(),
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
            start,
            session: session.clone(),
            local,
            dir,
            bridge: Some(bridge),
            _alive: alive,
            _lock: lock,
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
        let control = z(s
            .declare_subscriber(wire::control_key(&run_id, &self.start.host))
            .wait())?;
        let launcher = z(s
            .liveliness()
            .declare_subscriber(wire::alive_key(&run_id, wire::LAUNCHER))
            .history(true)
            .wait())?;
        let opts = SwarmOptions {
            deadline_ms: self.start.deadline_ms,
            ..SwarmOptions::default()
        };
        let logs = self.dir.join("agents");
        std::fs::create_dir_all(&logs).context("cannot create the run's agents folder")?;
        // The launcher's origin in this host's clock: event wall times count from it.
        let origin = self.start.origin_ns as i64 + self.start.clock_offset_ns;
        let spawner = Spawner {
            run_id: self.local.run_id.clone(),
            run_dir: &self.dir,
            scenario: self.start.scenario.clone(),
            opts: &opts,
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
        let mut launcher_seen = false;
        let mut launcher_gone: Option<Instant> = None;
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
            let never_came = !launcher_seen && opened.elapsed() > Duration::from_secs(10);
            if never_came || launcher_gone.is_some_and(|t| t.elapsed() >= LAUNCHER_GONE_AFTER) {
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
                    Ok(other) => tracing::warn!("ignored {other:?}: not an agent of this host"),
                    Err(e) => tracing::warn!("ignored a control message: {e}"),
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
        let _ = self.local.remove_all();
        let _ = std::fs::remove_dir_all(&self.dir);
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

/// Reports each child that has ended and not been reported.
fn report_exits(children: &mut BTreeMap<AgentId, Running>, report: &impl Fn(&Report)) {
    for r in children.values_mut() {
        reap(std::slice::from_mut(r));
        if let (Some(status), false) = (r.status, r.handled) {
            r.handled = true;
            report(&Report::Exited {
                agent: r.agent,
                pid: r.pid(),
                wait_status: status.into_raw(),
            });
        }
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
            run_id: "r1".into(),
            host: "b".into(),
            slot: 0,
            placement: Placement {
                world: None,
                coordinator: None,
                hunters: vec![None, None, Some(0), Some(0)],
            },
            deadline_ms: 5000,
            origin_ns: 0,
            scenario: Vec::new(),
            clock_offset_ns: 0,
        }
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

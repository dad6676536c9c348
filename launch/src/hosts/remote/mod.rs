//! The launcher's side of a run across hosts: it connects to every host (a host that cannot be
//! reached, or refuses, fails the start with a line that names it), asks each to take its
//! agents, runs the hub bridge, and gives the supervisor a [`RemoteChild`] per remote agent
//! that starts, signals, kills and reaps like a local child. The events a remote world or
//! coordinator logs come as they are written ([`RemoteHosts::take_events`]); at the end it
//! gathers the files the hosts' agents wrote into the run folder.

use std::collections::BTreeMap;
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::ExitStatus;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow, bail};
use swarmhunt_shared::ipc::{RunIpc, wire_fingerprint};
use swarmhunt_shared::{AgentId, RunId};
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;

use super::bridge::{Bridge, BridgeStats, Link, Plan, estimate_offset};
use super::wire::{self, Control, Report, Start, StartReply};
use super::{
    HostSpec, Placement, Throttle, ZenohBase, at_host, open_session, printable, z, zenoh_config,
};
use crate::agent_process::RemoteProcess;

/// The wait status of a process killed by SIGKILL.
const SIGKILLED: i32 = 9;

/// How long a host gets to answer an order (start a hunter, finish the run).
const ANSWER_WITHIN: Duration = Duration::from_secs(10);

/// What a host has reported.
#[derive(Debug, Default)]
struct Reports {
    /// Each agent's newest process.
    started: BTreeMap<AgentId, u32>,
    /// Raw wait statuses of the processes that ended, by pid.
    exited: BTreeMap<u32, i32>,
    failed: BTreeMap<AgentId, String>,
    /// Lines of events.jsonl not yet taken.
    events: String,
    files: Option<Vec<(String, Vec<u8>)>>,
    finished: bool,
    /// The host's own token went: it died, or the link to it is cut.
    gone: bool,
}

impl Reports {
    /// Nothing more will come from the host.
    fn over(&self) -> bool {
        self.finished || self.gone
    }
}

/// One connected host.
struct HostEnd {
    spec: HostSpec,
    /// Its clock minus the launcher's (ns), and the estimate's uncertainty.
    clock_offset_ns: i64,
    clock_uncertainty_ns: u64,
    session: zenoh::Session,
    control: Publisher<'static>,
    reports: Arc<Mutex<Reports>>,
    _reports_sub: Subscriber<()>,
    _host_alive: Subscriber<()>,
    _alive: LivelinessToken,
}

impl HostEnd {
    fn order(&self, c: Control) -> anyhow::Result<()> {
        let body = serde_json::to_vec(&c)?;
        z(self.control.put(body).wait())
    }

    fn reports(&self) -> std::sync::MutexGuard<'_, Reports> {
        self.reports.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Waits up to [`ANSWER_WITHIN`] for `done` to hold of the reports.
    fn await_report<T>(&self, mut done: impl FnMut(&Reports) -> Option<T>) -> Option<T> {
        let start = Instant::now();
        while start.elapsed() < ANSWER_WITHIN {
            if let Some(v) = done(&self.reports()) {
                return Some(v);
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        None
    }
}

/// Every host of a run, from the launcher.
pub(crate) struct RemoteHosts {
    hosts: Vec<Arc<HostEnd>>,
    placement: Placement,
    bridge: Option<Bridge>,
    finished: bool,
}

impl std::fmt::Debug for RemoteHosts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<&str> = self.hosts.iter().map(|h| h.spec.name.as_str()).collect();
        f.debug_struct("RemoteHosts")
            .field("hosts", &names)
            .finish()
    }
}

impl RemoteHosts {
    /// Connects to every host and has each take its agents of the run on `local` (`scenario`:
    /// the resolved scenario's TOML, which each host checks and hands its agents;
    /// `deadline_ms` and `origin_ns` as the local agents get them); then starts the hub bridge.
    pub fn start(
        specs: &[HostSpec],
        placement: &Placement,
        local: &RunIpc,
        scenario: &str,
        zenoh: &ZenohBase,
        (deadline_ms, origin_ns): (u64, u64),
    ) -> anyhow::Result<Self> {
        if scenario.len() > super::MAX_SCENARIO_BYTES {
            bail!(
                "the scenario is too large to send to a host: {} bytes of TOML, at most {}",
                scenario.len(),
                super::MAX_SCENARIO_BYTES
            );
        }
        let run_id = local.run_id.clone();
        let mut hosts = Vec::new();
        for (slot, spec) in specs.iter().enumerate() {
            let end = at_host(connect(spec, &run_id, zenoh), spec)?;
            let start = Start {
                protocol: wire::PROTOCOL,
                fingerprint: wire_fingerprint(),
                version: env!("CARGO_PKG_VERSION").to_string(),
                run_id: run_id.clone(),
                host: spec.name.clone(),
                slot,
                placement: placement.clone(),
                deadline_ms,
                origin_ns,
                scenario: scenario.to_string(),
                clock_offset_ns: end.clock_offset_ns,
            };
            at_host(ask_to_start(&end.session, &start), spec)?;
            hosts.push(Arc::new(end));
        }
        let bridge = Bridge::start(hub_plan(local, placement, &hosts))?;
        Ok(Self {
            hosts,
            placement: placement.clone(),
            bridge: Some(bridge),
            finished: false,
        })
    }

    /// Is `agent` placed on a host?
    pub fn is_remote(&self, agent: AgentId) -> bool {
        self.placement.of(agent).is_some()
    }

    /// Starts remote agent `agent` (again) on its host; a coordinator that comes back resumes.
    pub fn spawn(&self, agent: AgentId, resume: bool) -> anyhow::Result<RemoteChild> {
        let h = self
            .placement
            .of(agent)
            .ok_or_else(|| anyhow!("{agent} is not placed on a host"))?;
        let host = Arc::clone(&self.hosts[h]);
        let before = {
            let mut r = host.reports();
            r.failed.remove(&agent);
            r.started.get(&agent).copied()
        };
        host.order(Control::Spawn { agent, resume })?;
        let answer = host.await_report(|r| {
            if let Some(reason) = r.failed.get(&agent) {
                return Some(Err(reason.clone()));
            }
            r.started
                .get(&agent)
                .copied()
                .filter(|&pid| Some(pid) != before)
                .map(Ok)
        });
        let name = &host.spec.name;
        match answer {
            Some(Ok(pid)) => Ok(RemoteChild { host, agent, pid }),
            Some(Err(reason)) => bail!(
                "host `{name}` cannot start {agent}: {}",
                printable(&reason, 300)
            ),
            None => bail!("host `{name}` did not start {agent} within {ANSWER_WITHIN:?}"),
        }
    }

    /// The name of `agent`'s host if that host is gone (it died, or the link to it is cut).
    pub fn gone_host(&self, agent: AgentId) -> Option<&str> {
        let host = &self.hosts[self.placement.of(agent)?];
        let gone = host.reports().gone;
        gone.then_some(host.spec.name.as_str())
    }

    /// The events.jsonl lines the hosts' agents wrote since the last call, host by host.
    pub fn take_events(&self) -> String {
        let mut all = String::new();
        for host in &self.hosts {
            all.push_str(&std::mem::take(&mut host.reports().events));
        }
        all
    }

    /// Ends the run on every host (they stop their hunters and clean up) and writes the files
    /// their agents wrote into `run_dir`; then stops the bridge.
    pub fn finish(&mut self, run_dir: Option<&Path>) -> BridgeStats {
        if self.finished {
            return BridgeStats::default();
        }
        self.finished = true;
        for host in &self.hosts {
            if let Err(e) = host.order(Control::Finish) {
                tracing::warn!(
                    "host `{}`: cannot send the end of the run: {e}",
                    host.spec.name
                );
            }
        }
        for (h, host) in self.hosts.iter().enumerate() {
            let world_there = self.placement.world == Some(h);
            if host.await_report(|r| r.over().then_some(())).is_none() {
                tracing::warn!(
                    "host `{}` did not confirm the end of the run within {ANSWER_WITHIN:?}",
                    host.spec.name
                );
            }
            if let (Some(dir), Some(files)) = (run_dir, host.reports().files.take()) {
                for (rel, bytes) in files {
                    if let Err(e) = write_gathered(dir, &rel, &bytes, world_there) {
                        tracing::warn!("host `{}`: {e:#}", host.spec.name);
                    }
                }
            }
        }
        let stats = self.bridge.take().map(Bridge::stop).unwrap_or_default();
        for host in &self.hosts {
            let _ = host.session.close().wait();
        }
        if let Some(dir) = run_dir
            && let Err(e) = self.add_bridge_latency(dir, &stats)
        {
            tracing::warn!("cannot add the bridge's latency to latency.json: {e:#}");
        }
        stats
    }

    /// Adds `bridge_delivery` (per direction: `launcher->b` from host b's bridge, `b->launcher`
    /// from this one's) and each host's clock offset to the run's latency.json.
    fn add_bridge_latency(&self, dir: &Path, launcher: &BridgeStats) -> anyhow::Result<()> {
        use swarmhunt_shared::latency::{LatencyBook, LatencyHist, hop};
        let mut book = LatencyBook::default();
        let mut offsets = serde_json::Map::new();
        for host in &self.hosts {
            let name = &host.spec.name;
            if let Some(b) = launcher.delivery_buckets.get(name.as_str()) {
                let h = LatencyHist::from_buckets(b);
                book.add(
                    hop::BRIDGE_DELIVERY,
                    &format!("{name}->{}", wire::LAUNCHER),
                    &h,
                );
            }
            let theirs = dir.join("agents").join(format!("bridge-{name}.json"));
            if let Ok(text) = std::fs::read(&theirs) {
                let v: serde_json::Value = serde_json::from_slice(&text)?;
                let b: Vec<(u64, u64)> =
                    serde_json::from_value(v["delivery_buckets"][wire::LAUNCHER].clone())
                        .unwrap_or_default();
                let h = LatencyHist::from_buckets(&b);
                book.add(
                    hop::BRIDGE_DELIVERY,
                    &format!("{}->{name}", wire::LAUNCHER),
                    &h,
                );
            }
            offsets.insert(
                name.to_string(),
                serde_json::json!({
                    "offset_us": host.clock_offset_ns as f64 / 1000.0,
                    "uncertainty_us": host.clock_uncertainty_ns as f64 / 1000.0,
                }),
            );
        }
        let path = dir.join(swarmhunt_shared::runfolder::LATENCY_FILE);
        let mut latency: serde_json::Value = match std::fs::read(&path) {
            Ok(text) => serde_json::from_slice(&text)?,
            Err(_) => serde_json::json!({ "clock": "CLOCK_MONOTONIC", "unit": "us", "hops": {} }),
        };
        if let Some(h) = book.hop_json(hop::BRIDGE_DELIVERY) {
            latency["hops"][hop::BRIDGE_DELIVERY] = h;
        }
        latency["clock_offsets"] = serde_json::Value::Object(offsets);
        swarmhunt_shared::runfolder::write_json(
            dir,
            swarmhunt_shared::runfolder::LATENCY_FILE,
            &latency,
        )?;
        Ok(())
    }
}

impl Drop for RemoteHosts {
    fn drop(&mut self) {
        let _ = self.finish(None);
    }
}

/// The files of the run folder a remote world writes.
const WORLD_FILES: [&str; 4] = [
    swarmhunt_shared::runfolder::TRAJECTORY_FILE,
    swarmhunt_shared::runfolder::OBSTACLES_FILE,
    swarmhunt_shared::runfolder::VERTICES_FILE,
    swarmhunt_shared::runfolder::LATENCY_FILE,
];

/// Writes a file a host gathered, if it is one its agents write: under `agents/`, or, from the
/// world's host, one of the world's (the launcher's own — summary, pids, events, scenario —
/// are never replaced).
fn write_gathered(dir: &Path, rel: &str, bytes: &[u8], world_there: bool) -> anyhow::Result<()> {
    let path = Path::new(rel);
    let normal = path
        .components()
        .all(|c| matches!(c, std::path::Component::Normal(_)));
    let safe = normal && (path.starts_with("agents") || world_there && WORLD_FILES.contains(&rel));
    if !safe {
        bail!("refused a gathered file that is not an agent's: {rel}");
    }
    let to = dir.join(path);
    if let Some(parent) = to.parent() {
        std::fs::create_dir_all(parent)?;
    }
    std::fs::write(&to, bytes).with_context(|| format!("cannot write {}", to.display()))
}

fn connect(spec: &HostSpec, run_id: &RunId, zenoh: &ZenohBase) -> anyhow::Result<HostEnd> {
    let session = open_session(zenoh_config(zenoh, None, &[spec.endpoint.as_str()])?)
        .context("cannot be reached")?;
    let reports = Arc::new(Mutex::new(Reports::default()));
    let sink = Arc::clone(&reports);
    let key = wire::report_key(run_id, &spec.name);
    let odd = Mutex::new(Throttle::default());
    let reports_sub = z(session
        .declare_subscriber(key.clone())
        .callback(move |sample| {
            let Ok(r) = serde_json::from_slice::<Report>(&sample.payload().to_bytes()) else {
                odd.lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .warn(|| format!("ignored a report on `{key}` that does not parse"));
                return;
            };
            let mut s = sink.lock().unwrap_or_else(|p| p.into_inner());
            match r {
                Report::Started { agent, pid } => {
                    s.started.insert(agent, pid);
                }
                Report::Exited {
                    pid, wait_status, ..
                } => {
                    s.exited.insert(pid, wait_status);
                }
                Report::Failed { agent, reason } => {
                    s.failed.insert(agent, reason);
                }
                Report::Events { lines } => s.events.push_str(&lines),
                Report::Files { files } => s.files = Some(files),
                Report::Finished => s.finished = true,
            }
        })
        .wait())?;
    let sink = Arc::clone(&reports);
    let host_alive = z(session
        .liveliness()
        .declare_subscriber(wire::alive_key(run_id, &wire::host_agent(&spec.name)))
        .callback(move |sample| {
            if sample.kind() == zenoh::sample::SampleKind::Delete {
                sink.lock().unwrap_or_else(|p| p.into_inner()).gone = true;
            }
        })
        .wait())?;
    let control = z(session
        .declare_publisher(wire::control_key(run_id, &spec.name))
        .congestion_control(CongestionControl::Block)
        .wait())?;
    let alive = z(session
        .liveliness()
        .declare_token(wire::alive_key(run_id, wire::LAUNCHER))
        .wait())?;
    let (clock_offset_ns, clock_uncertainty_ns) =
        estimate_offset(CLOCK_PINGS, || ask_clock(&session)).unwrap_or((0, u64::MAX));
    Ok(HostEnd {
        spec: spec.clone(),
        clock_offset_ns,
        clock_uncertainty_ns,
        session,
        control,
        reports,
        _reports_sub: reports_sub,
        _host_alive: host_alive,
        _alive: alive,
    })
}

/// Round trips to each host's clock at the start.
const CLOCK_PINGS: usize = 16;

/// The host's CLOCK_MONOTONIC, asked once.
fn ask_clock(session: &zenoh::Session) -> Option<u64> {
    let replies = session
        .get(wire::CLOCK_KEY)
        .timeout(Duration::from_secs(1))
        .wait()
        .ok()?;
    let reply = replies.recv().ok()?;
    let bytes = reply.result().ok()?.payload().to_bytes();
    Some(u64::from_le_bytes(bytes.as_ref().try_into().ok()?))
}

fn ask_to_start(session: &zenoh::Session, start: &Start) -> anyhow::Result<()> {
    let replies = z(session
        .get(wire::START_KEY)
        .payload(serde_json::to_vec(start)?)
        .timeout(ANSWER_WITHIN)
        .wait())?;
    let reply = replies
        .recv()
        .map_err(|_| anyhow!("no `swarmhunt host` answers there"))?;
    let sample = reply.result().map_err(|e| {
        let why = String::from_utf8_lossy(&e.payload().to_bytes()).into_owned();
        anyhow!("the start request failed: {}", printable(&why, 200))
    })?;
    let answer: StartReply = serde_json::from_slice(&sample.payload().to_bytes())
        .context("its answer does not parse")?;
    match answer {
        StartReply::Ready => Ok(()),
        StartReply::Refused { reason } => bail!("refused the run: {}", printable(&reason, 300)),
    }
}

/// The hub's bridge: it reads what the launcher's processes write and others read, writes in
/// what they read and others write, and passes on between hosts what one writes and another
/// reads ([`Placement`] says which is which).
fn hub_plan(local: &RunIpc, placement: &Placement, hosts: &[Arc<HostEnd>]) -> Plan {
    let links = hosts
        .iter()
        .enumerate()
        .map(|(h, host)| {
            Link {
                peer: host.spec.name.to_string(),
                session: host.session.clone(),
                // A host sends only what its own processes wrote, stamped in its clock.
                timed: placement.reads_at(Some(h)).into_iter().collect(),
                clock_offset_ns: host.clock_offset_ns,
                wants: placement.writes_at(Some(h)).into_iter().collect(),
                theirs: placement
                    .on(Some(h))
                    .iter()
                    .map(|a| a.to_string())
                    .collect(),
            }
        })
        .collect();
    Plan {
        local: local.clone(),
        run_id: local.run_id.clone(),
        me: wire::LAUNCHER.to_string(),
        reads: placement.reads_at(None),
        writes: placement.writes_at(None),
        last: placement.sends_last(None),
        agents: placement.agents().map(|a| a.to_string()).collect(),
        links,
    }
}

/// An agent's process on another host, as the supervisor sees it.
pub(crate) struct RemoteChild {
    host: Arc<HostEnd>,
    agent: AgentId,
    pid: u32,
}

impl std::fmt::Debug for RemoteChild {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} (pid {}) on {}",
            self.agent, self.pid, self.host.spec.name
        )
    }
}

impl RemoteChild {
    /// How it ended, if its host has said so. Once the host has finished the run, a process
    /// it did not report has been killed with the rest.
    fn status(&self) -> Option<ExitStatus> {
        let r = self.host.reports();
        match r.exited.get(&self.pid) {
            Some(&ws) => Some(ExitStatus::from_raw(ws)),
            None if r.over() => Some(ExitStatus::from_raw(SIGKILLED)),
            None => None,
        }
    }
}

impl RemoteProcess for RemoteChild {
    fn id(&self) -> u32 {
        self.pid
    }

    fn try_wait(&mut self) -> Option<ExitStatus> {
        self.status()
    }

    /// SIGKILL on its host, and wait for the host's report (a host that does not answer counts
    /// as the kill done).
    fn kill_and_wait(&mut self) -> ExitStatus {
        if let Some(s) = self.status() {
            return s;
        }
        let _ = self.host.order(Control::Kill { agent: self.agent });
        let pid = self.pid;
        self.host
            .await_report(|r| {
                let gone = r.over().then_some(SIGKILLED);
                r.exited.get(&pid).copied().or(gone)
            })
            .map_or(ExitStatus::from_raw(SIGKILLED), ExitStatus::from_raw)
    }

    /// SIGTERM on its host.
    fn terminate(&self) {
        let _ = self.host.order(Control::Terminate { agent: self.agent });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_agents_files_are_written_back() {
        let dir = std::env::temp_dir().join(format!("swarmhunt-gathered-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        write_gathered(&dir, "agents/hunter-1.json", b"{}", false).unwrap();
        assert!(dir.join("agents/hunter-1.json").exists());
        // A remote world's files, from its host only.
        assert!(write_gathered(&dir, "trajectory.csv", b"t\n", false).is_err());
        assert!(!dir.join("trajectory.csv").exists());
        write_gathered(&dir, "trajectory.csv", b"t\n", true).unwrap();
        write_gathered(&dir, "latency.json", b"{}", true).unwrap();
        assert!(dir.join("trajectory.csv").exists());
        for bad in [
            "summary.json",
            "agents/../summary.json",
            "/etc/x",
            "events.jsonl",
            "pids.json",
            "scenario.toml",
            "x/trajectory.csv",
        ] {
            assert!(write_gathered(&dir, bad, b"x", true).is_err(), "{bad}");
        }
        assert!(!dir.join("summary.json").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! Connecting to one host: its Zenoh session, its clock's offset from the launcher's, the
//! start request it must accept, and the reports it sends, gathered as they come.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow, bail};
use swarmhunt_shared::{AgentId, RunId};
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;

use super::ANSWER_WITHIN;
use crate::hosts::bridge::estimate_offset;
use crate::hosts::wire::{self, Control, Report, Start, StartReply};
use crate::hosts::{HostSpec, Throttle, ZenohBase, open_session, printable, z, zenoh_config};

/// What a host has reported.
#[derive(Debug, Default)]
pub(super) struct Reports {
    /// Each agent's newest process.
    pub(super) started: BTreeMap<AgentId, u32>,
    /// Raw wait statuses of the processes that ended, by pid.
    pub(super) exited: BTreeMap<u32, i32>,
    pub(super) failed: BTreeMap<AgentId, String>,
    /// Lines of events.jsonl not yet taken.
    pub(super) events: String,
    pub(super) files: Option<Vec<(String, Vec<u8>)>>,
    pub(super) finished: bool,
    /// The host's own token went: it died, or the link to it is cut.
    pub(super) gone: bool,
}

impl Reports {
    /// Nothing more will come from the host.
    pub(super) fn over(&self) -> bool {
        self.finished || self.gone
    }
}

/// One connected host.
pub(super) struct HostEnd {
    pub(super) spec: HostSpec,
    /// Its clock minus the launcher's (ns), and the estimate's uncertainty.
    pub(super) clock_offset_ns: i64,
    pub(super) clock_uncertainty_ns: u64,
    pub(super) session: zenoh::Session,
    pub(super) control: Publisher<'static>,
    pub(super) reports: Arc<Mutex<Reports>>,
    _reports_sub: Subscriber<()>,
    _host_alive: Subscriber<()>,
    _alive: LivelinessToken,
}

impl HostEnd {
    pub(super) fn order(&self, c: Control) -> anyhow::Result<()> {
        let body = serde_json::to_vec(&c)?;
        z(self.control.put(body).wait())
    }

    pub(super) fn reports(&self) -> std::sync::MutexGuard<'_, Reports> {
        self.reports.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Waits up to [`ANSWER_WITHIN`] for `done` to hold of the reports.
    pub(super) fn await_report<T>(&self, mut done: impl FnMut(&Reports) -> Option<T>) -> Option<T> {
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

/// Opens a session to `spec`, subscribes to its reports and its token, and measures its clock.
pub(super) fn connect(
    spec: &HostSpec,
    run_id: &RunId,
    zenoh: &ZenohBase,
) -> anyhow::Result<HostEnd> {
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

/// Sends the start request and waits for the host to take the run or say why not.
pub(super) fn ask_to_start(session: &zenoh::Session, start: &Start) -> anyhow::Result<()> {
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
    let answer: StartReply = serde_json::from_slice(&sample.payload().to_bytes()).map_err(|e| {
        anyhow!(
            "its answer does not parse: {}",
            printable(&e.to_string(), 200)
        )
    })?;
    match answer {
        StartReply::Ready => Ok(()),
        StartReply::Refused { reason } => bail!("refused the run: {}", printable(&reason, 300)),
    }
}

//! One run this host has taken: its bridge and token, the agents the launcher orders started,
//! stopped or killed, and at the end the files sent back and the run's files removed.

use std::collections::BTreeMap;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;
use nix::sys::signal::Signal;
use swarmhunt_shared::clock::RunClock;
use swarmhunt_shared::ipc::RunIpc;
use swarmhunt_shared::process::StopFlag;
use swarmhunt_shared::{AgentId, RunId, Scenario, codec};
use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};

use super::start::{Claim, local_run_id};
use super::tail::{EventTail, gather};
use crate::agent_process::{Running, Spawner, reap, stop_all};
use crate::hosts::bridge::{Bridge, Link, Plan};
use crate::hosts::wire::{self, Control, Report, Start};
use crate::hosts::{LEASE_MS, Throttle, z};

/// How long a host waits, after its last report, for the launcher to take it and leave.
const LAUNCHER_TAKES_FILES_WITHIN: Duration = Duration::from_secs(10);

/// How long a hosted run outlives a launcher that vanished without saying so: the lease.
const LAUNCHER_GONE_AFTER: Duration = Duration::from_millis(LEASE_MS);

/// How long a run the host has taken waits for its launcher's token and its first order to
/// start an agent: a start request that is never followed up does not hold the host.
const FIRST_ORDER_WITHIN: Duration = Duration::from_secs(20);

/// A Zenoh subscriber read by polling, as the serve loop reads its orders and the launcher's
/// token.
type Polled = Subscriber<FifoChannelHandler<Sample>>;

/// One run served on this host. Fields drop in order: the bridge stops before the claim
/// removes the run's files.
pub(super) struct Hosted {
    bridge: Option<Bridge>,
    /// This host's token for the run: while it is there, the launcher expects reports.
    _alive: zenoh::liveliness::LivelinessToken,
    start: Start,
    session: zenoh::Session,
    /// The resolved scenario as the agents take it on their stdin.
    scenario: Vec<u8>,
    cfg: Scenario,
    /// Programs this host's operator allowed to run as agents (`swarmhunt host --agent`).
    allowed: Allowed,
    dir: PathBuf,
    claim: Claim,
}

/// The programs a host's operator allows to run as agents placed on it: each agent's command,
/// in words. Never anything the launcher sends: it can only place the agent here.
pub(crate) type Allowed = BTreeMap<AgentId, Vec<String>>;

impl Hosted {
    /// Takes the run: claims its files on this host (removed again if a later step fails),
    /// starts its bridge and shows this host's token to the launcher.
    pub(super) fn open(
        session: &zenoh::Session,
        start: Start,
        cfg: &Scenario,
        allowed: &Allowed,
    ) -> anyhow::Result<Self> {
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
            cfg: cfg.clone(),
            allowed: allowed.clone(),
            dir,
            claim,
        })
    }

    pub(super) fn run_id(&self) -> &RunId {
        &self.start.run_id
    }

    /// Runs the placed agents as the launcher orders until it says the run is over (or is
    /// gone); then sends the files back and cleans up.
    pub(super) fn serve(mut self, stop: &StopFlag) -> anyhow::Result<()> {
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
        // A copy, so the agents' spawner does not hold `self` while the run ends.
        let dir = self.dir.clone();
        let logs = dir.join("agents");
        std::fs::create_dir_all(&logs).context("cannot create the run's agents folder")?;
        let mut agents = self.agents(&dir, &logs, control_key);
        let mut watch = LauncherWatch::new();
        while !stop.stopped() {
            watch.take(&launcher);
            if let Some(why) = watch.why_stop(&run_id, agents.ordered) {
                eprintln!("swarmhunt host: {why}; stopping");
                break;
            }
            let mut finish = false;
            while let Ok(Some(sample)) = control.try_recv() {
                finish |= agents.obey(&sample.payload().to_bytes(), &report);
            }
            agents.send_news(&report);
            if finish {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        agents.stop(&report);
        self.send_back(&report);
        if watch.gone.is_none() {
            wait_for_launcher_to_leave(&launcher, stop);
        }
        Ok(())
    }

    /// The agents placed here, none started yet, with what each is started with.
    fn agents<'a>(&self, dir: &'a Path, logs: &'a Path, control_key: String) -> Agents<'a> {
        // The launcher's origin in this host's clock: event wall times count from it.
        let origin = self.start.origin_ns as i64 + self.start.clock_offset_ns;
        let spawner = Spawner {
            run_id: self.claim.local.run_id.clone(),
            run_dir: dir,
            scenario: self.scenario.clone(),
            deadline_ms: self.start.deadline_ms,
            spin_us: 0,
            router: None,
            clock: RunClock::from_origin(origin.max(0) as u64),
            log_dir: Some(logs),
            foreign: self.foreign(origin.max(0) as u64),
        };
        let placed = self.start.placement.on(Some(self.start.slot));
        // Only the world and the coordinator write events.
        let events_path = dir.join(swarmhunt_shared::runfolder::EVENTS_FILE);
        let events = placed
            .iter()
            .any(|a| !a.is_hunter())
            .then(|| EventTail::new(events_path));
        Agents {
            spawner,
            placed,
            children: BTreeMap::new(),
            events,
            ordered: false,
            odd_orders: Throttle::default(),
            control_key,
        }
    }

    /// The programs of the operator's own among the agents placed here, and their join file
    /// (beside the run's folder, so it is not sent back). A host never runs a command it is
    /// sent: the launcher only places an agent here, and this host's `--agent` says what runs it.
    fn foreign(&self, origin_ns: u64) -> crate::agent_process::Foreign {
        let placed = self.start.placement.on(Some(self.start.slot));
        let commands: Allowed = self
            .allowed
            .iter()
            .filter(|(a, _)| placed.contains(a))
            .map(|(a, w)| (*a, w.clone()))
            .collect();
        let mut foreign = crate::agent_process::Foreign {
            commands,
            join_file: PathBuf::new(),
        };
        if foreign.commands.is_empty() {
            return foreign;
        }
        let hand_over = self.claim.local.scratch_dir().with_extension("join");
        let written = std::fs::create_dir_all(&hand_over)
            .map_err(anyhow::Error::from)
            .and_then(|()| {
                let scenario = hand_over.join(swarmhunt_shared::runfolder::SCENARIO_FILE);
                std::fs::write(&scenario, self.cfg.to_toml())?;
                crate::swarm::join::write_join_file_at(
                    &hand_over,
                    &self.dir,
                    &self.cfg,
                    &self.claim.local,
                    (origin_ns, self.start.deadline_ms),
                )
            });
        match written {
            Ok(path) => foreign.join_file = path,
            Err(e) => tracing::warn!("cannot write the join file of this host's programs: {e:#}"),
        }
        foreign
    }

    /// The end of the run, once every agent here is stopped: the bridge's statistics and the
    /// agents' files go to the launcher (events.jsonl went line by line), the run's shared
    /// memory goes, and the launcher hears that this host is done.
    fn send_back(&mut self, report: &impl Fn(&Report)) {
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
        let mut files = gather(&self.dir);
        files.retain(|(rel, _)| rel != swarmhunt_shared::runfolder::EVENTS_FILE);
        report(&Report::Files { files });
        let _ = self.claim.local.remove_resources();
        let _ = std::fs::remove_dir_all(self.claim.local.scratch_dir().with_extension("join"));
        report(&Report::Finished);
    }
}

/// Closing the session at once could drop what is still queued (the files are large and go
/// out in fragments, slowly over TLS): stay until the launcher has them and leaves.
fn wait_for_launcher_to_leave(launcher: &Polled, stop: &StopFlag) {
    let until = Instant::now() + LAUNCHER_TAKES_FILES_WITHIN;
    while Instant::now() < until && !stop.stopped() {
        match launcher.recv_timeout(Duration::from_millis(50)) {
            Ok(Some(sample)) if sample.kind() == SampleKind::Delete => break,
            _ => {}
        }
    }
}

/// What the host has seen of its launcher's token: a run that no launcher takes up, or whose
/// launcher vanishes, must not hold the host.
struct LauncherWatch {
    seen: bool,
    /// When its token went, if it has not come back since.
    gone: Option<Instant>,
    opened: Instant,
}

impl LauncherWatch {
    fn new() -> Self {
        Self {
            seen: false,
            gone: None,
            opened: Instant::now(),
        }
    }

    /// Takes the token's comings and goings since the last call.
    fn take(&mut self, launcher: &Polled) {
        while let Ok(Some(sample)) = launcher.try_recv() {
            match sample.kind() {
                SampleKind::Put => (self.seen, self.gone) = (true, None),
                SampleKind::Delete => self.gone = Some(Instant::now()),
            }
        }
    }

    /// Why the run must stop now, if it must (`ordered`: an agent has been ordered started).
    fn why_stop(&self, run_id: &RunId, ordered: bool) -> Option<String> {
        if !(self.seen && ordered) && self.opened.elapsed() > FIRST_ORDER_WITHIN {
            return Some(format!(
                "no launcher took up run {run_id} within {} s",
                FIRST_ORDER_WITHIN.as_secs()
            ));
        }
        self.gone
            .is_some_and(|t| t.elapsed() >= LAUNCHER_GONE_AFTER)
            .then(|| format!("the launcher of run {run_id} is gone"))
    }
}

/// The agents placed on this host, their processes, and what the launcher is told of them.
struct Agents<'a> {
    spawner: Spawner<'a>,
    placed: Vec<AgentId>,
    children: BTreeMap<AgentId, Running>,
    /// events.jsonl, if a writer of it (the world, the coordinator) is placed here.
    events: Option<EventTail>,
    /// The launcher has ordered an agent started: the run is taken up.
    ordered: bool,
    /// Orders that are refused or ignored are logged, but not one line each.
    odd_orders: Throttle,
    control_key: String,
}

impl Agents<'_> {
    /// Carries out one order from the launcher; true if it ends the run.
    fn obey(&mut self, body: &[u8], report: &impl Fn(&Report)) -> bool {
        let control_key = &self.control_key;
        let order: Result<Control, _> = serde_json::from_slice(body);
        match order {
            Ok(Control::Finish) => return true,
            Ok(Control::Spawn { agent, resume }) if self.placed.contains(&agent) => {
                self.ordered = true;
                if let Some(pid) = still_running(&mut self.children, agent, report) {
                    let reason = format!("{agent} is already running here (pid {pid})");
                    self.odd_orders
                        .warn(|| format!("refused an order on `{control_key}`: {reason}"));
                    report(&Report::Failed { agent, reason });
                    return false;
                }
                match self.spawner.spawn(agent, resume) {
                    Ok(r) => {
                        report(&Report::Started {
                            agent,
                            pid: r.pid(),
                        });
                        self.children.insert(agent, r);
                    }
                    Err(e) => report(&Report::Failed {
                        agent,
                        reason: format!("{e:#}"),
                    }),
                }
            }
            Ok(Control::Kill { agent }) => {
                if let Some(r) = self.children.get_mut(&agent) {
                    r.kill_now();
                }
            }
            Ok(Control::Terminate { agent }) => {
                if let Some(r) = self.children.get(&agent) {
                    r.signal(Signal::SIGTERM);
                }
            }
            Ok(other) => self.odd_orders.warn(|| {
                format!("ignored {other:?} on `{control_key}`: not an agent of this host")
            }),
            Err(e) => self.odd_orders.warn(|| {
                format!(
                    "ignored an order on `{control_key}` that does not parse: {}",
                    crate::hosts::printable(&e.to_string(), 200)
                )
            }),
        }
        false
    }

    /// Reports the new lines of events.jsonl, then the agents that have ended.
    fn send_news(&mut self, report: &impl Fn(&Report)) {
        if let Some(tail) = &mut self.events {
            tail.send_new(report);
        }
        report_exits(&mut self.children, report);
    }

    /// Stops every agent still running here, and reports the last events and every exit.
    fn stop(&mut self, report: &impl Fn(&Report)) {
        let mut all: Vec<Running> = std::mem::take(&mut self.children).into_values().collect();
        stop_all(&mut all);
        self.children = all.into_iter().map(|r| (r.agent, r)).collect();
        self.send_news(report);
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

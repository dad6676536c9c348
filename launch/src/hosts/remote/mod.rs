//! The launcher's side of a run across hosts: it connects to every host (a host that cannot be
//! reached, or refuses, fails the start with a line that names it), asks each to take its
//! agents, runs the hub bridge, and gives the supervisor a [`RemoteChild`] per remote agent
//! that starts, signals, kills and reaps like a local child. The events a remote world or
//! coordinator logs come as they are written ([`RemoteHosts::take_events`]); at the end it
//! gathers the files the hosts' agents wrote into the run folder.
//!
//! - this file: [`RemoteHosts`], the run's hosts as the supervisor uses them, and the hub's
//!   bridge;
//! - `connect`: one host's session, its clock, its start request and the reports it sends;
//! - `child`: [`RemoteChild`], an agent's process on a host;
//! - `gather`: what the hosts send back at the end: their agents' files and the bridge's
//!   latency.

mod child;
mod connect;
mod gather;

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{anyhow, bail};
use swarmhunt_shared::AgentId;
use swarmhunt_shared::ipc::{RunIpc, wire_fingerprint};
use zenoh::Wait;

use super::bridge::{Bridge, BridgeStats, Link, Plan};
use super::wire::{self, Control, Start};
use super::{HostSpec, Placement, ZenohBase, at_host, printable};
use child::RemoteChild;
use connect::{HostEnd, ask_to_start, connect};
use gather::write_gathered;

/// How long a host gets to answer an order (start a hunter, finish the run).
const ANSWER_WITHIN: Duration = Duration::from_secs(10);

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
}

impl Drop for RemoteHosts {
    fn drop(&mut self) {
        let _ = self.finish(None);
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

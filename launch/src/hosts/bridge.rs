//! The bridge between one host's iceoryx2 run and its Zenoh peers: the same loop on the
//! launcher (peers: every host) and on a host (peer: the launcher). See the module above for the
//! order it keeps and the liveness it mirrors.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::Context;
use serde::Serialize;
use swarmhunt_shared::clock::monotonic_ns;
use swarmhunt_shared::ipc::{Channel, Relay, RunIpc, sent_ns};
use swarmhunt_shared::latency::{LatencyHist, Percentiles};
use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};

use super::{Throttle, wire, z};
use swarmhunt_shared::RunId;

/// The largest batch one put carries (bytes): a pass with more is sent as several batches, in
/// order, so that a host can refuse anything larger ([`super::MAX_HOST_MESSAGE_BYTES`]).
pub(crate) const MAX_BATCH_BYTES: usize = 1 << 20;

/// How often the bridge looks at its local agents' node states.
const LIVENESS_EVERY: Duration = Duration::from_millis(20);

/// How long an idle pass sleeps: from the shortest, doubling while nothing moves, up to the
/// longest (so an idle bridge costs little CPU and a busy one adds at most tens of µs).
const IDLE_MIN: Duration = Duration::from_micros(20);
const IDLE_MAX: Duration = Duration::from_micros(500);

/// One peer of this end.
pub(crate) struct Link {
    /// The peer's name in keys: a host's name, or [`wire::LAUNCHER`].
    pub peer: String,
    pub session: zenoh::Session,
    /// The channels the peer wants (of this end's own, and of what it passes on).
    pub wants: BTreeSet<Channel>,
    /// The messages from this peer whose delivery is timed: those written on the peer's own
    /// host (not the ones it passes on), whose send stamps are in its clock.
    pub timed: BTreeSet<Channel>,
    /// The agents on the peer's side of this link: its tokens stand in for these alone, and
    /// this end announces every other agent alive here.
    pub theirs: BTreeSet<String>,
    /// The peer's CLOCK_MONOTONIC minus this end's (ns), as [`estimate_offset`] found it.
    pub clock_offset_ns: i64,
}

/// What a bridge reads, writes and mirrors.
pub(crate) struct Plan {
    /// The local iceoryx2 run (its id may differ from the run's: hosts on one machine).
    pub local: RunIpc,
    /// The run's id, as the launcher named it: the Zenoh keys use it.
    pub run_id: RunId,
    /// This end's name in keys.
    pub me: String,
    pub reads: Vec<Channel>,
    pub writes: Vec<Channel>,
    /// The channels that let the others go on: sent after everything read with them.
    pub last: fn(Channel) -> bool,
    /// Every agent of the run.
    pub agents: Vec<String>,
    pub links: Vec<Link>,
}

/// What a bridge did, written at the end of a run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct BridgeStats {
    pub batches_sent: u64,
    pub frames_sent: u64,
    pub batches_received: u64,
    pub frames_received: u64,
    /// Batches refused whole because a frame was malformed.
    pub batches_rejected: u64,
    /// Messages that arrived and could not be written locally.
    pub write_errors: u64,
    /// From each peer: writer's send → this bridge's receipt, the peer's clock offset applied
    /// (percentiles, and the histogram as (ns, count) buckets to merge).
    pub delivery_us: BTreeMap<String, Percentiles>,
    pub delivery_buckets: BTreeMap<String, Vec<(u64, u64)>>,
}

/// A running bridge: its thread, until [`Bridge::stop`].
pub(crate) struct Bridge {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<BridgeStats>>,
}

impl std::fmt::Debug for Bridge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bridge").finish_non_exhaustive()
    }
}

impl Bridge {
    /// Starts the bridge; returns once its ports and Zenoh subscriptions are open.
    pub fn start(plan: Plan) -> anyhow::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<(), String>>();
        let flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name(format!("bridge-{}", plan.me))
            .spawn(move || match Ends::open(plan) {
                Ok(mut ends) => {
                    let _ = ready_tx.send(Ok(()));
                    ends.run(&flag);
                    ends.finish_stats()
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(format!("{e:#}")));
                    BridgeStats::default()
                }
            })
            .context("cannot start the bridge's thread")?;
        let ready = ready_rx
            .recv_timeout(Duration::from_secs(10))
            .map_err(|_| anyhow::anyhow!("the bridge did not come up within 10 s"));
        let bridge = Self {
            stop,
            thread: Some(thread),
        };
        ready?.map_err(|e| anyhow::anyhow!("the bridge: {e}"))?;
        Ok(bridge)
    }

    /// Stops the bridge (its tokens and stand-ins go with it); what it did.
    pub fn stop(mut self) -> BridgeStats {
        self.halt()
    }

    fn halt(&mut self) -> BridgeStats {
        self.stop.store(true, Ordering::Relaxed);
        self.thread
            .take()
            .and_then(|t| t.join().ok())
            .unwrap_or_default()
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        let _ = self.halt();
    }
}

/// The peer's clock minus this end's (ns) and its uncertainty (half the best round trip), from
/// `pings` round trips: `ask` sends this end's time and returns the peer's time at the answer.
/// The sample with the shortest round trip is kept (Cristian's method).
pub(crate) fn estimate_offset(
    pings: usize,
    mut ask: impl FnMut() -> Option<u64>,
) -> Option<(i64, u64)> {
    let mut best: Option<(u64, i64)> = None;
    for _ in 0..pings {
        let t0 = monotonic_ns();
        let Some(peer) = ask() else { continue };
        let t2 = monotonic_ns();
        let rtt = t2.saturating_sub(t0);
        let offset = peer as i64 - (t0 / 2 + t2 / 2) as i64;
        if best.is_none_or(|(r, _)| rtt < r) {
            best = Some((rtt, offset));
        }
    }
    best.map(|(rtt, offset)| (offset, rtt / 2))
}

/// One peer, opened.
struct Open {
    link: Link,
    publisher: Publisher<'static>,
    frames: Subscriber<FifoChannelHandler<Sample>>,
    alive: Subscriber<FifoChannelHandler<Sample>>,
    /// Messages from other peers to pass on to this one, before the next batch's own (frames,
    /// and how many).
    forward: Vec<u8>,
    forwarded: u64,
    /// This end's agents' tokens on this peer's session.
    tokens: BTreeMap<String, LivelinessToken>,
    delivery: LatencyHist,
}

/// The bridge's thread state.
struct Ends {
    relay: Relay,
    local: RunIpc,
    run_id: RunId,
    /// The key this end's frames arrive on (what a warning about a bad batch names).
    inbox: String,
    reads_last: fn(Channel) -> bool,
    /// What arrives that is read here (the rest is only passed on).
    writes: BTreeSet<Channel>,
    agents: Vec<String>,
    peers: Vec<Open>,
    /// A hello from one peer waits in another's queue: tokens go out before it does.
    hello_passed_on: bool,
    stats: BridgeStats,
    refused_batches: Throttle,
    write_failures: Throttle,
}

impl Ends {
    fn open(plan: Plan) -> anyhow::Result<Self> {
        let relay = Relay::open(&plan.local, &plan.reads, &plan.writes)
            .context("opening the run's services")?;
        let mut peers = Vec::new();
        for link in plan.links {
            let s = &link.session;
            let publisher = z(s
                .declare_publisher(wire::frames_key(&plan.run_id, &link.peer))
                .congestion_control(CongestionControl::Block)
                .express(true)
                .wait())?;
            let frames = z(s
                .declare_subscriber(wire::frames_key(&plan.run_id, &plan.me))
                .wait())?;
            let alive = z(s
                .liveliness()
                .declare_subscriber(wire::alive_all(&plan.run_id))
                .history(true)
                .wait())?;
            peers.push(Open {
                link,
                publisher,
                frames,
                alive,
                forward: Vec::new(),
                forwarded: 0,
                tokens: BTreeMap::new(),
                delivery: LatencyHist::new(),
            });
        }
        Ok(Self {
            relay,
            local: plan.local,
            inbox: wire::frames_key(&plan.run_id, &plan.me),
            run_id: plan.run_id,
            reads_last: plan.last,
            writes: plan.writes.iter().copied().collect(),
            agents: plan.agents,
            peers,
            hello_passed_on: false,
            stats: BridgeStats::default(),
            refused_batches: Throttle::default(),
            write_failures: Throttle::default(),
        })
    }

    fn finish_stats(mut self) -> BridgeStats {
        for p in &self.peers {
            let name = p.link.peer.clone();
            self.stats
                .delivery_us
                .insert(name.clone(), p.delivery.percentiles_us());
            self.stats
                .delivery_buckets
                .insert(name, p.delivery.to_buckets());
        }
        self.stats
    }

    fn run(&mut self, stop: &AtomicBool) {
        let mut last_liveness = Instant::now() - LIVENESS_EVERY;
        let (mut first, mut rest) = (Vec::new(), Vec::new());
        let mut idle = IDLE_MIN;
        while !stop.load(Ordering::Relaxed) {
            let mut moved = self.send(&mut first, &mut rest);
            moved |= self.receive();
            if last_liveness.elapsed() >= LIVENESS_EVERY {
                last_liveness = Instant::now();
                self.announce();
            }
            self.follow_remote_liveness();
            if moved {
                idle = IDLE_MIN;
            } else {
                std::thread::sleep(idle);
                idle = (idle * 2).min(IDLE_MAX);
            }
        }
    }

    /// Reads the channels sent last first, then the rest, and sends each peer one batch: the
    /// rest, what other peers passed on, then the last. Returns whether anything went.
    fn send(
        &mut self,
        last: &mut Vec<(Channel, Vec<u8>)>,
        rest: &mut Vec<(Channel, Vec<u8>)>,
    ) -> bool {
        last.clear();
        rest.clear();
        let is_last = self.reads_last;
        let read = self
            .relay
            .drain(is_last, last)
            .and_then(|()| self.relay.drain(|c| !is_last(c), rest));
        if let Err(e) = read {
            tracing::warn!("bridge: reading the run's topics: {e}");
        }
        // An agent's token goes out before its hello, on the same link: so a peer stands in for
        // it before the world can count it present (the world sweeps node states at its start).
        let hello = rest
            .iter()
            .chain(last.iter())
            .any(|(ch, _)| *ch == Channel::Hello);
        if hello || std::mem::take(&mut self.hello_passed_on) {
            self.announce();
        }
        let mut moved = false;
        for p in &mut self.peers {
            let mut batch = Vec::new();
            let mut frames = 0;
            for (ch, bytes) in rest.iter() {
                if p.link.wants.contains(ch) {
                    wire::push_frame(&mut batch, *ch, bytes);
                    frames += 1;
                }
            }
            batch.append(&mut p.forward);
            frames += std::mem::take(&mut p.forwarded);
            for (ch, bytes) in last.iter() {
                if p.link.wants.contains(ch) {
                    wire::push_frame(&mut batch, *ch, bytes);
                    frames += 1;
                }
            }
            if batch.is_empty() {
                continue;
            }
            moved = true;
            for part in wire::split_batch(&batch, MAX_BATCH_BYTES) {
                match p.publisher.put(part.to_vec()).wait() {
                    Ok(()) => self.stats.batches_sent += 1,
                    Err(e) => tracing::warn!("bridge: sending to {}: {e}", p.link.peer),
                }
            }
            self.stats.frames_sent += frames;
        }
        moved
    }

    /// Writes what arrived and is read here; what other peers want is passed on to them, in
    /// the order it came. Returns whether anything came.
    fn receive(&mut self) -> bool {
        let mut moved = false;
        for from in 0..self.peers.len() {
            while let Ok(Some(sample)) = self.peers[from].frames.try_recv() {
                moved = true;
                // Tokens that came before this batch are in their queue by now: stand in first,
                // so nothing written below names an agent that is not there yet.
                self.follow_remote_liveness();
                let batch = sample.payload().to_bytes();
                let frames = match wire::read_frames(&batch) {
                    Ok(f) => f,
                    Err(e) => {
                        // Anyone who can reach this end can publish on its key: the batch is
                        // named by the key it came on, not blamed on the peer.
                        self.stats.batches_rejected += 1;
                        let inbox = &self.inbox;
                        self.refused_batches
                            .warn(|| format!("bridge: a batch on `{inbox}` refused: {e}"));
                        continue;
                    }
                };
                self.stats.batches_received += 1;
                let now = monotonic_ns();
                for (ch, bytes) in frames {
                    self.stats.frames_received += 1;
                    let link = &self.peers[from].link;
                    if link.timed.contains(&ch)
                        && let Some(sent) = sent_ns(ch, bytes)
                    {
                        let here = sent as i64 - link.clock_offset_ns;
                        if sent > 0 && here > 0 && now as i64 >= here {
                            self.peers[from].delivery.record_ns(now - here as u64);
                        }
                    }
                    if self.writes.contains(&ch)
                        && let Err(e) = self.relay.write(ch, bytes)
                    {
                        self.stats.write_errors += 1;
                        let inbox = &self.inbox;
                        self.write_failures
                            .warn(|| format!("bridge: a message on `{inbox}`: {e}"));
                    }
                    for (to, p) in self.peers.iter_mut().enumerate() {
                        if to != from && p.link.wants.contains(&ch) {
                            wire::push_frame(&mut p.forward, ch, bytes);
                            p.forwarded += 1;
                            self.hello_passed_on |= ch == Channel::Hello;
                        }
                    }
                }
            }
        }
        moved
    }

    /// Holds a token on every peer for each agent on this side of its link whose node is alive
    /// here (a stand-in for a third end's agent counts), and only those.
    fn announce(&mut self) {
        let Ok(nodes) = self.local.nodes() else {
            return;
        };
        let alive: BTreeSet<&String> = self.agents.iter().filter(|a| nodes.is_alive(a)).collect();
        for p in &mut self.peers {
            let ours = |agent: &String| alive.contains(agent) && !p.link.theirs.contains(agent);
            p.tokens.retain(|agent, _| ours(agent));
            for agent in &alive {
                if p.tokens.contains_key(*agent) || !ours(agent) {
                    continue;
                }
                let token = p
                    .link
                    .session
                    .liveliness()
                    .declare_token(wire::alive_key(&self.run_id, agent))
                    .wait();
                match token {
                    Ok(t) => {
                        p.tokens.insert((*agent).clone(), t);
                    }
                    Err(e) => tracing::warn!("bridge: announcing {agent}: {e}"),
                }
            }
        }
    }

    /// Stands in for every agent on a peer's side whose token appeared; stands down when it
    /// goes.
    fn follow_remote_liveness(&mut self) {
        for p in &self.peers {
            while let Ok(Some(sample)) = p.alive.try_recv() {
                let Some(agent) = wire::agent_of_alive_key(sample.key_expr().as_str()) else {
                    continue;
                };
                // The agents on that side only: not the launcher's or a host's own token, not
                // this end's agents, not a third end's (its own link says those).
                if !p.link.theirs.contains(agent) {
                    continue;
                }
                match sample.kind() {
                    SampleKind::Put => {
                        if let Err(e) = self.relay.stand_in(agent) {
                            tracing::warn!("bridge: standing in for {agent}: {e}");
                        }
                    }
                    SampleKind::Delete => self.relay.stand_down(agent),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_peer_clocks_offset_is_found_within_its_uncertainty() {
        for true_offset in [5_000_000_i64, -3_000_000, 0] {
            let (offset, within) = estimate_offset(8, || {
                std::thread::sleep(Duration::from_micros(50));
                Some((monotonic_ns() as i64 + true_offset) as u64)
            })
            .expect("an estimate");
            assert!(
                within >= 25_000,
                "half a round trip of at least 50 µs: {within}"
            );
            assert!(
                (offset - true_offset).unsigned_abs() <= within + 1,
                "{offset} vs {true_offset} ± {within}"
            );
        }
        assert_eq!(estimate_offset(4, || None), None, "no answer, no estimate");
    }

    #[test]
    fn the_shortest_round_trip_is_kept_and_its_half_is_the_uncertainty() {
        // The peer reads its clock at once and the answer is slow to come back: each reading is
        // early by the whole round trip's delay, so the estimate is off by exactly half of it.
        // The first round trip is slow; the others are fast.
        let offset = 1_000_000_000_i64;
        let mut k = 0;
        let (est, within) = estimate_offset(6, || {
            let peer = (monotonic_ns() as i64 + offset) as u64;
            let delay = if k == 0 { 5_000 } else { 500 };
            k += 1;
            std::thread::sleep(Duration::from_micros(delay));
            Some(peer)
        })
        .expect("an estimate");
        assert!(
            within < 1_000_000,
            "a fast round trip is kept: ± {within} ns"
        );
        let error = est - offset;
        assert!(
            (error + within as i64).abs() < 20_000,
            "off by half the round trip: {error} vs ± {within}"
        );
    }
}

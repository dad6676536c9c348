//! A multi-process run's summary.json, from the statistics its processes left in `agents/`,
//! its latency.json and its events.jsonl.

use std::collections::BTreeMap;
use std::path::Path;

use swarmhunt_shared::latency::hop;
use swarmhunt_shared::runfolder::{self, CoordinatorStats, HunterStats, RunEvent};
use swarmhunt_shared::{AgentId, Scenario};
use swarmhunt_world::metrics::MetricsSummary;

use super::{HopFigures, LatencyFigure, Summary, faults_from_events, latency_digest};

type WorldStats = runfolder::WorldStats<MetricsSummary>;

/// summary.json of the ipc run of `cfg` in `dir`, which took `wall_s` and whose last tick the
/// launcher saw at `last_sim_s`.
pub fn compose_summary(
    cfg: &Scenario,
    dir: &Path,
    wall_s: f64,
    interrupted: bool,
    last_sim_s: f64,
) -> Summary {
    let world: Option<WorldStats> = runfolder::read_stats(dir, "world");
    let mut metrics = match &world {
        Some(w) => w.metrics.clone(),
        None => {
            // The world died before it could report: what is known is how far it got.
            let mut m = swarmhunt_world::World::new(cfg).metrics();
            m.sim_time_s = last_sim_s;
            m
        }
    };
    // A world that died after its last snapshot (agents/world.json) may have captured since:
    // events.jsonl, written line by line, has the word on that.
    if !metrics.captured {
        let capture = runfolder::read_events(dir)
            .into_iter()
            .find_map(|e| match e.event {
                RunEvent::Capture { capture_time_s, .. } => Some(capture_time_s),
                _ => None,
            });
        if let Some(t) = capture {
            metrics.captured = true;
            metrics.capture_time_s = Some(t);
        }
    }
    let mut s = Summary::new(cfg, "ipc", metrics, wall_s);
    s.faults = faults_from_events(dir);
    s.rejected_messages =
        world.as_ref().map_or(0, |w| w.rejected_messages) + agents_rejected(cfg, dir);
    s.latency_us = latency(dir, world.as_ref());
    s.interrupted = interrupted || world.as_ref().is_none_or(|w| w.interrupted);
    s
}

/// The messages the coordinator and the hunters rejected.
fn agents_rejected(cfg: &Scenario, dir: &Path) -> u64 {
    let coordinator = runfolder::read_stats::<CoordinatorStats>(dir, "coordinator");
    let hunters = (0..cfg.hunters.len())
        .filter_map(|i| runfolder::read_stats::<HunterStats>(dir, &AgentId::Hunter(i).to_string()))
        .map(|h| h.rejected);
    coordinator.map_or(0, |c| c.rejected) + hunters.sum::<u64>()
}

/// latency.json's hops, with the world's own round trip and jitter where latency.json has none,
/// and its deadline misses.
fn latency(dir: &Path, world: Option<&WorldStats>) -> BTreeMap<String, LatencyFigure> {
    let mut latency = runfolder::read_latency(dir)
        .map(|l| latency_digest(&l))
        .unwrap_or_default();
    if let Some(w) = world {
        for (name, p) in [
            (hop::TICK_ROUND_TRIP, &w.tick_round_trip_us),
            (hop::TICK_JITTER, &w.tick_jitter_us),
        ] {
            if p.count > 0 {
                let full = LatencyFigure::Hop(HopFigures::full(p));
                latency.entry(name.to_string()).or_insert(full);
            }
        }
        let misses = LatencyFigure::Count(w.deadline_misses);
        latency.insert("deadline_misses".into(), misses);
    }
    latency
}

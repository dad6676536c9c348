//! Latency histograms (HDR): record nanoseconds, report microsecond percentiles.

use serde::{Deserialize, Serialize};

/// Percentiles of one histogram, in microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Percentiles {
    pub count: u64,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
}

/// An HDR histogram of durations from 1 ns to 10 minutes at three significant digits.
#[derive(Debug, Clone)]
pub struct LatencyHist(hdrhistogram::Histogram<u64>);

impl Default for LatencyHist {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHist {
    pub fn new() -> Self {
        // The bounds are constants that hdrhistogram accepts; fall back to auto-resizing anyway.
        let h =
            hdrhistogram::Histogram::new_with_bounds(1, 600_000_000_000, 3).unwrap_or_else(|_| {
                hdrhistogram::Histogram::new(3).unwrap_or_else(|_| unreachable_histogram())
            });
        Self(h)
    }

    pub fn record_ns(&mut self, ns: u64) {
        self.0.saturating_record(ns.max(1));
    }

    pub fn add(&mut self, other: &LatencyHist) {
        let _ = self.0.add(&other.0);
    }

    pub fn count(&self) -> u64 {
        self.0.len()
    }

    /// Its recorded values as (value ns, count) pairs: what another process needs to merge it
    /// exactly, at the histogram's precision (a host's bridge sends its own this way).
    pub fn to_buckets(&self) -> Vec<(u64, u64)> {
        self.0
            .iter_recorded()
            .map(|v| (v.value_iterated_to(), v.count_at_value()))
            .collect()
    }

    /// A histogram of (value ns, count) pairs from [`LatencyHist::to_buckets`].
    pub fn from_buckets(buckets: &[(u64, u64)]) -> Self {
        let mut h = Self::new();
        for &(value, count) in buckets {
            let _ = h.0.record_n(value.max(1), count);
        }
        h
    }

    pub fn percentiles_us(&self) -> Percentiles {
        if self.0.is_empty() {
            return Percentiles::default();
        }
        let us = |q: f64| self.0.value_at_quantile(q) as f64 / 1000.0;
        Percentiles {
            count: self.0.len(),
            p50: us(0.5),
            p90: us(0.9),
            p99: us(0.99),
            p999: us(0.999),
            max: self.0.max() as f64 / 1000.0,
        }
    }
}

fn unreachable_histogram() -> hdrhistogram::Histogram<u64> {
    // Histogram::new(3) only fails for sigfig > 5; this is never reached.
    hdrhistogram::Histogram::new_with_max(1 << 40, 2).unwrap_or_else(|_| std::process::abort())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_in_microseconds() {
        let mut h = LatencyHist::new();
        for k in 1..=1000u64 {
            h.record_ns(k * 1000);
        }
        let p = h.percentiles_us();
        assert_eq!(p.count, 1000);
        assert!((p.p50 - 500.0).abs() < 2.0, "{p:?}");
        assert!((p.max - 1000.0).abs() < 2.0, "{p:?}");
    }

    #[test]
    fn buckets_carry_a_histogram_whole() {
        let mut h = LatencyHist::new();
        for k in [5_000u64, 5_000, 70_000, 1_300_000, 9] {
            h.record_ns(k);
        }
        let back = LatencyHist::from_buckets(&h.to_buckets());
        assert_eq!(back.count(), 5);
        assert_eq!(back.percentiles_us(), h.percentiles_us());
    }
}

/// Hop names in latency.json, in the order of a tick.
pub mod hop {
    pub const TICK_DELIVERY: &str = "tick_delivery";
    pub const OBS_DELIVERY: &str = "obs_delivery";
    pub const SENSING: &str = "sensing";
    pub const PLANNING: &str = "planning";
    pub const AVOIDANCE: &str = "avoidance";
    pub const CONTROL: &str = "control";
    pub const HUNTER_COMPUTE: &str = "hunter_compute";
    pub const COMMAND_DELIVERY: &str = "command_delivery";
    pub const COORDINATOR_COMPUTE: &str = "coordinator_compute";
    /// The coordinator sends → the world, woken by it, has it. One send reaches every reader
    /// at once; the hunters are not woken by it (see [`ASSIGNMENT_AGE`]).
    pub const ASSIGNMENT_DELIVERY: &str = "assignment_delivery";
    /// The coordinator sent the orders a hunter flies at tick k → the hunter reads them for k:
    /// their age at use, about a period in real time (orders of k−1 fly at k).
    pub const ASSIGNMENT_AGE: &str = "assignment_age";
    pub const TICK_ROUND_TRIP: &str = "tick_round_trip";
    /// The round trip minus the slowest hunter's compute: what the transport and the
    /// scheduling cost per tick.
    pub const TICK_OVERHEAD: &str = "tick_overhead";
    pub const TICK_JITTER: &str = "tick_jitter";
    /// A message's way from its writer on one host to the bridge on another (runs across hosts;
    /// per direction, `launcher->b`, `b->launcher`).
    pub const BRIDGE_DELIVERY: &str = "bridge_delivery";
    pub const STAGES: [&str; 4] = [SENSING, PLANNING, AVOIDANCE, CONTROL];
}

/// One histogram per hop and agent; the aggregate of a hop is the sum of its agents'.
#[derive(Debug, Clone, Default)]
pub struct LatencyBook {
    hops: std::collections::BTreeMap<&'static str, std::collections::BTreeMap<String, LatencyHist>>,
}

impl LatencyBook {
    /// The agent's name is copied only the first time: a run records a few per hunter a tick.
    pub fn record(&mut self, hop: &'static str, agent: &str, ns: u64) {
        let agents = self.hops.entry(hop).or_default();
        match agents.get_mut(agent) {
            Some(h) => h.record_ns(ns),
            None => agents.entry(agent.to_string()).or_default().record_ns(ns),
        }
    }

    /// Records a one-way latency `recv − sent`, if both stamps are there and plausible.
    pub fn record_between(&mut self, hop: &'static str, agent: &str, sent_ns: u64, recv_ns: u64) {
        if sent_ns > 0 && recv_ns >= sent_ns && recv_ns - sent_ns < 60_000_000_000 {
            self.record(hop, agent, recv_ns - sent_ns);
        }
    }

    pub fn is_empty(&self) -> bool {
        self.hops.is_empty()
    }

    /// Adds `h` to `agent`'s histogram of `hop`.
    pub fn add(&mut self, hop: &'static str, agent: &str, h: &LatencyHist) {
        self.hops
            .entry(hop)
            .or_default()
            .entry(agent.to_string())
            .or_default()
            .add(h);
    }

    /// The aggregate and per-agent percentiles of one hop, as latency.json has them.
    pub fn hop_json(&self, hop: &str) -> Option<serde_json::Value> {
        self.to_json()["hops"].get(hop).cloned()
    }

    /// latency.json: `{clock, unit, hops: {hop: {aggregate, per_agent: {agent: percentiles}}}}`.
    pub fn to_json(&self) -> serde_json::Value {
        let mut hops = serde_json::Map::new();
        for (hop, agents) in &self.hops {
            let mut all = LatencyHist::new();
            let mut per_agent = serde_json::Map::new();
            for (agent, h) in agents {
                all.add(h);
                per_agent.insert(
                    agent.clone(),
                    serde_json::to_value(h.percentiles_us()).unwrap_or_default(),
                );
            }
            hops.insert(
                (*hop).to_string(),
                serde_json::json!({ "aggregate": all.percentiles_us(), "per_agent": per_agent }),
            );
        }
        serde_json::json!({ "clock": "CLOCK_MONOTONIC", "unit": "us", "hops": hops })
    }
}

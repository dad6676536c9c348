//! The run folder's JSON records, typed both ways: what the processes leave in `agents/*.json`
//! and latency.json, and what the launcher reads back for summary.json. The field names are the
//! files' format.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::{LATENCY_FILE, write_atomic, write_json};
use crate::latency::{LatencyBook, Percentiles};

/// `agents/world.json`: what the world leaves for the launcher's summary. `M` is the world's
/// `MetricsSummary` (the world crate owns that type).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WorldStats<M> {
    pub metrics: M,
    pub ticks: u64,
    pub rejected_messages: u64,
    pub deadline_misses: u64,
    pub interrupted: bool,
    /// Publish of tick k to the last command of k (lockstep), µs.
    pub tick_round_trip_us: Percentiles,
    /// Actual minus scheduled tick start (real time), µs.
    pub tick_jitter_us: Percentiles,
    /// Real time: ticks that started more than two periods late.
    #[serde(default)]
    pub stalls: u64,
    pub wall_time_s: f64,
}

/// `agents/hunter-<i>.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct HunterStats {
    pub ticks: u64,
    pub rejected: u64,
    pub rejected_by_port: RejectedByPort,
    /// Valid messages the links lost on their way to it (`[links]`); absent when none were.
    #[serde(default, skip_serializing_if = "LostByLink::is_none")]
    pub lost_by_link: LostByLink,
}

/// The neighbour states and assignments a hunter's links lost.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LostByLink {
    pub states: u64,
    pub assignments: u64,
}

impl LostByLink {
    pub fn is_none(&self) -> bool {
        self.states == 0 && self.assignments == 0
    }
}

/// A hunter's rejected messages, by the port they came in on.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RejectedByPort {
    pub observations: u64,
    pub states: u64,
    pub assignments: u64,
    pub ticks: u64,
}

/// `agents/coordinator.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CoordinatorStats {
    pub ticks: u64,
    pub rejected: u64,
}

/// latency.json: `{clock, hops: {hop: {aggregate, per_agent}}, mode, ticks, transport, unit}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatencyReport {
    /// `CLOCK_MONOTONIC`.
    pub clock: String,
    pub hops: BTreeMap<String, HopLatency>,
    /// `lockstep` or `realtime`.
    pub mode: String,
    pub ticks: u64,
    /// `ipc` or `inproc`.
    pub transport: String,
    /// `us`.
    pub unit: String,
}

/// One hop of latency.json: all agents together and each on its own (µs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HopLatency {
    pub aggregate: Percentiles,
    pub per_agent: BTreeMap<String, Percentiles>,
}

impl LatencyReport {
    /// The report of `book` for a run over `transport` in `mode` that made `ticks` ticks.
    pub fn new(
        book: &LatencyBook,
        transport: &str,
        mode: &str,
        ticks: u64,
    ) -> Result<Self, serde_json::Error> {
        let mut latency = book.to_json();
        latency["transport"] = transport.into();
        latency["mode"] = mode.into();
        latency["ticks"] = ticks.into();
        serde_json::from_value(latency)
    }

    /// Writes latency.json into `dir`: the one writer for the world process and the in-process
    /// engine. Keys are sorted at every level (through a JSON value), as the file always had
    /// them.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let doc = serde_json::to_value(self).map_err(std::io::Error::other)?;
        write_json(dir, LATENCY_FILE, &doc)
    }
}

/// `path` parsed as a `T`; `None` if it is missing or is not one.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Option<T> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

/// `<run>/agents/<name>.json`: where an agent leaves its statistics when it ends.
pub fn stats_path(run_dir: &Path, agent: &str) -> PathBuf {
    run_dir
        .join(super::AGENTS_DIR)
        .join(format!("{agent}.json"))
}

/// Writes an agent's statistics (whole file or nothing).
pub fn write_stats<T: serde::Serialize>(
    run_dir: &Path,
    agent: &str,
    stats: &T,
) -> std::io::Result<()> {
    let path = stats_path(run_dir, agent);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let text = serde_json::to_string_pretty(stats).map_err(std::io::Error::other)?;
    write_atomic(&path, text.as_bytes())
}

/// The statistics `agent` left in `run_dir` (see [`write_stats`]).
pub fn read_stats<T: DeserializeOwned>(run_dir: &Path, agent: &str) -> Option<T> {
    read_json(&stats_path(run_dir, agent))
}

/// `run_dir`'s latency.json.
pub fn read_latency(run_dir: &Path) -> Option<LatencyReport> {
    read_json(&run_dir.join(LATENCY_FILE))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_json_reads_back_typed() {
        let dir = std::env::temp_dir().join(format!("swarmhunt-latency-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let mut book = LatencyBook::default();
        book.record("tick_round_trip", "world", 250_000);
        book.record("planning", "hunter-0", 1_000_000);
        book.record("planning", "hunter-1", 3_000_000);
        let before = {
            let mut v = book.to_json();
            v["transport"] = "inproc".into();
            v["mode"] = "lockstep".into();
            v["ticks"] = 2.into();
            serde_json::to_string_pretty(&v).expect("json")
        };
        let report = LatencyReport::new(&book, "inproc", "lockstep", 2).expect("report");
        report.write(&dir).expect("write");
        let text = std::fs::read_to_string(dir.join(LATENCY_FILE)).expect("read");
        let r = read_latency(&dir).expect("typed");
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(
            (r.transport.as_str(), r.mode.as_str(), r.ticks),
            ("inproc", "lockstep", 2)
        );
        assert_eq!(
            (r.clock.as_str(), r.unit.as_str()),
            ("CLOCK_MONOTONIC", "us")
        );
        let planning = &r.hops["planning"];
        assert_eq!(planning.aggregate.count, 2);
        assert_eq!(planning.per_agent["hunter-1"].count, 1);
        // The typed writer writes the bytes the hand-built document had.
        assert_eq!(text, before);
        assert_eq!(r, report);
    }

    #[test]
    fn stats_keep_their_field_names() {
        let h = HunterStats {
            ticks: 10,
            rejected: 3,
            rejected_by_port: RejectedByPort {
                observations: 1,
                states: 1,
                assignments: 0,
                ticks: 1,
            },
            lost_by_link: LostByLink::default(),
        };
        assert_eq!(
            serde_json::to_string(&h).expect("json"),
            r#"{"ticks":10,"rejected":3,"rejected_by_port":{"observations":1,"states":1,"assignments":0,"ticks":1}}"#
        );
        let lossy = HunterStats {
            lost_by_link: LostByLink {
                states: 4,
                assignments: 1,
            },
            ..h
        };
        assert!(
            serde_json::to_string(&lossy)
                .expect("json")
                .ends_with(r#","lost_by_link":{"states":4,"assignments":1}}"#)
        );
        let c = CoordinatorStats {
            ticks: 10,
            rejected: 0,
        };
        assert_eq!(
            serde_json::to_string(&c).expect("json"),
            r#"{"ticks":10,"rejected":0}"#
        );
        let w = WorldStats {
            metrics: 7u8,
            ticks: 600,
            rejected_messages: 2,
            deadline_misses: 0,
            interrupted: false,
            tick_round_trip_us: Percentiles::default(),
            tick_jitter_us: Percentiles::default(),
            stalls: 1,
            wall_time_s: 1.5,
        };
        let v = serde_json::to_value(&w).expect("json");
        let keys: Vec<&str> = v
            .as_object()
            .expect("object")
            .keys()
            .map(|k| k.as_str())
            .collect();
        assert_eq!(
            keys,
            [
                "deadline_misses",
                "interrupted",
                "metrics",
                "rejected_messages",
                "stalls",
                "tick_jitter_us",
                "tick_round_trip_us",
                "ticks",
                "wall_time_s"
            ]
        );
        let back: WorldStats<u8> = serde_json::from_value(v).expect("back");
        assert_eq!((back.metrics, back.ticks), (7, 600));
    }
}

//! What the hosts send back at the end of a run: the files their agents wrote, of which only
//! an agent's own are let into the run folder, and the bridge's delivery times and the hosts'
//! clock offsets, added to latency.json.

use std::path::Path;

use anyhow::{Context, bail};

use super::RemoteHosts;
use crate::hosts::bridge::BridgeStats;
use crate::hosts::wire;

impl RemoteHosts {
    /// Adds `bridge_delivery` (per direction: `launcher->b` from host b's bridge, `b->launcher`
    /// from this one's) and each host's clock offset to the run's latency.json.
    pub(super) fn add_bridge_latency(
        &self,
        dir: &Path,
        launcher: &BridgeStats,
    ) -> anyhow::Result<()> {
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
pub(super) fn write_gathered(
    dir: &Path,
    rel: &str,
    bytes: &[u8],
    world_there: bool,
) -> anyhow::Result<()> {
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

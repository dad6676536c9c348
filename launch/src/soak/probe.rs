//! What the soak watches grow: open files and resident memory of every process of a run (from
//! /proc), and the run's files in /dev/shm.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;
use swarmhunt_shared::ipc::RunIpc;
use swarmhunt_shared::runfolder::{self, PIDS_FILE};

/// One process at one moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ProcessSample {
    pub pid: u32,
    pub fds: usize,
    pub rss_kb: u64,
}

/// The run at one moment.
#[derive(Debug, Clone, Serialize)]
pub struct Sample {
    /// Since the round's launcher started (s).
    pub at_s: f64,
    /// By agent name (`launcher`, `world`, `coordinator`, `hunter-<i>`); a process that is gone
    /// is left out.
    pub processes: BTreeMap<String, ProcessSample>,
    pub shm_files: usize,
}

/// Reads every process in pids.json and the run's shared-memory files.
pub fn sample(run_dir: &Path, run: Option<&RunIpc>, at_s: f64) -> Sample {
    let pids: BTreeMap<String, u32> =
        runfolder::read_json(&run_dir.join(PIDS_FILE)).unwrap_or_default();
    let processes = pids
        .into_iter()
        .filter_map(|(agent, pid)| Some((agent, process(pid)?)))
        .collect();
    Sample {
        at_s,
        processes,
        shm_files: run.map_or(0, |r| r.leftovers().0.len()),
    }
}

fn process(pid: u32) -> Option<ProcessSample> {
    let proc_dir = Path::new("/proc").join(pid.to_string());
    let status = std::fs::read_to_string(proc_dir.join("status")).ok()?;
    // A zombie (killed, not reaped yet) holds nothing any more.
    if status
        .lines()
        .any(|l| l.starts_with("State:") && l.contains('Z'))
    {
        return None;
    }
    let rss_kb = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0);
    let fds = std::fs::read_dir(proc_dir.join("fd")).ok()?.count();
    Some(ProcessSample { pid, fds, rss_kb })
}

/// How much one process grew over a round: from its first sample to its last.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Growth {
    pub agent: String,
    pub pid: u32,
    /// How long it was watched (s).
    pub watched_s: f64,
    pub fds: i64,
    pub rss_kb: i64,
}

/// The growth of every process watched for at least `min_watch_s` (the long-lived ones: the
/// launcher, the world, and agents that were not killed early), in name order. A process that
/// appears after the first sample (a respawn) is measured from `warm_up_s` after it appeared:
/// until then it is still making its connections.
pub fn growth(samples: &[Sample], warm_up_s: f64, min_watch_s: f64) -> Vec<Growth> {
    let mut seen: BTreeMap<(&str, u32), f64> = BTreeMap::new();
    let mut first: BTreeMap<(&str, u32), (f64, ProcessSample)> = BTreeMap::new();
    let mut last: BTreeMap<(&str, u32), (f64, ProcessSample)> = BTreeMap::new();
    for (n, s) in samples.iter().enumerate() {
        for (agent, p) in &s.processes {
            let key = (agent.as_str(), p.pid);
            let since = *seen.entry(key).or_insert(s.at_s);
            if n == 0 || s.at_s >= since + warm_up_s {
                first.entry(key).or_insert((s.at_s, *p));
                last.insert(key, (s.at_s, *p));
            }
        }
    }
    first
        .into_iter()
        .filter_map(|(key, (t0, p0))| {
            let (t1, p1) = last[&key];
            (t1 - t0 >= min_watch_s).then(|| Growth {
                agent: key.0.to_string(),
                pid: key.1,
                watched_s: t1 - t0,
                fds: p1.fds as i64 - p0.fds as i64,
                rss_kb: p1.rss_kb as i64 - p0.rss_kb as i64,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_can_be_read() {
        let me = process(std::process::id()).expect("/proc/self");
        assert!(me.fds >= 3 && me.rss_kb > 0, "{me:?}");
    }

    #[test]
    fn growth_is_last_minus_first_of_each_long_lived_process() {
        let at = |t: f64, fds: usize, procs: &[(&str, u32)]| Sample {
            at_s: t,
            processes: procs
                .iter()
                .map(|&(a, pid)| {
                    let rss_kb = 1000 + fds as u64;
                    (a.to_string(), ProcessSample { pid, fds, rss_kb })
                })
                .collect(),
            shm_files: 0,
        };
        let samples = [
            at(0.0, 10, &[("world", 1), ("hunter-0", 2)]),
            at(1.0, 12, &[("world", 1), ("hunter-0", 3)]),
            at(5.0, 13, &[("world", 1), ("hunter-0", 3)]),
        ];
        // The respawned hunter-0 (pid 3) warms up for 3 s: measured from 5 s, too short.
        let warm = growth(&samples, 3.0, 2.0);
        assert_eq!(warm.len(), 1, "{warm:?}");
        assert_eq!((warm[0].agent.as_str(), warm[0].fds), ("world", 3));
        let g = growth(&samples, 0.0, 2.0);
        assert_eq!(g.len(), 2, "{g:?}");
        assert_eq!(
            (g[0].agent.as_str(), g[0].pid, g[0].fds),
            ("hunter-0", 3, 1)
        );
        assert_eq!(
            (g[1].agent.as_str(), g[1].fds, g[1].rss_kb),
            ("world", 3, 3)
        );
    }
}

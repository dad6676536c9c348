//! What the launcher and a host say to each other over Zenoh: the key expressions, the control
//! messages (JSON: few and small) and the message frames (the run's messages as their bytes,
//! batched, in the order the bridge read them).

use serde::{Deserialize, Serialize};
pub use swarmhunt_shared::ipc::{FrameError, push_frame, read_frames, split_batch};
use swarmhunt_shared::{AgentId, RunId};

use super::{HostName, Placement};

/// Raised when what the two ends say to each other changes.
/// 3: the scenario goes as its resolved TOML; run ids and host names have a strict form.
pub const PROTOCOL: u32 = 3;

/// The name the launcher's end goes by in keys.
pub const LAUNCHER: &str = "launcher";

/// The host's queryable that starts a run.
pub const START_KEY: &str = "swarmhunt/host/start";

/// The host's queryable that answers its CLOCK_MONOTONIC (ns, 8 bytes little-endian): the
/// launcher estimates each host's clock offset from it before the run.
pub const CLOCK_KEY: &str = "swarmhunt/host/clock";

/// Frames for `dest` (a host's name, or [`LAUNCHER`]).
pub fn frames_key(run: &RunId, dest: &str) -> String {
    format!("swarmhunt/run/{run}/frames/{dest}")
}

/// The launcher's orders to host `host`.
pub fn control_key(run: &RunId, host: &HostName) -> String {
    format!("swarmhunt/run/{run}/control/{host}")
}

/// Host `host`'s reports to the launcher.
pub fn report_key(run: &RunId, host: &HostName) -> String {
    format!("swarmhunt/run/{run}/report/{host}")
}

/// The liveliness token of `agent` while its process is alive (on any host).
pub fn alive_key(run: &RunId, agent: &str) -> String {
    format!("swarmhunt/run/{run}/alive/{agent}")
}

/// The name a host's own liveliness token goes by (it holds it while it serves the run).
pub fn host_agent(host: &HostName) -> String {
    format!("host-{host}")
}

/// Every liveliness token of a run.
pub fn alive_all(run: &RunId) -> String {
    format!("swarmhunt/run/{run}/alive/*")
}

/// The agent a liveliness key names.
pub fn agent_of_alive_key(key: &str) -> Option<&str> {
    key.rsplit_once("/alive/").map(|(_, agent)| agent)
}

/// The launcher's request to run some agents of a run on a host.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Start {
    pub protocol: u32,
    /// [`swarmhunt_shared::ipc::wire_fingerprint`] of the launcher's build.
    pub fingerprint: String,
    pub version: String,
    pub run_id: RunId,
    /// The host's name in the launcher's `--hosts`: its keys use it.
    pub host: HostName,
    /// Its place in `--hosts` (0, 1, ...): its local run id is `<run id>h<slot>`.
    pub slot: usize,
    /// Where every agent runs (its hunter count sizes the services): the host runs those of
    /// its slot, and its bridge's plan follows from the rest.
    pub placement: Placement,
    /// Lockstep: the world's wait for one tick's commands (ms), as the launcher was given it.
    pub deadline_ms: u64,
    /// The run's clock origin on the launcher's CLOCK_MONOTONIC (ns): with the offset below,
    /// the host's agents count event wall times from the launcher's moment.
    pub origin_ns: u64,
    /// The resolved scenario (TOML), checked here as every agent checks it.
    pub scenario: String,
    /// The host's CLOCK_MONOTONIC minus the launcher's (ns), as the launcher estimated it.
    pub clock_offset_ns: i64,
}

/// The host's answer to a [`Start`].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum StartReply {
    Ready,
    Refused { reason: String },
}

/// The launcher's orders to a host during a run.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub enum Control {
    /// Start `agent`'s process (again; a coordinator that comes back resumes).
    Spawn { agent: AgentId, resume: bool },
    /// SIGKILL `agent`'s process.
    Kill { agent: AgentId },
    /// SIGTERM `agent`'s process.
    Terminate { agent: AgentId },
    /// The run is over: stop every process, send the files back, clean up.
    Finish,
}

/// A host's reports during a run.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Report {
    Started {
        agent: AgentId,
        pid: u32,
    },
    /// A process ended; `wait_status` is its raw wait status (as `waitpid` gives it).
    Exited {
        agent: AgentId,
        pid: u32,
        wait_status: i32,
    },
    /// An agent could not be started.
    Failed {
        agent: AgentId,
        reason: String,
    },
    /// Lines the world or the coordinator here appended to events.jsonl, as they come: the
    /// launcher's run folder has one events.jsonl, and its supervisor reads it as the run goes.
    Events {
        lines: String,
    },
    /// The files the host's agents wrote into their run folder, relative paths and contents.
    Files {
        files: Vec<(String, Vec<u8>)>,
    },
    /// Nothing of the run is left on the host.
    Finished,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(s: &str) -> RunId {
        s.parse().expect("a run id")
    }

    fn host(s: &str) -> HostName {
        s.parse().expect("a host name")
    }

    #[test]
    fn each_run_and_end_has_keys_of_its_own() {
        let mut all: Vec<(String, String, String)> = Vec::new();
        for run in ["r1", "r2"] {
            let r = id(run);
            for end in ["b", "c"] {
                let h = host(end);
                for k in [
                    frames_key(&r, end),
                    control_key(&r, &h),
                    report_key(&r, &h),
                    alive_key(&r, end),
                ] {
                    all.push((k, run.into(), end.into()));
                }
            }
            for k in [frames_key(&r, LAUNCHER), alive_key(&r, LAUNCHER)] {
                all.push((k, run.into(), LAUNCHER.into()));
            }
        }
        for (k, run, end) in &all {
            assert!(k.starts_with(&format!("swarmhunt/run/{run}/")), "{k}");
            assert!(k.ends_with(&format!("/{end}")), "{k}");
        }
        let mut keys: Vec<&String> = all.iter().map(|(k, _, _)| k).collect();
        let n = keys.len();
        keys.sort();
        keys.dedup();
        assert_eq!(keys.len(), n, "two purposes share a key");
    }

    #[test]
    fn every_token_of_a_run_and_only_those_match_its_liveliness_subscription() {
        use zenoh::key_expr::KeyExpr;
        let all = KeyExpr::new(alive_all(&id("r1"))).expect("key");
        for agent in ["hunter-3", "world", LAUNCHER, &host_agent(&host("b"))] {
            let mine = KeyExpr::new(alive_key(&id("r1"), agent)).expect("key");
            assert!(all.intersects(&mine), "{mine}");
            let other = KeyExpr::new(alive_key(&id("r2"), agent)).expect("key");
            assert!(!all.intersects(&other), "{other}");
        }
        let frames = KeyExpr::new(frames_key(&id("r1"), "b")).expect("key");
        assert!(!all.intersects(&frames));
    }

    #[test]
    fn a_hosts_token_is_no_agents_name() {
        assert_eq!(host_agent(&host("b")), "host-b");
        assert!(
            host_agent(&host("b"))
                .parse::<swarmhunt_shared::AgentId>()
                .is_err()
        );
        assert!(host_agent(&host("b")) != host_agent(&host("c")));
    }

    #[test]
    fn alive_keys_name_their_agent() {
        assert_eq!(
            agent_of_alive_key(&alive_key(&id("r1"), "hunter-3")),
            Some("hunter-3")
        );
    }
}

//! What the launcher and a host say to each other over Zenoh: the key expressions, the control
//! messages (JSON: few and small) and the message frames (the run's messages as their bytes,
//! batched, in the order the bridge read them).

use serde::{Deserialize, Serialize};
use swarmhunt_shared::ipc::Channel;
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

/// The frame header: channel tag, channel index, payload length.
const HEADER: usize = 1 + 2 + 4;

/// Appends one message to a batch.
pub fn push_frame(batch: &mut Vec<u8>, ch: Channel, bytes: &[u8]) {
    let (tag, index) = ch.code();
    batch.push(tag);
    batch.extend_from_slice(&index.to_le_bytes());
    batch.extend_from_slice(&(bytes.len() as u32).to_le_bytes());
    batch.extend_from_slice(bytes);
}

/// A batch cut at frame boundaries into parts of at most `max` bytes (a frame longer than `max`
/// goes alone): the parts, read in order, are the batch's frames in order.
pub fn split_batch(batch: &[u8], max: usize) -> Vec<&[u8]> {
    let mut parts = Vec::new();
    let (mut start, mut at) = (0, 0);
    while at < batch.len() {
        let len = batch.get(at + 3..at + HEADER).map_or(batch.len(), |l| {
            HEADER + u32::from_le_bytes([l[0], l[1], l[2], l[3]]) as usize
        });
        let end = (at + len).min(batch.len());
        if end - start > max && at > start {
            parts.push(&batch[start..at]);
            start = at;
        }
        at = end;
    }
    if start < batch.len() {
        parts.push(&batch[start..]);
    }
    parts
}

/// A batch that cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("a frame is cut off at byte {0}")]
    CutOff(usize),
    #[error("unknown channel tag {0}")]
    UnknownChannel(u8),
    #[error("{0:?}: {1} bytes, a message has {2}")]
    Length(Channel, usize, usize),
}

/// The messages of a batch, in order; the whole batch is refused if any frame is malformed.
pub fn read_frames(batch: &[u8]) -> Result<Vec<(Channel, &[u8])>, FrameError> {
    let mut out = Vec::new();
    let mut at = 0;
    while at < batch.len() {
        let head = batch.get(at..at + HEADER).ok_or(FrameError::CutOff(at))?;
        let tag = head[0];
        let index = u16::from_le_bytes([head[1], head[2]]);
        let len = u32::from_le_bytes([head[3], head[4], head[5], head[6]]) as usize;
        let ch = Channel::from_code(tag, index).ok_or(FrameError::UnknownChannel(tag))?;
        if len != ch.message_len() {
            return Err(FrameError::Length(ch, len, ch.message_len()));
        }
        let body = batch
            .get(at + HEADER..at + HEADER + len)
            .ok_or(FrameError::CutOff(at))?;
        out.push((ch, body));
        at += HEADER + len;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(ch: Channel, fill: u8) -> Vec<u8> {
        vec![fill; ch.message_len()]
    }

    #[test]
    fn frames_come_back_in_order() {
        let sent = [
            (Channel::State(2), msg(Channel::State(2), 7)),
            (Channel::Cmd(2), msg(Channel::Cmd(2), 9)),
            (Channel::Hello, msg(Channel::Hello, 1)),
        ];
        let mut batch = Vec::new();
        for (ch, m) in &sent {
            push_frame(&mut batch, *ch, m);
        }
        let got = read_frames(&batch).unwrap();
        assert_eq!(got.len(), 3);
        for ((ch, m), (gch, gm)) in sent.iter().zip(&got) {
            assert_eq!(ch, gch);
            assert_eq!(&m[..], *gm);
        }
    }

    #[test]
    fn a_malformed_batch_is_refused() {
        let mut batch = Vec::new();
        push_frame(&mut batch, Channel::Tick, &msg(Channel::Tick, 3));
        let cut = &batch[..batch.len() - 1];
        assert_eq!(read_frames(cut), Err(FrameError::CutOff(0)));
        let mut wrong = Vec::new();
        push_frame(&mut wrong, Channel::Tick, &[0; 5]);
        assert_eq!(
            read_frames(&wrong),
            Err(FrameError::Length(
                Channel::Tick,
                5,
                Channel::Tick.message_len()
            ))
        );
        let mut unknown = batch.clone();
        unknown[0] = 99;
        assert_eq!(read_frames(&unknown), Err(FrameError::UnknownChannel(99)));
    }

    #[test]
    fn a_batch_split_in_parts_is_the_same_frames_in_order() {
        let mut batch = Vec::new();
        let mut sent = Vec::new();
        for i in 0..40u16 {
            let ch = if i % 3 == 0 {
                Channel::Obs(i)
            } else {
                Channel::State(i)
            };
            push_frame(&mut batch, ch, &msg(ch, i as u8));
            sent.push(ch);
        }
        let obs = Channel::Obs(0).message_len() + HEADER;
        for max in [
            1,
            obs,
            obs + 1,
            3 * obs,
            batch.len() / 2,
            batch.len(),
            usize::MAX,
        ] {
            let parts = split_batch(&batch, max);
            assert_eq!(parts.concat(), batch, "max {max}");
            let mut got = Vec::new();
            for p in &parts {
                let frames = read_frames(p).expect("each part is a batch");
                assert!(
                    p.len() <= max || frames.len() == 1,
                    "max {max}: {}",
                    p.len()
                );
                got.extend(frames.into_iter().map(|(ch, _)| ch));
            }
            assert_eq!(got, sent, "max {max}");
        }
        assert!(split_batch(&[], 10).is_empty());
    }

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

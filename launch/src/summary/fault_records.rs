//! summary.json's `faults`: one record per fault of a run (a planned kill, or a death the
//! launcher saw), with what followed it in events.jsonl.

use std::path::Path;

use serde::Serialize;
use swarmhunt_shared::AgentId;
use swarmhunt_shared::runfolder::{self, EventRecord, RunEvent};

/// How an agent went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum FaultKind {
    #[serde(rename = "planned kill")]
    PlannedKill,
    #[serde(rename = "died")]
    Died,
}

/// When something happened: simulated and wall time (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct When {
    pub t: f64,
    pub wall_s: f64,
}

impl From<&EventRecord> for When {
    fn from(e: &EventRecord) -> Self {
        Self {
            t: e.t,
            wall_s: e.wall_s,
        }
    }
}

/// From the fault to its detection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DetectionLatency {
    pub sim_s: f64,
    pub wall_ms: f64,
}

/// The first new formation (or coordinator resume) after the fault.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Reformation {
    pub epoch: u64,
    pub t: f64,
}

/// One fault and what followed it: detection (and its latency), failsafe, re-formation,
/// respawn, rejoin and the next capture. Fields in alphabetical order, as summary.json always
/// had them; what did not follow is `null`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultRecord {
    pub agent: String,
    pub detection: Option<When>,
    pub detection_latency: Option<DetectionLatency>,
    pub failsafe: Option<When>,
    pub kill_to_recapture_s: Option<f64>,
    pub kind: FaultKind,
    pub recapture: Option<When>,
    pub reformation: Option<Reformation>,
    pub rejoin: Option<When>,
    pub respawn: Option<When>,
    pub t: f64,
    pub wall_s: f64,
}

/// One record per kill and per unplanned exit in `dir`'s events.jsonl.
pub fn faults_from_events(dir: &Path) -> Vec<FaultRecord> {
    let mut events = runfolder::read_events(dir);
    events.sort_by(|a, b| {
        (a.t, a.wall_s)
            .partial_cmp(&(b.t, b.wall_s))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    (0..events.len())
        .filter_map(|k| fault_record(&events, k))
        .collect()
}

/// The record of `events[k]`, if that is a fault.
fn fault_record(events: &[EventRecord], k: usize) -> Option<FaultRecord> {
    let e = &events[k];
    let (agent, kind) = match &e.event {
        RunEvent::Kill { agent, .. } => (agent.as_str(), FaultKind::PlannedKill),
        RunEvent::Exit { agent, .. } => (agent.as_str(), FaultKind::Died),
        _ => return None,
    };
    // What followed the fault in simulated time. Events of the same tick may carry a wall time
    // a little before the kill's (the world can see the node gone before the launcher has
    // written its kill line), so they count as after it too.
    let after: Vec<&EventRecord> = events
        .iter()
        .enumerate()
        .filter(|(j, x)| *j != k && x.t >= e.t - 1e-9)
        .map(|(_, x)| x)
        .collect();
    let find = |pred: &dyn Fn(&RunEvent) -> bool| after.iter().copied().find(|x| pred(&x.event));
    let of_agent = |x: &RunEvent| x.agent() == Some(agent);
    // A hunter's loss is detected by the coordinator; the coordinator's by the world.
    let detection = if agent.parse::<AgentId>().is_ok_and(AgentId::is_hunter) {
        find(&|x| matches!(x, RunEvent::Detection { .. }) && of_agent(x))
    } else {
        find(&|x| matches!(x, RunEvent::Lost { .. }) && of_agent(x))
    };
    let reformation = find(&|x| matches!(x, RunEvent::Assignment { .. } | RunEvent::Resume { .. }));
    let recapture = find(&|x| matches!(x, RunEvent::Capture { .. } | RunEvent::Recapture { .. }));
    Some(FaultRecord {
        agent: agent.to_string(),
        detection: detection.map(When::from),
        detection_latency: detection.map(|d| DetectionLatency {
            sim_s: d.t - e.t,
            wall_ms: (d.wall_s - e.wall_s) * 1000.0,
        }),
        failsafe: find(&|x| matches!(x, RunEvent::Failsafe { .. }) && of_agent(x)).map(When::from),
        kill_to_recapture_s: recapture.map(|r| r.t - e.t),
        kind,
        recapture: recapture.map(When::from),
        reformation: reformation.and_then(|r| match r.event {
            RunEvent::Assignment { epoch, .. } | RunEvent::Resume { epoch } => {
                Some(Reformation { epoch, t: r.t })
            }
            _ => None,
        }),
        rejoin: find(&|x| matches!(x, RunEvent::Rejoin { .. }) && of_agent(x)).map(When::from),
        respawn: find(&|x| matches!(x, RunEvent::Respawn { .. }) && of_agent(x)).map(When::from),
        t: e.t,
        wall_s: e.wall_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(t: f64, wall_s: f64, e: RunEvent) -> String {
        let mut ev = e.at(t);
        ev.wall_s = wall_s;
        serde_json::to_string(&ev).expect("line")
    }

    /// A planned kill and what followed it, read back as the record summary.json has always
    /// carried (keys sorted, `null` for what did not follow).
    #[test]
    fn a_kill_and_its_aftermath() {
        let dir = std::env::temp_dir().join(format!("swarmhunt-faults-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let agent = || "hunter-1".to_string();
        let lines = [
            line(
                1.0,
                0.1,
                RunEvent::Capture {
                    capture_time_s: 1.0,
                    hunters: 4,
                },
            ),
            line(
                5.0,
                0.5,
                RunEvent::Kill {
                    agent: agent(),
                    pid: 42,
                    signal: "SIGKILL".into(),
                },
            ),
            line(
                5.0,
                0.49,
                RunEvent::Failsafe {
                    agent: agent(),
                    reason: "lost".into(),
                },
            ),
            line(
                5.3,
                0.6,
                RunEvent::Detection {
                    agent: agent(),
                    via: "heartbeat".into(),
                },
            ),
            line(
                5.3,
                0.61,
                RunEvent::Assignment {
                    epoch: 2,
                    live: vec![],
                    shape: "triangle".into(),
                    radius_m: 2.0,
                    offsets: vec![],
                },
            ),
            line(
                9.5,
                0.9,
                RunEvent::Recapture {
                    since_s: 9.5,
                    hunters: 3,
                },
            ),
            r#"{"t":9.6,"wall_s":0.95,"event":"respawn","agent":"hunt"#.to_string(),
        ];
        std::fs::write(dir.join(runfolder::EVENTS_FILE), lines.join("\n")).expect("write");
        let faults = faults_from_events(&dir);
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(faults.len(), 1);
        let json = serde_json::to_value(&faults[0]).expect("json");
        let expected = serde_json::json!({
            "agent": "hunter-1",
            "detection": { "t": 5.3, "wall_s": 0.6 },
            "detection_latency": { "sim_s": 5.3 - 5.0, "wall_ms": (0.6 - 0.5) * 1000.0 },
            "failsafe": { "t": 5.0, "wall_s": 0.49 },
            "kill_to_recapture_s": 4.5,
            "kind": "planned kill",
            "recapture": { "t": 9.5, "wall_s": 0.9 },
            "reformation": { "epoch": 2, "t": 5.3 },
            "rejoin": null,
            "respawn": null,
            "t": 5.0,
            "wall_s": 0.5,
        });
        assert_eq!(json, expected);
        // The struct writes its keys in the order the JSON map always had them.
        assert_eq!(
            serde_json::to_string(&faults[0]).expect("text"),
            serde_json::to_string(&expected).expect("text")
        );
    }
}

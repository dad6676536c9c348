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

/// The launcher did not restart the agent, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NotRespawned {
    pub reason: String,
    pub t: f64,
    pub wall_s: f64,
}

/// One fault and what followed it: detection (and its latency), failsafe, re-formation,
/// respawn (or why there was none), rejoin and the next capture. Fields in alphabetical
/// order, as summary.json always had them; what did not follow is `null`.
///
/// What is about the agent (detection, failsafe, respawn, rejoin) and the re-formation are
/// taken only from the fault's own window: from its kill (or death) up to the next fault of
/// the same agent. Under a kill storm an agent can die again before all of it followed, and
/// what followed the next death is that fault's, not this one's. The rejoin is the respawned
/// process's, so it comes at or after the respawn. The recapture is the swarm's next capture
/// after the fault, whoever died since.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultRecord {
    pub agent: String,
    pub detection: Option<When>,
    pub detection_latency: Option<DetectionLatency>,
    pub failsafe: Option<When>,
    pub kill_to_recapture_s: Option<f64>,
    pub kind: FaultKind,
    pub not_respawned: Option<NotRespawned>,
    pub recapture: Option<When>,
    pub reformation: Option<Reformation>,
    pub rejoin: Option<When>,
    pub respawn: Option<When>,
    pub t: f64,
    pub wall_s: f64,
}

/// One record per kill and per unplanned exit in `dir`'s events.jsonl.
pub fn faults_from_events(dir: &Path) -> Vec<FaultRecord> {
    faults_in(runfolder::read_events(dir))
}

/// One record per kill and per unplanned exit among `events` (in any order).
pub fn faults_in(mut events: Vec<EventRecord>) -> Vec<FaultRecord> {
    events.sort_by(|a, b| {
        (a.t, a.wall_s)
            .partial_cmp(&(b.t, b.wall_s))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    (0..events.len())
        .filter_map(|k| fault_record(&events, k))
        .collect()
}

/// Events of the same tick may carry a wall time a little before the kill's (the world can
/// see the node gone before the launcher has written its kill line): simulated time decides
/// which fault an event follows, and an event of a fault's own tick follows that fault.
const SAME_TICK: f64 = 1e-9;

/// The agent and kind of `e`, if it is a fault.
fn fault_of(e: &RunEvent) -> Option<(&str, FaultKind)> {
    match e {
        RunEvent::Kill { agent, .. } => Some((agent.as_str(), FaultKind::PlannedKill)),
        RunEvent::Exit { agent, .. } => Some((agent.as_str(), FaultKind::Died)),
        _ => None,
    }
}

/// The record of `events[k]` (sorted by time), if that is a fault.
fn fault_record(events: &[EventRecord], k: usize) -> Option<FaultRecord> {
    let e = &events[k];
    let (agent, kind) = fault_of(&e.event)?;
    // The window ends at the agent's next fault.
    let next = events[k + 1..]
        .iter()
        .find(|x| fault_of(&x.event).is_some_and(|(a, _)| a == agent))
        .map(|x| x.t);
    let follows = |x: &EventRecord| x.t >= e.t - SAME_TICK;
    let in_window = |x: &EventRecord| follows(x) && next.is_none_or(|n| x.t < n - SAME_TICK);
    let others = || {
        events
            .iter()
            .enumerate()
            .filter(move |(j, _)| *j != k)
            .map(|(_, x)| x)
    };
    let window: Vec<&EventRecord> = others().filter(|x| in_window(x)).collect();
    let find = |pred: &dyn Fn(&RunEvent) -> bool| window.iter().copied().find(|x| pred(&x.event));
    let of_agent = |x: &RunEvent| x.agent() == Some(agent);
    let is_hunter = agent.parse::<AgentId>().is_ok_and(AgentId::is_hunter);
    // A hunter's loss is detected by the coordinator; the coordinator's by the world.
    let detection = if is_hunter {
        find(&|x| matches!(x, RunEvent::Detection { .. }) && of_agent(x))
    } else {
        find(&|x| matches!(x, RunEvent::Lost { .. }) && of_agent(x))
    };
    // A hunter's re-formation leaves it out; a coordinator's is its successor's first word.
    let reformation = find(&|x| match x {
        RunEvent::Assignment { live, .. } => !is_hunter || !live.iter().any(|l| l == agent),
        RunEvent::Resume { .. } => !is_hunter,
        _ => false,
    });
    let respawn = find(&|x| matches!(x, RunEvent::Respawn { .. }) && of_agent(x));
    let rejoin = respawn.and_then(|r| {
        window.iter().copied().find(|x| {
            matches!(x.event, RunEvent::Rejoin { .. })
                && of_agent(&x.event)
                && x.t >= r.t - SAME_TICK
        })
    });
    let not_respawned = find(&|x| matches!(x, RunEvent::NotRespawned { .. }) && of_agent(x))
        .and_then(|x| match &x.event {
            RunEvent::NotRespawned { reason, .. } => Some(NotRespawned {
                reason: reason.clone(),
                t: x.t,
                wall_s: x.wall_s,
            }),
            _ => None,
        });
    let recapture = others().filter(|x| follows(x)).find(|x| {
        matches!(
            x.event,
            RunEvent::Capture { .. } | RunEvent::Recapture { .. }
        )
    });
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
        not_respawned,
        recapture: recapture.map(When::from),
        reformation: reformation.and_then(|r| match r.event {
            RunEvent::Assignment { epoch, .. } | RunEvent::Resume { epoch } => {
                Some(Reformation { epoch, t: r.t })
            }
            _ => None,
        }),
        rejoin: rejoin.map(When::from),
        respawn: respawn.map(When::from),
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
            "not_respawned": null,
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

    fn at(t: f64, wall_s: f64, event: RunEvent) -> EventRecord {
        EventRecord { t, wall_s, event }
    }

    fn kill(agent: &str, pid: u32) -> RunEvent {
        RunEvent::Kill {
            agent: agent.into(),
            pid,
            signal: "SIGKILL".into(),
        }
    }

    fn respawn(agent: &str, pid: u32) -> RunEvent {
        RunEvent::Respawn {
            agent: agent.into(),
            pid,
        }
    }

    fn failsafe(agent: &str) -> RunEvent {
        RunEvent::Failsafe {
            agent: agent.into(),
            reason: "process gone".into(),
        }
    }

    fn detection(agent: &str) -> RunEvent {
        RunEvent::Detection {
            agent: agent.into(),
            via: "node state".into(),
        }
    }

    fn lost(agent: &str) -> RunEvent {
        RunEvent::Lost {
            agent: agent.into(),
            via: "node state".into(),
        }
    }

    fn rejoin(agent: &str) -> RunEvent {
        RunEvent::Rejoin {
            agent: agent.into(),
        }
    }

    fn assignment(epoch: u64, live: &[&str]) -> RunEvent {
        RunEvent::Assignment {
            epoch,
            live: live.iter().map(|s| s.to_string()).collect(),
            shape: "triangle".into(),
            radius_m: 2.0,
            offsets: vec![],
        }
    }

    fn t_of(w: Option<When>) -> Option<f64> {
        w.map(|w| w.t)
    }

    /// A hunter killed again just after its respawn, before it rejoined: its first fault got
    /// no failsafe (the drone was still in failsafe), no detection and no re-formation of its
    /// own. What followed the second kill is the second fault's alone.
    #[test]
    fn a_kill_storm_keeps_each_faults_events_to_itself() {
        let (h0, h1, h2, h3) = ("hunter-0", "hunter-1", "hunter-2", "hunter-3");
        let events = vec![
            at(3.0, 0.30, kill(h1, 10)),
            at(3.0, 0.30, kill(h2, 20)),
            at(3.0, 0.31, failsafe(h2)),
            at(3.1, 0.32, detection(h2)),
            at(3.1, 0.33, assignment(2, &[h0, h1, h3])),
            at(3.1, 0.34, respawn(h1, 11)),
            at(3.2, 0.40, kill(h1, 11)),
            at(3.2, 0.40, lost(h1)),
            at(3.2, 0.40, failsafe(h1)),
            at(3.3, 0.41, detection(h1)),
            at(3.3, 0.42, assignment(3, &[h0, h3])),
            at(3.7, 0.50, respawn(h1, 12)),
            at(3.7, 0.55, rejoin(h1)),
            at(3.8, 0.56, assignment(4, &[h0, h1, h3])),
        ];
        let f = faults_in(events);
        assert_eq!(
            f.iter()
                .map(|f| (f.agent.as_str(), f.t))
                .collect::<Vec<_>>(),
            [(h1, 3.0), (h2, 3.0), (h1, 3.2)]
        );
        let (first, second) = (&f[0], &f[2]);
        assert_eq!(first.detection, None);
        assert_eq!(first.detection_latency, None);
        assert_eq!(first.failsafe, None);
        // The epoch-2 formation still counted hunter-1 in: it was no re-formation for it.
        assert_eq!(first.reformation, None);
        assert_eq!(t_of(first.respawn), Some(3.1));
        assert_eq!(
            first.rejoin, None,
            "the rejoin at 3.7 is the second fault's"
        );
        assert_eq!(t_of(second.detection), Some(3.3));
        assert_eq!(t_of(second.failsafe), Some(3.2));
        assert_eq!(second.reformation, Some(Reformation { epoch: 3, t: 3.3 }));
        assert_eq!(t_of(second.respawn), Some(3.7));
        assert_eq!(t_of(second.rejoin), Some(3.7));
        // hunter-2 died once: its fault has what followed it, re-formation included.
        assert_eq!(t_of(f[1].detection), Some(3.1));
        assert_eq!(f[1].reformation, Some(Reformation { epoch: 2, t: 3.1 }));
    }

    /// A coordinator killed twice in a row, its first successor killed before it resumed, and
    /// the first death never seen by the world (real time before the fix): the second fault's
    /// detection and resume are not the first's, with a latency spanning both.
    #[test]
    fn a_coordinator_killed_twice_gets_no_detection_or_resume_of_the_next() {
        let c = "coordinator";
        let events = vec![
            at(5.0, 1.0, kill(c, 30)),
            at(5.0, 1.04, respawn(c, 31)),
            at(7.0, 3.0, kill(c, 31)),
            at(7.1, 3.05, lost(c)),
            at(7.1, 3.06, respawn(c, 32)),
            at(7.4, 3.4, RunEvent::Resume { epoch: 3 }),
        ];
        let f = faults_in(events);
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].detection, None);
        assert_eq!(f[0].reformation, None);
        assert_eq!(t_of(f[0].respawn), Some(5.0));
        let latency = f[1].detection_latency.expect("detected");
        assert!((latency.sim_s - 0.1).abs() < 1e-9, "{latency:?}");
        assert_eq!(f[1].reformation, Some(Reformation { epoch: 3, t: 7.4 }));
    }

    /// A late command of the dead process can make the world log a rejoin before the respawn:
    /// that is not the respawned hunter's rejoin.
    #[test]
    fn a_rejoin_before_the_respawn_is_not_the_respawned_hunters() {
        let h = "hunter-2";
        let events = vec![
            at(3.0, 0.30, kill(h, 20)),
            at(3.0, 0.35, rejoin(h)),
            at(3.5, 0.50, respawn(h, 21)),
            at(3.6, 0.60, rejoin(h)),
        ];
        let f = faults_in(events);
        assert_eq!(t_of(f[0].rejoin), Some(3.6));
        // Without a respawn there is no rejoin at all.
        let f = faults_in(vec![at(3.0, 0.30, kill(h, 20)), at(3.0, 0.35, rejoin(h))]);
        assert_eq!(f[0].rejoin, None);
    }

    /// A hunter whose drone crashed while it was dead is not respawned: the record says so.
    #[test]
    fn a_hunter_not_respawned_says_why() {
        let h = "hunter-0";
        let events = vec![
            at(0.5, 0.1, kill(h, 5)),
            at(0.5, 0.1, failsafe(h)),
            at(
                1.4,
                0.2,
                RunEvent::Collision(runfolder::Collision::Obstacle {
                    agent: h.into(),
                    obstacle: 0,
                    downed: true,
                }),
            ),
            at(
                3.5,
                0.4,
                RunEvent::NotRespawned {
                    agent: h.into(),
                    reason: "drone crashed".into(),
                },
            ),
        ];
        let f = faults_in(events);
        assert_eq!(f[0].respawn, None);
        let why = f[0].not_respawned.as_ref().expect("not respawned");
        assert_eq!((why.reason.as_str(), why.t), ("drone crashed", 3.5));
        let json = serde_json::to_value(&f[0]).expect("json");
        assert_eq!(json["not_respawned"]["reason"], "drone crashed");
    }
}

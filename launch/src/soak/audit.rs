//! What a soak round's run folder says about the faults it took: was each kill and pause
//! noticed, were records lost, did the world stall.

use std::path::Path;

use serde::Serialize;
use swarmhunt_shared::runfolder::{
    self, EventRecord, RunEvent, TRAJECTORY_FILE, read_events, stats_path,
};
use swarmhunt_world::metrics::MetricsSummary;

use super::chaos::{FaultKind, Injected};

/// How far the soak's clock and the run's may disagree (s): the launcher's clock starts a
/// moment after the soak spawned it, and its events are written when they are seen.
const CLOCK_SLACK_S: f64 = 1.0;

/// Faults this close to the world's end (s) are not judged: nothing is left to notice them.
const JUDGE_BEFORE_END_S: f64 = 1.0;

/// How much earlier than the launcher's reap the world may notice a death (s).
const REAP_SLACK_S: f64 = 0.2;

/// A pause is noticed within this long after it ends (s): the silent hunter's failsafe or its
/// rejoin can come a few ticks after SIGCONT.
const PAUSE_NOTICE_S: f64 = 2.0;

/// One injected fault and what the run did about it.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    #[serde(flatten)]
    pub fault: Injected,
    /// The event that noticed it (the world's `lost` or `failsafe`, the coordinator's
    /// `detection`, the launcher's `hang`), if one did.
    pub noticed_by: Option<String>,
    /// Kills: from the launcher reaping the process to the first such event (ms).
    pub detection_ms: Option<f64>,
    /// Kills: the launcher started a new process.
    pub respawned: bool,
    /// Whether there was something to notice: the world ran on long enough after it (a fault
    /// in a round's last second is recorded, not judged), and a hunter's drone was flown by it
    /// (a hunter killed or paused again before it rejoined leaves its drone in the failsafe it
    /// is in already: nothing changes that anyone could notice).
    pub judged: bool,
}

/// What one round's folder shows.
#[derive(Debug, Clone, Serialize)]
pub struct RoundAudit {
    pub ticks: u64,
    pub stalls: u64,
    /// Ticks missing from the trajectory, or with rows missing.
    pub lost_records: u64,
    pub captures: usize,
    pub recaptures: usize,
    pub outcomes: Vec<Outcome>,
}

/// Reads `dir` after its run ended; `hunters` is the team size.
pub fn audit(dir: &Path, hunters: usize, faults: &[Injected]) -> RoundAudit {
    let events = read_events(dir);
    let world: Option<runfolder::WorldStats<MetricsSummary>> =
        runfolder::read_json(&stats_path(dir, "world"));
    let count = |f: fn(&RunEvent) -> bool| events.iter().filter(|e| f(&e.event)).count();
    let world_end = events
        .iter()
        .find(|e| matches!(e.event, RunEvent::WorldEnd { .. }))
        .map(|e| e.wall_s);
    RoundAudit {
        ticks: world.as_ref().map_or(0, |w| w.ticks),
        stalls: world.as_ref().map_or(0, |w| w.stalls),
        lost_records: lost_records(&dir.join(TRAJECTORY_FILE), hunters + 1),
        captures: count(|e| matches!(e, RunEvent::Capture { .. })),
        recaptures: count(|e| matches!(e, RunEvent::Recapture { .. })),
        outcomes: faults
            .iter()
            .map(|f| Outcome {
                judged: world_end.is_none_or(|end| f.at_s + JUDGE_BEFORE_END_S <= end)
                    && flying(&events, f),
                ..outcome(f, &events)
            })
            .collect(),
    }
}

/// Was the fault's agent flying when it struck: the coordinator always; a hunter unless its
/// last sign before the fault was a death or a failsafe it has not rejoined from.
fn flying(events: &[EventRecord], f: &Injected) -> bool {
    if !f.agent.starts_with("hunter-") {
        return true;
    }
    let last = events
        .iter()
        .rev()
        .filter(|e| e.wall_s < f.at_s && e.event.agent() == Some(f.agent.as_str()))
        .find(|e| {
            matches!(
                e.event,
                RunEvent::Rejoin { .. }
                    | RunEvent::Failsafe { .. }
                    | RunEvent::Lost { .. }
                    | RunEvent::Exit { .. }
            )
        });
    last.is_none_or(|e| matches!(e.event, RunEvent::Rejoin { .. }))
}

/// Is `e` a sign that someone noticed `agent` gone or silent?
fn notices(e: &RunEvent, agent: &str) -> bool {
    e.agent() == Some(agent)
        && matches!(
            e,
            RunEvent::Lost { .. }
                | RunEvent::Detection { .. }
                | RunEvent::Failsafe { .. }
                | RunEvent::Hang { .. }
        )
}

fn outcome(f: &Injected, events: &[EventRecord]) -> Outcome {
    let named = |e: &&EventRecord| e.event.agent() == Some(f.agent.as_str());
    match f.kind {
        FaultKind::Kill => {
            // The launcher's reap of that very process: the run's own clock for the kill.
            let reaped = events
                .iter()
                .filter(named)
                .find(|e| matches!(&e.event, RunEvent::Exit { pid, .. } if *pid == f.pid));
            // The world may see the death a moment before the launcher reaps it.
            let since = reaped.map_or(f.at_s - CLOCK_SLACK_S, |e| e.wall_s - REAP_SLACK_S);
            let noticed = events
                .iter()
                .filter(named)
                .find(|e| e.wall_s >= since && notices(&e.event, &f.agent));
            let respawned = events.iter().filter(named).any(|e| {
                e.wall_s >= since
                    && matches!(&e.event, RunEvent::Respawn { pid, .. } if *pid != f.pid)
            });
            Outcome {
                fault: f.clone(),
                noticed_by: noticed.map(|e| kind_of(&e.event)),
                detection_ms: reaped
                    .zip(noticed)
                    .map(|(r, n)| (n.wall_s - r.wall_s).max(0.0) * 1000.0),
                respawned,
                judged: true,
            }
        }
        FaultKind::Pause => {
            let until = f.until_s.unwrap_or(f.at_s);
            let noticed = events.iter().filter(named).find(|e| {
                e.wall_s >= f.at_s - CLOCK_SLACK_S
                    && e.wall_s <= until + PAUSE_NOTICE_S + CLOCK_SLACK_S
                    && notices(&e.event, &f.agent)
            });
            Outcome {
                fault: f.clone(),
                noticed_by: noticed.map(|e| kind_of(&e.event)),
                detection_ms: None,
                respawned: false,
                judged: true,
            }
        }
    }
}

/// The event's name as events.jsonl writes it.
fn kind_of(e: &RunEvent) -> String {
    serde_json::to_value(e)
        .ok()
        .and_then(|v| v.get("event")?.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// Ticks of the trajectory that are missing (a gap between two written ticks) or short of
/// `rows_per_tick` rows. The last tick may be cut off by an interrupt: it does not count.
fn lost_records(path: &Path, rows_per_tick: usize) -> u64 {
    // The run folder's one reader: a malformed row is left out, and its tick comes up short.
    let Ok(bytes) = std::fs::read(path) else {
        return 0;
    };
    let Ok(read) = swarmhunt_shared::runfolder::parse_trajectory(&bytes) else {
        return 0;
    };
    let mut per_tick: Vec<(u64, usize)> = Vec::new();
    for row in &read.rows {
        match per_tick.last_mut() {
            Some((t, n)) if *t == row.tick => *n += 1,
            _ => per_tick.push((row.tick, 1)),
        }
    }
    per_tick.pop();
    let mut lost = 0;
    for pair in per_tick.windows(2) {
        lost += pair[1].0.saturating_sub(pair[0].0 + 1);
    }
    lost + per_tick.iter().filter(|(_, n)| *n < rows_per_tick).count() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_and_short_ticks_are_lost_records() {
        let dir = std::env::temp_dir().join(format!("soak-audit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("t.csv");
        let row = |t: u64| format!("0.0,{t},a,hunter,0,0,0,0,0,0,0,0,0,0,0,alive\n");
        let mut text = format!("{}\n", swarmhunt_shared::runfolder::TRAJECTORY_HEADER);
        for t in [0, 0, 1, 1, 3, 3, 4, 5, 5, 6] {
            text.push_str(&row(t));
        }
        // A malformed row: left out, as the report and the replay leave it out.
        text.insert_str(text.find("0.0,5,").expect("tick 5"), "0.0,5,a,garbage\n");
        std::fs::write(&path, text).expect("write");
        // Tick 2 is missing, tick 4 has one row of two; tick 6, the last, may be cut off.
        assert_eq!(lost_records(&path, 2), 2);
        std::fs::remove_dir_all(&dir).expect("clean");
    }

    #[test]
    fn a_kill_is_noticed_by_the_first_sign_after_the_reap() {
        let at = |wall_s: f64, event: RunEvent| EventRecord {
            t: 0.0,
            wall_s,
            event,
        };
        let s = |x: &str| x.to_string();
        let events = [
            at(
                1.0,
                RunEvent::Failsafe {
                    agent: s("hunter-1"),
                    reason: s("silent"),
                },
            ),
            at(
                5.0,
                RunEvent::Exit {
                    agent: s("hunter-1"),
                    pid: 42,
                    status: s("signal: 9"),
                },
            ),
            at(
                5.02,
                RunEvent::Lost {
                    agent: s("hunter-1"),
                    via: s("node state"),
                },
            ),
            at(
                7.0,
                RunEvent::Respawn {
                    agent: s("hunter-1"),
                    pid: 43,
                },
            ),
        ];
        let kill = Injected {
            kind: FaultKind::Kill,
            agent: s("hunter-1"),
            pid: 42,
            at_s: 5.1,
            until_s: None,
        };
        let o = outcome(&kill, &events);
        assert_eq!(o.noticed_by.as_deref(), Some("lost"));
        assert!((o.detection_ms.expect("latency") - 20.0).abs() < 1e-6);
        assert!(o.respawned);
        let pause = Injected {
            kind: FaultKind::Pause,
            agent: s("hunter-2"),
            pid: 50,
            at_s: 2.0,
            until_s: Some(3.0),
        };
        assert_eq!(outcome(&pause, &events).noticed_by, None);
    }

    #[test]
    fn a_hunter_not_back_from_its_failsafe_is_not_flying() {
        let s = |x: &str| x.to_string();
        let at = |wall_s: f64, event: RunEvent| EventRecord {
            t: 0.0,
            wall_s,
            event,
        };
        let events = [
            at(
                1.0,
                RunEvent::Failsafe {
                    agent: s("hunter-0"),
                    reason: s("silent"),
                },
            ),
            at(
                1.5,
                RunEvent::Rejoin {
                    agent: s("hunter-0"),
                },
            ),
            at(
                3.0,
                RunEvent::Lost {
                    agent: s("hunter-0"),
                    via: s("node state"),
                },
            ),
            at(
                3.0,
                RunEvent::Respawn {
                    agent: s("hunter-0"),
                    pid: 8,
                },
            ),
        ];
        let fault = |agent: &str, at_s: f64| Injected {
            kind: FaultKind::Pause,
            agent: s(agent),
            pid: 8,
            at_s,
            until_s: Some(at_s + 1.0),
        };
        assert!(flying(&events, &fault("hunter-0", 0.5)), "before anything");
        assert!(!flying(&events, &fault("hunter-0", 1.2)), "in its failsafe");
        assert!(flying(&events, &fault("hunter-0", 2.0)), "rejoined");
        assert!(
            !flying(&events, &fault("hunter-0", 3.5)),
            "respawned, not rejoined"
        );
        assert!(flying(&events, &fault("coordinator", 3.5)));
    }
}

//! The replay's timeline: the formations and the marks drawn from events.jsonl.

use std::collections::HashMap;
use std::path::Path;

use swarmhunt_shared::runfolder::{Collision, EVENTS_FILE, RunEvent, read_events};

/// A new formation: its vertices are the target's position plus `offsets[k]` for `live[k]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Epoch {
    pub t: f64,
    pub epoch: u64,
    pub shape: String,
    /// Indices into [`super::ReplayData::agents`].
    pub live: Vec<usize>,
    pub offsets: Vec<[f64; 3]>,
}

/// A mark on the timeline.
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    pub t: f64,
    /// kill, lost, respawn, collision, capture, failsafe, gate, ...
    pub kind: &'static str,
    /// Index into [`super::ReplayData::agents`], if the event is about one.
    pub agent: Option<usize>,
    pub label: String,
}

/// The formations and the marks of events.jsonl (whose torn lines `read_events` leaves out).
pub(super) fn timeline(run_dir: &Path, index: &HashMap<&str, usize>) -> (Vec<Epoch>, Vec<Mark>) {
    let mut epochs = Vec::new();
    let mut marks = Vec::new();
    if !run_dir.join(EVENTS_FILE).exists() {
        return (epochs, marks);
    }
    let who = |a: &str| index.get(a).copied();
    for rec in read_events(run_dir) {
        let t = rec.t;
        let mut mark = |kind: &'static str, agent: Option<&str>, label: String| {
            marks.push(Mark {
                t,
                kind,
                agent: agent.and_then(who),
                label,
            });
        };
        match rec.event {
            RunEvent::Assignment {
                epoch,
                live,
                shape,
                offsets,
                ..
            } => {
                // `offsets[k]` is the vertex of `live[k]`.
                let (live, offsets) = live
                    .iter()
                    .zip(&offsets)
                    .filter_map(|(a, o)| match (who(a), o.as_slice()) {
                        (Some(i), &[x, y, z]) => Some((i, [x, y, z])),
                        _ => None,
                    })
                    .unzip();
                mark("assignment", None, format!("epoch {epoch}: {shape}"));
                epochs.push(Epoch {
                    t,
                    epoch,
                    shape,
                    live,
                    offsets,
                });
            }
            RunEvent::Gate { go, epoch } => mark(
                "gate",
                None,
                format!("gate {} (epoch {epoch})", if go { "go" } else { "hold" }),
            ),
            RunEvent::Kill { agent, signal, .. } => {
                mark("kill", Some(&agent), format!("{agent} killed ({signal})"))
            }
            RunEvent::Lost { agent, via } => {
                mark("lost", Some(&agent), format!("{agent} lost ({via})"))
            }
            RunEvent::Detection { agent, via } => mark(
                "lost",
                Some(&agent),
                format!("coordinator saw {agent} gone ({via})"),
            ),
            RunEvent::Respawn { agent, .. } => {
                mark("respawn", Some(&agent), format!("{agent} respawned"))
            }
            RunEvent::NotRespawned { agent, reason } => mark(
                "respawn",
                Some(&agent),
                format!("{agent} not respawned: {reason}"),
            ),
            RunEvent::Hang { agent, silent_s } => mark(
                "hang",
                Some(&agent),
                format!("{agent} hung ({silent_s:.1} s silent)"),
            ),
            RunEvent::Exit { agent, status, .. } => {
                mark("exit", Some(&agent), format!("{agent} exited ({status})"))
            }
            RunEvent::Failsafe { agent, reason } => mark(
                "failsafe",
                Some(&agent),
                format!("{agent} failsafe: {reason}"),
            ),
            RunEvent::Rejoin { agent } => mark("rejoin", Some(&agent), format!("{agent} rejoined")),
            RunEvent::Landed { agent } => mark("landed", Some(&agent), format!("{agent} landed")),
            RunEvent::Collision(c) => match c {
                Collision::Ground { agent, speed_mps } => mark(
                    "collision",
                    Some(&agent),
                    format!("{agent} hit the ground at {speed_mps:.2} m/s"),
                ),
                Collision::Obstacle {
                    agent,
                    obstacle,
                    downed,
                } => mark(
                    "collision",
                    Some(&agent),
                    if downed {
                        format!("obstacle {obstacle} hit {agent}, down on the ground")
                    } else {
                        format!("{agent} hit obstacle {obstacle}")
                    },
                ),
                Collision::Uav {
                    agents, distance_m, ..
                } => mark(
                    "collision",
                    agents.first().map(String::as_str),
                    format!("{} collided ({distance_m:.2} m)", agents.join(" and ")),
                ),
            },
            RunEvent::Capture {
                capture_time_s,
                hunters,
            } => mark(
                "capture",
                None,
                format!("captured by {hunters} at {capture_time_s:.1} s"),
            ),
            RunEvent::Recapture { since_s, hunters } => mark(
                "capture",
                None,
                format!("recaptured by {hunters} ({since_s:.1} s after the loss)"),
            ),
            RunEvent::EncirclementLost => mark("lost", None, "encirclement lost".to_string()),
            _ => {}
        }
    }
    (epochs, marks)
}

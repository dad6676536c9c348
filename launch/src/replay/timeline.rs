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
        if let RunEvent::Assignment {
            epoch,
            live,
            shape,
            offsets,
            ..
        } = rec.event
        {
            marks.push(Mark {
                t,
                kind: "assignment",
                agent: None,
                label: format!("epoch {epoch}: {shape}"),
            });
            let (live, offsets) = vertices(&live, &offsets, who);
            epochs.push(Epoch {
                t,
                epoch,
                shape,
                live,
                offsets,
            });
        } else if let Some((kind, agent, label)) = describe(&rec.event) {
            marks.push(Mark {
                t,
                kind,
                agent: agent.and_then(who),
                label,
            });
        }
    }
    (epochs, marks)
}

/// An assignment's hunters (as agent indices) with their offsets: `offsets[k]` is the vertex
/// of `live[k]`; a name not in the replay or an offset not of three numbers is left out.
fn vertices(
    live: &[String],
    offsets: &[Vec<f64>],
    who: impl Fn(&str) -> Option<usize>,
) -> (Vec<usize>, Vec<[f64; 3]>) {
    live.iter()
        .zip(offsets)
        .filter_map(|(a, o)| match (who(a), o.as_slice()) {
            (Some(i), &[x, y, z]) => Some((i, [x, y, z])),
            _ => None,
        })
        .unzip()
}

/// What a mark says of an event: its kind, the agent it is about (by name), its label.
type Described<'a> = (&'static str, Option<&'a str>, String);

/// The mark of any event but an assignment; none for events the timeline does not show.
fn describe(event: &RunEvent) -> Option<Described<'_>> {
    agent_event(event).or_else(|| team_event(event))
}

/// An event about one agent: its process (killed, lost, respawned, ...) or its flight.
fn agent_event(event: &RunEvent) -> Option<Described<'_>> {
    let (kind, agent, label) = match event {
        RunEvent::Kill { agent, signal, .. } => {
            ("kill", agent, format!("{agent} killed ({signal})"))
        }
        RunEvent::Lost { agent, via } => ("lost", agent, format!("{agent} lost ({via})")),
        RunEvent::Detection { agent, via } => (
            "lost",
            agent,
            format!("coordinator saw {agent} gone ({via})"),
        ),
        RunEvent::Respawn { agent, .. } => ("respawn", agent, format!("{agent} respawned")),
        RunEvent::NotRespawned { agent, reason } => {
            ("respawn", agent, format!("{agent} not respawned: {reason}"))
        }
        RunEvent::Hang { agent, silent_s } => (
            "hang",
            agent,
            format!("{agent} hung ({silent_s:.1} s silent)"),
        ),
        RunEvent::Exit { agent, status, .. } => {
            ("exit", agent, format!("{agent} exited ({status})"))
        }
        RunEvent::Failsafe { agent, reason } => {
            ("failsafe", agent, format!("{agent} failsafe: {reason}"))
        }
        RunEvent::Rejoin { agent } => ("rejoin", agent, format!("{agent} rejoined")),
        RunEvent::Landed { agent } => ("landed", agent, format!("{agent} landed")),
        RunEvent::Collision(c) => return Some(collision(c)),
        _ => return None,
    };
    Some((kind, Some(agent.as_str()), label))
}

/// A collision, marked on the agent that hit (the first of two UAVs).
fn collision(c: &Collision) -> Described<'_> {
    match c {
        Collision::Ground { agent, speed_mps } => (
            "collision",
            Some(agent.as_str()),
            format!("{agent} hit the ground at {speed_mps:.2} m/s"),
        ),
        Collision::Obstacle {
            agent,
            obstacle,
            downed,
        } => (
            "collision",
            Some(agent.as_str()),
            if *downed {
                format!("obstacle {obstacle} hit {agent}, down on the ground")
            } else {
                format!("{agent} hit obstacle {obstacle}")
            },
        ),
        Collision::Uav {
            agents, distance_m, ..
        } => (
            "collision",
            agents.first().map(String::as_str),
            format!("{} collided ({distance_m:.2} m)", agents.join(" and ")),
        ),
    }
}

/// An event about the team: the start gate, the capture and its loss.
fn team_event(event: &RunEvent) -> Option<Described<'_>> {
    let (kind, label) = match event {
        RunEvent::Gate { go, epoch } => (
            "gate",
            format!("gate {} (epoch {epoch})", if *go { "go" } else { "hold" }),
        ),
        RunEvent::Capture {
            capture_time_s,
            hunters,
        } => (
            "capture",
            format!("captured by {hunters} at {capture_time_s:.1} s"),
        ),
        RunEvent::Recapture { since_s, hunters } => (
            "capture",
            format!("recaptured by {hunters} ({since_s:.1} s after the loss)"),
        ),
        RunEvent::EncirclementLost => ("lost", "encirclement lost".to_string()),
        _ => return None,
    };
    Some((kind, None, label))
}

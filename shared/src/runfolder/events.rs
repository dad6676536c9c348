//! The lines of events.jsonl as one typed enum. A writer builds a [`RunEvent`] and stamps it
//! with [`RunEvent::at`]; a reader parses whole lines into [`EventRecord`]s. Both go through the
//! field names below, which are the file's format (SPEC §9): rename one and the golden lines
//! in the tests fail.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{EVENTS_FILE, Event};

/// What happened, with its own fields. Serialized as `"event": "<snake_case name>"` plus the
/// fields, exactly as the `Event::new(t, name).with(..)` lines the processes write.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum RunEvent {
    /// The launcher (or the in-process engine) started the run. `run_id` only over ipc.
    Start {
        transport: String,
        hunters: usize,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        run_id: Option<String>,
    },
    /// The run ended: `interrupted` over ipc, `captured` in process.
    End {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        interrupted: Option<bool>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        captured: Option<bool>,
    },
    WorldStart {
        mode: String,
    },
    WorldEnd {
        interrupted: bool,
    },
    /// Lockstep: the world went on without the commands of these hunters.
    DeadlineMiss {
        missing: Vec<String>,
    },
    /// The world saw an agent gone (`via`: how it knew).
    Lost {
        agent: String,
        via: String,
    },
    /// The coordinator saw a hunter gone.
    Detection {
        agent: String,
        via: String,
    },
    /// The launcher killed an agent by plan.
    Kill {
        agent: String,
        pid: u32,
        signal: String,
    },
    /// An agent process ended without being killed by plan.
    Exit {
        agent: String,
        pid: u32,
        status: String,
    },
    Respawn {
        agent: String,
        pid: u32,
    },
    /// The launcher did not restart an agent that was due back (`reason`: why, e.g. its drone
    /// crashed while it was dead, so there is nothing for it to fly).
    NotRespawned {
        agent: String,
        reason: String,
    },
    /// Lockstep: the world held a tick `waited_s` seconds of wall time for the hello of an agent
    /// due back, and went on without it.
    HelloTimeout {
        agent: String,
        waited_s: f64,
    },
    /// The launcher saw a live agent make no progress for `silent_s` seconds of wall time.
    Hang {
        agent: String,
        silent_s: f64,
    },
    /// A drone in failsafe is flown by its hunter again.
    Rejoin {
        agent: String,
    },
    Failsafe {
        agent: String,
        reason: String,
    },
    Landed {
        agent: String,
    },
    Collision(Collision),
    Capture {
        capture_time_s: f64,
        hunters: usize,
    },
    Recapture {
        since_s: f64,
        hunters: usize,
    },
    EncirclementLost,
    /// A restarted coordinator adopted the hunters' epoch.
    Resume {
        epoch: u64,
    },
    /// A new formation for the live hunters.
    Assignment {
        epoch: u64,
        live: Vec<String>,
        shape: String,
        radius_m: f64,
        offsets: Vec<Vec<f64>>,
    },
    Gate {
        go: bool,
        epoch: u64,
    },
    /// Read side only: a line of a kind this version does not know.
    #[serde(other)]
    Other,
}

/// A `collision` event: what hit what.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Collision {
    Ground {
        agent: String,
        speed_mps: f64,
    },
    Uav {
        agents: Vec<String>,
        distance_m: f64,
    },
    Obstacle {
        agent: String,
        obstacle: usize,
        /// The drone was down already (landed, or on the ground with its process dead): the
        /// obstacle walked into it. Not a collision of the team that flies.
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        downed: bool,
    },
}

impl RunEvent {
    /// The event at simulated time `t`, as the writers take it (`wall_s` is stamped by the
    /// process that writes the line).
    pub fn at(&self, t: f64) -> Event {
        let mut event = Event::new(t, "");
        if let Ok(serde_json::Value::Object(mut fields)) = serde_json::to_value(self) {
            if let Some(serde_json::Value::String(name)) = fields.remove("event") {
                event.event = name;
            }
            event.fields = fields;
        }
        event
    }

    /// The agent the event is about, if it is about one.
    pub fn agent(&self) -> Option<&str> {
        match self {
            RunEvent::Lost { agent, .. }
            | RunEvent::Detection { agent, .. }
            | RunEvent::Kill { agent, .. }
            | RunEvent::Exit { agent, .. }
            | RunEvent::Respawn { agent, .. }
            | RunEvent::NotRespawned { agent, .. }
            | RunEvent::HelloTimeout { agent, .. }
            | RunEvent::Hang { agent, .. }
            | RunEvent::Rejoin { agent }
            | RunEvent::Failsafe { agent, .. }
            | RunEvent::Landed { agent }
            | RunEvent::Collision(
                Collision::Ground { agent, .. } | Collision::Obstacle { agent, .. },
            ) => Some(agent),
            _ => None,
        }
    }
}

impl RunEvent {
    /// Does this event say that `agent`'s drone crashed? Every collision the world logs crashes
    /// the drones it names (a touchdown only counts as one when too fast).
    pub fn crashes(&self, agent: &str) -> bool {
        match self {
            RunEvent::Collision(Collision::Ground { agent: a, .. })
            | RunEvent::Collision(Collision::Obstacle { agent: a, .. }) => a == agent,
            RunEvent::Collision(Collision::Uav { agents, .. }) => agents.iter().any(|a| a == agent),
            _ => false,
        }
    }
}

/// One parsed line of events.jsonl.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    /// Simulated time (s).
    pub t: f64,
    /// Wall time since the run started (s).
    pub wall_s: f64,
    #[serde(flatten)]
    pub event: RunEvent,
}

/// The whole lines of `dir`'s events.jsonl, in file order; a torn or unreadable line is left
/// out (a killed writer can leave one at the end).
/// Is `line` an events.jsonl line: one JSON object with a string `event` and a numeric `t`?
/// (What the launcher checks of the lines an agent on another host wrote before it appends
/// them; a kind it does not know is kept, as a local agent's would be.)
pub fn is_event_line(line: &str) -> bool {
    let v: Option<serde_json::Value> = serde_json::from_str(line).ok();
    v.is_some_and(|e| {
        e.get("event").is_some_and(serde_json::Value::is_string)
            && e.get("t").is_some_and(serde_json::Value::is_number)
    })
}

pub fn read_events(dir: &Path) -> Vec<EventRecord> {
    std::fs::read_to_string(dir.join(EVENTS_FILE))
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_event_line_is_an_object_with_its_kind_and_time() {
        assert!(is_event_line(
            r#"{"t":1.5,"wall_s":0.2,"event":"lost","agent":"hunter-1"}"#
        ));
        assert!(is_event_line(r#"{"t":0,"event":"a_kind_not_known_here"}"#));
        for bad in [
            "",
            "{",
            "[]",
            r#"{"t":1.0}"#,
            r#"{"event":"lost"}"#,
            r#"{"t":"1.0","event":"lost"}"#,
            r#"{"t":1.0,"event":3}"#,
            r#"{"t":1.0,"event":"lost"} trailing"#,
        ] {
            assert!(!is_event_line(bad), "{bad}");
        }
    }

    /// The typed event and the builder it replaces give the same line, and the line parses back.
    fn same(typed: RunEvent, built: Event) {
        let line = serde_json::to_string(&typed.at(built.t)).expect("typed");
        assert_eq!(line, serde_json::to_string(&built).expect("built"));
        let back: EventRecord = serde_json::from_str(&line).expect("parse");
        assert_eq!(back.event, typed);
        assert_eq!(back.t, built.t);
    }

    fn s(v: &str) -> String {
        v.to_string()
    }

    #[test]
    fn launcher_lines() {
        same(
            RunEvent::Start {
                transport: s("ipc"),
                hunters: 4,
                run_id: Some(s("ab12")),
            },
            Event::new(0.0, "start")
                .with("transport", "ipc")
                .with("hunters", 4)
                .with("run_id", "ab12"),
        );
        same(
            RunEvent::Start {
                transport: s("inproc"),
                hunters: 4,
                run_id: None,
            },
            Event::new(0.0, "start")
                .with("transport", "inproc")
                .with("hunters", 4),
        );
        same(
            RunEvent::End {
                interrupted: Some(false),
                captured: None,
            },
            Event::new(60.0, "end").with("interrupted", false),
        );
        same(
            RunEvent::End {
                interrupted: None,
                captured: Some(true),
            },
            Event::new(60.0, "end").with("captured", true),
        );
        same(
            RunEvent::Kill {
                agent: s("hunter-1"),
                pid: 4242,
                signal: s("SIGKILL"),
            },
            Event::new(5.0, "kill")
                .with("agent", "hunter-1")
                .with("pid", 4242)
                .with("signal", "SIGKILL"),
        );
        same(
            RunEvent::Exit {
                agent: s("coordinator"),
                pid: 7,
                status: s("signal: 9 (SIGKILL)"),
            },
            Event::new(8.1, "exit")
                .with("agent", "coordinator")
                .with("pid", 7)
                .with("status", "signal: 9 (SIGKILL)"),
        );
        same(
            RunEvent::Respawn {
                agent: s("hunter-2"),
                pid: 9,
            },
            Event::new(10.0, "respawn")
                .with("agent", "hunter-2")
                .with("pid", 9),
        );
        same(
            RunEvent::NotRespawned {
                agent: s("hunter-2"),
                reason: s("drone crashed"),
            },
            Event::new(10.0, "not_respawned")
                .with("agent", "hunter-2")
                .with("reason", "drone crashed"),
        );
        same(
            RunEvent::HelloTimeout {
                agent: s("hunter-2"),
                waited_s: 10.0,
            },
            Event::new(10.0, "hello_timeout")
                .with("agent", "hunter-2")
                .with("waited_s", 10.0),
        );
    }

    #[test]
    fn world_lines() {
        same(
            RunEvent::WorldStart {
                mode: s("lockstep"),
            },
            Event::new(0.0, "world_start").with("mode", "lockstep"),
        );
        same(
            RunEvent::WorldEnd { interrupted: true },
            Event::new(3.0, "world_end").with("interrupted", true),
        );
        same(
            RunEvent::DeadlineMiss {
                missing: vec![s("hunter-0")],
            },
            Event::new(1.0, "deadline_miss").with("missing", vec![s("hunter-0")]),
        );
        same(
            RunEvent::Lost {
                agent: s("coordinator"),
                via: s("node state"),
            },
            Event::new(1.0, "lost")
                .with("agent", "coordinator")
                .with("via", "node state"),
        );
        same(
            RunEvent::Rejoin {
                agent: s("hunter-0"),
            },
            Event::new(1.0, "rejoin").with("agent", "hunter-0"),
        );
        same(
            RunEvent::Failsafe {
                agent: s("hunter-0"),
                reason: s("lost"),
            },
            Event::new(1.0, "failsafe")
                .with("agent", "hunter-0")
                .with("reason", "lost"),
        );
        same(
            RunEvent::Landed {
                agent: s("hunter-3"),
            },
            Event::new(1.0, "landed").with("agent", "hunter-3"),
        );
        same(
            RunEvent::Capture {
                capture_time_s: 12.5,
                hunters: 4,
            },
            Event::new(12.5, "capture")
                .with("capture_time_s", 12.5)
                .with("hunters", 4),
        );
        same(
            RunEvent::Recapture {
                since_s: 20.25,
                hunters: 3,
            },
            Event::new(20.25, "recapture")
                .with("since_s", 20.25)
                .with("hunters", 3),
        );
        same(
            RunEvent::EncirclementLost,
            Event::new(14.0, "encirclement_lost"),
        );
    }

    #[test]
    fn collision_lines() {
        same(
            RunEvent::Collision(Collision::Ground {
                agent: s("hunter-1"),
                speed_mps: 1.25,
            }),
            Event::new(2.0, "collision")
                .with("kind", "ground")
                .with("agent", "hunter-1")
                .with("speed_mps", 1.25),
        );
        same(
            RunEvent::Collision(Collision::Uav {
                agents: vec![s("hunter-0"), s("target")],
                distance_m: 0.25,
            }),
            Event::new(2.0, "collision")
                .with("kind", "uav")
                .with("agents", vec![s("hunter-0"), s("target")])
                .with("distance_m", 0.25),
        );
        same(
            RunEvent::Collision(Collision::Obstacle {
                agent: s("hunter-2"),
                obstacle: 3,
                downed: false,
            }),
            Event::new(2.0, "collision")
                .with("kind", "obstacle")
                .with("agent", "hunter-2")
                .with("obstacle", 3),
        );
        same(
            RunEvent::Collision(Collision::Obstacle {
                agent: s("hunter-2"),
                obstacle: 3,
                downed: true,
            }),
            Event::new(2.0, "collision")
                .with("kind", "obstacle")
                .with("agent", "hunter-2")
                .with("obstacle", 3)
                .with("downed", true),
        );
    }

    #[test]
    fn coordinator_lines() {
        same(
            RunEvent::Resume { epoch: 3 },
            Event::new(9.0, "resume").with("epoch", 3u64),
        );
        same(
            RunEvent::Detection {
                agent: s("hunter-1"),
                via: s("heartbeat"),
            },
            Event::new(5.3, "detection")
                .with("agent", "hunter-1")
                .with("via", "heartbeat"),
        );
        same(
            RunEvent::Assignment {
                epoch: 2,
                live: vec![s("hunter-0"), s("hunter-2")],
                shape: s("pair"),
                radius_m: 2.5,
                offsets: vec![vec![2.5, 0.0, 0.0], vec![-2.5, 0.0, 0.0]],
            },
            Event::new(5.4, "assignment")
                .with("epoch", 2u64)
                .with("live", vec![s("hunter-0"), s("hunter-2")])
                .with("shape", "pair")
                .with("radius_m", 2.5)
                .with("offsets", vec![vec![2.5, 0.0, 0.0], vec![-2.5, 0.0, 0.0]]),
        );
        same(
            RunEvent::Gate { go: true, epoch: 1 },
            Event::new(6.0, "gate").with("go", true).with("epoch", 1u64),
        );
    }

    #[test]
    fn unknown_kinds_and_torn_lines() {
        let r: EventRecord =
            serde_json::from_str(r#"{"t":1.0,"wall_s":0.5,"event":"something_new","x":1}"#)
                .expect("unknown kind");
        assert_eq!(r.event, RunEvent::Other);
        assert!(serde_json::from_str::<EventRecord>(r#"{"t":1.0,"wall_s":0.5,"ev"#).is_err());
        assert_eq!(
            RunEvent::Kill {
                agent: s("world"),
                pid: 1,
                signal: s("SIGKILL")
            }
            .agent(),
            Some("world")
        );
        assert_eq!(RunEvent::EncirclementLost.agent(), None);
        let uav = RunEvent::Collision(Collision::Uav {
            agents: vec![s("hunter-0"), s("hunter-3")],
            distance_m: 0.4,
        });
        assert!(uav.crashes("hunter-3") && !uav.crashes("hunter-1"));
        let obstacle = RunEvent::Collision(Collision::Obstacle {
            agent: s("hunter-1"),
            obstacle: 0,
            downed: false,
        });
        assert!(obstacle.crashes("hunter-1") && !obstacle.crashes("hunter-0"));
        assert!(
            !RunEvent::Landed {
                agent: s("hunter-1")
            }
            .crashes("hunter-1")
        );
    }
}

//! The wire contract, as data: every service of a run with its payload, who writes and who reads
//! it and what wakes the readers; the numbers the messages carry (run states, roles, event ids,
//! kinds); and each message's layout. `swarmhunt wire` prints it (`--json` for a program, the
//! default a Markdown page), so an agent in another language is checked against the code, and
//! the docs show what the code says.

use serde::Serialize;

use super::names;
use crate::messages::layout::{MessageLayout, layouts};
use crate::messages::{
    self, Assignment, Command, Hello, HunterState, InboxEvent, Observation, Role, TargetMsg,
    TickMsg,
};

/// One service of a run (under the run's prefix).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ServiceDoc {
    /// Its name; `<i>` stands for a hunter's index.
    pub name: String,
    /// `publish_subscribe` or `event`.
    pub pattern: &'static str,
    /// The payload's iceoryx2 type name (publish-subscribe only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub payload: Option<String>,
    pub writers: &'static str,
    pub readers: &'static str,
    /// Samples a subscriber that comes late receives on connecting.
    pub history: usize,
    /// The event service a writer notifies after each send, and with which event id.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wakes: Option<(String, u64)>,
}

fn type_name<T: iceoryx2::prelude::ZeroCopySend>() -> Option<String> {
    Some(crate::messages::layout::type_name::<T>())
}

fn event_id(e: InboxEvent) -> u64 {
    iceoryx2::prelude::EventId::from(e).as_value() as u64
}

/// Every service of a run, in the order a hunter opens them.
pub fn services() -> Vec<ServiceDoc> {
    let inbox = |e| Some((names::INBOX.to_string(), event_id(e)));
    let pubsub = |name: String, payload, writers, readers, history, wakes| ServiceDoc {
        name,
        pattern: "publish_subscribe",
        payload,
        writers,
        readers,
        history,
        wakes,
    };
    let event = |name: &str, writers, readers| ServiceDoc {
        name: name.to_string(),
        pattern: "event",
        payload: None,
        writers,
        readers,
        history: 0,
        wakes: None,
    };
    vec![
        pubsub(
            names::TICK.into(),
            type_name::<TickMsg>(),
            "world",
            "hunters, coordinator, launcher",
            1,
            Some((names::TICK.to_string(), 0)),
        ),
        event(
            names::TICK,
            "world",
            "hunters, coordinator, launcher (sleep on it)",
        ),
        pubsub(
            names::obs(0).replace('0', "<i>"),
            type_name::<Observation>(),
            "world",
            "hunter i",
            1,
            None,
        ),
        pubsub(
            names::TARGET.into(),
            type_name::<TargetMsg>(),
            "world",
            "coordinator",
            0,
            None,
        ),
        pubsub(
            names::state(0).replace('0', "<i>"),
            type_name::<HunterState>(),
            "hunter i",
            "the other hunters, coordinator",
            0,
            None,
        ),
        pubsub(
            names::cmd(0).replace('0', "<i>"),
            type_name::<Command>(),
            "hunter i",
            "world",
            0,
            inbox(InboxEvent::Command),
        ),
        pubsub(
            names::ASSIGN.into(),
            type_name::<Assignment>(),
            "coordinator",
            "hunters, world",
            0,
            inbox(InboxEvent::Assignment),
        ),
        pubsub(
            names::HELLO.into(),
            type_name::<Hello>(),
            "every hunter and the coordinator",
            "world",
            0,
            inbox(InboxEvent::Hello),
        ),
        event(
            names::INBOX,
            "every hunter and the coordinator",
            "world (sleeps on it)",
        ),
    ]
}

/// The numbers the messages carry, by name.
pub fn constants() -> Vec<(&'static str, u64)> {
    vec![
        ("RUN_RUNNING", messages::RUN_RUNNING.into()),
        ("RUN_STOPPING", messages::RUN_STOPPING.into()),
        ("RUN_HOLDING", messages::RUN_HOLDING.into()),
        ("ROLE_HUNTER", u32::from(Role::Hunter).into()),
        ("ROLE_COORDINATOR", u32::from(Role::Coordinator).into()),
        ("EVENT_HELLO", event_id(InboxEvent::Hello)),
        ("EVENT_COMMAND", event_id(InboxEvent::Command)),
        ("EVENT_ASSIGNMENT", event_id(InboxEvent::Assignment)),
        ("EVENT_NOTIFIER_DEAD", event_id(InboxEvent::NotifierDead)),
        ("UAV_HUNTER", messages::UAV_HUNTER.into()),
        ("UAV_TARGET", messages::UAV_TARGET.into()),
        ("UAV_UNCONTROLLED", messages::UAV_UNCONTROLLED.into()),
        ("TARGET_ID", messages::TARGET_ID.into()),
        ("OBSTACLE_CYLINDER", messages::OBSTACLE_CYLINDER.into()),
        ("OBSTACLE_SPHERE", messages::OBSTACLE_SPHERE.into()),
        ("STAGE_SENSING", messages::STAGE_SENSING as u64),
        ("STAGE_PLANNING", messages::STAGE_PLANNING as u64),
        ("STAGE_AVOIDANCE", messages::STAGE_AVOIDANCE as u64),
        ("STAGE_CONTROL", messages::STAGE_CONTROL as u64),
        ("MAX_HUNTERS", crate::MAX_HUNTERS as u64),
        ("MAX_SENSED_OBSTACLES", crate::MAX_SENSED_OBSTACLES as u64),
    ]
}

/// The whole contract, as `swarmhunt wire --json` prints it.
#[derive(Debug, Clone, Serialize)]
pub struct Contract {
    pub iceoryx2: &'static str,
    pub messages: Vec<MessageLayout>,
    pub services: Vec<ServiceDoc>,
    pub constants: std::collections::BTreeMap<&'static str, u64>,
}

impl Contract {
    pub fn of_this_build() -> Self {
        Self {
            iceoryx2: "0.10",
            messages: layouts(),
            services: services(),
            constants: constants().into_iter().collect(),
        }
    }

    /// The contract as Markdown tables: services, messages with their fields, constants.
    pub fn markdown(&self) -> String {
        let mut s = String::from(
            "| service | pattern | payload | written by | read by | history | wakes |\n\
             |---|---|---|---|---|---|---|\n",
        );
        for v in &self.services {
            let wakes = v
                .wakes
                .as_ref()
                .map_or("".to_string(), |(e, id)| format!("`{e}` id {id}"));
            s += &format!(
                "| `{}` | {} | {} | {} | {} | {} | {} |\n",
                v.name,
                v.pattern,
                v.payload
                    .as_deref()
                    .map_or(String::new(), |p| format!("`{p}`")),
                v.writers,
                v.readers,
                v.history,
                wakes
            );
        }
        for m in &self.messages {
            s += &format!(
                "\n`{}`: {} bytes, alignment {}\n\n| field | offset | size | type |\n|---|---|---|---|\n",
                m.type_name, m.size, m.align
            );
            for f in &m.fields {
                s += &format!(
                    "| `{}` | {} | {} | `{}` |\n",
                    f.name, f.offset, f.size, f.ty
                );
            }
        }
        s += "\n| constant | value |\n|---|---|\n";
        for (k, v) in &self.constants {
            s += &format!("| `{k}` | {v} |\n");
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_payload_is_a_message_of_the_layout() {
        let c = Contract::of_this_build();
        for s in c
            .services
            .iter()
            .filter(|s| s.pattern == "publish_subscribe")
        {
            let p = s.payload.as_deref().expect("a payload");
            assert!(
                c.messages.iter().any(|m| m.type_name == p),
                "{}: {p}",
                s.name
            );
        }
        assert_eq!(c.constants["EVENT_COMMAND"], 2);
        assert!(c.markdown().contains("`hunter/<i>/cmd`"));
    }
}

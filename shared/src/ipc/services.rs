//! The run's services: their names, their limits and one opener each.
//!
//! Every process opens a service through the opener here, with the same limits, so an opener
//! never asks for more than the creator set (iceoryx2 refuses that with
//! `DoesNotSupportRequestedAmountOf*`).

use std::time::Duration;

use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};

use super::port::Payload;
use super::topic::{EventService, Inbox, Topic};
use super::zlink::ZLink;
use super::{Channel, RunIpc};
use crate::messages::{Assignment, Command, Hello, HunterState, InboxEvent, Observation};
use crate::messages::{TargetMsg, TickMsg};
use crate::transport::{Op, Result, TransportError};

/// Service names (under the run's prefix).
pub mod names {
    pub const TICK: &str = "world/tick";
    pub const TARGET: &str = "world/target";
    pub const INBOX: &str = "world/inbox";
    pub const HELLO: &str = "run/hello";
    pub const ASSIGN: &str = "coord/assign";
    pub fn obs(i: usize) -> String {
        format!("world/obs/{i}")
    }
    pub fn state(i: usize) -> String {
        format!("hunter/{i}/state")
    }
    pub fn cmd(i: usize) -> String {
        format!("hunter/{i}/cmd")
    }
}

/// Limits of one pub-sub service.
#[derive(Debug, Clone, Copy)]
struct Limits {
    publishers: usize,
    subscribers: usize,
    buffer: usize,
    /// Samples a late subscriber receives on connecting (ticks and observations keep the newest,
    /// so a restarted agent can pick up the tick in progress).
    history: usize,
}

impl Limits {
    /// A single-writer topic: its owner and one spare writer (a respawned agent, a diagnostic);
    /// its readers plus the launcher's monitor and one spare reader.
    fn one_writer(readers: usize) -> Self {
        Self {
            publishers: 2,
            subscribers: readers + 2,
            buffer: 4,
            history: 0,
        }
    }

    /// A single-writer topic whose newest sample a late subscriber receives.
    fn one_writer_with_history(readers: usize) -> Self {
        Self {
            history: 1,
            ..Self::one_writer(readers)
        }
    }
}

/// Opens a service, retrying briefly while another process is creating it at the same moment
/// (or iceoryx2 is cleaning up after a dead one). `half_made` tells a service whose creation
/// never finished: its creator was killed while it created it (an agent killed as it started),
/// iceoryx2 keeps it so, and nobody can open it in this run; the error says so in our words.
fn retry_open<S, E>(
    service: &str,
    half_made: impl Fn(&E) -> bool,
    mut open: impl FnMut() -> std::result::Result<S, E>,
) -> Result<S>
where
    E: std::error::Error + Send + Sync + 'static,
{
    const ATTEMPTS: u64 = 20;
    // A creation takes microseconds, and iceoryx2's own open waits for one in progress (its
    // creation timeout): still "in creation" two seconds after the first sight of it, the
    // creator is gone, not slow.
    const HALF_MADE_FOR: Duration = Duration::from_secs(2);
    let mut attempt = 1;
    let mut half_made_since: Option<std::time::Instant> = None;
    loop {
        match open() {
            Ok(s) => return Ok(s),
            Err(e) => {
                if half_made(&e) {
                    let since = *half_made_since.get_or_insert_with(std::time::Instant::now);
                    if since.elapsed() >= HALF_MADE_FOR {
                        return Err(TransportError::on(
                            Op::Open,
                            service,
                            HalfMade(e.to_string()),
                        ));
                    }
                } else {
                    half_made_since = None;
                }
                std::thread::sleep(Duration::from_millis(5 * attempt));
                if attempt == ATTEMPTS {
                    return Err(TransportError::on(Op::Open, service, e));
                }
                attempt += 1;
            }
        }
    }
}

/// A service its creator never finished making (iceoryx2's `HangsInCreation`).
#[derive(Debug, thiserror::Error)]
#[error(
    "a process was killed while it created this service, and it can never be opened in this \
     run (iceoryx2: {0}); start the run again"
)]
struct HalfMade(String);

/// One opener per service of the run, for the process whose node is `node` (or whose Zenoh
/// session is `link`).
pub(crate) struct Services<'a> {
    run: &'a RunIpc,
    on: On<'a>,
}

/// What a process opens its services through.
#[derive(Clone, Copy)]
enum On<'a> {
    Ipc(&'a Node<ipc::Service>),
    Zenoh(&'a ZLink),
}

impl<'a> Services<'a> {
    pub(crate) fn new(run: &'a RunIpc, node: &'a Node<ipc::Service>) -> Self {
        Self {
            run,
            on: On::Ipc(node),
        }
    }

    /// The same services over Zenoh, through `link`.
    pub(crate) fn zenoh(run: &'a RunIpc, link: &'a ZLink) -> Self {
        Self {
            run,
            on: On::Zenoh(link),
        }
    }

    /// `world/tick` (+ its event): the world writes; hunters, coordinator and monitor read;
    /// the newest tick is kept for a restarted agent.
    pub(crate) fn tick(&self) -> Result<Topic<TickMsg>> {
        let n = self.run.hunters;
        let l = Limits::one_writer_with_history(n + 1);
        let topic = self.pubsub(names::TICK, Channel::Tick, l)?;
        match self.on {
            On::Ipc(_) => Ok(topic.woken_by(names::TICK, self.event(names::TICK, 2, n + 3)?)),
            On::Zenoh(_) => Ok(topic),
        }
    }

    /// `world/target`: the world writes, the coordinator reads.
    pub(crate) fn target(&self) -> Result<Topic<TargetMsg>> {
        self.pubsub(names::TARGET, Channel::Target, Limits::one_writer(1))
    }

    /// `world/obs/<i>`: the world writes, hunter i reads (a restarted one gets the newest).
    pub(crate) fn obs(&self, i: usize) -> Result<Topic<Observation>> {
        self.pubsub(
            &names::obs(i),
            Channel::Obs(i as u16),
            Limits::one_writer_with_history(1),
        )
    }

    /// `hunter/<i>/cmd`: hunter i writes, the world reads.
    pub(crate) fn cmd(&self, i: usize) -> Result<Topic<Command>> {
        self.pubsub(
            &names::cmd(i),
            Channel::Cmd(i as u16),
            Limits::one_writer(1),
        )
    }

    /// `hunter/<i>/state`: hunter i writes; the other hunters and the coordinator read.
    pub(crate) fn state(&self, i: usize) -> Result<Topic<HunterState>> {
        self.pubsub(
            &names::state(i),
            Channel::State(i as u16),
            Limits::one_writer(self.run.hunters),
        )
    }

    /// `coord/assign`: the coordinator writes; hunters and the world read.
    pub(crate) fn assign(&self) -> Result<Topic<Assignment>> {
        self.pubsub(
            names::ASSIGN,
            Channel::Assign,
            Limits::one_writer(self.run.hunters + 1),
        )
    }

    /// `run/hello`: every agent writes, the world reads.
    pub(crate) fn hello(&self) -> Result<Topic<Hello>> {
        let n = self.run.hunters;
        let l = Limits {
            publishers: n + 3,
            subscribers: 2,
            buffer: 2 * n + 8,
            history: 0,
        };
        self.pubsub(names::HELLO, Channel::Hello, l)
    }

    /// `world/inbox` (event only): every agent wakes the world.
    pub(crate) fn inbox(&self) -> Result<Inbox> {
        let n = self.run.hunters;
        match self.on {
            On::Ipc(_) => Ok(Inbox::Ipc(self.event(names::INBOX, n + 3, 2)?)),
            On::Zenoh(link) => Ok(Inbox::Zenoh(link.clone())),
        }
    }

    fn pubsub<T: Payload>(&self, name: &str, ch: Channel, l: Limits) -> Result<Topic<T>> {
        let node = match self.on {
            On::Ipc(node) => node,
            On::Zenoh(link) => return Ok(Topic::zenoh(name, link, ch, l.history > 0)),
        };
        let service = service_name(name)?;
        let half_made = |e: &PublishSubscribeOpenOrCreateError| {
            matches!(
                e,
                PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                    PublishSubscribeOpenError::HangsInCreation
                )
            )
        };
        let pubsub = retry_open(name, half_made, || {
            node.service_builder(&service)
                .publish_subscribe::<T>()
                .max_publishers(l.publishers)
                .max_subscribers(l.subscribers)
                .max_nodes(self.run.max_nodes())
                .history_size(l.history)
                .subscriber_max_buffer_size(l.buffer)
                .enable_safe_overflow(true)
                .open_or_create()
        })?;
        Ok(Topic::new(name, pubsub))
    }

    /// Every event service of a run sends [`InboxEvent::NotifierDead`] when a dead notifier
    /// is cleaned up.
    fn event(&self, name: &str, notifiers: usize, listeners: usize) -> Result<EventService> {
        let On::Ipc(node) = self.on else {
            return Err(TransportError::on(
                Op::Open,
                name,
                "no event service over Zenoh",
            ));
        };
        let service = service_name(name)?;
        let half_made = |e: &EventOpenOrCreateError| {
            matches!(
                e,
                EventOpenOrCreateError::EventOpenError(EventOpenError::HangsInCreation)
            )
        };
        retry_open(name, half_made, || {
            node.service_builder(&service)
                .event()
                .max_notifiers(notifiers)
                .max_listeners(listeners)
                .max_nodes(self.run.max_nodes())
                .notifier_dead_event(InboxEvent::NotifierDead.into())
                .open_or_create()
        })
    }
}

fn service_name(name: &str) -> Result<ServiceName> {
    ServiceName::new(name).map_err(|e| TransportError::on(Op::Open, name, e))
}

//! An opened service, from which a process makes its ports: a [`Topic`] gives writers and
//! readers (with the wake-up of the topic's own event, if it has one); the [`Inbox`] gives the
//! world its listener and every agent its notifier. Over Zenoh a topic is its key and channel,
//! and a reader wakes on arrival: there is no event service, and no notifier to send.

use std::rc::Rc;

use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;

use super::Channel;
use super::names;
use super::port::{IpcWaiter, Payload, Rx, RxWay, Tx, TxWay, Waiter, Wake};
use super::zlink::ZLink;
use crate::transport::{Op, Result, TransportError};

pub(crate) type PubSub<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;
pub(crate) type EventService = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// An opened pub-sub service and, for a topic whose readers sleep on it, its event service; or
/// a Zenoh key, its channel, and whether a restarted reader is handed the newest message again.
pub(crate) struct Topic<T: Payload> {
    name: String,
    way: TopicWay<T>,
}

enum TopicWay<T: Payload> {
    Ipc {
        pubsub: PubSub<T>,
        event: Option<(&'static str, EventService)>,
    },
    Zenoh {
        link: ZLink,
        ch: Channel,
        again: bool,
    },
}

impl<T: Payload> Topic<T> {
    pub(crate) fn new(name: &str, pubsub: PubSub<T>) -> Self {
        Self {
            name: name.to_string(),
            way: TopicWay::Ipc {
                pubsub,
                event: None,
            },
        }
    }

    /// The topic over Zenoh, on `link`.
    pub(crate) fn zenoh(name: &str, link: &ZLink, ch: Channel, again: bool) -> Self {
        Self {
            name: name.to_string(),
            way: TopicWay::Zenoh {
                link: link.clone(),
                ch,
                again,
            },
        }
    }

    /// The topic with its readers woken by the event service `name`.
    pub(crate) fn woken_by(self, name: &'static str, event: EventService) -> Self {
        let way = match self.way {
            TopicWay::Ipc { pubsub, .. } => TopicWay::Ipc {
                pubsub,
                event: Some((name, event)),
            },
            zenoh => zenoh,
        };
        Self { way, ..self }
    }

    /// A writer; on a topic with an event it wakes the readers after each send.
    pub(crate) fn tx(&self) -> Result<Tx<T>> {
        let wake = match &self.way {
            TopicWay::Ipc {
                event: Some((name, e)),
                ..
            } => Some(Wake {
                service: name,
                notifier: Rc::new(notifier(e, name)?),
                id: EventId::default(),
            }),
            _ => None,
        };
        self.tx_waking(wake)
    }

    /// A writer that sends `wake` after each send (a wake-up on another service).
    pub(crate) fn tx_waking(&self, wake: Option<Wake>) -> Result<Tx<T>> {
        let way = match &self.way {
            TopicWay::Ipc { pubsub, .. } => {
                let p = pubsub.publisher_builder().create();
                TxWay::Ipc {
                    publisher: p.map_err(|e| TransportError::on(Op::Open, &self.name, e))?,
                    wake,
                }
            }
            TopicWay::Zenoh { link, ch, .. } => TxWay::Zenoh(link.tx(&self.name, *ch)?),
        };
        Ok(Tx {
            service: self.name.clone(),
            way,
        })
    }

    /// A reader; on a topic with an event it can sleep until a writer wakes it.
    pub(crate) fn rx(&self) -> Result<Rx<T>> {
        let way = match &self.way {
            TopicWay::Ipc { pubsub, event } => {
                let waiter = match event {
                    Some((name, e)) => Some(listener(e, name)?),
                    None => None,
                };
                let s = pubsub.subscriber_builder().create();
                RxWay::Ipc {
                    subscriber: s.map_err(|e| TransportError::on(Op::Open, &self.name, e))?,
                    waiter,
                }
            }
            TopicWay::Zenoh { link, ch, again } => RxWay::Zenoh(link.rx(&self.name, *ch, *again)?),
        };
        Ok(Rx {
            service: self.name.clone(),
            way,
        })
    }
}

/// `world/inbox`, opened: the event service every agent wakes the world on; over Zenoh, the
/// world's session, whose readers wake it.
pub(crate) enum Inbox {
    Ipc(EventService),
    Zenoh(ZLink),
}

impl Inbox {
    /// The world's end: sleeps until an agent wakes it.
    pub(crate) fn waiter(&self) -> Result<Waiter> {
        match self {
            Inbox::Ipc(e) => Ok(Waiter::Ipc(listener(e, names::INBOX)?)),
            Inbox::Zenoh(link) => Ok(Waiter::Zenoh(link.waiter())),
        }
    }

    /// An agent's end: one notifier, shared by the writers that wake the world (none over
    /// Zenoh).
    pub(crate) fn notifier(&self) -> Result<InboxNotifier> {
        match self {
            Inbox::Ipc(e) => Ok(InboxNotifier(Some(Rc::new(notifier(e, names::INBOX)?)))),
            Inbox::Zenoh(_) => Ok(InboxNotifier(None)),
        }
    }
}

/// A process's one notifier on `world/inbox`.
#[derive(Debug)]
pub(crate) struct InboxNotifier(Option<Rc<Notifier<ipc::Service>>>);

impl InboxNotifier {
    /// A wake-up through this notifier that says `id` (none over Zenoh).
    pub(crate) fn wake(&self, id: impl Into<EventId>) -> Option<Wake> {
        self.0.as_ref().map(|n| Wake {
            service: names::INBOX,
            notifier: Rc::clone(n),
            id: id.into(),
        })
    }
}

fn notifier(e: &EventService, name: &str) -> Result<Notifier<ipc::Service>> {
    let n = e.notifier_builder().create();
    n.map_err(|e| TransportError::on(Op::Open, name, e))
}

fn listener(e: &EventService, name: &'static str) -> Result<IpcWaiter> {
    let l = e.listener_builder().create();
    let l = l.map_err(|e| TransportError::on(Op::Open, name, e))?;
    Ok(IpcWaiter::new(name, l))
}

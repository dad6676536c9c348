//! An opened service, from which a process makes its ports: a [`Topic`] gives writers and
//! readers (with the wake-up of the topic's own event, if it has one); the [`Inbox`] gives the
//! world its listener and every agent its notifier.

use std::rc::Rc;

use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;

use super::names;
use super::port::{Payload, Rx, Tx, Waiter, Wake};
use crate::transport::{Op, Result, TransportError};

pub(crate) type PubSub<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;
pub(crate) type EventService = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// An opened pub-sub service and, for a topic whose readers sleep on it, its event service.
pub(crate) struct Topic<T: Payload> {
    name: String,
    pubsub: PubSub<T>,
    event: Option<(&'static str, EventService)>,
}

impl<T: Payload> Topic<T> {
    pub(crate) fn new(name: &str, pubsub: PubSub<T>) -> Self {
        Self {
            name: name.to_string(),
            pubsub,
            event: None,
        }
    }

    /// The topic with its readers woken by the event service `name`.
    pub(crate) fn woken_by(self, name: &'static str, event: EventService) -> Self {
        Self {
            event: Some((name, event)),
            ..self
        }
    }

    /// A writer; on a topic with an event it wakes the readers after each send.
    pub(crate) fn tx(&self) -> Result<Tx<T>> {
        let wake = match &self.event {
            Some((name, e)) => Some(Wake {
                service: name,
                notifier: Rc::new(notifier(e, name)?),
                id: EventId::default(),
            }),
            None => None,
        };
        self.tx_waking(wake)
    }

    /// A writer that sends `wake` after each send (a wake-up on another service).
    pub(crate) fn tx_waking(&self, wake: Option<Wake>) -> Result<Tx<T>> {
        let p = self.pubsub.publisher_builder().create();
        Ok(Tx {
            service: self.name.clone(),
            publisher: p.map_err(|e| TransportError::on(Op::Open, &self.name, e))?,
            wake,
        })
    }

    /// A reader; on a topic with an event it can sleep until a writer wakes it.
    pub(crate) fn rx(&self) -> Result<Rx<T>> {
        let waiter = match &self.event {
            Some((name, e)) => Some(listener(e, name)?),
            None => None,
        };
        let s = self.pubsub.subscriber_builder().create();
        Ok(Rx {
            service: self.name.clone(),
            subscriber: s.map_err(|e| TransportError::on(Op::Open, &self.name, e))?,
            waiter,
        })
    }
}

/// `world/inbox`, opened: the event service every agent wakes the world on.
pub(crate) struct Inbox(pub(crate) EventService);

impl Inbox {
    /// The world's end: sleeps until an agent wakes it.
    pub(crate) fn waiter(&self) -> Result<Waiter> {
        listener(&self.0, names::INBOX)
    }

    /// An agent's end: one notifier, shared by the writers that wake the world.
    pub(crate) fn notifier(&self) -> Result<InboxNotifier> {
        Ok(InboxNotifier(Rc::new(notifier(&self.0, names::INBOX)?)))
    }
}

/// A process's one notifier on `world/inbox`.
#[derive(Debug)]
pub(crate) struct InboxNotifier(Rc<Notifier<ipc::Service>>);

impl InboxNotifier {
    /// A wake-up through this notifier that says `id`.
    pub(crate) fn wake(&self, id: impl Into<EventId>) -> Wake {
        Wake {
            service: names::INBOX,
            notifier: Rc::clone(&self.0),
            id: id.into(),
        }
    }
}

fn notifier(e: &EventService, name: &str) -> Result<Notifier<ipc::Service>> {
    let n = e.notifier_builder().create();
    n.map_err(|e| TransportError::on(Op::Open, name, e))
}

fn listener(e: &EventService, name: &'static str) -> Result<Waiter> {
    let l = e.listener_builder().create();
    let l = l.map_err(|e| TransportError::on(Op::Open, name, e))?;
    Ok(Waiter::new(name, l))
}

//! Small typed halves of a topic: [`Tx`] writes (stamping the send time and waking the readers),
//! [`Rx`] reads (everything waiting, the newest, or the newest after a sleep on the wake-up).
//! The shape of iceoryx2's `event_based_communication` example, one type per direction.

use std::rc::Rc;
use std::time::Duration;

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use crate::clock::monotonic_ns;
use crate::messages::{Assignment, Command, Hello, HunterState, Observation, TargetMsg, TickMsg};
use crate::transport::{Op, Result, TransportError};

/// A message that travels on a topic; those with a send time have it stamped by [`Tx::send`].
/// Its bytes are what the bridge between hosts sends (`IntoBytes`, `FromBytes`).
pub(crate) trait Payload:
    ZeroCopySend
    + zerocopy::IntoBytes
    + zerocopy::FromBytes
    + zerocopy::Immutable
    + std::fmt::Debug
    + Copy
    + 'static
{
    fn stamp_send(&mut self, _now_ns: u64) {}
}

macro_rules! stamped {
    ($($t:ty),*) => {$(
        impl Payload for $t {
            fn stamp_send(&mut self, now_ns: u64) {
                self.t_send_ns = now_ns;
            }
        }
    )*};
}
stamped!(TickMsg, Observation, TargetMsg, HunterState);
stamped!(Command, Assignment);
impl Payload for Hello {}

/// A wake-up: a notifier on an event service and the event id it sends.
#[derive(Debug)]
pub(crate) struct Wake {
    pub(super) service: &'static str,
    pub(super) notifier: Rc<Notifier<ipc::Service>>,
    pub(super) id: EventId,
}

impl Wake {
    pub(crate) fn notify(&self) -> Result<()> {
        self.notifier
            .notify_with_custom_event_id(self.id)
            .map(|_| ())
            .map_err(|e| TransportError::on(Op::Send, self.service, e))
    }
}

/// A listener to sleep on.
#[derive(Debug)]
pub(crate) struct Waiter {
    pub(super) service: &'static str,
    pub(super) listener: Listener<ipc::Service>,
}

impl Waiter {
    /// Sleeps until woken or `timeout` passes, draining the wake-ups. A timeout below a few
    /// microseconds does not sleep at all: the socket timeout underneath has microsecond
    /// resolution and takes zero to mean "wait forever".
    ///
    /// A signal that interrupts the sleep (SIGSTOP/SIGCONT from a debugger attach, `strace -p`
    /// or a shell's Ctrl-Z, and SIGINT/SIGTERM, which set the stop flag) ends it early like a
    /// wake-up: every caller sleeps in a loop that checks its clock and the stop flag again.
    pub(crate) fn sleep(&self, timeout: Duration) -> Result<()> {
        let woken = if timeout < Duration::from_micros(5) {
            self.listener.try_wait(|_| {})
        } else {
            self.listener.timed_wait(|_| {}, timeout)
        };
        match woken {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(TransportError::on(Op::Wait, self.service, e)),
        }
    }
}

/// The writing half of a topic.
#[derive(Debug)]
pub(crate) struct Tx<T: Payload> {
    pub(super) service: String,
    pub(super) publisher: Publisher<ipc::Service, T, ()>,
    pub(super) wake: Option<Wake>,
}

impl<T: Payload> Tx<T> {
    /// Stamps the send time, sends, and wakes the readers.
    pub(crate) fn send(&self, mut m: T) -> Result<()> {
        m.stamp_send(monotonic_ns());
        self.send_as_is(m)?;
        self.wake()
    }

    /// Sends `m` exactly as it is, without a wake-up; returns how many readers it reached.
    pub(crate) fn send_as_is(&self, m: T) -> Result<usize> {
        self.publisher
            .send_copy(m)
            .map_err(|e| TransportError::on(Op::Send, &self.service, e))
    }

    /// Wakes the readers (if the topic has a wake-up).
    pub(crate) fn wake(&self) -> Result<()> {
        self.wake.as_ref().map_or(Ok(()), Wake::notify)
    }

    /// Connects readers that came after the last send, delivering them the history.
    pub(crate) fn update_connections(&self) -> Result<()> {
        self.publisher
            .update_connections()
            .map_err(|e| TransportError::on(Op::Connect, &self.service, e))
    }
}

/// The reading half of a topic.
#[derive(Debug)]
pub(crate) struct Rx<T: Payload> {
    pub(super) service: String,
    pub(super) subscriber: Subscriber<ipc::Service, T, ()>,
    pub(super) waiter: Option<Waiter>,
}

impl<T: Payload> Rx<T> {
    fn receive(&self) -> Result<Option<T>> {
        let sample = self.subscriber.receive();
        let sample = sample.map_err(|e| TransportError::on(Op::Receive, &self.service, e))?;
        Ok(sample.map(|s| *s.payload()))
    }

    /// Appends every waiting sample.
    pub(crate) fn drain(&self, out: &mut Vec<T>) -> Result<()> {
        while let Some(m) = self.receive()? {
            out.push(m);
        }
        Ok(())
    }

    /// Appends every waiting sample that `belongs` to this topic (its id is the topic's);
    /// returns how many others were dropped.
    pub(crate) fn drain_addressed(
        &self,
        out: &mut Vec<T>,
        belongs: impl Fn(&T) -> bool,
    ) -> Result<u64> {
        let mut dropped = 0;
        while let Some(m) = self.receive()? {
            if belongs(&m) {
                out.push(m);
            } else {
                dropped += 1;
            }
        }
        Ok(dropped)
    }

    /// The newest waiting sample, dropping older ones.
    pub(crate) fn newest(&self) -> Result<Option<T>> {
        let mut last = None;
        while let Some(m) = self.receive()? {
            last = Some(m);
        }
        Ok(last)
    }

    /// The newest sample waiting, or — after sleeping on the topic's wake-up up to `timeout`
    /// — the newest that has come since.
    pub(crate) fn wait(&self, timeout: Duration) -> Result<Option<T>> {
        if let Some(m) = self.newest()? {
            return Ok(Some(m));
        }
        if let Some(w) = &self.waiter {
            w.sleep(timeout)?;
        }
        self.newest()
    }
}

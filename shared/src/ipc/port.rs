//! Small typed halves of a topic: [`Tx`] writes (stamping the send time and waking the readers),
//! [`Rx`] reads (everything waiting, the newest, or the newest after a sleep on the wake-up).
//! The shape of iceoryx2's `event_based_communication` example, one type per direction.

use std::cell::OnceCell;
use std::rc::Rc;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use nix::sys::time::TimeSpec;
use nix::sys::timerfd::{ClockId, Expiration, TimerFd, TimerFlags, TimerSetTimeFlags};
use std::os::fd::{AsFd, AsRawFd};

use super::zlink::{ZRx, ZTx, ZWaiter};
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
    + Send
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

/// The environment variable that turns the low-latency wait on: how long (µs) a wait looks at
/// its topics, spinning, before it sleeps on their wake-up. Unset or 0: off (the default), every
/// wait sleeps at once. The launcher sets it for the agents it starts (`swarmhunt run
/// --spin-us`).
pub const SPIN_ENV: &str = "SWARMHUNT_SPIN_US";

/// The longest spin `SPIN_ENV` may ask for (µs): a spin is a few round trips, not a poll loop.
pub const MAX_SPIN_US: u64 = 1000;

/// Reads a spin (µs) as `SPIN_ENV` has it: unset or empty is 0 (off).
pub fn parse_spin(value: Option<&str>) -> std::result::Result<Duration, String> {
    let Some(v) = value.map(str::trim).filter(|v| !v.is_empty()) else {
        return Ok(Duration::ZERO);
    };
    match v.parse::<u64>() {
        Ok(us) if us <= MAX_SPIN_US => Ok(Duration::from_micros(us)),
        _ => Err(format!(
            "{SPIN_ENV}={v}: a whole number of microseconds, 0 to {MAX_SPIN_US}"
        )),
    }
}

/// This process's spin before a sleep on a wake-up, from `SPIN_ENV` (0 when it does not read;
/// the launcher checks the value before it starts anyone).
pub(crate) fn spin() -> Duration {
    static SPIN: OnceLock<Duration> = OnceLock::new();
    *SPIN.get_or_init(|| parse_spin(std::env::var(SPIN_ENV).ok().as_deref()).unwrap_or_default())
}

/// Spins up to `budget`, while the caller's work is not there (`ready`); whether it came. A
/// spin is bounded and only ever comes before a sleep, so an idle swarm still sleeps: each wait
/// costs at most `budget` of CPU.
pub(crate) fn spin_for(budget: Duration, mut ready: impl FnMut() -> bool) -> bool {
    if budget.is_zero() {
        return false;
    }
    let end = Instant::now() + budget;
    loop {
        if ready() {
            return true;
        }
        if Instant::now() >= end {
            return false;
        }
        std::hint::spin_loop();
    }
}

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

/// What a process sleeps on until a writer wakes it: an iceoryx2 listener, or the wake-up of a
/// Zenoh session's readers.
// A few per process, made once: boxing the usual iceoryx2 case would only add a hop.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub(crate) enum Waiter {
    Ipc(IpcWaiter),
    Zenoh(ZWaiter),
}

impl Waiter {
    /// Sleeps until woken or `timeout` passes, draining the wake-ups.
    pub(crate) fn sleep(&self, timeout: Duration) -> Result<()> {
        match self {
            Waiter::Ipc(w) => w.sleep(timeout),
            Waiter::Zenoh(w) => {
                w.sleep_until(Instant::now() + timeout);
                Ok(())
            }
        }
    }

    /// Sleeps until woken or until `deadline`, on time, draining the wake-ups.
    pub(crate) fn sleep_until(&self, deadline: Instant) -> Result<()> {
        match self {
            Waiter::Ipc(w) => w.sleep_until(deadline),
            Waiter::Zenoh(w) => {
                w.sleep_until(deadline);
                Ok(())
            }
        }
    }

    /// Drains the wake-ups that have come, without sleeping.
    pub(crate) fn drain(&self) -> Result<()> {
        match self {
            Waiter::Ipc(w) => w.drain(),
            Waiter::Zenoh(w) => {
                w.sleep_until(Instant::now());
                Ok(())
            }
        }
    }
}

/// A listener to sleep on: for a while ([`IpcWaiter::sleep`]) or up to a deadline
/// ([`IpcWaiter::sleep_until`]).
#[derive(Debug)]
pub(crate) struct IpcWaiter {
    pub(super) service: &'static str,
    pub(super) listener: Listener<ipc::Service>,
    /// What a sleep to a deadline sleeps on beside the listener, made by the first one.
    pub(super) pacer: OnceCell<Pacer>,
}

impl IpcWaiter {
    pub(super) fn new(service: &'static str, listener: Listener<ipc::Service>) -> Self {
        Self {
            service,
            listener,
            pacer: OnceCell::new(),
        }
    }

    /// Sleeps until woken or `timeout` passes, draining the wake-ups. A timeout below a few
    /// microseconds does not sleep at all: the socket timeout underneath has microsecond
    /// resolution and takes zero to mean "wait forever". The kernel counts that timeout in
    /// scheduler ticks (4 ms at CONFIG_HZ=250), so a timeout ends up to a tick or two late:
    /// what has to be on time sleeps with [`Waiter::sleep_until`].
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
        self.drained(woken)
    }

    /// Sleeps until woken or until `deadline`, draining the wake-ups: on a WaitSet that holds
    /// the listener and a timerfd set to the deadline on CLOCK_MONOTONIC, a high-resolution
    /// timer that fires within the timer slack (50 µs) of it. A signal ends the sleep early,
    /// as in [`Waiter::sleep`].
    pub(crate) fn sleep_until(&self, deadline: Instant) -> Result<()> {
        let now = Instant::now();
        let ahead = deadline.saturating_duration_since(now);
        if ahead < Duration::from_micros(5) {
            return self.drained(self.listener.try_wait(|_| {}));
        }
        let pacer = self.pacer()?;
        let fail = |e: crate::transport::Cause| TransportError::on(Op::Wait, self.service, e);
        // The deadline on CLOCK_MONOTONIC, which is also what `Instant` reads on Linux.
        let at = Duration::from_nanos(monotonic_ns()) + ahead;
        let expiration = Expiration::OneShot(TimeSpec::from_duration(at));
        pacer
            .alarm
            .timer
            .set(expiration, TimerSetTimeFlags::TFD_TIMER_ABSTIME)
            .map_err(|e| fail(e.into()))?;
        let ws = &pacer.waitset;
        let woken = {
            let _inbox = ws
                .attach_notification(&self.listener)
                .map_err(|e| fail(e.into()))?;
            let _alarm = ws
                .attach_notification(&pacer.alarm)
                .map_err(|e| fail(e.into()))?;
            ws.wait_and_process_once(|_| CallbackProgression::Continue)
        };
        // Woken, timed out, or a signal: all the same to a caller that looks at its clock.
        woken.map_err(|e| fail(e.into()))?;
        self.drained(self.listener.try_wait(|_| {}))
    }

    /// Drains the wake-ups that have come, without sleeping.
    pub(crate) fn drain(&self) -> Result<()> {
        self.drained(self.listener.try_wait(|_| {}))
    }

    fn pacer(&self) -> Result<&Pacer> {
        if self.pacer.get().is_none() {
            let p = Pacer::new().map_err(|e| TransportError::on(Op::Open, self.service, e))?;
            let _ = self.pacer.set(p);
        }
        self.pacer.get().ok_or_else(|| {
            TransportError::on(Op::Open, self.service, "the deadline timer is missing")
        })
    }

    fn drained<T>(&self, woken: std::result::Result<T, ListenerWaitError>) -> Result<()> {
        match woken {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(TransportError::on(Op::Wait, self.service, e)),
        }
    }
}

/// A WaitSet and a timer to sleep on beside a listener, until a deadline.
#[derive(Debug)]
pub(crate) struct Pacer {
    waitset: WaitSet<ipc::Service>,
    alarm: Alarm,
}

impl Pacer {
    fn new() -> std::result::Result<Self, crate::transport::Cause> {
        // The process's own signal handling (the stop flag) stays in charge: a signal ends a
        // sleep early, and the caller looks at the flag.
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()?;
        let timer = TimerFd::new(
            ClockId::CLOCK_MONOTONIC,
            TimerFlags::TFD_NONBLOCK | TimerFlags::TFD_CLOEXEC,
        )?;
        let fd = FileDescriptor::non_owning_new(timer.as_fd().as_raw_fd())
            .ok_or("the timerfd is not a file descriptor")?;
        Ok(Self {
            waitset,
            alarm: Alarm { timer, fd },
        })
    }
}

/// A timerfd, as something a WaitSet can wait on. Setting it again clears a past expiry, so it
/// is never read.
#[derive(Debug)]
struct Alarm {
    timer: TimerFd,
    /// The timer's descriptor, borrowed (the `TimerFd` closes it).
    fd: FileDescriptor,
}

impl FileDescriptorBased for Alarm {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for Alarm {}

/// The writing half of a topic.
#[derive(Debug)]
pub(crate) struct Tx<T: Payload> {
    pub(super) service: String,
    pub(super) way: TxWay<T>,
}

/// A writer over iceoryx2 (with the wake-up it sends) or over Zenoh (whose readers wake on
/// arrival).
#[derive(Debug)]
pub(crate) enum TxWay<T: Payload> {
    Ipc {
        publisher: Publisher<ipc::Service, T, ()>,
        wake: Option<Wake>,
    },
    Zenoh(ZTx<T>),
}

impl<T: Payload> Tx<T> {
    /// Stamps the send time, sends, and wakes the readers.
    pub(crate) fn send(&self, mut m: T) -> Result<()> {
        m.stamp_send(monotonic_ns());
        self.send_as_is(m)?;
        self.wake()
    }

    /// Sends `m` exactly as it is, without a wake-up; returns how many readers it reached
    /// (over Zenoh: 1, the router).
    pub(crate) fn send_as_is(&self, m: T) -> Result<usize> {
        match &self.way {
            TxWay::Ipc { publisher, .. } => publisher
                .send_copy(m)
                .map_err(|e| TransportError::on(Op::Send, &self.service, e)),
            TxWay::Zenoh(z) => z.send(&m),
        }
    }

    /// Wakes the readers (if the topic has a wake-up).
    pub(crate) fn wake(&self) -> Result<()> {
        match &self.way {
            TxWay::Ipc { wake, .. } => wake.as_ref().map_or(Ok(()), Wake::notify),
            TxWay::Zenoh(_) => Ok(()),
        }
    }

    /// Connects readers that came after the last send, delivering them the history; over
    /// Zenoh, hands `reader` (a restarted agent) the newest message again.
    pub(crate) fn update_connections(&self, reader: &str) -> Result<()> {
        match &self.way {
            TxWay::Ipc { publisher, .. } => publisher
                .update_connections()
                .map_err(|e| TransportError::on(Op::Connect, &self.service, e)),
            TxWay::Zenoh(z) => z.again_to(reader),
        }
    }
}

/// The reading half of a topic.
#[derive(Debug)]
pub(crate) struct Rx<T: Payload> {
    pub(super) service: String,
    pub(super) way: RxWay<T>,
}

/// A reader over iceoryx2 (with the listener it sleeps on, if the topic has a wake-up) or over
/// Zenoh.
// One per reader, made once: boxing the usual iceoryx2 case would only add a hop.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub(crate) enum RxWay<T: Payload> {
    Ipc {
        subscriber: Subscriber<ipc::Service, T, ()>,
        waiter: Option<IpcWaiter>,
    },
    Zenoh(ZRx<T>),
}

impl<T: Payload> Rx<T> {
    fn receive(&self) -> Result<Option<T>> {
        match &self.way {
            RxWay::Ipc { subscriber, .. } => {
                let sample = subscriber.receive();
                let sample =
                    sample.map_err(|e| TransportError::on(Op::Receive, &self.service, e))?;
                Ok(sample.map(|s| *s.payload()))
            }
            RxWay::Zenoh(z) => Ok(z.receive()),
        }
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

    /// Are samples waiting? (A failure to look counts as yes: the receive that follows says.)
    pub(crate) fn has_samples(&self) -> bool {
        match &self.way {
            RxWay::Ipc { subscriber, .. } => subscriber.has_samples().unwrap_or(true),
            RxWay::Zenoh(z) => z.has_samples(),
        }
    }

    /// The newest sample waiting, or — after sleeping on the topic's wake-up up to `timeout`
    /// — the newest that has come since. With the low-latency wait on ([`SPIN_ENV`]) it
    /// looks at the topic for that long before it sleeps.
    pub(crate) fn wait(&self, timeout: Duration) -> Result<Option<T>> {
        if let Some(m) = self.newest()? {
            return Ok(Some(m));
        }
        match &self.way {
            RxWay::Ipc {
                waiter: Some(w), ..
            } => {
                if spin_for(spin().min(timeout), || self.has_samples()) {
                    // Its wake-up, if it has come already; one that comes later is a spare
                    // wake-up.
                    w.drain()?;
                } else {
                    w.sleep(timeout)?;
                }
            }
            RxWay::Ipc { waiter: None, .. } => {}
            RxWay::Zenoh(z) => {
                if !spin_for(spin().min(timeout), || self.has_samples()) {
                    z.sleep(timeout);
                }
            }
        }
        self.newest()
    }
}

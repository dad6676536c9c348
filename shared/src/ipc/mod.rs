//! The iceoryx2 transport, one concern a file:
//!
//! - `run`: the run's namespace (prefix, root, config, nodes, cleanup): [`RunIpc`];
//! - `services`: the service names, their limits and one opener per service;
//! - `topic`: an opened service, from which a process makes its ports;
//! - `port`: the typed halves of a topic, `Tx` (stamps the send time, wakes the readers) and
//!   `Rx` (drain, newest, wait);
//! - one endpoint per role, each implementing its port trait of [`crate::transport`]:
//!   [`WorldEndpoint`], [`HunterEndpoint`], [`CoordinatorEndpoint`], and the launcher's
//!   [`TickMonitor`];
//! - `zlink`: the same topics over Zenoh on one host (`--transport zenoh`), chosen by [`Way`]
//!   when a process joins its run;
//! - `frames`: the frames messages travel in off shared memory, and their checks;
//! - `relay`: the bridge's end, for a transport between hosts: [`Relay`];
//! - `probe`: a test tool, [`Probe`], that writes on a live run's topics;
//! - `contract`: the services, numbers and message layouts as data, for agents in other
//!   languages and the docs: [`Contract`].
//!
//! Only the process mains and the launcher use this module; the nodes see the port traits.

mod contract;
mod coordinator;
mod frames;
mod hunter;
mod monitor;
mod port;
mod probe;
mod relay;
mod run;
mod services;
mod topic;
mod world;
mod zlink;

use std::time::Duration;

pub use contract::{Contract, ServiceDoc};
pub use coordinator::CoordinatorEndpoint;
pub use frames::{FrameError, push_frame, read_frames, split_batch};
pub use hunter::HunterEndpoint;
pub use monitor::TickMonitor;
pub use port::{MAX_SPIN_US, SPIN_ENV, parse_spin};
pub use probe::Probe;
pub use relay::{Channel, Relay, RelayError, sent_ns, wire_fingerprint};
pub use run::{NodeStates, RunIpc, RunLock, claim_runtime_dir, remove_stale_runs, runtime_dir};
pub use services::names;
pub use world::WorldEndpoint;

use iceoryx2::prelude::{Node, ipc};

use crate::messages::TickMsg;
use crate::transport;
use services::Services;
use zlink::ZLink;

/// How a process reaches its run: iceoryx2 shared memory, or Zenoh through the run's router at
/// a loopback locator (`tcp/127.0.0.1:<port>`, which the launcher chose).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Way {
    Ipc,
    Zenoh(String),
}

impl Way {
    /// The way an agent's `--zenoh LOCATOR` says: over Zenoh with one, else iceoryx2.
    pub fn from_arg(zenoh: Option<&str>) -> Self {
        zenoh.map_or(Way::Ipc, |l| Way::Zenoh(l.to_string()))
    }

    /// The transport's name in the run's records (`ipc`, `zenoh`).
    pub fn name(&self) -> &'static str {
        match self {
            Way::Ipc => "ipc",
            Way::Zenoh(_) => "zenoh",
        }
    }
}

/// What a process holds of its run while its ports are open: its iceoryx2 node, or its Zenoh
/// session (with its liveliness token). Either tells who else is alive.
#[derive(Debug)]
pub(crate) enum Member {
    Ipc(Node<ipc::Service>),
    Zenoh(ZLink),
}

impl Member {
    /// Joins `run` as `name`, the way `way` says.
    pub(crate) fn join(run: &RunIpc, way: &Way, name: &str) -> transport::Result<Self> {
        Ok(match way {
            Way::Ipc => Member::Ipc(run.node(name)?),
            Way::Zenoh(locator) => Member::Zenoh(ZLink::peer(run, name, locator)?),
        })
    }

    /// The openers of the run's services, through this membership.
    pub(crate) fn services<'a>(&'a self, run: &'a RunIpc) -> Services<'a> {
        match self {
            Member::Ipc(node) => Services::new(run, node),
            Member::Zenoh(link) => Services::zenoh(run, link),
        }
    }

    /// Who is alive in the run: iceoryx2's node states, or the Zenoh tokens there.
    pub(crate) fn nodes(&self, run: &RunIpc) -> transport::Result<NodeStates> {
        match self {
            Member::Ipc(_) => run.nodes(),
            Member::Zenoh(link) => Ok(link.nodes()),
        }
    }

    /// Frames refused on arrival (malformed, or on the wrong key); none over shared memory.
    pub(crate) fn rejected_frames(&self) -> u64 {
        match self {
            Member::Ipc(_) => 0,
            Member::Zenoh(link) => link.rejected(),
        }
    }
}

/// The run's Zenoh router, in the launcher, for `--transport zenoh`: every agent connects to
/// it, on the loopback, and to nothing else. Dropped, the run's sessions lose their link.
#[derive(Debug)]
pub struct LocalRouter {
    _link: ZLink,
    locator: String,
}

impl LocalRouter {
    /// A router for `run` on a free loopback port.
    pub fn start(run: &RunIpc) -> transport::Result<Self> {
        let (link, locator) = ZLink::router(run)?;
        Ok(Self {
            _link: link,
            locator,
        })
    }

    /// The way the run's processes join it.
    pub fn way(&self) -> Way {
        Way::Zenoh(self.locator.clone())
    }
}

/// What an agent's run loop needs of its endpoint: the ticks, and a hello for the world's start
/// barrier.
pub trait TickSource {
    /// Sleeps until a tick is there or `timeout` passes; the newest tick, if any.
    fn wait_tick(&mut self, timeout: Duration) -> transport::Result<Option<TickMsg>>;
    /// Tells the world this agent's ports are open.
    fn say_hello(&self) -> transport::Result<()>;
    /// Who is alive in the run (is the world still there?).
    fn nodes(&self) -> transport::Result<NodeStates>;
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use iceoryx2::prelude::EventId;

    use super::RunIpc;
    use super::services::Services;
    use crate::messages::{Hello, HunterState, InboxEvent, Role};

    #[test]
    fn wire_ids_are_what_they_were() {
        assert_eq!(u32::from(Role::Hunter), 0);
        assert_eq!(u32::from(Role::Coordinator), 1);
        assert_eq!(Role::try_from(2), Err(2));
        for (e, id) in [
            (InboxEvent::Hello, 1),
            (InboxEvent::Command, 2),
            (InboxEvent::Assignment, 3),
            (InboxEvent::NotifierDead, 7),
        ] {
            assert_eq!(EventId::from(e).as_value(), id);
            assert_eq!(InboxEvent::try_from(EventId::new(id)), Ok(e));
        }
        assert!(InboxEvent::try_from(EventId::default()).is_err());
        assert_eq!(std::mem::size_of::<Hello>(), 16);
        let h = Hello::new(Role::Coordinator, 0);
        assert_eq!(
            (h.role, h.role(), h.pid),
            (1, Some(Role::Coordinator), std::process::id())
        );
    }

    #[test]
    fn a_topic_stamps_drops_misaddressed_and_keeps_the_newest() {
        let run = RunIpc::new(&format!("t{}", std::process::id()).parse().expect("id"), 2);
        let node = run.node("test").expect("node");
        let topic = Services::new(&run, &node).state(1).expect("open");
        let (tx, rx) = (topic.tx().expect("tx"), topic.rx().expect("rx"));
        for (id, tick) in [(1, 5), (7, 5), (1, 6)] {
            tx.send(HunterState {
                id,
                tick,
                ..HunterState::default()
            })
            .expect("send");
        }
        let mut got = Vec::new();
        assert_eq!(
            rx.drain_addressed(&mut got, |m| m.id == 1).expect("drain"),
            1
        );
        assert_eq!(got.iter().map(|m| m.tick).collect::<Vec<_>>(), [5, 6]);
        assert!(got.iter().all(|m| m.t_send_ns > 0), "send time stamped");
        assert_eq!(tx.send_as_is(HunterState::default()).expect("send"), 1);
        tx.send(HunterState {
            tick: 9,
            ..HunterState::default()
        })
        .expect("send");
        let newest = rx.wait(Duration::from_millis(1)).expect("wait");
        assert_eq!(newest.map(|m| m.tick), Some(9));
        drop((tx, rx, topic, node));
        run.remove_all().expect("cleanup");
    }

    /// A service whose creator was killed before it finished (iceoryx2 marks a service being
    /// made by its static file's owner-only permissions) can never be opened in this run: the
    /// opener says so in a few seconds, in words, rather than after twenty tries with iceoryx2's
    /// bare `HangsInCreation` (an agent killed as it started left `world/tick` so once).
    #[test]
    fn a_service_left_half_made_is_named_as_such() {
        use std::os::unix::fs::PermissionsExt as _;
        let run = RunIpc::new(&format!("h{}", std::process::id()).parse().expect("id"), 2);
        let node = run.node("test").expect("node");
        let first = Services::new(&run, &node).state(1).expect("open");
        // As if its creator had died half way: its static file back to "in creation".
        let services = run.root().join("services");
        let mut marked = 0;
        for e in std::fs::read_dir(&services).expect("services").flatten() {
            if e.path().to_string_lossy().ends_with(".service") {
                std::fs::set_permissions(e.path(), std::fs::Permissions::from_mode(0o600))
                    .expect("chmod");
                marked += 1;
            }
        }
        assert_eq!(marked, 1, "the service's static file under {services:?}");
        let again = Services::new(&run, &node).state(1);
        let e = again.err().expect("a half-made service does not open");
        let e = format!("{e}: {}", std::error::Error::source(&e).expect("a cause"));
        assert!(e.contains("killed while it created this service"), "{e}");
        assert!(e.contains("hunter/1/state"), "{e}");
        drop((first, node));
        run.remove_all().expect("cleanup");
    }

    /// A sleep to a deadline ends at the deadline (not before: the expiry of the sleep before
    /// does not end the next one), or when an agent wakes the inbox, long before it.
    #[test]
    fn a_sleep_until_a_deadline_reaches_it_or_ends_on_a_wake_up() {
        use std::time::Instant;
        let run = RunIpc::new(&format!("d{}", std::process::id()).parse().expect("id"), 1);
        let node = run.node("test").expect("node");
        let inbox = Services::new(&run, &node).inbox().expect("inbox");
        let (waiter, notifier) = (
            inbox.waiter().expect("waiter"),
            inbox.notifier().expect("n"),
        );
        for _ in 0..3 {
            let deadline = Instant::now() + Duration::from_millis(15);
            waiter.sleep_until(deadline).expect("sleep");
            assert!(Instant::now() >= deadline, "woke before its deadline");
        }
        let far = Instant::now() + Duration::from_secs(60);
        notifier
            .wake(InboxEvent::Command)
            .expect("a notifier over iceoryx2")
            .notify()
            .expect("notify");
        waiter.sleep_until(far).expect("sleep");
        assert!(Instant::now() < far, "a wake-up ends the sleep");
        // The wake-up was drained: the next sleep goes on to its deadline.
        let deadline = Instant::now() + Duration::from_millis(15);
        waiter.sleep_until(deadline).expect("sleep");
        assert!(Instant::now() >= deadline);
        drop((waiter, notifier, inbox, node));
        run.remove_all().expect("cleanup");
    }

    #[test]
    fn the_low_latency_wait_is_off_unless_asked_for_and_bounded() {
        use super::port::{parse_spin, spin_for};
        assert_eq!(parse_spin(None), Ok(Duration::ZERO));
        assert_eq!(parse_spin(Some(" ")), Ok(Duration::ZERO));
        assert_eq!(parse_spin(Some("20")), Ok(Duration::from_micros(20)));
        assert_eq!(parse_spin(Some("1000")), Ok(Duration::from_millis(1)));
        for bad in ["1001", "-3", "2.5", "fast"] {
            let e = parse_spin(Some(bad)).expect_err(bad);
            assert!(e.starts_with("SWARMHUNT_SPIN_US="), "{e}");
        }
        // Off: not even one look.
        assert!(!spin_for(Duration::ZERO, || panic!("looked")));
        let mut looks = 0;
        assert!(spin_for(Duration::from_secs(60), || {
            looks += 1;
            looks == 3
        }));
        // Nothing comes: it gives up, and sleeping is the caller's business.
        assert!(!spin_for(Duration::from_micros(50), || false));
    }
}

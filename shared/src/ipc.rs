//! The iceoryx2 transport: per-run isolation, service names, one builder per service with
//! limits sized from the hunter count, and the role endpoints that implement the port traits.
//!
//! Every process of a run builds its services through the functions here, with the same
//! limits, so an opener never asks for more than the creator set. Senders stamp `t_send_ns`.

use std::path::PathBuf;
use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use crate::clock::monotonic_ns;
use crate::messages::{Assignment, Command, HunterState, Observation, TargetMsg, TickMsg};
use crate::transport::{self, CoordinatorPort, HunterPort, TransportError, WorldPort};

/// Where a run's shared memory and files live: `/dev/shm/<prefix>*` and `<root>/`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunIpc {
    pub run_id: String,
    pub hunters: usize,
}

/// The hello an agent repeats until the first tick arrives: the world's start barrier.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("swarmhunt::Hello")]
pub struct Hello {
    /// 0 = hunter, 1 = coordinator.
    pub role: u32,
    pub id: u32,
    pub pid: u32,
    pub _pad: u32,
}

pub const ROLE_HUNTER: u32 = 0;
pub const ROLE_COORDINATOR: u32 = 1;

/// Event ids on `world/inbox`.
pub const EVENT_HELLO: usize = 1;
pub const EVENT_COMMAND: usize = 2;
pub const EVENT_ASSIGNMENT: usize = 3;
/// Sent by iceoryx2 when a dead notifier is cleaned up.
pub const EVENT_NOTIFIER_DEAD: usize = 7;

fn err(context: &str, e: impl std::fmt::Debug) -> TransportError {
    TransportError::Other(format!("{context}: {e:?}"))
}

impl RunIpc {
    pub fn new(run_id: &str, hunters: usize) -> Self {
        Self {
            run_id: run_id.to_string(),
            hunters,
        }
    }

    /// Shared-memory file prefix. Short: root + prefix must stay under ~60 characters because
    /// listeners are Unix sockets named `<root>/<prefix><id>.event` (107-byte limit).
    pub fn prefix(&self) -> String {
        format!("sh_{}_", self.run_id)
    }

    pub fn root(&self) -> PathBuf {
        PathBuf::from(format!("/tmp/swarmhunt/{}", self.run_id))
    }

    pub fn config(&self) -> Result<Config, TransportError> {
        let mut cfg = Config::default();
        cfg.global.prefix =
            FileName::new(self.prefix().as_bytes()).map_err(|e| err("prefix", e))?;
        let root = self.root();
        let root = root.to_string_lossy();
        cfg.global
            .set_root_path(&Path::new(root.as_bytes()).map_err(|e| err("root path", e))?);
        Ok(cfg)
    }

    /// Nodes per service: every agent, plus the launcher's monitor and one spare (a respawned
    /// agent overlapping its dead predecessor, or a diagnostic tool).
    fn max_nodes(&self) -> usize {
        self.hunters + 4
    }

    /// Removes every shared-memory file and the root folder of this run. Call only when no
    /// process of the run is alive (a live process would lose its resources).
    pub fn remove_all(&self) -> std::io::Result<usize> {
        let prefix = self.prefix();
        let mut removed = 0;
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix)
                    && std::fs::remove_file(e.path()).is_ok()
                {
                    removed += 1;
                }
            }
        }
        match std::fs::remove_dir_all(self.root()) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
        Ok(removed)
    }

    /// Files of this run left in /dev/shm and whether the root folder exists.
    pub fn leftovers(&self) -> (Vec<String>, bool) {
        let prefix = self.prefix();
        let files = std::fs::read_dir("/dev/shm")
            .map(|d| {
                d.flatten()
                    .map(|e| e.file_name().to_string_lossy().to_string())
                    .filter(|n| n.starts_with(&prefix))
                    .collect()
            })
            .unwrap_or_default();
        (files, self.root().exists())
    }

    pub fn node(&self, name: &str) -> Result<Node<ipc::Service>, TransportError> {
        set_log_level_from_env_or(LogLevel::Error);
        let cfg = self.config()?;
        let name = NodeName::new(name).map_err(|e| err("node name", e))?;
        NodeBuilder::new()
            .name(&name)
            .config(&cfg)
            .create::<ipc::Service>()
            .map_err(|e| err("node", e))
    }

    /// Names and states of the run's nodes: `(name, alive)`. Dead entries without details
    /// (a known iceoryx2 leftover) are skipped.
    pub fn nodes(&self) -> Result<Vec<(String, bool)>, TransportError> {
        let cfg = self.config()?;
        let mut out = Vec::new();
        Node::<ipc::Service>::list(&cfg, |state| {
            match &state {
                NodeState::Alive(v) => {
                    if let Some(d) = v.details() {
                        out.push((d.name().to_string(), true));
                    }
                }
                NodeState::Dead(v) => {
                    if let Some(d) = v.details() {
                        out.push((d.name().to_string(), false));
                    }
                }
                NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
            }
            CallbackProgression::Continue
        })
        .map_err(|e| err("node list", e))?;
        Ok(out)
    }

    /// Cleans up the resources of dead nodes; returns how many were cleaned. Failures on the
    /// known phantom entries are tolerated.
    pub fn clean_dead_nodes(&self) -> usize {
        let Ok(cfg) = self.config() else { return 0 };
        let mut cleaned = 0;
        let _ = Node::<ipc::Service>::list(&cfg, |state| {
            if let NodeState::Dead(d) = state
                && d.details().is_some()
                && d.blocking_remove_stale_resources(Duration::from_millis(200))
                    .is_ok()
            {
                cleaned += 1;
            }
            CallbackProgression::Continue
        });
        cleaned
    }
}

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

type PubSub<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;
type EventService = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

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

/// Opens (or creates) a pub-sub service with explicit limits, retrying briefly when another
/// process is creating it at the same moment.
fn pubsub<T: ZeroCopySend + std::fmt::Debug + 'static>(
    run: &RunIpc,
    node: &Node<ipc::Service>,
    name: &str,
    l: Limits,
) -> Result<PubSub<T>, TransportError> {
    let service_name = ServiceName::new(name).map_err(|e| err(name, e))?;
    let mut last = None;
    for attempt in 0..20 {
        match node
            .service_builder(&service_name)
            .publish_subscribe::<T>()
            .max_publishers(l.publishers)
            .max_subscribers(l.subscribers)
            .max_nodes(run.max_nodes())
            .history_size(l.history)
            .subscriber_max_buffer_size(l.buffer)
            .enable_safe_overflow(true)
            .open_or_create()
        {
            Ok(s) => return Ok(s),
            Err(e) => {
                last = Some(format!("{e:?}"));
                std::thread::sleep(Duration::from_millis(5 * (attempt + 1)));
            }
        }
    }
    Err(TransportError::Other(format!(
        "service {name}: {}",
        last.unwrap_or_default()
    )))
}

fn event(
    run: &RunIpc,
    node: &Node<ipc::Service>,
    name: &str,
    notifiers: usize,
    listeners: usize,
) -> Result<EventService, TransportError> {
    let service_name = ServiceName::new(name).map_err(|e| err(name, e))?;
    let mut last = None;
    for attempt in 0..20 {
        match node
            .service_builder(&service_name)
            .event()
            .max_notifiers(notifiers)
            .max_listeners(listeners)
            .max_nodes(run.max_nodes())
            .notifier_dead_event(EventId::new(EVENT_NOTIFIER_DEAD))
            .open_or_create()
        {
            Ok(s) => return Ok(s),
            Err(e) => {
                last = Some(format!("{e:?}"));
                std::thread::sleep(Duration::from_millis(5 * (attempt + 1)));
            }
        }
    }
    Err(TransportError::Other(format!(
        "event {name}: {}",
        last.unwrap_or_default()
    )))
}

/// A single-writer topic: its owner and one spare writer (a respawned agent, a diagnostic);
/// its readers plus the launcher's monitor and one spare reader.
fn one_writer(readers: usize) -> Limits {
    Limits {
        publishers: 2,
        subscribers: readers + 2,
        buffer: 4,
        history: 0,
    }
}

/// A single-writer topic whose newest sample a late subscriber receives.
fn one_writer_with_history(readers: usize) -> Limits {
    Limits {
        history: 1,
        ..one_writer(readers)
    }
}

/// `run/hello`: every agent writes, the world reads.
fn hello_limits(hunters: usize) -> Limits {
    Limits {
        publishers: hunters + 3,
        subscribers: 2,
        buffer: 2 * hunters + 8,
        history: 0,
    }
}

fn publisher<T: ZeroCopySend + std::fmt::Debug + 'static>(
    s: &PubSub<T>,
    name: &str,
) -> Result<Publisher<ipc::Service, T, ()>, TransportError> {
    s.publisher_builder().create().map_err(|e| err(name, e))
}

fn subscriber<T: ZeroCopySend + std::fmt::Debug + 'static>(
    s: &PubSub<T>,
    name: &str,
) -> Result<Subscriber<ipc::Service, T, ()>, TransportError> {
    s.subscriber_builder().create().map_err(|e| err(name, e))
}

fn send<T: ZeroCopySend + std::fmt::Debug + Copy + 'static>(
    p: &Publisher<ipc::Service, T, ()>,
    value: T,
) -> transport::Result<()> {
    p.send_copy(value).map(|_| ()).map_err(|e| err("send", e))
}

/// Appends every waiting sample.
fn drain<T: ZeroCopySend + std::fmt::Debug + Copy + 'static>(
    s: &Subscriber<ipc::Service, T, ()>,
    out: &mut Vec<T>,
) -> transport::Result<()> {
    while let Some(sample) = s.receive().map_err(|e| err("receive", e))? {
        out.push(*sample.payload());
    }
    Ok(())
}

/// Sleeps on `listener` for up to `timeout`, draining its wake-ups. A timeout below a few
/// microseconds does not sleep at all: the socket timeout underneath has microsecond
/// resolution and takes zero to mean "wait forever".
fn sleep_on(
    listener: &Listener<ipc::Service>,
    timeout: Duration,
    what: &str,
) -> transport::Result<()> {
    if timeout < Duration::from_micros(5) {
        listener
            .try_wait(|_| {})
            .map(|_| ())
            .map_err(|e| err(what, e))
    } else {
        listener
            .timed_wait(|_| {}, timeout)
            .map(|_| ())
            .map_err(|e| err(what, e))
    }
}

/// The newest tick waiting, or — after sleeping on the tick event up to `timeout` — the newest
/// that has come since.
fn next_tick(
    tick: &Subscriber<ipc::Service, TickMsg, ()>,
    listener: &Listener<ipc::Service>,
    timeout: Duration,
) -> transport::Result<Option<TickMsg>> {
    if let Some(t) = newest(tick)? {
        return Ok(Some(t));
    }
    sleep_on(listener, timeout, "tick wait")?;
    newest(tick)
}

/// The newest waiting sample, dropping older ones.
fn newest<T: ZeroCopySend + std::fmt::Debug + Copy + 'static>(
    s: &Subscriber<ipc::Service, T, ()>,
) -> transport::Result<Option<T>> {
    let mut last = None;
    while let Some(sample) = s.receive().map_err(|e| err("receive", e))? {
        last = Some(*sample.payload());
    }
    Ok(last)
}

/// Wakes the world: something it waits for is in.
fn wake(inbox: &Notifier<ipc::Service>) -> transport::Result<()> {
    inbox
        .notify()
        .map(|_| ())
        .map_err(|e| err("inbox notify", e))
}

/// Drops the messages from `out[from..]` that fail `belongs` (an id that is not its topic's);
/// returns how many.
fn drop_misaddressed<T>(out: &mut Vec<T>, from: usize, belongs: impl Fn(&T) -> bool) -> u64 {
    let tail: Vec<T> = out.drain(from..).collect();
    let before = tail.len();
    out.extend(tail.into_iter().filter(|m| belongs(m)));
    (before - (out.len() - from)) as u64
}

/// The services several roles open, each with its limits in this one place, so every opener
/// asks for exactly what the creator set.
///
/// `world/tick` (+ its event): the world writes; hunters, coordinator and monitor read; the newest
/// tick is kept for a restarted agent.
fn tick_services(
    run: &RunIpc,
    node: &Node<ipc::Service>,
) -> Result<(PubSub<TickMsg>, EventService), TransportError> {
    let n = run.hunters;
    Ok((
        pubsub::<TickMsg>(run, node, names::TICK, one_writer_with_history(n + 1))?,
        event(run, node, names::TICK, 2, n + 3)?,
    ))
}

/// `coord/assign`: the coordinator writes; hunters and the world read.
fn assign_service(
    run: &RunIpc,
    node: &Node<ipc::Service>,
) -> Result<PubSub<Assignment>, TransportError> {
    pubsub::<Assignment>(run, node, names::ASSIGN, one_writer(run.hunters + 1))
}

/// `run/hello`: every agent writes, the world reads.
fn hello_service(run: &RunIpc, node: &Node<ipc::Service>) -> Result<PubSub<Hello>, TransportError> {
    pubsub::<Hello>(run, node, names::HELLO, hello_limits(run.hunters))
}

/// `world/inbox` (event): every agent wakes the world.
fn inbox_service(run: &RunIpc, node: &Node<ipc::Service>) -> Result<EventService, TransportError> {
    event(run, node, names::INBOX, run.hunters + 3, 2)
}

/// Readers of every hunter's state: the other hunters, the coordinator.
fn state_limits(run: &RunIpc) -> Limits {
    one_writer(run.hunters)
}

/// What an agent's run loop needs of its endpoint: the ticks, and a hello for the world's start
/// barrier.
pub trait TickSource {
    /// Sleeps until a tick is there or `timeout` passes; the newest tick, if any.
    fn wait_tick(&mut self, timeout: Duration) -> transport::Result<Option<TickMsg>>;
    fn say_hello(&self) -> transport::Result<()>;
}

/// The world's end of a run.
pub struct WorldEndpoint {
    pub node: Node<ipc::Service>,
    tick: Publisher<ipc::Service, TickMsg, ()>,
    tick_event: Notifier<ipc::Service>,
    target: Publisher<ipc::Service, TargetMsg, ()>,
    obs: Vec<Publisher<ipc::Service, Observation, ()>>,
    cmds: Vec<Subscriber<ipc::Service, Command, ()>>,
    assign: Subscriber<ipc::Service, Assignment, ()>,
    hello: Subscriber<ipc::Service, Hello, ()>,
    pub inbox: Listener<ipc::Service>,
    /// Commands whose id did not match their topic (dropped).
    pub misaddressed: u64,
}

impl std::fmt::Debug for WorldEndpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("WorldEndpoint")
    }
}

impl WorldEndpoint {
    pub fn open(run: &RunIpc) -> Result<Self, TransportError> {
        let node = run.node("world")?;
        let n = run.hunters;
        let (tick_s, tick_e) = tick_services(run, &node)?;
        let target_s = pubsub::<TargetMsg>(run, &node, names::TARGET, one_writer(1))?;
        let assign_s = assign_service(run, &node)?;
        let hello_s = hello_service(run, &node)?;
        let inbox_e = inbox_service(run, &node)?;
        let mut obs = Vec::with_capacity(n);
        let mut cmds = Vec::with_capacity(n);
        for i in 0..n {
            let o = pubsub::<Observation>(run, &node, &names::obs(i), one_writer_with_history(1))?;
            obs.push(publisher(&o, &names::obs(i))?);
            let c = pubsub::<Command>(run, &node, &names::cmd(i), one_writer(1))?;
            cmds.push(subscriber(&c, &names::cmd(i))?);
        }
        Ok(Self {
            tick: publisher(&tick_s, names::TICK)?,
            tick_event: tick_e
                .notifier_builder()
                .create()
                .map_err(|e| err("tick notifier", e))?,
            target: publisher(&target_s, names::TARGET)?,
            assign: subscriber(&assign_s, names::ASSIGN)?,
            hello: subscriber(&hello_s, names::HELLO)?,
            inbox: inbox_e
                .listener_builder()
                .create()
                .map_err(|e| err("inbox listener", e))?,
            obs,
            cmds,
            node,
            misaddressed: 0,
        })
    }

    /// Delivers the tick in progress (and hunter `hunter`'s observation) to agents that
    /// subscribed after it was published — a restarted agent — and wakes them.
    pub fn reconnect(&self, hunter: Option<usize>) -> transport::Result<()> {
        use iceoryx2::port::update_connections::UpdateConnections;
        self.tick
            .update_connections()
            .map_err(|e| err("tick reconnect", e))?;
        if let Some(p) = hunter.and_then(|i| self.obs.get(i)) {
            p.update_connections()
                .map_err(|e| err("obs reconnect", e))?;
        }
        self.tick_event
            .notify()
            .map(|_| ())
            .map_err(|e| err("tick notify", e))
    }

    /// Hellos received since the last call.
    pub fn receive_hellos(&mut self, out: &mut Vec<Hello>) -> transport::Result<()> {
        drain(&self.hello, out)
    }

    /// Sleeps until an agent notifies the inbox or `timeout` passes; drains the wake-ups.
    pub fn wait(&self, timeout: Duration) -> transport::Result<()> {
        sleep_on(&self.inbox, timeout, "inbox wait")
    }
}

impl WorldPort for WorldEndpoint {
    fn publish_tick(&mut self, m: &TickMsg) -> transport::Result<()> {
        send(
            &self.tick,
            TickMsg {
                t_send_ns: monotonic_ns(),
                ..*m
            },
        )?;
        self.tick_event
            .notify()
            .map(|_| ())
            .map_err(|e| err("tick notify", e))
    }
    fn publish_observation(&mut self, m: &Observation) -> transport::Result<()> {
        let p = self
            .obs
            .get(m.hunter_id as usize)
            .ok_or_else(|| err("observation", m.hunter_id))?;
        send(
            p,
            Observation {
                t_send_ns: monotonic_ns(),
                ..*m
            },
        )
    }
    fn publish_target(&mut self, m: &TargetMsg) -> transport::Result<()> {
        send(
            &self.target,
            TargetMsg {
                t_send_ns: monotonic_ns(),
                ..*m
            },
        )
    }
    fn receive_commands(&mut self, out: &mut Vec<Command>) -> transport::Result<()> {
        for (i, c) in self.cmds.iter().enumerate() {
            let before = out.len();
            drain(c, out)?;
            let now = monotonic_ns();
            out[before..].iter_mut().for_each(|m| m.recv_ns = now);
            self.misaddressed += drop_misaddressed(out, before, |m| m.id as usize == i);
        }
        Ok(())
    }
    fn receive_assignments(&mut self, out: &mut Vec<Assignment>) -> transport::Result<()> {
        let before = out.len();
        drain(&self.assign, out)?;
        let now = monotonic_ns();
        out[before..].iter_mut().for_each(|m| m.recv_ns = now);
        Ok(())
    }
}

/// Hunter i's end.
pub struct HunterEndpoint {
    pub node: Node<ipc::Service>,
    id: usize,
    tick: Subscriber<ipc::Service, TickMsg, ()>,
    pub tick_listener: Listener<ipc::Service>,
    obs: Subscriber<ipc::Service, Observation, ()>,
    states_in: Vec<(usize, Subscriber<ipc::Service, HunterState, ()>)>,
    state_out: Publisher<ipc::Service, HunterState, ()>,
    cmd: Publisher<ipc::Service, Command, ()>,
    assign: Subscriber<ipc::Service, Assignment, ()>,
    hello: Publisher<ipc::Service, Hello, ()>,
    inbox: Notifier<ipc::Service>,
    /// States whose id did not match their topic (dropped).
    pub misaddressed: u64,
    /// One-way latencies of the newest tick, observation and assignment (ns), reported in the
    /// next command.
    tick_delivery_ns: u64,
    obs_delivery_ns: u64,
    assign_delivery_ns: u64,
}

impl std::fmt::Debug for HunterEndpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "HunterEndpoint({})", self.id)
    }
}

impl HunterEndpoint {
    pub fn open(run: &RunIpc, id: usize) -> Result<Self, TransportError> {
        let n = run.hunters;
        let node = run.node(&crate::hunter_name(id))?;
        let (tick_s, tick_e) = tick_services(run, &node)?;
        let obs_s = pubsub::<Observation>(run, &node, &names::obs(id), one_writer_with_history(1))?;
        let cmd_s = pubsub::<Command>(run, &node, &names::cmd(id), one_writer(1))?;
        let assign_s = assign_service(run, &node)?;
        let hello_s = hello_service(run, &node)?;
        let inbox_e = inbox_service(run, &node)?;
        let mut states_in = Vec::with_capacity(n);
        let mut state_out = None;
        for j in 0..n {
            let s = pubsub::<HunterState>(run, &node, &names::state(j), state_limits(run))?;
            if j == id {
                state_out = Some(publisher(&s, &names::state(j))?);
            } else {
                states_in.push((j, subscriber(&s, &names::state(j))?));
            }
        }
        Ok(Self {
            id,
            tick: subscriber(&tick_s, names::TICK)?,
            tick_listener: tick_e
                .listener_builder()
                .create()
                .map_err(|e| err("tick listener", e))?,
            obs: subscriber(&obs_s, &names::obs(id))?,
            state_out: state_out.ok_or_else(|| err("state", id))?,
            states_in,
            cmd: publisher(&cmd_s, &names::cmd(id))?,
            assign: subscriber(&assign_s, names::ASSIGN)?,
            hello: publisher(&hello_s, names::HELLO)?,
            inbox: inbox_e
                .notifier_builder()
                .default_event_id(EventId::new(EVENT_COMMAND))
                .create()
                .map_err(|e| err("inbox notifier", e))?,
            node,
            misaddressed: 0,
            tick_delivery_ns: 0,
            obs_delivery_ns: 0,
            assign_delivery_ns: 0,
        })
    }

    pub fn say_hello(&self) -> transport::Result<()> {
        send(
            &self.hello,
            Hello {
                role: ROLE_HUNTER,
                id: self.id as u32,
                pid: std::process::id(),
                _pad: 0,
            },
        )?;
        self.inbox
            .notify_with_custom_event_id(EventId::new(EVENT_HELLO))
            .map(|_| ())
            .map_err(|e| err("hello notify", e))
    }

    /// Sleeps until the world notifies a tick or `timeout` passes; returns the newest tick.
    pub fn wait_tick(&mut self, timeout: Duration) -> transport::Result<Option<TickMsg>> {
        let t = next_tick(&self.tick, &self.tick_listener, timeout)?;
        if let Some(t) = &t {
            self.tick_delivery_ns = one_way(t.t_send_ns);
        }
        Ok(t)
    }
}

/// `now − sent` on the shared clock, 0 when the stamp is missing or implausible.
fn one_way(sent_ns: u64) -> u64 {
    let now = monotonic_ns();
    if sent_ns > 0 && now >= sent_ns && now - sent_ns < 60_000_000_000 {
        now - sent_ns
    } else {
        0
    }
}

impl HunterPort for HunterEndpoint {
    fn receive_observation(&mut self) -> transport::Result<Option<Observation>> {
        let obs = newest(&self.obs)?;
        if let Some(o) = &obs {
            self.obs_delivery_ns = one_way(o.t_send_ns);
        }
        Ok(obs)
    }
    fn receive_states(&mut self, out: &mut Vec<HunterState>) -> transport::Result<()> {
        for (j, s) in &self.states_in {
            let before = out.len();
            drain(s, out)?;
            self.misaddressed += drop_misaddressed(out, before, |m| m.id as usize == *j);
        }
        Ok(())
    }
    fn receive_assignments(&mut self, out: &mut Vec<Assignment>) -> transport::Result<()> {
        let before = out.len();
        drain(&self.assign, out)?;
        if let Some(a) = out[before..].iter().max_by_key(|a| a.tick) {
            self.assign_delivery_ns = one_way(a.t_send_ns);
        }
        Ok(())
    }
    fn publish_state(&mut self, m: &HunterState) -> transport::Result<()> {
        send(
            &self.state_out,
            HunterState {
                t_send_ns: monotonic_ns(),
                ..*m
            },
        )
    }
    fn publish_command(&mut self, m: &Command) -> transport::Result<()> {
        send(
            &self.cmd,
            Command {
                t_send_ns: monotonic_ns(),
                tick_delivery_ns: self.tick_delivery_ns,
                obs_delivery_ns: self.obs_delivery_ns,
                assign_delivery_ns: std::mem::take(&mut self.assign_delivery_ns),
                ..*m
            },
        )?;
        wake(&self.inbox)
    }
}

/// The coordinator's end.
pub struct CoordinatorEndpoint {
    pub node: Node<ipc::Service>,
    tick: Subscriber<ipc::Service, TickMsg, ()>,
    pub tick_listener: Listener<ipc::Service>,
    target: Subscriber<ipc::Service, TargetMsg, ()>,
    states: Vec<Subscriber<ipc::Service, HunterState, ()>>,
    assign: Publisher<ipc::Service, Assignment, ()>,
    hello: Publisher<ipc::Service, Hello, ()>,
    inbox: Notifier<ipc::Service>,
    /// States whose id did not match their topic (dropped).
    pub misaddressed: u64,
    /// When the tick in progress arrived (CLOCK_MONOTONIC ns).
    tick_recv_ns: u64,
}

impl std::fmt::Debug for CoordinatorEndpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("CoordinatorEndpoint")
    }
}

impl CoordinatorEndpoint {
    pub fn open(run: &RunIpc) -> Result<Self, TransportError> {
        let n = run.hunters;
        let node = run.node("coordinator")?;
        let (tick_s, tick_e) = tick_services(run, &node)?;
        let target_s = pubsub::<TargetMsg>(run, &node, names::TARGET, one_writer(1))?;
        let assign_s = assign_service(run, &node)?;
        let hello_s = hello_service(run, &node)?;
        let inbox_e = inbox_service(run, &node)?;
        let mut states = Vec::with_capacity(n);
        for j in 0..n {
            let s = pubsub::<HunterState>(run, &node, &names::state(j), state_limits(run))?;
            states.push(subscriber(&s, &names::state(j))?);
        }
        Ok(Self {
            tick: subscriber(&tick_s, names::TICK)?,
            tick_listener: tick_e
                .listener_builder()
                .create()
                .map_err(|e| err("tick listener", e))?,
            target: subscriber(&target_s, names::TARGET)?,
            assign: publisher(&assign_s, names::ASSIGN)?,
            hello: publisher(&hello_s, names::HELLO)?,
            inbox: inbox_e
                .notifier_builder()
                .default_event_id(EventId::new(EVENT_ASSIGNMENT))
                .create()
                .map_err(|e| err("inbox notifier", e))?,
            states,
            node,
            misaddressed: 0,
            tick_recv_ns: 0,
        })
    }

    pub fn say_hello(&self) -> transport::Result<()> {
        send(
            &self.hello,
            Hello {
                role: ROLE_COORDINATOR,
                id: 0,
                pid: std::process::id(),
                _pad: 0,
            },
        )?;
        self.inbox
            .notify_with_custom_event_id(EventId::new(EVENT_HELLO))
            .map(|_| ())
            .map_err(|e| err("hello notify", e))
    }

    pub fn wait_tick(&mut self, timeout: Duration) -> transport::Result<Option<TickMsg>> {
        let t = next_tick(&self.tick, &self.tick_listener, timeout)?;
        if t.is_some() {
            self.tick_recv_ns = monotonic_ns();
        }
        Ok(t)
    }
}

impl CoordinatorPort for CoordinatorEndpoint {
    fn receive_target(&mut self) -> transport::Result<Option<TargetMsg>> {
        newest(&self.target)
    }
    fn receive_states(&mut self, out: &mut Vec<HunterState>) -> transport::Result<()> {
        for (j, s) in self.states.iter().enumerate() {
            let before = out.len();
            drain(s, out)?;
            self.misaddressed += drop_misaddressed(out, before, |m| m.id as usize == j);
        }
        Ok(())
    }
    fn publish_assignment(&mut self, m: &Assignment) -> transport::Result<()> {
        send(
            &self.assign,
            Assignment {
                t_send_ns: monotonic_ns(),
                compute_ns: monotonic_ns().saturating_sub(self.tick_recv_ns),
                ..*m
            },
        )?;
        wake(&self.inbox)
    }
}

/// The launcher's view of a run: it watches the ticks go by (progress, timed faults).
pub struct TickMonitor {
    pub node: Node<ipc::Service>,
    tick: Subscriber<ipc::Service, TickMsg, ()>,
    listener: Listener<ipc::Service>,
}

impl std::fmt::Debug for TickMonitor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("TickMonitor")
    }
}

impl TickMonitor {
    pub fn open(run: &RunIpc) -> Result<Self, TransportError> {
        let node = run.node("launcher")?;
        let (tick_s, tick_e) = tick_services(run, &node)?;
        Ok(Self {
            tick: subscriber(&tick_s, names::TICK)?,
            listener: tick_e
                .listener_builder()
                .create()
                .map_err(|e| err("tick listener", e))?,
            node,
        })
    }

    /// Sleeps up to `timeout` for a tick; the newest one seen, if any.
    pub fn wait(&self, timeout: Duration) -> transport::Result<Option<TickMsg>> {
        next_tick(&self.tick, &self.listener, timeout)
    }
}

/// A diagnostic endpoint that can write on any topic of a run (it takes the spare writer slot):
/// for tests that play a rogue process, and for tools.
pub struct Probe {
    pub node: Node<ipc::Service>,
    run: RunIpc,
    tick: Subscriber<ipc::Service, TickMsg, ()>,
    listener: Listener<ipc::Service>,
    cmds: Vec<Publisher<ipc::Service, Command, ()>>,
    states: Vec<Publisher<ipc::Service, HunterState, ()>>,
    assign: Publisher<ipc::Service, Assignment, ()>,
    inbox: Notifier<ipc::Service>,
}

impl std::fmt::Debug for Probe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Probe({})", self.run.run_id)
    }
}

impl Probe {
    pub fn open(run: &RunIpc, name: &str) -> Result<Self, TransportError> {
        let n = run.hunters;
        let node = run.node(name)?;
        let (tick_s, tick_e) = tick_services(run, &node)?;
        let assign_s = assign_service(run, &node)?;
        let inbox_e = inbox_service(run, &node)?;
        let mut cmds = Vec::with_capacity(n);
        let mut states = Vec::with_capacity(n);
        for i in 0..n {
            let c = pubsub::<Command>(run, &node, &names::cmd(i), one_writer(1))?;
            cmds.push(publisher(&c, &names::cmd(i))?);
            let s = pubsub::<HunterState>(run, &node, &names::state(i), state_limits(run))?;
            states.push(publisher(&s, &names::state(i))?);
        }
        Ok(Self {
            tick: subscriber(&tick_s, names::TICK)?,
            listener: tick_e
                .listener_builder()
                .create()
                .map_err(|e| err("tick listener", e))?,
            assign: publisher(&assign_s, names::ASSIGN)?,
            inbox: inbox_e
                .notifier_builder()
                .create()
                .map_err(|e| err("inbox notifier", e))?,
            cmds,
            states,
            node,
            run: run.clone(),
        })
    }

    pub fn wait_tick(&self, timeout: Duration) -> transport::Result<Option<TickMsg>> {
        next_tick(&self.tick, &self.listener, timeout)
    }

    /// Publishes `m` on hunter `topic`'s command topic, whatever its id; returns the readers reached.
    pub fn command(&self, topic: usize, m: Command) -> transport::Result<usize> {
        let p = self
            .cmds
            .get(topic)
            .ok_or_else(|| err("probe topic", topic))?;
        let reached = p.send_copy(m).map_err(|e| err("send", e))?;
        let _ = self.inbox.notify();
        Ok(reached)
    }

    pub fn state(&self, topic: usize, m: HunterState) -> transport::Result<usize> {
        let p = self
            .states
            .get(topic)
            .ok_or_else(|| err("probe topic", topic))?;
        p.send_copy(m).map_err(|e| err("send", e))
    }

    pub fn assignment(&self, m: Assignment) -> transport::Result<usize> {
        self.assign.send_copy(m).map_err(|e| err("send", e))
    }
}

impl TickSource for HunterEndpoint {
    fn wait_tick(&mut self, timeout: Duration) -> transport::Result<Option<TickMsg>> {
        HunterEndpoint::wait_tick(self, timeout)
    }
    fn say_hello(&self) -> transport::Result<()> {
        HunterEndpoint::say_hello(self)
    }
}

impl TickSource for CoordinatorEndpoint {
    fn wait_tick(&mut self, timeout: Duration) -> transport::Result<Option<TickMsg>> {
        CoordinatorEndpoint::wait_tick(self, timeout)
    }
    fn say_hello(&self) -> transport::Result<()> {
        CoordinatorEndpoint::say_hello(self)
    }
}

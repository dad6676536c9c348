//! The run's topics over Zenoh on one host (`swarmhunt run --transport zenoh`): every process a
//! Zenoh session on the loopback, the same services under the run's own key prefix, and
//! liveliness tokens for the node states iceoryx2 would give.
//!
//! The launcher's session is a router listening on `127.0.0.1:<free port>`; every agent is a
//! Zenoh client that connects to it alone (no multicast scouting, no listening port), so
//! nothing leaves the machine and two runs never meet. (Peers of the router, with gossip's
//! autoconnect off, heard nothing from each other in zenoh 1.10.2; a client routes everything
//! through its router, which is the order lockstep needs anyway.) Every message goes through that one
//! router, in the order each sender wrote it: a hunter's state reaches the others before its
//! command reaches the world, so before the next tick — the causal order lockstep needs for the
//! same trajectory as iceoryx2 and in process.
//!
//! A message travels as one frame ([`super::frames`]); what arrives is read with
//! [`read_frames`] and checked to be of the channel subscribed to, or counted as rejected.

use std::collections::{BTreeSet, VecDeque};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};

use super::frames::{push_frame, read_frames};
use super::{Channel, NodeStates, RunIpc};
use crate::transport::{Op, Result, TransportError};

/// How many messages one reader keeps before it drops the oldest (iceoryx2's safe overflow).
const QUEUE: usize = 64;

/// How long a peer waits for the launcher's router at its start.
const CONNECT_TIMEOUT_MS: u64 = 10_000;

/// Where a run's keys live: `swarmhunt/local/<run id>/...`.
fn prefix(run: &RunIpc) -> String {
    format!("swarmhunt/local/{}", run.run_id)
}

/// A wake-up shared by every reader of one process: a counter that each arrival moves on.
#[derive(Debug, Default)]
struct Bell {
    rung: Mutex<u64>,
    cv: Condvar,
}

impl Bell {
    fn ring(&self) {
        let mut n = self.rung.lock().unwrap_or_else(|e| e.into_inner());
        *n += 1;
        self.cv.notify_all();
    }

    fn count(&self) -> u64 {
        *self.rung.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Sleeps until the count moves past `seen` or `deadline` comes; the count then.
    fn wait_past(&self, seen: u64, deadline: Instant) -> u64 {
        let mut n = self.rung.lock().unwrap_or_else(|e| e.into_inner());
        while *n == seen {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            n = self
                .cv
                .wait_timeout(n, left)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        *n
    }
}

/// One process's Zenoh session in a run: its liveliness token, and the tokens of the others.
#[derive(Clone)]
pub(crate) struct ZLink {
    session: zenoh::Session,
    prefix: String,
    /// This process's name in the run (`world`, `hunter-3`, `launcher`).
    me: String,
    bell: Arc<Bell>,
    alive: Arc<Mutex<BTreeSet<String>>>,
    /// Frames refused: malformed, or of another channel than their key's.
    rejected: Arc<AtomicU64>,
    _token: Arc<(LivelinessToken, Subscriber<()>)>,
}

impl std::fmt::Debug for ZLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZLink")
            .field("prefix", &self.prefix)
            .field("me", &self.me)
            .finish_non_exhaustive()
    }
}

/// Zenoh's setting `key` to `value` (JSON5).
fn set(c: &mut zenoh::Config, key: &str, value: &str) -> Result<()> {
    c.insert_json5(key, value)
        .map_err(|e| TransportError::setup("zenoh config", e.to_string()))
}

/// A session that talks only to what it is told: no multicast scouting, and no connection to
/// a peer learned by gossip.
fn config(mode: &str, listen: &[&str], connect: &[&str]) -> Result<zenoh::Config> {
    let mut c = zenoh::Config::default();
    let list = |l: &[&str]| {
        let quoted: Vec<String> = l.iter().map(|e| format!("\"{e}\"")).collect();
        format!("[{}]", quoted.join(","))
    };
    set(&mut c, "mode", &format!("\"{mode}\""))?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "scouting/gossip/autoconnect", "[]")?;
    set(&mut c, "listen/endpoints", &list(listen))?;
    set(&mut c, "connect/endpoints", &list(connect))?;
    if !connect.is_empty() {
        set(
            &mut c,
            "connect/timeout_ms",
            &CONNECT_TIMEOUT_MS.to_string(),
        )?;
        set(&mut c, "connect/exit_on_failure", "true")?;
    }
    Ok(c)
}

/// A free TCP port on the loopback, as the kernel hands one out.
fn free_port() -> Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0")
        .map_err(|e| TransportError::setup("a loopback port", e))?;
    l.local_addr()
        .map(|a| a.port())
        .map_err(|e| TransportError::setup("a loopback port", e))
}

impl ZLink {
    /// The launcher's end: a router on a free loopback port; the locator the agents connect to.
    pub(crate) fn router(run: &RunIpc) -> Result<(Self, String)> {
        let mut last = None;
        // The port is free when asked for, and could be taken before the router binds it.
        for _ in 0..5 {
            let locator = format!("tcp/127.0.0.1:{}", free_port()?);
            match Self::open(run, "router", config("router", &[&locator], &[])?) {
                Ok(link) => return Ok((link, locator)),
                Err(e) => last = Some(e),
            }
        }
        Err(last.unwrap_or_else(|| TransportError::setup("zenoh router", "no port")))
    }

    /// An agent's end: a client of the launcher's router at `locator` (a loopback TCP locator).
    pub(crate) fn peer(run: &RunIpc, me: &str, locator: &str) -> Result<Self> {
        if !locator.starts_with("tcp/127.0.0.1:") {
            return Err(TransportError::setup(
                "zenoh locator",
                format!("{locator}: the run's router is on tcp/127.0.0.1:<port>"),
            ));
        }
        Self::open(run, me, config("client", &[], &[locator])?)
    }

    fn open(run: &RunIpc, me: &str, cfg: zenoh::Config) -> Result<Self> {
        let session = zenoh::open(cfg)
            .wait()
            .map_err(|e| TransportError::setup("zenoh session", e.to_string()))?;
        let prefix = prefix(run);
        let bell = Arc::new(Bell::default());
        let alive = Arc::new(Mutex::new(BTreeSet::new()));
        let (seen, ring) = (Arc::clone(&alive), Arc::clone(&bell));
        let alive_prefix = format!("{prefix}/alive/");
        let watch = session
            .liveliness()
            .declare_subscriber(format!("{prefix}/alive/*"))
            .history(true)
            .callback(move |s: Sample| {
                let Some(agent) = s.key_expr().as_str().strip_prefix(&alive_prefix) else {
                    return;
                };
                let mut set = seen.lock().unwrap_or_else(|e| e.into_inner());
                match s.kind() {
                    SampleKind::Put => set.insert(agent.to_string()),
                    SampleKind::Delete => set.remove(agent),
                };
                drop(set);
                ring.ring();
            })
            .wait()
            .map_err(|e| TransportError::setup("zenoh liveliness", e.to_string()))?;
        let token = session
            .liveliness()
            .declare_token(format!("{prefix}/alive/{me}"))
            .wait()
            .map_err(|e| TransportError::setup("zenoh liveliness", e.to_string()))?;
        Ok(Self {
            session,
            prefix,
            me: me.to_string(),
            bell,
            alive,
            rejected: Arc::new(AtomicU64::new(0)),
            _token: Arc::new((token, watch)),
        })
    }

    /// The agents whose tokens are there: alive, as far as this process knows.
    pub(crate) fn nodes(&self) -> NodeStates {
        let alive = self.alive.lock().unwrap_or_else(|e| e.into_inner());
        NodeStates(alive.iter().map(|a| (a.clone(), true)).collect())
    }

    /// Frames refused so far.
    pub(crate) fn rejected(&self) -> u64 {
        self.rejected.load(Ordering::Relaxed)
    }

    fn key(&self, service: &str) -> String {
        format!("{}/{service}", self.prefix)
    }

    /// The key on which a writer hands `reader` its newest message again (a restarted agent).
    fn again_key(&self, service: &str, reader: &str) -> String {
        format!("{}/again/{reader}/{service}", self.prefix)
    }

    /// A writer of `ch` on `service`.
    pub(crate) fn tx<T: zerocopy::IntoBytes + zerocopy::Immutable>(
        &self,
        service: &str,
        ch: Channel,
    ) -> Result<ZTx<T>> {
        let publisher = self
            .session
            .declare_publisher(self.key(service))
            .congestion_control(CongestionControl::Block)
            .express(true)
            .wait()
            .map_err(|e| TransportError::on(Op::Open, service, e.to_string()))?;
        Ok(ZTx {
            link: self.clone(),
            service: service.to_string(),
            ch,
            publisher,
            last: Mutex::new(None),
            _t: std::marker::PhantomData,
        })
    }

    /// A reader of `ch` on `service`; `again`: also what a writer hands this process again.
    pub(crate) fn rx<T: zerocopy::FromBytes + Send + 'static>(
        &self,
        service: &str,
        ch: Channel,
        again: bool,
    ) -> Result<ZRx<T>> {
        let queue = Arc::new(Mutex::new(VecDeque::new()));
        let mut keys = vec![self.key(service)];
        if again {
            keys.push(self.again_key(service, &self.me));
        }
        let mut subs = Vec::new();
        for key in keys {
            let (q, bell, rejected) = (
                Arc::clone(&queue),
                Arc::clone(&self.bell),
                Arc::clone(&self.rejected),
            );
            let sub = self
                .session
                .declare_subscriber(key)
                .callback(move |s: Sample| {
                    let bytes = s.payload().to_bytes();
                    let taken = take_frames::<T>(&bytes, ch, &q);
                    if taken.rejected > 0 {
                        rejected.fetch_add(taken.rejected, Ordering::Relaxed);
                    }
                    if taken.kept > 0 {
                        bell.ring();
                    }
                })
                .wait()
                .map_err(|e| TransportError::on(Op::Open, service, e.to_string()))?;
            subs.push(sub);
        }
        Ok(ZRx {
            queue,
            bell: Arc::clone(&self.bell),
            _subs: subs,
        })
    }

    /// The process's wake-up, to sleep on as the world sleeps on its inbox.
    pub(crate) fn waiter(&self) -> ZWaiter {
        ZWaiter {
            seen: Mutex::new(self.bell.count()),
            bell: Arc::clone(&self.bell),
        }
    }
}

/// What became of one arrival's frames.
#[derive(Debug, Default, PartialEq, Eq)]
struct Taken {
    kept: u64,
    rejected: u64,
}

/// Reads the frames of one arrival into `queue`: a malformed arrival is refused whole, a frame
/// of another channel than `ch` alone; the oldest go when the queue is full.
fn take_frames<T: zerocopy::FromBytes>(
    bytes: &[u8],
    ch: Channel,
    queue: &Mutex<VecDeque<T>>,
) -> Taken {
    let mut taken = Taken::default();
    let Ok(frames) = read_frames(bytes) else {
        taken.rejected = 1;
        return taken;
    };
    let mut q = queue.lock().unwrap_or_else(|e| e.into_inner());
    for (got, body) in frames {
        match T::read_from_bytes(body) {
            Ok(m) if got == ch => {
                if q.len() == QUEUE {
                    q.pop_front();
                }
                q.push_back(m);
                taken.kept += 1;
            }
            _ => taken.rejected += 1,
        }
    }
    taken
}

/// The writing half of a topic over Zenoh; it keeps its newest frame to hand a late reader.
pub(crate) struct ZTx<T> {
    link: ZLink,
    service: String,
    ch: Channel,
    publisher: Publisher<'static>,
    last: Mutex<Option<Vec<u8>>>,
    _t: std::marker::PhantomData<fn(T)>,
}

impl<T> std::fmt::Debug for ZTx<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZTx")
            .field("service", &self.service)
            .finish_non_exhaustive()
    }
}

impl<T: zerocopy::IntoBytes + zerocopy::Immutable> ZTx<T> {
    pub(crate) fn send(&self, m: &T) -> Result<usize> {
        let mut frame = Vec::with_capacity(16 + size_of::<T>());
        push_frame(&mut frame, self.ch, m.as_bytes());
        self.publisher
            .put(frame.clone())
            .wait()
            .map_err(|e| TransportError::on(Op::Send, &self.service, e.to_string()))?;
        *self.last.lock().unwrap_or_else(|e| e.into_inner()) = Some(frame);
        Ok(1)
    }

    /// Hands `reader` the newest message again, as it was sent (its send stamp unchanged).
    pub(crate) fn again_to(&self, reader: &str) -> Result<()> {
        let last = self.last.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let Some(frame) = last else { return Ok(()) };
        self.link
            .session
            .put(self.link.again_key(&self.service, reader), frame)
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(|e| TransportError::on(Op::Send, &self.service, e.to_string()))
    }
}

/// The reading half of a topic over Zenoh: what has arrived, oldest first.
pub(crate) struct ZRx<T> {
    queue: Arc<Mutex<VecDeque<T>>>,
    bell: Arc<Bell>,
    _subs: Vec<Subscriber<()>>,
}

impl<T> std::fmt::Debug for ZRx<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZRx").finish_non_exhaustive()
    }
}

impl<T> ZRx<T> {
    pub(crate) fn receive(&self) -> Option<T> {
        self.queue
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop_front()
    }

    pub(crate) fn has_samples(&self) -> bool {
        !self
            .queue
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .is_empty()
    }

    /// Sleeps until something is there or `timeout` passes.
    pub(crate) fn sleep(&self, timeout: Duration) {
        let deadline = Instant::now() + timeout;
        loop {
            let seen = self.bell.count();
            if self.has_samples() || Instant::now() >= deadline {
                return;
            }
            self.bell.wait_past(seen, deadline);
        }
    }
}

/// What the world sleeps on: any arrival in its process since the last sleep.
#[derive(Debug)]
pub(crate) struct ZWaiter {
    bell: Arc<Bell>,
    seen: Mutex<u64>,
}

impl ZWaiter {
    /// Sleeps until something arrives (since the last call) or `deadline`; drains the wake-ups.
    pub(crate) fn sleep_until(&self, deadline: Instant) {
        let mut seen = self.seen.lock().unwrap_or_else(|e| e.into_inner());
        *seen = self.bell.wait_past(*seen, deadline);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reader_keeps_its_channels_frames_and_counts_the_rest() {
        use crate::messages::TickMsg;
        use zerocopy::IntoBytes;
        let q = Mutex::new(VecDeque::<TickMsg>::new());
        let t = TickMsg {
            tick: 3,
            ..TickMsg::default()
        };
        let mut good = Vec::new();
        push_frame(&mut good, Channel::Tick, t.as_bytes());
        push_frame(
            &mut good,
            Channel::Target,
            &vec![0; Channel::Target.message_len()],
        );
        let taken = take_frames(&good, Channel::Tick, &q);
        assert_eq!(
            taken,
            Taken {
                kept: 1,
                rejected: 1
            }
        );
        // Cut off, or garbage: refused whole, nothing kept, no panic.
        for bad in [&good[..good.len() - 1], &[7u8; 3][..], &[][..]] {
            let taken = take_frames(bad, Channel::Tick, &q);
            assert_eq!(taken.kept, 0);
        }
        assert_eq!(take_frames(&[9u8; 40], Channel::Tick, &q).rejected, 1);
        let got: Vec<u64> = q.lock().unwrap().iter().map(|m| m.tick).collect();
        assert_eq!(got, [3]);
        for _ in 0..QUEUE + 5 {
            take_frames(&good, Channel::Tick, &q);
        }
        assert_eq!(q.lock().unwrap().len(), QUEUE, "the oldest go");
    }

    #[test]
    fn each_run_has_keys_of_its_own() {
        let a = prefix(&RunIpc::new(&"r1".parse().expect("id"), 2));
        let b = prefix(&RunIpc::new(&"r12".parse().expect("id"), 2));
        assert_eq!(a, "swarmhunt/local/r1");
        let (ka, kb) = (format!("{a}/world/tick"), format!("{b}/world/tick"));
        let ka = zenoh::key_expr::KeyExpr::new(ka).expect("key");
        let all_a = zenoh::key_expr::KeyExpr::new(format!("{a}/alive/*")).expect("key");
        assert!(!all_a.intersects(&zenoh::key_expr::KeyExpr::new(kb).expect("key")));
        assert!(!all_a.intersects(&ka));
    }
}

#[cfg(test)]
mod live {
    use super::*;
    use crate::messages::Hello;

    /// Two clients of one router: what one writes the other reads, and each sees the other's
    /// token go when it leaves.
    #[test]
    fn peers_of_one_router_hear_each_other_and_their_tokens() {
        let run = RunIpc::new(&format!("z{}", std::process::id()).parse().expect("id"), 1);
        let (_router, locator) = ZLink::router(&run).expect("router");
        let a = ZLink::peer(&run, "world", &locator).expect("a");
        let rx = a
            .rx::<Hello>("run/hello", Channel::Hello, false)
            .expect("rx");
        let b = ZLink::peer(&run, "hunter-0", &locator).expect("b");
        let tx = b.tx::<Hello>("run/hello", Channel::Hello).expect("tx");
        let mut got = None;
        for _ in 0..200 {
            tx.send(&Hello::default()).expect("send");
            rx.sleep(Duration::from_millis(10));
            got = rx.receive();
            if got.is_some() {
                break;
            }
        }
        assert!(got.is_some(), "no hello came through the router");
        assert!(a.nodes().is_alive("hunter-0"));
        drop((tx, b));
        let deadline = Instant::now() + Duration::from_secs(5);
        while a.nodes().is_alive("hunter-0") && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
        }
        assert!(
            !a.nodes().is_alive("hunter-0"),
            "the token outlived its session"
        );
    }
}

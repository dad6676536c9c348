//! `swarmhunt bench ipc`: the raw transport between two processes, measured in one run —
//! iceoryx2 pub-sub with busy polling, iceoryx2 pub-sub woken by events, and a Unix datagram
//! socket as the non-zero-copy reference — then the swarm's own tick overhead beside it.
//!
//! The peer is `swarmhunt agent pong`, this binary in another process. Each message carries its
//! send time (CLOCK_MONOTONIC) in bytes 0..8; the peer writes its receive time into bytes 8..16
//! and echoes it, so one-way and round-trip times come from one exchange. Busy polling exists
//! here only: the swarm itself always sleeps on events.

use std::os::unix::net::UnixDatagram;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use serde::Serialize;
use swarmhunt_shared::clock::monotonic_ns;
use swarmhunt_shared::ipc::RunIpc;
use swarmhunt_shared::latency::{LatencyHist, Percentiles};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Wire {
    /// iceoryx2 pub-sub, both sides spin on receive.
    BusyPoll,
    /// iceoryx2 pub-sub, both sides sleep on an iceoryx2 event.
    Event,
    /// A Unix datagram socket (the kernel copies the bytes).
    Uds,
}

/// The peer's arguments (`swarmhunt agent pong`).
#[derive(Debug, Clone, Args)]
pub struct PongArgs {
    #[arg(long)]
    pub run_id: swarmhunt_shared::RunId,
    #[arg(long, value_enum)]
    pub wire: Wire,
    #[arg(long)]
    pub size: usize,
    /// Exchanges to answer (warm-up included).
    #[arg(long)]
    pub count: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct IpcRow {
    pub wire: Wire,
    pub payload_bytes: usize,
    pub samples: usize,
    pub one_way_us: Percentiles,
    pub round_trip_us: Percentiles,
}

const WARMUP: usize = 500;

struct Ports {
    _node: Node<ipc::Service>,
    tx: Publisher<ipc::Service, [u8], ()>,
    rx: Subscriber<ipc::Service, [u8], ()>,
    wake_tx: Notifier<ipc::Service>,
    wake_rx: Listener<ipc::Service>,
}

/// Opens the two directions; `ping` is the side that starts the exchange.
fn ports(run: &RunIpc, ping: bool, size: usize) -> anyhow::Result<Ports> {
    let node = run.node(if ping { "bench-ping" } else { "bench-pong" })?;
    let open = |name: &str| -> anyhow::Result<_> {
        let sn = ServiceName::new(name).map_err(|e| anyhow::anyhow!("{e:?}"))?;
        node.service_builder(&sn)
            .publish_subscribe::<[u8]>()
            .subscriber_max_buffer_size(2)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| anyhow::anyhow!("{name}: {e:?}"))
    };
    let event = |name: &str| -> anyhow::Result<_> {
        let sn = ServiceName::new(name).map_err(|e| anyhow::anyhow!("{e:?}"))?;
        node.service_builder(&sn)
            .event()
            .open_or_create()
            .map_err(|e| anyhow::anyhow!("{name}: {e:?}"))
    };
    let (out, inn) = if ping {
        ("bench/ping", "bench/pong")
    } else {
        ("bench/pong", "bench/ping")
    };
    let (so, si) = (open(out)?, open(inn)?);
    let (eo, ei) = (event(out)?, event(inn)?);
    Ok(Ports {
        tx: so
            .publisher_builder()
            .initial_max_slice_len(size)
            .create()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?,
        rx: si
            .subscriber_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?,
        wake_tx: eo
            .notifier_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?,
        wake_rx: ei
            .listener_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?,
        _node: node,
    })
}

fn send(p: &Ports, size: usize, stamp: impl FnOnce(&mut [u8])) -> anyhow::Result<()> {
    let mut s =
        p.tx.loan_slice(size)
            .map_err(|e| anyhow::anyhow!("loan: {e:?}"))?;
    stamp(s.payload_mut());
    s.send().map_err(|e| anyhow::anyhow!("send: {e:?}"))?;
    Ok(())
}

/// Waits for one message: spinning, or sleeping on the event. Returns (its bytes 0..16, now).
fn receive(p: &Ports, busy: bool, limit: Duration) -> anyhow::Result<([u8; 16], u64)> {
    let start = Instant::now();
    loop {
        if let Some(s) =
            p.rx.receive()
                .map_err(|e| anyhow::anyhow!("receive: {e:?}"))?
        {
            let now = monotonic_ns();
            let mut head = [0u8; 16];
            let b = s.payload();
            head.copy_from_slice(&b[..16.min(b.len())]);
            return Ok((head, now));
        }
        if start.elapsed() > limit {
            bail!("no answer within {limit:?}");
        }
        if busy {
            std::hint::spin_loop();
        } else {
            p.wake_rx
                .timed_wait(|_| {}, Duration::from_millis(50))
                .map_err(|e| anyhow::anyhow!("wait: {e:?}"))?;
        }
    }
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut w = [0u8; 8];
    w.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(w)
}

/// The peer: answers `count` exchanges and exits.
pub fn pong_main(a: PongArgs) -> i32 {
    match pong(&a) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("pong: {e:#}");
            1
        }
    }
}

fn pong(a: &PongArgs) -> anyhow::Result<()> {
    swarmhunt_shared::process::die_with_parent();
    let run = RunIpc::new(&a.run_id, 1);
    if a.wire == Wire::Uds {
        let dir = run.root();
        let sock = UnixDatagram::bind(dir.join("pong.sock")).context("bind pong.sock")?;
        let mut buf = vec![0u8; a.size.max(16)];
        for _ in 0..a.count {
            let (n, from) = sock.recv_from(&mut buf).context("recv")?;
            let now = monotonic_ns();
            buf[8..16].copy_from_slice(&now.to_le_bytes());
            let to = from.as_pathname().context("peer address")?.to_path_buf();
            sock.send_to(&buf[..n], to).context("send")?;
        }
        return Ok(());
    }
    let busy = a.wire == Wire::BusyPoll;
    let p = ports(&run, false, a.size)?;
    for _ in 0..a.count {
        let (head, now) = receive(&p, busy, Duration::from_secs(10))?;
        send(&p, a.size, |b| {
            b[..8].copy_from_slice(&head[..8]);
            b[8..16].copy_from_slice(&now.to_le_bytes());
        })?;
        if !busy {
            p.wake_tx
                .notify()
                .map_err(|e| anyhow::anyhow!("notify: {e:?}"))?;
        }
    }
    // Let the last answer be read before the ports go.
    std::thread::sleep(Duration::from_millis(50));
    Ok(())
}

fn spawn_pong(run: &RunIpc, wire: Wire, size: usize, count: usize) -> anyhow::Result<Child> {
    let me = std::env::current_exe().context("own executable")?;
    let wire_name = match wire {
        Wire::BusyPoll => "busy-poll",
        Wire::Event => "event",
        Wire::Uds => "uds",
    };
    Command::new(me)
        .args([
            "agent",
            "pong",
            "--run-id",
            run.run_id.as_str(),
            "--wire",
            wire_name,
        ])
        .args(["--size", &size.to_string(), "--count", &count.to_string()])
        .stdin(Stdio::null())
        .spawn()
        .context("start the pong peer")
}

/// One wire at one payload size: `samples` exchanges after a warm-up.
fn measure(wire: Wire, size: usize, samples: usize) -> anyhow::Result<IpcRow> {
    let run = RunIpc::new(&crate::swarm::new_run_id().with_suffix("b")?, 1);
    let _ = run.remove_all();
    run.create_root()?;
    let count = samples + WARMUP;
    let mut child = spawn_pong(&run, wire, size, count)?;
    let result = exchange(&run, wire, size, samples);
    let _ = child.wait();
    let _ = run.remove_all();
    result
}

fn exchange(run: &RunIpc, wire: Wire, size: usize, samples: usize) -> anyhow::Result<IpcRow> {
    let mut one_way = LatencyHist::new();
    let mut rtt = LatencyHist::new();
    let count = samples + WARMUP;
    if wire == Wire::Uds {
        let me = run.root().join("ping.sock");
        let peer = run.root().join("pong.sock");
        let sock = UnixDatagram::bind(&me).context("bind ping.sock")?;
        let start = Instant::now();
        while !peer.exists() {
            if start.elapsed() > Duration::from_secs(10) {
                bail!("the peer never bound its socket");
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        let mut buf = vec![0u8; size.max(16)];
        for k in 0..count {
            let t0 = monotonic_ns();
            buf[..8].copy_from_slice(&t0.to_le_bytes());
            sock.send_to(&buf, &peer).context("send")?;
            let n = sock.recv(&mut buf).context("recv")?;
            let t1 = monotonic_ns();
            if k >= WARMUP && n >= 16 {
                one_way.record_ns(u64_at(&buf, 8).saturating_sub(t0));
                rtt.record_ns(t1 - t0);
            }
        }
    } else {
        let busy = wire == Wire::BusyPoll;
        let p = ports(run, true, size)?;
        // The peer may not be up yet: ping until the first answer.
        let start = Instant::now();
        loop {
            send(&p, size, |b| {
                b[..8].copy_from_slice(&monotonic_ns().to_le_bytes())
            })?;
            let _ = p.wake_tx.notify();
            if receive(&p, busy, Duration::from_millis(100)).is_ok() {
                break;
            }
            if start.elapsed() > Duration::from_secs(10) {
                bail!("the peer never answered");
            }
        }
        for k in 1..count {
            let t0 = monotonic_ns();
            send(&p, size, |b| b[..8].copy_from_slice(&t0.to_le_bytes()))?;
            if !busy {
                p.wake_tx
                    .notify()
                    .map_err(|e| anyhow::anyhow!("notify: {e:?}"))?;
            }
            let (head, t1) = receive(&p, busy, Duration::from_secs(10))?;
            if k >= WARMUP {
                one_way.record_ns(u64_at(&head, 8).saturating_sub(t0));
                rtt.record_ns(t1 - t0);
            }
        }
    }
    Ok(IpcRow {
        wire,
        payload_bytes: size,
        samples: one_way.count() as usize,
        one_way_us: one_way.percentiles_us(),
        round_trip_us: rtt.percentiles_us(),
    })
}

/// Every wire at every size, one after the other, in this run.
pub fn raw(sizes: &[usize], samples: usize) -> anyhow::Result<Vec<IpcRow>> {
    let mut rows = Vec::new();
    for wire in [Wire::BusyPoll, Wire::Event, Wire::Uds] {
        for &size in sizes {
            rows.push(measure(wire, size.max(16), samples)?);
        }
    }
    Ok(rows)
}

pub fn table(rows: &[IpcRow]) -> String {
    let mut s = String::from(
        "wire        bytes   one-way p50 µs  p99 µs   max µs   round trip p50 µs  p99 µs\n",
    );
    for r in rows {
        let w = match r.wire {
            Wire::BusyPoll => "busy-poll",
            Wire::Event => "event",
            Wire::Uds => "uds",
        };
        s.push_str(&format!(
            "{w:<10} {:>6} {:>15.2} {:>7.2} {:>8.1} {:>19.2} {:>7.2}\n",
            r.payload_bytes,
            r.one_way_us.p50,
            r.one_way_us.p99,
            r.one_way_us.max,
            r.round_trip_us.p50,
            r.round_trip_us.p99
        ));
    }
    s
}

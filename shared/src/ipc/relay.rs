//! The bridge's end of a run, for a transport between hosts (which lives in the launcher): it
//! reads, as bytes, the topics whose writers are on this host and readers elsewhere, and writes
//! the ones that arrive, waking their readers as the real writer would. It also stands in for
//! agents on other hosts with a node of their name, so that the node-state checks every process
//! makes (is the world there? is hunter 3?) see a remote agent alive exactly while its host says so.
//!
//! Messages travel as their in-memory bytes (`#[repr(C)]`, no padding: zerocopy checks it at
//! compile time), so both ends must have the same architecture, endianness and layout:
//! [`wire_fingerprint`] is what they compare before a run.

use std::collections::BTreeMap;

use iceoryx2::prelude::*;

use super::RunIpc;
use super::port::{Payload, Rx, Tx};
use super::services::Services;
use crate::messages::{Assignment, Command, Hello, HunterState, InboxEvent, Observation};
use crate::messages::{TargetMsg, TickMsg};
use crate::transport::TransportError;

/// One pub-sub service of a run, as the bridge names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Channel {
    Tick,
    Target,
    Obs(u16),
    State(u16),
    Cmd(u16),
    Assign,
    Hello,
}

impl Channel {
    /// The wire tag and index of this channel.
    pub fn code(self) -> (u8, u16) {
        match self {
            Channel::Tick => (0, 0),
            Channel::Target => (1, 0),
            Channel::Obs(i) => (2, i),
            Channel::State(i) => (3, i),
            Channel::Cmd(i) => (4, i),
            Channel::Assign => (5, 0),
            Channel::Hello => (6, 0),
        }
    }

    /// The channel of a wire tag and index; `None` for a tag no channel has.
    pub fn from_code(tag: u8, index: u16) -> Option<Self> {
        Some(match tag {
            0 => Channel::Tick,
            1 => Channel::Target,
            2 => Channel::Obs(index),
            3 => Channel::State(index),
            4 => Channel::Cmd(index),
            5 => Channel::Assign,
            6 => Channel::Hello,
            _ => return None,
        })
    }

    /// The size of one message on this channel (bytes).
    pub fn message_len(self) -> usize {
        match self {
            Channel::Tick => size_of::<TickMsg>(),
            Channel::Target => size_of::<TargetMsg>(),
            Channel::Obs(_) => size_of::<Observation>(),
            Channel::State(_) => size_of::<HunterState>(),
            Channel::Cmd(_) => size_of::<Command>(),
            Channel::Assign => size_of::<Assignment>(),
            Channel::Hello => size_of::<Hello>(),
        }
    }
}

/// The send stamp (`t_send_ns`, the writer's CLOCK_MONOTONIC) of a message in its bytes; `None`
/// for a hello (it has none) or bytes of the wrong length.
pub fn sent_ns(ch: Channel, bytes: &[u8]) -> Option<u64> {
    use zerocopy::FromBytes;
    let t = match ch {
        Channel::Tick => TickMsg::read_from_bytes(bytes).ok()?.t_send_ns,
        Channel::Target => TargetMsg::read_from_bytes(bytes).ok()?.t_send_ns,
        Channel::Obs(_) => Observation::read_from_bytes(bytes).ok()?.t_send_ns,
        Channel::State(_) => HunterState::read_from_bytes(bytes).ok()?.t_send_ns,
        Channel::Cmd(_) => Command::read_from_bytes(bytes).ok()?.t_send_ns,
        Channel::Assign => Assignment::read_from_bytes(bytes).ok()?.t_send_ns,
        Channel::Hello => return None,
    };
    Some(t)
}

/// What two hosts must share to exchange messages as bytes: architecture, byte order, pointer
/// width and every message's size. Equal strings ⇒ the same layout for the same build.
pub fn wire_fingerprint() -> String {
    let endian = if cfg!(target_endian = "little") {
        "le"
    } else {
        "be"
    };
    format!(
        "{}-{}-{}bit tick{} obs{} target{} state{} cmd{} assign{} hello{}",
        std::env::consts::ARCH,
        endian,
        usize::BITS,
        size_of::<TickMsg>(),
        size_of::<Observation>(),
        size_of::<TargetMsg>(),
        size_of::<HunterState>(),
        size_of::<Command>(),
        size_of::<Assignment>(),
        size_of::<Hello>(),
    )
}

/// A message that arrived and cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum RelayError {
    #[error("{0:?}: {1} bytes, a message has {2}")]
    Length(Channel, usize, usize),
    #[error("{0:?}: this end does not write it")]
    NotWritten(Channel),
    #[error(transparent)]
    Transport(#[from] TransportError),
}

/// The bytes of the messages waiting on one read channel.
trait ReadBytes {
    fn drain_bytes(&self, out: &mut Vec<Vec<u8>>) -> Result<(), TransportError>;
}

impl<T: Payload> ReadBytes for Rx<T> {
    fn drain_bytes(&self, out: &mut Vec<Vec<u8>>) -> Result<(), TransportError> {
        let mut msgs = Vec::new();
        self.drain(&mut msgs)?;
        out.extend(msgs.iter().map(|m| m.as_bytes().to_vec()));
        Ok(())
    }
}

/// Writes one message from its bytes, as they are (the send stamp is the sender's), and wakes.
trait WriteBytes {
    fn write_bytes(&self, ch: Channel, bytes: &[u8]) -> Result<(), RelayError>;
}

impl<T: Payload> WriteBytes for Tx<T> {
    fn write_bytes(&self, ch: Channel, bytes: &[u8]) -> Result<(), RelayError> {
        let m = T::read_from_bytes(bytes)
            .map_err(|_| RelayError::Length(ch, bytes.len(), size_of::<T>()))?;
        self.send_as_is(m)?;
        Ok(self.wake()?)
    }
}

/// The bridge's end of a run on one host.
pub struct Relay {
    run: RunIpc,
    reads: Vec<(Channel, Box<dyn ReadBytes>)>,
    writes: BTreeMap<Channel, Box<dyn WriteBytes>>,
    /// Nodes named after agents on other hosts, alive while those agents are.
    stand_ins: BTreeMap<String, Node<ipc::Service>>,
    _node: Node<ipc::Service>,
}

impl std::fmt::Debug for Relay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Relay")
            .field("run", &self.run.run_id)
            .field("reads", &self.reads.iter().map(|r| r.0).collect::<Vec<_>>())
            .field("writes", &self.writes.keys().collect::<Vec<_>>())
            .field("stand_ins", &self.stand_ins.keys().collect::<Vec<_>>())
            .finish()
    }
}

impl Relay {
    /// Joins `run` as the node `bridge`, reading `reads` and writing `writes`.
    pub fn open(run: &RunIpc, reads: &[Channel], writes: &[Channel]) -> Result<Self, RelayError> {
        let node = run.node("bridge")?;
        let open = Services::new(run, &node);
        let mut r: Vec<(Channel, Box<dyn ReadBytes>)> = Vec::new();
        for &ch in reads {
            r.push((ch, reader(&open, ch)?));
        }
        let inbox = open.inbox()?.notifier()?;
        let mut w: BTreeMap<Channel, Box<dyn WriteBytes>> = BTreeMap::new();
        for &ch in writes {
            let tx: Box<dyn WriteBytes> = match ch {
                Channel::Tick => Box::new(open.tick()?.tx()?),
                Channel::Target => Box::new(open.target()?.tx()?),
                Channel::Obs(i) => Box::new(open.obs(i.into())?.tx()?),
                Channel::State(i) => Box::new(open.state(i.into())?.tx()?),
                Channel::Cmd(i) => Box::new(
                    open.cmd(i.into())?
                        .tx_waking(inbox.wake(InboxEvent::Command))?,
                ),
                Channel::Assign => Box::new(
                    open.assign()?
                        .tx_waking(inbox.wake(InboxEvent::Assignment))?,
                ),
                Channel::Hello => Box::new(open.hello()?.tx_waking(inbox.wake(InboxEvent::Hello))?),
            };
            w.insert(ch, tx);
        }
        Ok(Self {
            run: run.clone(),
            reads: r,
            writes: w,
            stand_ins: BTreeMap::new(),
            _node: node,
        })
    }

    /// Appends the bytes of every message waiting on the read channels `which` picks, channel
    /// by channel in the order they were opened.
    pub fn drain(
        &self,
        which: impl Fn(Channel) -> bool,
        out: &mut Vec<(Channel, Vec<u8>)>,
    ) -> Result<(), RelayError> {
        let mut msgs = Vec::new();
        for (ch, rx) in self.reads.iter().filter(|(ch, _)| which(*ch)) {
            msgs.clear();
            rx.drain_bytes(&mut msgs)?;
            out.extend(msgs.drain(..).map(|m| (*ch, m)));
        }
        Ok(())
    }

    /// Writes one message that arrived from another host.
    pub fn write(&self, ch: Channel, bytes: &[u8]) -> Result<(), RelayError> {
        self.writes
            .get(&ch)
            .ok_or(RelayError::NotWritten(ch))?
            .write_bytes(ch, bytes)
    }

    /// Stands in for `agent` (on another host): a node of its name, until [`Relay::stand_down`].
    pub fn stand_in(&mut self, agent: &str) -> Result<(), RelayError> {
        if !self.stand_ins.contains_key(agent) {
            let node = self.run.node(agent)?;
            self.stand_ins.insert(agent.to_string(), node);
        }
        Ok(())
    }

    /// `agent` is gone from its host: its stand-in node goes, so node-state checks see it dead.
    pub fn stand_down(&mut self, agent: &str) {
        self.stand_ins.remove(agent);
    }
}

fn reader(open: &Services<'_>, ch: Channel) -> Result<Box<dyn ReadBytes>, TransportError> {
    Ok(match ch {
        Channel::Tick => Box::new(open.tick()?.rx()?),
        Channel::Target => Box::new(open.target()?.rx()?),
        Channel::Obs(i) => Box::new(open.obs(i.into())?.rx()?),
        Channel::State(i) => Box::new(open.state(i.into())?.rx()?),
        Channel::Cmd(i) => Box::new(open.cmd(i.into())?.rx()?),
        Channel::Assign => Box::new(open.assign()?.rx()?),
        Channel::Hello => Box::new(open.hello()?.rx()?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channel_codes_round_trip() {
        for ch in [
            Channel::Tick,
            Channel::Target,
            Channel::Obs(3),
            Channel::State(31),
            Channel::Cmd(0),
            Channel::Assign,
            Channel::Hello,
        ] {
            let (tag, i) = ch.code();
            assert_eq!(Channel::from_code(tag, i), Some(ch));
        }
        assert_eq!(Channel::from_code(7, 0), None);
    }

    #[test]
    fn the_send_stamp_is_read_from_the_bytes() {
        use zerocopy::IntoBytes;
        let c = Command {
            t_send_ns: 123_456,
            ..Command::default()
        };
        assert_eq!(sent_ns(Channel::Cmd(0), c.as_bytes()), Some(123_456));
        let t = TickMsg {
            t_send_ns: 7,
            ..TickMsg::default()
        };
        assert_eq!(sent_ns(Channel::Tick, t.as_bytes()), Some(7));
        assert_eq!(sent_ns(Channel::Tick, &[0; 3]), None);
        assert_eq!(sent_ns(Channel::Hello, Hello::default().as_bytes()), None);
    }

    #[test]
    fn the_fingerprint_names_the_layout() {
        let f = wire_fingerprint();
        assert!(f.contains(std::env::consts::ARCH), "{f}");
        assert!(
            f.contains(&format!("obs{}", size_of::<Observation>())),
            "{f}"
        );
    }
}

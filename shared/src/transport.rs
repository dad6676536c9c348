//! How messages move. Each role sees only its own ports, through one trait per role; the
//! in-process bus implements all three, the iceoryx2 endpoints one each.
//!
//! Ports carry messages, and the iceoryx2 ports stamp the latency fields (send and receive
//! times, the deliveries a hunter saw); the nodes that use them validate what they receive, so
//! the same checks run over every transport.

use crate::messages::{Assignment, Command, HunterState, Observation, TargetMsg, TickMsg};

/// What went wrong, and where: the run's setup, an operation on one named service (the hop),
/// or a per-hunter topic that does not exist. The iceoryx2 error, if any, is the source.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The run's namespace: its config, a node, the node listing.
    #[error("transport: setting up the {what}")]
    Setup { what: &'static str, source: Cause },
    #[error("transport: {op} {service}")]
    Service {
        op: Op,
        service: String,
        source: Cause,
    },
    /// An id beyond the run's hunters.
    #[error("transport: {service} has no topic for hunter {index}")]
    NoTopic { service: &'static str, index: usize },
}

/// The error underneath a [`TransportError`].
pub type Cause = Box<dyn std::error::Error + Send + Sync>;

/// What a port was doing on its service when it failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    Open,
    Connect,
    Send,
    Receive,
    Wait,
}

impl std::fmt::Display for Op {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Op::Open => "opening",
            Op::Connect => "connecting",
            Op::Send => "sending on",
            Op::Receive => "receiving on",
            Op::Wait => "waiting on",
        })
    }
}

impl TransportError {
    pub(crate) fn setup(what: &'static str, e: impl Into<Cause>) -> Self {
        Self::Setup {
            what,
            source: e.into(),
        }
    }

    /// `op` failed on `service`.
    pub(crate) fn on(op: Op, service: &str, e: impl Into<Cause>) -> Self {
        Self::Service {
            op,
            service: service.into(),
            source: e.into(),
        }
    }
}

pub type Result<T> = std::result::Result<T, TransportError>;

/// The world's ports.
pub trait WorldPort {
    fn publish_tick(&mut self, m: &TickMsg) -> Result<()>;
    fn publish_observation(&mut self, m: &Observation) -> Result<()>;
    fn publish_target(&mut self, m: &TargetMsg) -> Result<()>;
    /// Appends every command received since the last call.
    fn receive_commands(&mut self, out: &mut Vec<Command>) -> Result<()>;
    /// Appends every assignment received since the last call.
    fn receive_assignments(&mut self, out: &mut Vec<Assignment>) -> Result<()>;
}

/// Hunter i's ports.
pub trait HunterPort {
    /// The observation published for this hunter, if one is waiting.
    fn receive_observation(&mut self) -> Result<Option<Observation>>;
    /// [`HunterPort::receive_observation`] into `out` (left as it was when none is waiting),
    /// for a caller that keeps one buffer: an observation is kilobytes, and a port that holds
    /// it can copy it once instead of passing it up through return values.
    fn receive_observation_into(&mut self, out: &mut Observation) -> Result<bool> {
        match self.receive_observation()? {
            Some(o) => {
                *out = o;
                Ok(true)
            }
            None => Ok(false),
        }
    }
    /// Appends every neighbour state received since the last call (own ones excluded).
    fn receive_states(&mut self, out: &mut Vec<HunterState>) -> Result<()>;
    fn receive_assignments(&mut self, out: &mut Vec<Assignment>) -> Result<()>;
    fn publish_state(&mut self, m: &HunterState) -> Result<()>;
    fn publish_command(&mut self, m: &Command) -> Result<()>;
}

/// The coordinator's ports.
pub trait CoordinatorPort {
    fn receive_target(&mut self) -> Result<Option<TargetMsg>>;
    fn receive_states(&mut self, out: &mut Vec<HunterState>) -> Result<()>;
    fn publish_assignment(&mut self, m: &Assignment) -> Result<()>;
}

/// All services of a run inside one process: the fast path and the determinism reference.
///
/// Broadcast topics keep one queue per subscriber, so each reader sees every message once,
/// exactly as an iceoryx2 subscriber would.
#[derive(Debug)]
pub struct InProcBus {
    hunters: usize,
    observations: Vec<Option<Observation>>,
    target: Option<TargetMsg>,
    /// states_for[r]: states waiting for reader r (hunters 0..n, the coordinator at n).
    states_for: Vec<Vec<HunterState>>,
    /// assignments_for[r]: hunters 0..n, the world at n.
    assignments_for: Vec<Vec<Assignment>>,
    commands: Vec<Command>,
    last_tick: Option<TickMsg>,
}

impl InProcBus {
    pub fn new(hunters: usize) -> Self {
        Self {
            hunters,
            observations: vec![None; hunters],
            target: None,
            states_for: vec![Vec::new(); hunters + 1],
            assignments_for: vec![Vec::new(); hunters + 1],
            commands: Vec::new(),
            last_tick: None,
        }
    }

    pub fn last_tick(&self) -> Option<TickMsg> {
        self.last_tick
    }

    pub fn world(&mut self) -> InProcWorld<'_> {
        InProcWorld(self)
    }

    pub fn hunter(&mut self, id: usize) -> InProcHunter<'_> {
        InProcHunter { bus: self, id }
    }

    pub fn coordinator(&mut self) -> InProcCoordinator<'_> {
        InProcCoordinator(self)
    }
}

#[derive(Debug)]
pub struct InProcWorld<'a>(&'a mut InProcBus);

impl WorldPort for InProcWorld<'_> {
    fn publish_tick(&mut self, m: &TickMsg) -> Result<()> {
        self.0.last_tick = Some(*m);
        Ok(())
    }
    fn publish_observation(&mut self, m: &Observation) -> Result<()> {
        let slot =
            self.0
                .observations
                .get_mut(m.hunter_id as usize)
                .ok_or(TransportError::NoTopic {
                    service: "world/obs",
                    index: m.hunter_id as usize,
                })?;
        *slot = Some(*m);
        Ok(())
    }
    fn publish_target(&mut self, m: &TargetMsg) -> Result<()> {
        self.0.target = Some(*m);
        Ok(())
    }
    fn receive_commands(&mut self, out: &mut Vec<Command>) -> Result<()> {
        out.append(&mut self.0.commands);
        Ok(())
    }
    fn receive_assignments(&mut self, out: &mut Vec<Assignment>) -> Result<()> {
        let n = self.0.hunters;
        out.append(&mut self.0.assignments_for[n]);
        Ok(())
    }
}

#[derive(Debug)]
pub struct InProcHunter<'a> {
    bus: &'a mut InProcBus,
    id: usize,
}

impl HunterPort for InProcHunter<'_> {
    fn receive_observation(&mut self) -> Result<Option<Observation>> {
        Ok(self
            .bus
            .observations
            .get_mut(self.id)
            .and_then(Option::take))
    }
    fn receive_observation_into(&mut self, out: &mut Observation) -> Result<bool> {
        let Some(slot) = self.bus.observations.get_mut(self.id) else {
            return Ok(false);
        };
        match slot.as_ref() {
            Some(o) => {
                *out = *o;
                *slot = None;
                Ok(true)
            }
            None => Ok(false),
        }
    }
    fn receive_states(&mut self, out: &mut Vec<HunterState>) -> Result<()> {
        out.append(&mut self.bus.states_for[self.id]);
        Ok(())
    }
    fn receive_assignments(&mut self, out: &mut Vec<Assignment>) -> Result<()> {
        out.append(&mut self.bus.assignments_for[self.id]);
        Ok(())
    }
    fn publish_state(&mut self, m: &HunterState) -> Result<()> {
        for (reader, queue) in self.bus.states_for.iter_mut().enumerate() {
            if reader != self.id {
                queue.push(*m);
            }
        }
        Ok(())
    }
    fn publish_command(&mut self, m: &Command) -> Result<()> {
        self.bus.commands.push(*m);
        Ok(())
    }
}

#[derive(Debug)]
pub struct InProcCoordinator<'a>(&'a mut InProcBus);

impl CoordinatorPort for InProcCoordinator<'_> {
    fn receive_target(&mut self) -> Result<Option<TargetMsg>> {
        Ok(self.0.target.take())
    }
    fn receive_states(&mut self, out: &mut Vec<HunterState>) -> Result<()> {
        let n = self.0.hunters;
        out.append(&mut self.0.states_for[n]);
        Ok(())
    }
    fn publish_assignment(&mut self, m: &Assignment) -> Result<()> {
        for queue in &mut self.0.assignments_for {
            queue.push(*m);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn observation(hunter: u32, tick: u64) -> Observation {
        Observation {
            hunter_id: hunter,
            tick,
            ..Observation::default()
        }
    }

    /// A port that only has `receive_observation`: the trait's own `receive_observation_into`.
    struct Plain(Option<Observation>);

    impl HunterPort for Plain {
        fn receive_observation(&mut self) -> Result<Option<Observation>> {
            Ok(self.0.take())
        }
        fn receive_states(&mut self, _: &mut Vec<HunterState>) -> Result<()> {
            Ok(())
        }
        fn receive_assignments(&mut self, _: &mut Vec<Assignment>) -> Result<()> {
            Ok(())
        }
        fn publish_state(&mut self, _: &HunterState) -> Result<()> {
            Ok(())
        }
        fn publish_command(&mut self, _: &Command) -> Result<()> {
            Ok(())
        }
    }

    #[test]
    fn an_observation_is_received_into_the_buffer_once_and_only_by_its_hunter() {
        let mut bus = InProcBus::new(3);
        bus.world().publish_observation(&observation(1, 7)).unwrap();
        let mut out = observation(9, 1);
        assert!(!bus.hunter(0).receive_observation_into(&mut out).unwrap());
        assert_eq!((out.hunter_id, out.tick), (9, 1), "left as it was");
        assert!(bus.hunter(1).receive_observation_into(&mut out).unwrap());
        assert_eq!((out.hunter_id, out.tick), (1, 7));
        assert!(!bus.hunter(1).receive_observation_into(&mut out).unwrap());
        assert_eq!(bus.hunter(1).receive_observation().unwrap(), None);
        // The trait's own version, for ports that do not keep the message, agrees.
        let mut plain = Plain(Some(observation(2, 3)));
        assert!(plain.receive_observation_into(&mut out).unwrap());
        assert_eq!((out.hunter_id, out.tick), (2, 3));
        assert!(!plain.receive_observation_into(&mut out).unwrap());
        assert_eq!((out.hunter_id, out.tick), (2, 3));
    }
}

//! The messages of SPEC §3: fixed-size, `#[repr(C)]`, no heap, so the same structs travel
//! through shared memory, through the in-process bus and, as their bytes, between hosts. Every
//! receiver validates before use.

use iceoryx2::prelude::ZeroCopySend;
// The bridge between hosts sends a message as its bytes: these derives refuse, at compile time, a
// message with padding or with a field that is not plain data.
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

use crate::{MAX_HUNTERS, MAX_SENSED_OBSTACLES};

pub mod layout;
mod validate;

pub use validate::{Reject, Validate, Window};

pub type V3 = [f64; 3];

/// Run state carried by the tick.
pub const RUN_RUNNING: u32 = 0;
pub const RUN_STOPPING: u32 = 1;
/// Lockstep: the world holds before tick `tick` for a planned fault (the launcher acts on it;
/// agents compute nothing, and a restarted one goes on saying hello).
pub const RUN_HOLDING: u32 = 2;

/// world/tick: the world has published tick `tick`; everyone computes it.
#[repr(C)]
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    Default,
    IntoBytes,
    FromBytes,
    Immutable,
    KnownLayout,
)]
#[type_name("swarmhunt::TickMsg")]
pub struct TickMsg {
    pub tick: u64,
    pub sim_time_s: f64,
    pub t_send_ns: u64,
    pub run_state: u32,
    /// Explicit padding, so the wire bytes have no hole (zerocopy checks it).
    pub _pad: u32,
    /// Bit i: the world has seen hunter i's process die and has not heard from it since
    /// (64 bits: one per hunter up to [`MAX_HUNTERS`]).
    pub lost: u64,
}

// `TickMsg::lost` holds one bit per hunter.
const _: () = assert!(MAX_HUNTERS <= u64::BITS as usize);

/// What a sensed UAV is.
pub const UAV_HUNTER: u32 = 0;
pub const UAV_TARGET: u32 = 1;
/// A hunter's drone flown by the world's failsafe, or crashed: an obstacle that moves.
pub const UAV_UNCONTROLLED: u32 = 2;

/// The id the target carries in sensed lists.
pub const TARGET_ID: u32 = u32::MAX;

#[repr(C)]
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    Default,
    IntoBytes,
    FromBytes,
    Immutable,
    KnownLayout,
)]
#[type_name("swarmhunt::SensedUav")]
pub struct SensedUav {
    pub id: u32,
    pub kind: u32,
    pub position: V3,
    pub velocity: V3,
}

pub const OBSTACLE_CYLINDER: u32 = 0;
pub const OBSTACLE_SPHERE: u32 = 1;

#[repr(C)]
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    Default,
    IntoBytes,
    FromBytes,
    Immutable,
    KnownLayout,
)]
#[type_name("swarmhunt::SensedObstacle")]
pub struct SensedObstacle {
    pub kind: u32,
    pub _pad: u32,
    /// Cylinders: xy centre with z = 0 (they stand on the ground); spheres: the centre.
    pub center: V3,
    pub radius_m: f64,
    /// Cylinders only.
    pub height_m: f64,
    pub velocity: V3,
}

impl SensedObstacle {
    pub fn solid(&self) -> crate::geometry::Solid {
        let center = crate::geometry::v3(self.center);
        if self.kind == OBSTACLE_SPHERE {
            crate::geometry::Solid::Sphere {
                center,
                radius_m: self.radius_m,
            }
        } else {
            crate::geometry::Solid::Cylinder {
                center,
                radius_m: self.radius_m,
                height_m: self.height_m,
            }
        }
    }
}

/// world/obs/<i>: hunter i's onboard view of tick `tick`.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, PartialEq, ZeroCopySend, IntoBytes, FromBytes, Immutable, KnownLayout,
)]
#[type_name("swarmhunt::Observation")]
pub struct Observation {
    pub tick: u64,
    pub t_send_ns: u64,
    pub hunter_id: u32,
    /// 1 if the target is within sensing range.
    pub target_visible: u32,
    pub position: V3,
    pub velocity: V3,
    /// roll, pitch, yaw (rad)
    pub attitude: V3,
    pub thrust_n: f64,
    pub target_position: V3,
    pub target_velocity: V3,
    pub n_uavs: u32,
    pub n_obstacles: u32,
    pub uavs: [SensedUav; MAX_HUNTERS + 1],
    pub obstacles: [SensedObstacle; MAX_SENSED_OBSTACLES],
}

impl Default for Observation {
    fn default() -> Self {
        Self {
            tick: 0,
            t_send_ns: 0,
            hunter_id: 0,
            target_visible: 0,
            position: [0.0; 3],
            velocity: [0.0; 3],
            attitude: [0.0; 3],
            thrust_n: 0.0,
            target_position: [0.0; 3],
            target_velocity: [0.0; 3],
            n_uavs: 0,
            n_obstacles: 0,
            uavs: [SensedUav::default(); MAX_HUNTERS + 1],
            obstacles: [SensedObstacle::default(); MAX_SENSED_OBSTACLES],
        }
    }
}

impl Observation {
    pub fn uavs(&self) -> &[SensedUav] {
        &self.uavs[..(self.n_uavs as usize).min(self.uavs.len())]
    }
    pub fn obstacles(&self) -> &[SensedObstacle] {
        &self.obstacles[..(self.n_obstacles as usize).min(self.obstacles.len())]
    }
}

/// world/target: the ground station's view of the target.
#[repr(C)]
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    Default,
    IntoBytes,
    FromBytes,
    Immutable,
    KnownLayout,
)]
#[type_name("swarmhunt::TargetMsg")]
pub struct TargetMsg {
    pub tick: u64,
    pub t_send_ns: u64,
    pub position: V3,
    pub velocity: V3,
}

/// hunter/<i>/state: the V2V broadcast of hunter i after computing tick `tick`.
#[repr(C)]
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    Default,
    IntoBytes,
    FromBytes,
    Immutable,
    KnownLayout,
)]
#[type_name("swarmhunt::HunterState")]
pub struct HunterState {
    pub id: u32,
    /// The assignment epoch the hunter is flying (a restarted coordinator resumes after it).
    pub epoch: u32,
    pub tick: u64,
    pub t_send_ns: u64,
    /// Increments with every message; a stuck heartbeat means a stuck hunter.
    pub heartbeat: u64,
    pub position: V3,
    pub velocity: V3,
    pub next_waypoint: V3,
    /// 1 when the hunter has an estimate of the target to share (the leader–follower's
    /// distributed observer), else 0 and the estimate is unused.
    pub estimate_valid: u32,
    pub _pad: u32,
    pub estimate_position: V3,
    pub estimate_velocity: V3,
}

/// Index of each stage in `Command::stage_ns`.
pub const STAGE_SENSING: usize = 0;
pub const STAGE_PLANNING: usize = 1;
pub const STAGE_AVOIDANCE: usize = 2;
pub const STAGE_CONTROL: usize = 3;

/// hunter/<i>/cmd: the attitude command of hunter i for tick `tick`.
#[repr(C)]
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    Default,
    IntoBytes,
    FromBytes,
    Immutable,
    KnownLayout,
)]
#[type_name("swarmhunt::Command")]
pub struct Command {
    pub id: u32,
    /// The sending process (its id, as in its hello), stamped by its transport: once a hunter's
    /// successor has said hello, what its predecessor still had queued is not applied. 0 in
    /// process, where there are no processes.
    pub pid: u32,
    pub tick: u64,
    pub t_send_ns: u64,
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
    pub thrust_n: f64,
    /// Compute time of each stage (ns), measured by the hunter's adapter.
    pub stage_ns: [u64; 4],
    /// What the hunter saw of its inputs for this tick (ns, 0 = none), stamped by its
    /// transport: the one-way latencies of the tick itself and of its observation (on the
    /// tick's wake-up), and — despite the field's name, kept for the wire — the age of the
    /// assignment it flies when it read it (`assignment_age`, not a delivery).
    pub tick_delivery_ns: u64,
    pub obs_delivery_ns: u64,
    pub assign_delivery_ns: u64,
    /// When the world's transport received it (CLOCK_MONOTONIC ns; set by the receiver).
    pub recv_ns: u64,
}

/// coord/assign: the coordinator's decision after tick `tick`.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, PartialEq, ZeroCopySend, IntoBytes, FromBytes, Immutable, KnownLayout,
)]
#[type_name("swarmhunt::Assignment")]
pub struct Assignment {
    pub tick: u64,
    pub t_send_ns: u64,
    /// Increments whenever the live set (and so the formation) changes.
    pub epoch: u64,
    /// 1 once every live hunter is within the gate range (Algorithm 1: all go).
    pub go: u32,
    pub n_hunters: u32,
    pub target_valid: u32,
    /// 0 while a restarted coordinator is still gathering states: hunters keep their last
    /// assignment, the world counts it as the coordinator's answer.
    pub valid: u32,
    pub target_position: V3,
    pub target_velocity: V3,
    /// 1 per live hunter.
    pub live: [u8; MAX_HUNTERS],
    /// 1 per hunter that must hold its position (Algorithm 1).
    pub hold: [u8; MAX_HUNTERS],
    /// Vertex offset from the target per hunter (m).
    pub offsets: [V3; MAX_HUNTERS],
    /// From the coordinator's receipt of the tick to this message (ns), stamped by its transport.
    pub compute_ns: u64,
    /// When the world's transport received it (set by the receiver).
    pub recv_ns: u64,
}

impl Default for Assignment {
    fn default() -> Self {
        Self {
            tick: 0,
            t_send_ns: 0,
            epoch: 0,
            go: 0,
            n_hunters: 0,
            target_valid: 0,
            valid: 1,
            target_position: [0.0; 3],
            target_velocity: [0.0; 3],
            live: [0; MAX_HUNTERS],
            hold: [0; MAX_HUNTERS],
            offsets: [[0.0; 3]; MAX_HUNTERS],
            compute_ns: 0,
            recv_ns: 0,
        }
    }
}

impl Command {
    /// The hunter's whole compute time for this command: its stage times summed (ns).
    pub fn compute_ns(&self) -> u64 {
        self.stage_ns.iter().fold(0u64, |a, b| a.saturating_add(*b))
    }
}

/// run/hello: the hello an agent repeats until the first tick arrives, the world's start
/// barrier (and how a restarted agent tells the world it is back).
#[repr(C)]
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Default,
    ZeroCopySend,
    IntoBytes,
    FromBytes,
    Immutable,
    KnownLayout,
)]
#[type_name("swarmhunt::Hello")]
pub struct Hello {
    /// A [`Role`] as its wire id.
    pub role: u32,
    pub id: u32,
    pub pid: u32,
    pub _pad: u32,
}

impl Hello {
    /// This process's hello as `role` number `id`.
    pub fn new(role: Role, id: u32) -> Self {
        Self {
            role: role.into(),
            id,
            pid: std::process::id(),
            _pad: 0,
        }
    }

    /// Who says hello; `None` for a role id no agent has.
    pub fn role(&self) -> Option<Role> {
        Role::try_from(self.role).ok()
    }
}

/// What an agent process is, as its hello says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Hunter,
    Coordinator,
}

impl From<Role> for u32 {
    fn from(r: Role) -> u32 {
        match r {
            Role::Hunter => 0,
            Role::Coordinator => 1,
        }
    }
}

impl TryFrom<u32> for Role {
    type Error = u32;
    fn try_from(id: u32) -> Result<Self, u32> {
        match id {
            0 => Ok(Role::Hunter),
            1 => Ok(Role::Coordinator),
            other => Err(other),
        }
    }
}

/// The event ids on `world/inbox`: what woke the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InboxEvent {
    Hello,
    Command,
    Assignment,
    /// Sent by iceoryx2 when it cleans up a dead notifier (on every event service of a run).
    NotifierDead,
}

impl From<InboxEvent> for iceoryx2::prelude::EventId {
    fn from(e: InboxEvent) -> Self {
        Self::new(match e {
            InboxEvent::Hello => 1,
            InboxEvent::Command => 2,
            InboxEvent::Assignment => 3,
            InboxEvent::NotifierDead => 7,
        })
    }
}

impl TryFrom<iceoryx2::prelude::EventId> for InboxEvent {
    type Error = iceoryx2::prelude::EventId;
    fn try_from(id: iceoryx2::prelude::EventId) -> Result<Self, Self::Error> {
        match id.as_value() {
            1 => Ok(InboxEvent::Hello),
            2 => Ok(InboxEvent::Command),
            3 => Ok(InboxEvent::Assignment),
            7 => Ok(InboxEvent::NotifierDead),
            _ => Err(id),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window() -> Window {
        Window {
            hunters: 4,
            min_tick: 10,
            max_tick: 11,
        }
    }

    #[test]
    fn a_tick_may_name_only_hunters_of_the_team_as_lost() {
        let tick = TickMsg {
            tick: 10,
            lost: 0b1001,
            ..Default::default()
        };
        assert_eq!(tick.validate(&window()), Ok(()));
        let beyond = TickMsg {
            lost: 1 << 4,
            ..tick
        };
        assert_eq!(beyond.validate(&window()), Err(Reject::BadId));
        // The full team: every one of the 64 bits names a hunter.
        let full = Window {
            hunters: MAX_HUNTERS as u32,
            ..window()
        };
        let all = TickMsg {
            lost: u64::MAX,
            ..tick
        };
        assert_eq!(all.validate(&full), Ok(()));
    }

    #[test]
    fn compute_time_is_the_stage_sum_and_saturates() {
        let mut c = Command {
            stage_ns: [1, 2, 3, 4],
            ..Default::default()
        };
        assert_eq!(c.compute_ns(), 10);
        c.stage_ns[0] = u64::MAX;
        assert_eq!(c.compute_ns(), u64::MAX);
    }

    #[test]
    fn commands_are_checked() {
        let good = Command {
            id: 1,
            tick: 10,
            thrust_n: 14.7,
            ..Default::default()
        };
        assert_eq!(good.validate(&window()), Ok(()));
        assert_eq!(
            Command {
                roll: f64::NAN,
                ..good
            }
            .validate(&window()),
            Err(Reject::NonFinite)
        );
        assert_eq!(
            Command { id: 4, ..good }.validate(&window()),
            Err(Reject::BadId)
        );
        assert_eq!(
            Command { tick: 9, ..good }.validate(&window()),
            Err(Reject::BadTick)
        );
        assert_eq!(
            Command {
                thrust_n: -1.0,
                ..good
            }
            .validate(&window()),
            Err(Reject::OutOfRange)
        );
    }

    #[test]
    fn observation_counts_are_bounded() {
        let o = Observation {
            tick: 10,
            n_uavs: 1000,
            ..Default::default()
        };
        assert_eq!(o.validate(&window()), Err(Reject::BadCount));
        assert!(o.uavs().len() <= MAX_HUNTERS + 1);
    }

    #[test]
    fn flags_are_zero_or_one_and_cylinders_have_height() {
        let good = Observation {
            tick: 10,
            target_visible: 1,
            ..Default::default()
        };
        assert_eq!(good.validate(&window()), Ok(()));
        let mut unclear = good;
        unclear.target_visible = 2;
        assert_eq!(unclear.validate(&window()), Err(Reject::OutOfRange));
        let mut flat = good;
        flat.n_obstacles = 1;
        flat.obstacles[0] = SensedObstacle {
            kind: OBSTACLE_CYLINDER,
            radius_m: 0.5,
            height_m: 0.0,
            ..SensedObstacle::default()
        };
        assert_eq!(flat.validate(&window()), Err(Reject::OutOfRange));
        flat.obstacles[0].height_m = 3.0;
        assert_eq!(flat.validate(&window()), Ok(()));
        let a = Assignment {
            tick: 10,
            n_hunters: 4,
            target_valid: 2,
            ..Assignment::default()
        };
        assert_eq!(a.validate(&window()), Err(Reject::OutOfRange));
        assert_eq!(
            Assignment {
                target_valid: 1,
                ..a
            }
            .validate(&window()),
            Ok(())
        );
    }
}

//! What the algorithms read and write ("parse, don't validate"). The wire structs of
//! [`messages`](crate::messages) are fixed-size `#[repr(C)]` records with `u32` flags, made to
//! cross shared memory; the tasks parse each one into these types once, after validating it
//! against its [`Window`], and build wire records from them. The algorithms never see a flag.

use crate::MAX_HUNTERS;
use crate::clutter::Moving;
use crate::geometry::{Solid, Vec3, arr, v3};
use crate::messages::{
    Assignment, Command, HunterState, OBSTACLE_CYLINDER, OBSTACLE_SPHERE, Observation, Reject,
    SensedObstacle, SensedUav, TargetMsg, UAV_HUNTER, UAV_TARGET, UAV_UNCONTROLLED, Validate,
    Window,
};

/// Where a drone is and how it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    pub position: Vec3,
    pub velocity: Vec3,
}

impl Track {
    fn from_wire(position: [f64; 3], velocity: [f64; 3]) -> Self {
        Self {
            position: v3(position),
            velocity: v3(velocity),
        }
    }
}

/// An attitude and collective thrust: what a hunter commands and a drone's inner loop tracks.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AttitudeCmd {
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
    pub thrust_n: f64,
}

impl AttitudeCmd {
    /// The command of hunter `id` for `tick`; the transport stamps the times.
    pub fn to_wire(&self, id: u32, tick: u64) -> Command {
        Command {
            id,
            tick,
            roll: self.roll,
            pitch: self.pitch,
            yaw: self.yaw,
            thrust_n: self.thrust_n,
            ..Command::default()
        }
    }
}

impl Command {
    /// The attitude a validated command commands (the world validates a command when it
    /// arrives and keeps it, with its time stamps for the latency report, until it applies it).
    pub fn attitude(&self) -> AttitudeCmd {
        AttitudeCmd {
            roll: self.roll,
            pitch: self.pitch,
            yaw: self.yaw,
            thrust_n: self.thrust_n,
        }
    }
}

impl TargetMsg {
    /// The target's track, if the message passes `window`.
    pub fn parse(&self, window: &Window) -> Result<Track, Reject> {
        self.validate(window)?;
        Ok(Track::from_wire(self.position, self.velocity))
    }
}

impl Track {
    /// The target message of `tick`.
    pub fn to_target_msg(&self, tick: u64) -> TargetMsg {
        TargetMsg {
            tick,
            position: arr(&self.position),
            velocity: arr(&self.velocity),
            ..TargetMsg::default()
        }
    }
}

/// What another drone is, as a hunter's sensors tell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DroneKind {
    /// Flown by its hunter.
    Hunter,
    Target,
    /// Nobody flies it: a failsafe or a crashed drone.
    Uncontrolled,
}

impl DroneKind {
    /// From its wire id (a validated observation has no other).
    fn from_wire(kind: u32) -> Self {
        match kind {
            UAV_HUNTER => DroneKind::Hunter,
            UAV_TARGET => DroneKind::Target,
            _ => DroneKind::Uncontrolled,
        }
    }

    fn to_wire(self) -> u32 {
        match self {
            DroneKind::Hunter => UAV_HUNTER,
            DroneKind::Target => UAV_TARGET,
            DroneKind::Uncontrolled => UAV_UNCONTROLLED,
        }
    }
}

/// Another drone in sensing range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sighting {
    /// The hunter's index, or [`TARGET_ID`](crate::messages::TARGET_ID).
    pub id: u32,
    pub kind: DroneKind,
    pub track: Track,
}

/// Hunter `hunter`'s onboard view of tick `tick` (SPEC §3, `world/obs/<i>`).
#[derive(Debug, Clone, PartialEq)]
pub struct Perception {
    pub tick: u64,
    pub hunter: u32,
    /// Its own state, as its estimator sees it (with noise).
    pub own: Track,
    pub attitude: Vec3,
    pub thrust_n: f64,
    /// The target, when it is in sensing range.
    pub target: Option<Track>,
    /// The other drones in range (the target among them).
    pub drones: Vec<Sighting>,
    /// The obstacles in range, nearest first.
    pub obstacles: Vec<Moving>,
}

impl Observation {
    /// Hunter `hunter`'s view, if the observation passes `window` and is addressed to it.
    pub fn parse(&self, window: &Window, hunter: u32) -> Result<Perception, Reject> {
        self.validate(window)?;
        if self.hunter_id != hunter {
            return Err(Reject::BadId);
        }
        let drones = self
            .uavs()
            .iter()
            .map(|u| Sighting {
                id: u.id,
                kind: DroneKind::from_wire(u.kind),
                track: Track::from_wire(u.position, u.velocity),
            })
            .collect();
        let obstacles = self
            .obstacles()
            .iter()
            .map(|o| Moving::new(o.solid(), v3(o.velocity)))
            .collect();
        Ok(Perception {
            tick: self.tick,
            hunter: self.hunter_id,
            own: Track::from_wire(self.position, self.velocity),
            attitude: v3(self.attitude),
            thrust_n: self.thrust_n,
            target: (self.target_visible == 1)
                .then(|| Track::from_wire(self.target_position, self.target_velocity)),
            drones,
            obstacles,
        })
    }
}

impl Perception {
    /// What was sensed of the others `ahead_s` ago moved on to now at constant velocity: a
    /// hunter that knows its sensor's latency predicts through it. Its own state is its
    /// estimator's of now, and stays. With `ahead_s` = 0 it is unchanged.
    pub fn predicted(mut self, ahead_s: f64) -> Self {
        if ahead_s <= 0.0 {
            return self;
        }
        let on = |t: &mut Track| t.position += t.velocity * ahead_s;
        if let Some(t) = self.target.as_mut() {
            on(t);
        }
        for d in &mut self.drones {
            on(&mut d.track);
        }
        for o in &mut self.obstacles {
            o.solid = o.at(ahead_s);
        }
        self
    }

    /// The wire observation; drones and obstacles beyond its capacity are left out (the world
    /// senses no more than fit).
    pub fn to_wire(&self) -> Observation {
        let mut obs = Observation {
            tick: self.tick,
            hunter_id: self.hunter,
            position: arr(&self.own.position),
            velocity: arr(&self.own.velocity),
            attitude: arr(&self.attitude),
            thrust_n: self.thrust_n,
            ..Observation::default()
        };
        if let Some(t) = self.target {
            obs.target_visible = 1;
            obs.target_position = arr(&t.position);
            obs.target_velocity = arr(&t.velocity);
        }
        for (slot, d) in obs.uavs.iter_mut().zip(&self.drones) {
            *slot = SensedUav {
                id: d.id,
                kind: d.kind.to_wire(),
                position: arr(&d.track.position),
                velocity: arr(&d.track.velocity),
            };
            obs.n_uavs += 1;
        }
        for (slot, o) in obs.obstacles.iter_mut().zip(&self.obstacles) {
            *slot = sensed_obstacle(o);
            obs.n_obstacles += 1;
        }
        obs
    }
}

fn sensed_obstacle(o: &Moving) -> SensedObstacle {
    let (kind, center, radius_m, height_m) = match o.solid {
        Solid::Cylinder {
            center,
            radius_m,
            height_m,
        } => (OBSTACLE_CYLINDER, center, radius_m, height_m),
        Solid::Sphere { center, radius_m } => (OBSTACLE_SPHERE, center, radius_m, 0.0),
    };
    SensedObstacle {
        kind,
        _pad: 0,
        center: arr(&center),
        radius_m,
        height_m,
        velocity: arr(&o.velocity),
    }
}

/// Another hunter's state as it published it (V2V, SPEC §3 `hunter/state/<j>`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeerState {
    pub id: u32,
    pub tick: u64,
    /// The newest formation epoch it has flown.
    pub epoch: u64,
    pub track: Track,
    pub next_waypoint: Vec3,
    /// Its estimate of the target, when it shares one (the leader–follower baseline).
    pub target_estimate: Option<Track>,
}

impl HunterState {
    /// The peer state, if it passes `window`.
    pub fn parse(&self, window: &Window) -> Result<PeerState, Reject> {
        self.validate(window)?;
        Ok(PeerState {
            id: self.id,
            tick: self.tick,
            epoch: u64::from(self.epoch),
            track: Track::from_wire(self.position, self.velocity),
            next_waypoint: v3(self.next_waypoint),
            target_estimate: (self.estimate_valid == 1)
                .then(|| Track::from_wire(self.estimate_position, self.estimate_velocity)),
        })
    }
}

/// One hunter's part in the formation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Slot {
    pub live: bool,
    /// Algorithm 1: it waits where it is.
    pub hold: bool,
    /// Its vertex relative to the target (m).
    pub offset: Vec3,
}

/// The coordinator's orders for one tick: the formation of an epoch, the gate and the target.
#[derive(Debug, Clone, PartialEq)]
pub struct Orders {
    pub tick: u64,
    pub epoch: u64,
    /// Algorithm 1's gate: every live hunter may close in.
    pub go: bool,
    /// The target as the coordinator last heard of it.
    pub target: Option<Track>,
    /// One per hunter, in id order.
    pub slots: Vec<Slot>,
}

impl Orders {
    /// The vertex offsets of every live hunter, in id order.
    pub fn live_offsets(&self) -> Vec<Vec3> {
        self.slots
            .iter()
            .filter(|s| s.live)
            .map(|s| s.offset)
            .collect()
    }

    /// Hunter `i`'s slot, if it has one.
    pub fn slot(&self, i: usize) -> Option<&Slot> {
        self.slots.get(i)
    }

    /// The wire assignment (at most [`MAX_HUNTERS`] slots).
    pub fn to_wire(&self) -> Assignment {
        let mut a = Assignment {
            go: u32::from(self.go),
            ..blank(self.tick, self.epoch, self.slots.len(), self.target)
        };
        for (i, s) in self.slots.iter().take(MAX_HUNTERS).enumerate() {
            a.live[i] = u8::from(s.live);
            a.hold[i] = u8::from(s.hold);
            a.offsets[i] = arr(&s.offset);
        }
        a
    }
}

/// The assignment a resuming coordinator publishes while it gathers the hunters' states: marked
/// not valid, so everyone keeps the orders it has.
pub fn waiting(tick: u64, epoch: u64, hunters: usize, target: Option<Track>) -> Assignment {
    Assignment {
        valid: 0,
        ..blank(tick, epoch, hunters, target)
    }
}

/// A valid assignment of `epoch` with the target fix: no one live, no one holding, the gate
/// closed.
fn blank(tick: u64, epoch: u64, hunters: usize, target: Option<Track>) -> Assignment {
    let mut a = Assignment {
        tick,
        epoch,
        n_hunters: hunters as u32,
        ..Assignment::default()
    };
    if let Some(t) = target {
        a.target_valid = 1;
        a.target_position = arr(&t.position);
        a.target_velocity = arr(&t.velocity);
    }
    a
}

/// What a valid assignment says.
#[derive(Debug, Clone, PartialEq)]
pub enum Parsed {
    Orders(Orders),
    /// A resuming coordinator is still gathering states: keep the orders you have.
    Gathering,
}

impl Assignment {
    /// The orders it carries, if it passes `window`.
    pub fn parse(&self, window: &Window) -> Result<Parsed, Reject> {
        self.validate(window)?;
        Ok(self.orders().map_or(Parsed::Gathering, Parsed::Orders))
    }

    /// The orders of a validated assignment (the world keeps it, with its time stamps, until the
    /// tick ends); `None` from a coordinator still gathering.
    pub fn orders(&self) -> Option<Orders> {
        if self.valid == 0 {
            return None;
        }
        let n = (self.n_hunters as usize).min(MAX_HUNTERS);
        Some(Orders {
            tick: self.tick,
            epoch: self.epoch,
            go: self.go == 1,
            target: (self.target_valid == 1)
                .then(|| Track::from_wire(self.target_position, self.target_velocity)),
            slots: (0..n)
                .map(|i| Slot {
                    live: self.live[i] == 1,
                    hold: self.hold[i] == 1,
                    offset: v3(self.offsets[i]),
                })
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::TARGET_ID;

    fn window() -> Window {
        Window {
            hunters: 3,
            min_tick: 5,
            max_tick: 6,
        }
    }

    #[test]
    fn orders_survive_the_wire() {
        let orders = Orders {
            tick: 5,
            epoch: 2,
            go: true,
            target: Some(Track {
                position: Vec3::new(1.0, 2.0, 3.0),
                velocity: Vec3::new(0.1, 0.0, -0.1),
            }),
            slots: vec![
                Slot {
                    live: true,
                    hold: false,
                    offset: Vec3::new(2.0, 0.0, 0.0),
                },
                Slot::default(),
                Slot {
                    live: true,
                    hold: true,
                    offset: Vec3::new(0.0, -2.0, 0.5),
                },
            ],
        };
        let wire = orders.to_wire();
        assert_eq!(wire.parse(&window()), Ok(Parsed::Orders(orders.clone())));
        assert_eq!(
            orders.live_offsets(),
            vec![Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, -2.0, 0.5)]
        );
        let gathering = waiting(5, 2, 3, orders.target);
        assert_eq!(gathering.parse(&window()), Ok(Parsed::Gathering));
        let mut bad = wire;
        bad.hold[1] = 2;
        assert_eq!(bad.parse(&window()), Err(Reject::OutOfRange));
    }

    #[test]
    fn a_perception_survives_the_wire() {
        let track = |x: f64| Track {
            position: Vec3::new(x, 1.0, 2.0),
            velocity: Vec3::new(0.0, x, 0.0),
        };
        let p = Perception {
            tick: 6,
            hunter: 1,
            own: track(0.5),
            attitude: Vec3::new(0.01, -0.02, 0.0),
            thrust_n: 14.7,
            target: Some(track(3.0)),
            drones: vec![
                Sighting {
                    id: TARGET_ID,
                    kind: DroneKind::Target,
                    track: track(3.0),
                },
                Sighting {
                    id: 2,
                    kind: DroneKind::Uncontrolled,
                    track: track(-1.0),
                },
            ],
            obstacles: vec![
                Moving::new(
                    Solid::Cylinder {
                        center: Vec3::new(4.0, 4.0, 0.0),
                        radius_m: 0.5,
                        height_m: 6.0,
                    },
                    Vec3::new(0.3, 0.0, 0.0),
                ),
                Moving::new(
                    Solid::Sphere {
                        center: Vec3::new(1.0, 4.0, 2.0),
                        radius_m: 0.7,
                    },
                    Vec3::zeros(),
                ),
            ],
        };
        let wire = p.to_wire();
        assert_eq!(wire.parse(&window(), 1), Ok(p));
        assert_eq!(wire.parse(&window(), 0), Err(Reject::BadId));
        let unseen = Observation {
            target_visible: 0,
            ..wire
        };
        assert_eq!(unseen.parse(&window(), 1).map(|p| p.target), Ok(None));
    }

    #[test]
    fn a_hunter_state_becomes_a_peer_state() {
        let s = HunterState {
            id: 2,
            tick: 5,
            epoch: 3,
            position: [1.0, 2.0, 3.0],
            velocity: [0.5, 0.0, 0.0],
            next_waypoint: [2.0, 2.0, 3.0],
            ..HunterState::default()
        };
        let p = s.parse(&window()).expect("valid");
        assert_eq!((p.id, p.tick, p.epoch), (2, 5, 3));
        assert_eq!(p.track.position, Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(p.next_waypoint, Vec3::new(2.0, 2.0, 3.0));
        assert_eq!(p.target_estimate, None);
        assert_eq!(
            HunterState { id: 3, ..s }.parse(&window()),
            Err(Reject::BadId)
        );
        let sharing = HunterState {
            estimate_valid: 1,
            estimate_position: [0.0, 0.0, 8.0],
            estimate_velocity: [0.1, 0.0, 0.0],
            ..s
        };
        assert_eq!(
            sharing.parse(&window()).expect("valid").target_estimate,
            Some(Track {
                position: Vec3::new(0.0, 0.0, 8.0),
                velocity: Vec3::new(0.1, 0.0, 0.0),
            })
        );
        let two = HunterState {
            estimate_valid: 2,
            ..sharing
        };
        assert_eq!(two.parse(&window()), Err(Reject::OutOfRange));
        let nan = HunterState {
            estimate_position: [f64::NAN, 0.0, 0.0],
            ..sharing
        };
        assert_eq!(nan.parse(&window()), Err(Reject::NonFinite));
    }
}

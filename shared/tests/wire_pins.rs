//! Pins of what crosses a process boundary: the layout of every `#[repr(C)]` message that
//! travels through shared memory, and the bytes of the scenario envelope the launcher writes
//! to every agent's stdin.
//!
//! These values are the contract. A failing assert here means the wire changed: that is a
//! protocol migration (every binary of a run must agree on it), never a refactor. Change the
//! expected value only together with that migration, on purpose (the model is dora's
//! `libraries/message/tests/uhlc_wire_format.rs`).

use std::mem::{align_of, offset_of, size_of};

use swarmhunt_shared::codec;
use swarmhunt_shared::messages::Hello;
use swarmhunt_shared::messages::{
    Assignment, Command, HunterState, Observation, SensedObstacle, SensedUav, TargetMsg, TickMsg,
};
use swarmhunt_shared::{MAX_HUNTERS, MAX_SENSED_OBSTACLES, scenario};

/// Asserts the size, the alignment and the offset of every field of a `#[repr(C)]` struct.
macro_rules! pin_layout {
    ($t:ty, size $size:expr, align $align:expr, { $($field:ident @ $offset:expr),* $(,)? }) => {{
        assert_eq!(size_of::<$t>(), $size, "size_of::<{}>()", stringify!($t));
        assert_eq!(align_of::<$t>(), $align, "align_of::<{}>()", stringify!($t));
        $(
            assert_eq!(
                offset_of!($t, $field),
                $offset,
                "offset_of!({}, {})",
                stringify!($t),
                stringify!($field)
            );
        )*
    }};
}

/// The capacities that size the arrays inside the messages.
#[test]
fn message_capacities_are_pinned() {
    assert_eq!(MAX_HUNTERS, 64);
    assert_eq!(MAX_SENSED_OBSTACLES, 64);
}

/// world/tick: every process reads it.
#[test]
fn tick_msg_layout_is_pinned() {
    pin_layout!(TickMsg, size 40, align 8, {
        tick @ 0, sim_time_s @ 8, t_send_ns @ 16, run_state @ 24, _pad @ 28, lost @ 32,
    });
}

/// An element of `Observation::uavs`.
#[test]
fn sensed_uav_layout_is_pinned() {
    pin_layout!(SensedUav, size 56, align 8, {
        id @ 0, kind @ 4, position @ 8, velocity @ 32,
    });
}

/// An element of `Observation::obstacles`.
#[test]
fn sensed_obstacle_layout_is_pinned() {
    pin_layout!(SensedObstacle, size 72, align 8, {
        kind @ 0, _pad @ 4, center @ 8, radius_m @ 32, height_m @ 40, velocity @ 48,
    });
}

/// world/obs/<i>: the largest message; its arrays are sized by the capacities above.
#[test]
fn observation_layout_is_pinned() {
    pin_layout!(Observation, size 8408, align 8, {
        tick @ 0, t_send_ns @ 8, hunter_id @ 16, target_visible @ 20, position @ 24,
        velocity @ 48, attitude @ 72, thrust_n @ 96, target_position @ 104,
        target_velocity @ 128, n_uavs @ 152, n_obstacles @ 156, uavs @ 160, obstacles @ 3800,
    });
}

/// world/target: the coordinator's view of the target.
#[test]
fn target_msg_layout_is_pinned() {
    pin_layout!(TargetMsg, size 64, align 8, {
        tick @ 0, t_send_ns @ 8, position @ 16, velocity @ 40,
    });
}

/// hunter/<i>/state: the V2V broadcast.
#[test]
fn hunter_state_layout_is_pinned() {
    pin_layout!(HunterState, size 160, align 8, {
        id @ 0, epoch @ 4, tick @ 8, t_send_ns @ 16, heartbeat @ 24, position @ 32,
        velocity @ 56, next_waypoint @ 80, estimate_valid @ 104, _pad @ 108,
        estimate_position @ 112, estimate_velocity @ 136,
    });
}

/// hunter/<i>/cmd: the attitude command and its latency stamps.
#[test]
fn command_layout_is_pinned() {
    pin_layout!(Command, size 120, align 8, {
        id @ 0, pid @ 4, tick @ 8, t_send_ns @ 16, roll @ 24, pitch @ 32, yaw @ 40,
        thrust_n @ 48, stage_ns @ 56, tick_delivery_ns @ 88, obs_delivery_ns @ 96,
        assign_delivery_ns @ 104, recv_ns @ 112,
    });
}

/// coord/assign: the formation and the gate.
#[test]
fn assignment_layout_is_pinned() {
    pin_layout!(Assignment, size 1768, align 8, {
        tick @ 0, t_send_ns @ 8, epoch @ 16, go @ 24, n_hunters @ 28, target_valid @ 32,
        valid @ 36, target_position @ 40, target_velocity @ 64, live @ 88, hold @ 152,
        offsets @ 216, compute_ns @ 1752, recv_ns @ 1760,
    });
}

/// The agents' hello on world/inbox: the start barrier.
#[test]
fn hello_layout_is_pinned() {
    pin_layout!(Hello, size 16, align 4, { role @ 0, id @ 4, pid @ 8, _pad @ 12 });
}

/// A small scenario whose resolved form is the envelope's payload.
const SMALL_SCENARIO: &str = "name = \"pin\"\nseed = 3\nduration_s = 1.0\n\
    [[hunters]]\nstart = [1.0, 0.0, 2.0]\n[[hunters]]\nstart = [-1.0, 0.0, 2.0]\n\
    [target]\nstart = [0.0, 0.0, 2.0]\n";

/// The envelope's frame, as bincode 2 `standard()` writes it: the wire version (varint 6, since
/// `planner.replan`), then the length of the resolved TOML (varint 0xfb: a u16 follows,
/// little-endian: 1611).
const GOLDEN_FRAME_HEX: &str = "06fb4b06";

/// The resolved TOML the envelope carries, byte for byte (also the run folder's scenario.toml).
const GOLDEN_RESOLVED_TOML: &str = include_str!("golden/small_scenario.resolved.toml");

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn golden_envelope() -> Vec<u8> {
    let frame = (0..GOLDEN_FRAME_HEX.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&GOLDEN_FRAME_HEX[i..i + 2], 16).expect("hex"));
    frame.chain(GOLDEN_RESOLVED_TOML.bytes()).collect()
}

/// The launcher writes these exact bytes to every agent's stdin. A change here is a wire
/// migration (bump `SCENARIO_WIRE_VERSION` and say so), not a refactor.
#[test]
fn scenario_envelope_bytes_are_pinned() {
    let s = scenario::parse(SMALL_SCENARIO, "pin.toml").expect("valid");
    let bytes = codec::encode_scenario(&s).expect("encodes");
    assert_eq!(
        hex(&bytes[..4]),
        GOLDEN_FRAME_HEX,
        "frame (version, length)"
    );
    assert_eq!(
        String::from_utf8_lossy(&bytes[4..]),
        GOLDEN_RESOLVED_TOML,
        "resolved TOML"
    );
    assert_eq!(hex(&bytes), hex(&golden_envelope()));
}

/// Bytes written by today's launcher decode to the same scenario (agents of the next build
/// still read what this one sends).
#[test]
fn golden_scenario_envelope_decodes() {
    let decoded = codec::decode_scenario(&golden_envelope()).expect("decodes");
    let expected = scenario::parse(SMALL_SCENARIO, "pin.toml").expect("valid");
    assert_eq!(decoded, expected);
}

/// Another wire version is refused, not misread.
#[test]
fn another_envelope_version_is_refused() {
    let mut bytes = golden_envelope();
    bytes[0] = 0x01;
    assert!(matches!(
        codec::decode_scenario(&bytes),
        Err(codec::ScenarioWireError::Version(1))
    ));
}

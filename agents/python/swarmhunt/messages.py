"""The messages of a swarmhunt run, as ctypes structures laid out like the Rust ones.

One source of truth: these definitions are checked, field by field, against the layout the Rust
code describes of itself (``swarmhunt wire --json``, and the ``wire`` of every run's join.json)
by :func:`swarmhunt.wire.check`. A structure that differs in its iceoryx2 type name, size or
alignment is refused by iceoryx2 with a bare ``IncompatibleTypes``; the check says which field.
"""

import ctypes

u8 = ctypes.c_uint8
u32 = ctypes.c_uint32
u64 = ctypes.c_uint64
f64 = ctypes.c_double
V3 = f64 * 3

# Capacities that size the arrays (Rust: MAX_HUNTERS, MAX_SENSED_OBSTACLES).
MAX_HUNTERS = 64
MAX_SENSED_OBSTACLES = 64

# The numbers the messages carry (Rust: shared/src/messages, shared/src/ipc/contract.rs).
RUN_RUNNING = 0
RUN_STOPPING = 1
RUN_HOLDING = 2
ROLE_HUNTER = 0
ROLE_COORDINATOR = 1
EVENT_HELLO = 1
EVENT_COMMAND = 2
EVENT_ASSIGNMENT = 3
EVENT_NOTIFIER_DEAD = 7
UAV_HUNTER = 0
UAV_TARGET = 1
UAV_UNCONTROLLED = 2
TARGET_ID = 0xFFFF_FFFF
OBSTACLE_CYLINDER = 0
OBSTACLE_SPHERE = 1
STAGE_SENSING = 0
STAGE_PLANNING = 1
STAGE_AVOIDANCE = 2
STAGE_CONTROL = 3


def _named(name):
    """The iceoryx2 type name a Rust message carries (``#[type_name(..)]``)."""
    return staticmethod(lambda: name)


class TickMsg(ctypes.Structure):
    """world/tick: the world has published tick ``tick``; everyone computes it."""

    _fields_ = [
        ("tick", u64),
        ("sim_time_s", f64),
        ("t_send_ns", u64),
        ("run_state", u32),
        ("_pad", u32),
        ("lost", u64),
    ]
    type_name = _named("swarmhunt::TickMsg")


class SensedUav(ctypes.Structure):
    _fields_ = [("id", u32), ("kind", u32), ("position", V3), ("velocity", V3)]
    type_name = _named("swarmhunt::SensedUav")


class SensedObstacle(ctypes.Structure):
    _fields_ = [
        ("kind", u32),
        ("_pad", u32),
        ("center", V3),
        ("radius_m", f64),
        ("height_m", f64),
        ("velocity", V3),
    ]
    type_name = _named("swarmhunt::SensedObstacle")


class Observation(ctypes.Structure):
    """world/obs/<i>: hunter i's onboard view of tick ``tick``."""

    _fields_ = [
        ("tick", u64),
        ("t_send_ns", u64),
        ("hunter_id", u32),
        ("target_visible", u32),
        ("position", V3),
        ("velocity", V3),
        ("attitude", V3),
        ("thrust_n", f64),
        ("target_position", V3),
        ("target_velocity", V3),
        ("n_uavs", u32),
        ("n_obstacles", u32),
        ("uavs", SensedUav * (MAX_HUNTERS + 1)),
        ("obstacles", SensedObstacle * MAX_SENSED_OBSTACLES),
    ]
    type_name = _named("swarmhunt::Observation")


class TargetMsg(ctypes.Structure):
    _fields_ = [("tick", u64), ("t_send_ns", u64), ("position", V3), ("velocity", V3)]
    type_name = _named("swarmhunt::TargetMsg")


class HunterState(ctypes.Structure):
    """hunter/<i>/state: the V2V broadcast of hunter i after computing tick ``tick``."""

    _fields_ = [
        ("id", u32),
        ("epoch", u32),
        ("tick", u64),
        ("t_send_ns", u64),
        ("heartbeat", u64),
        ("position", V3),
        ("velocity", V3),
        ("next_waypoint", V3),
        ("estimate_valid", u32),
        ("_pad", u32),
        ("estimate_position", V3),
        ("estimate_velocity", V3),
    ]
    type_name = _named("swarmhunt::HunterState")


class Command(ctypes.Structure):
    """hunter/<i>/cmd: the attitude command of hunter i for tick ``tick``, with its stamps."""

    _fields_ = [
        ("id", u32),
        ("pid", u32),
        ("tick", u64),
        ("t_send_ns", u64),
        ("roll", f64),
        ("pitch", f64),
        ("yaw", f64),
        ("thrust_n", f64),
        ("stage_ns", u64 * 4),
        ("tick_delivery_ns", u64),
        ("obs_delivery_ns", u64),
        ("assign_delivery_ns", u64),
        ("recv_ns", u64),
    ]
    type_name = _named("swarmhunt::Command")


class Assignment(ctypes.Structure):
    """coord/assign: the coordinator's decision after tick ``tick``."""

    _fields_ = [
        ("tick", u64),
        ("t_send_ns", u64),
        ("epoch", u64),
        ("go", u32),
        ("n_hunters", u32),
        ("target_valid", u32),
        ("valid", u32),
        ("target_position", V3),
        ("target_velocity", V3),
        ("live", u8 * MAX_HUNTERS),
        ("hold", u8 * MAX_HUNTERS),
        ("offsets", V3 * MAX_HUNTERS),
        ("compute_ns", u64),
        ("recv_ns", u64),
    ]
    type_name = _named("swarmhunt::Assignment")


class Hello(ctypes.Structure):
    """run/hello: repeated until the first tick; the world's start barrier."""

    _fields_ = [("role", u32), ("id", u32), ("pid", u32), ("_pad", u32)]
    type_name = _named("swarmhunt::Hello")


#: Every message, the element types of the arrays first (the order of ``swarmhunt wire``).
MESSAGES = [
    TickMsg,
    SensedUav,
    SensedObstacle,
    Observation,
    TargetMsg,
    HunterState,
    Command,
    Assignment,
    Hello,
]

#: Every number above, by the name the wire contract gives it.
CONSTANTS = {
    name: value
    for name, value in globals().items()
    if name.isupper() and isinstance(value, int) and not name.startswith("_")
}

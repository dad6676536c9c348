"""swarmhunt agents in Python: join a swarmhunt run as a hunter over iceoryx2 shared memory.

A hunter is a subclass of :class:`Hunter` with one method, ``step(seen, neighbours, orders)``,
returning an :class:`Attitude`; the base class does the protocol (join, hello, the tick loop,
holding and stopping, states and commands with their latency stamps, the vehicle's limits).
Start it with ``swarmhunt run --agent hunter-1="python3 my_hunter.py"``.

The package's layout leaves room for a compiled part: a ``swarmhunt._native`` extension module
(maturin's mixed Rust/Python layout, this folder's pyproject.toml with a Cargo.toml beside it)
would sit beside these modules; nothing here imports it yet.
"""

from .control import attitude_for_accel
from .hunter import Attitude, Hunter, main
from .run import Join, JoinError
from .scenario import Limits
from .view import Obstacle, Orders, Peer, Seen, Uav

__version__ = "0.1.0"

__all__ = [
    "Attitude",
    "Hunter",
    "Join",
    "JoinError",
    "Limits",
    "Obstacle",
    "Orders",
    "Peer",
    "Seen",
    "Uav",
    "attitude_for_accel",
    "main",
]

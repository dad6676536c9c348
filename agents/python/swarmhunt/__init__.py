"""swarmhunt agents in Python: join a swarmhunt run as a hunter over iceoryx2 shared memory.

A hunter is a subclass of :class:`Hunter` with one method, ``step(seen, neighbours, orders)``,
returning an :class:`Attitude`; the base class does the protocol (join, hello, the tick loop,
holding and stopping, states and commands with their latency stamps, the vehicle's limits).
Start it with ``swarmhunt run --agent hunter-1="python3 my_hunter.py"``.

The second door, ``swarmhunt.env`` (a PettingZoo environment over the in-process engine), needs
the compiled part ``swarmhunt._native`` (a second distribution, ``swarmhunt-native``:
``pip install ./agents/python ./agents/python/native``); nothing here
imports it, so the agent door works without a compiler.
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

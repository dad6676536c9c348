"""What ``Hunter.step`` is handed: plain Python views of the wire messages (tuples of floats),
each with the raw ctypes message as ``raw``."""

from dataclasses import dataclass

from . import messages as m


def _v(a):
    return (a[0], a[1], a[2])


@dataclass(frozen=True)
class Uav:
    """A UAV within sensing range: a hunter, the target, or a drone the world flies (failsafe)."""

    id: int
    kind: int
    position: tuple
    velocity: tuple

    @property
    def is_target(self):
        return self.kind == m.UAV_TARGET


@dataclass(frozen=True)
class Obstacle:
    """A sensed obstacle: a vertical cylinder standing on the ground (``center`` z = 0) or a
    sphere."""

    kind: int
    center: tuple
    radius_m: float
    height_m: float
    velocity: tuple

    @property
    def is_cylinder(self):
        return self.kind == m.OBSTACLE_CYLINDER


@dataclass(frozen=True)
class Seen:
    """This hunter's observation of the tick in progress."""

    tick: int
    position: tuple
    velocity: tuple
    attitude: tuple
    thrust_n: float
    #: (position, velocity) of the target if it is within sensing range, else None.
    target: tuple
    uavs: list
    obstacles: list
    raw: object

    @classmethod
    def of(cls, o):
        target = None
        if o.target_visible == 1:
            target = (_v(o.target_position), _v(o.target_velocity))
        return cls(
            tick=o.tick,
            position=_v(o.position),
            velocity=_v(o.velocity),
            attitude=_v(o.attitude),
            thrust_n=o.thrust_n,
            target=target,
            uavs=[Uav(u.id, u.kind, _v(u.position), _v(u.velocity)) for u in o.uavs[: o.n_uavs]],
            obstacles=[
                Obstacle(x.kind, _v(x.center), x.radius_m, x.height_m, _v(x.velocity))
                for x in o.obstacles[: o.n_obstacles]
            ],
            raw=o,
        )


@dataclass(frozen=True)
class Peer:
    """A neighbour hunter's V2V state, of the tick before the one in progress."""

    id: int
    tick: int
    position: tuple
    velocity: tuple
    next_waypoint: tuple
    raw: object

    @classmethod
    def of(cls, s):
        return cls(s.id, s.tick, _v(s.position), _v(s.velocity), _v(s.next_waypoint), s)


@dataclass(frozen=True)
class Orders:
    """The coordinator's newest assignment from before the tick in progress, as it concerns
    this hunter."""

    tick: int
    epoch: int
    #: Algorithm 1's gate: every live hunter may close in.
    go: bool
    #: This hunter must hold its position (it is within the gate range, others are not).
    hold: bool
    #: This hunter's vertex, as an offset from the target (m).
    offset: tuple
    #: (position, velocity) of the target as the coordinator knows it, or None.
    target: tuple
    #: The live hunters' ids.
    live: list
    raw: object

    @classmethod
    def of(cls, a, me):
        target = None
        if a.target_valid == 1:
            target = (_v(a.target_position), _v(a.target_velocity))
        n = a.n_hunters
        return cls(
            tick=a.tick,
            epoch=a.epoch,
            go=a.go == 1,
            hold=a.hold[me] == 1,
            offset=_v(a.offsets[me]),
            target=target,
            live=[i for i in range(n) if a.live[i] == 1],
            raw=a,
        )

    @property
    def vertex(self):
        """Where this hunter should be: the target plus its offset, or None without a target."""
        if self.target is None:
            return None
        p = self.target[0]
        return (p[0] + self.offset[0], p[1] + self.offset[1], p[2] + self.offset[2])

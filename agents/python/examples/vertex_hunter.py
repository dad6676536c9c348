#!/usr/bin/env python3
"""A hunter in Python: climb clear of the clutter, fly to the vertex the coordinator assigned,
keep away from every UAV and obstacle it senses. Run it in a slot of a swarmhunt run:

    swarmhunt run scenario2 --agent "hunter-1=python3 agents/python/examples/vertex_hunter.py"
"""

import math

from swarmhunt import Attitude, Hunter, attitude_for_accel, main

SPEED_GAIN = 0.8  # wanted speed per metre from the goal (1/s)
MAX_SPEED = 2.0  # m/s
VELOCITY_GAIN = 2.0  # acceleration per m/s of velocity error (1/s)
CLEAR_M = 1.6  # keep this far from other UAVs and from obstacles' surfaces (m)
PUSH = 4.0  # repulsion at contact (m/s²)
CRUISE_Z = 7.0  # below this, far from the goal, climb first (the obstacles stand 6 m tall)


def clip(v, most):
    n = math.sqrt(sum(x * x for x in v))
    return v if n <= most else [x * most / n for x in v]


class VertexHunter(Hunter):
    def __init__(self):
        super().__init__()
        self.hold_at = None

    def step(self, seen, neighbours, orders):
        p, v = seen.position, seen.velocity
        goal, goal_v = p, (0.0, 0.0, 0.0)
        if orders is not None and orders.hold:
            self.hold_at = self.hold_at or p
            goal = self.hold_at
        elif orders is not None and orders.vertex is not None:
            self.hold_at = None
            goal, goal_v = orders.vertex, orders.target[1]
        if p[2] < CRUISE_Z and math.dist(p[:2], goal[:2]) > 2.0:
            goal = (p[0], p[1], max(goal[2], CRUISE_Z + 0.5))
        err = [g - x for g, x in zip(goal, p)]
        want = [a + b for a, b in zip(clip([SPEED_GAIN * e for e in err], MAX_SPEED), goal_v)]
        accel = [VELOCITY_GAIN * (w - x) for w, x in zip(want, v)]
        for away, gap in self.closeness(seen):
            if gap < CLEAR_M:
                k = PUSH * (1.0 - max(gap, 0.0) / CLEAR_M)
                accel = [a + k * d for a, d in zip(accel, away)]
        accel = clip(accel, self.limits.max_accel_mps2)
        roll, pitch, thrust = attitude_for_accel(accel, self.limits)
        return Attitude(roll, pitch, 0.0, thrust, waypoint=goal)

    @staticmethod
    def closeness(seen):
        """(unit vector away, gap in m) to every sensed UAV and obstacle."""
        p = seen.position
        for u in seen.uavs:
            d = [a - b for a, b in zip(p, u.position)]
            n = math.sqrt(sum(x * x for x in d)) or 1e-9
            yield [x / n for x in d], n
        for o in seen.obstacles:
            c = o.center
            if o.is_cylinder:
                d = [p[0] - c[0], p[1] - c[1], 0.0]
                if p[2] > o.height_m:
                    d[2] = p[2] - o.height_m
            else:
                d = [a - b for a, b in zip(p, c)]
            n = math.sqrt(sum(x * x for x in d)) or 1e-9
            yield [x / n for x in d], n - o.radius_m


if __name__ == "__main__":
    main(VertexHunter)

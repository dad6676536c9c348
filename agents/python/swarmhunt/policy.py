"""From the env to the swarm: a policy trained in ``swarmhunt.env`` flown unchanged as a hunter
process of a live run (``swarmhunt run --agent hunter-1=...``).

:class:`PolicyHunter` is a :class:`swarmhunt.Hunter` that makes the env's observation vector of
what its process is handed (the same Rust code as the env, through ``swarmhunt._native``), asks
its policy for an acceleration and sends the env's command for it. Fly the env with
``python_agents=["hunter-1"]`` (that hunter tells its neighbours what this process tells them)
and the two give the same trajectory, to the bit, in lockstep.

    python -m swarmhunt.policy weights.npz             # a LinearPolicy saved with .save()
"""

import argparse
import math

import numpy as np

try:
    from . import _native
except ImportError as e:  # the pure-Python install
    raise ImportError(
        "swarmhunt.policy needs the compiled part swarmhunt._native: "
        f"`pip install ./agents/python ./agents/python/native` (needs Rust) ({e})"
    ) from e

from .hunter import Attitude, Hunter
from .hunter import main as _fly
from .scenario import GRAVITY


class LinearPolicy:
    """``action = clip(W · obs + b, -limit, limit)``: a small numpy policy. Evaluated in plain
    Python floats, in a fixed order, so two processes give the same bits (a BLAS dot product
    may sum in an order that depends on memory alignment)."""

    def __init__(self, W, b, limit):
        self.W = np.asarray(W, dtype=np.float64)
        self.b = np.asarray(b, dtype=np.float64)
        if self.W.ndim != 2 or self.W.shape[0] != 3 or self.b.shape != (3,):
            raise ValueError(f"LinearPolicy: W {self.W.shape}, b {self.b.shape}; want (3, obs_dim), (3,)")
        self.limit = float(limit)
        self._rows = self.W.tolist()
        self._bias = self.b.tolist()

    def __call__(self, obs):
        x = np.asarray(obs, dtype=np.float64).tolist()
        if len(x) != len(self._rows[0]):
            raise ValueError(f"LinearPolicy: observation of {len(x)}, want {len(self._rows[0])}")
        out = []
        for row, bias in zip(self._rows, self._bias):
            s = bias
            for w, v in zip(row, x):
                s += w * v
            out.append(min(max(s, -self.limit), self.limit))
        return np.array(out, dtype=np.float64)

    def save(self, path):
        np.savez(path, W=self.W, b=self.b, limit=np.float64(self.limit))

    @classmethod
    def load(cls, path):
        with np.load(path) as f:
            return cls(f["W"], f["b"], float(f["limit"]))


class PolicyHunter(Hunter):
    """A hunter process flown by ``policy`` (observation vector → acceleration, m/s²), with the
    env's observation layout (``neighbours``, ``obstacles``: as the env was made with)."""

    def __init__(self, policy, neighbours=4, obstacles=4, join=None):
        super().__init__(join)
        self.policy = policy
        self.neighbours, self.obstacles = neighbours, obstacles
        v = self.scenario["vehicle"]
        self._vehicle = (v["mass_kg"], v["max_tilt_deg"], v["max_thrust_ratio"])
        self._weight_n = v["mass_kg"] * GRAVITY

    def observe(self, seen, orders):
        """The env's observation of this tick, from the messages themselves."""
        raw = _native.observe(
            self.id,
            self.join.hunters,
            bytes(seen.raw),
            None if orders is None else bytes(orders.raw),
            neighbours=self.neighbours,
            obstacles=self.obstacles,
            weight_n=self._weight_n,
        )
        return np.frombuffer(bytearray(raw), dtype=np.float32)

    def step(self, seen, neighbours, orders):
        a = np.asarray(self.policy(self.observe(seen, orders)), dtype=np.float64)
        if a.shape != (3,) or not all(math.isfinite(x) for x in a):
            raise ValueError(f"{self.join.agent}: the policy gave {a!r}, want 3 finite numbers")
        roll, pitch, yaw, thrust = _native.command(tuple(float(x) for x in a), *self._vehicle)
        # No waypoint: the base class tells its position, as the env's python_agents do.
        return Attitude(roll, pitch, yaw, thrust)


def main():
    p = argparse.ArgumentParser(description="Fly a LinearPolicy (.npz) as this hunter process.")
    p.add_argument("weights", help="a LinearPolicy saved with .save()")
    p.add_argument("--neighbours", type=int, default=4)
    p.add_argument("--obstacles", type=int, default=4)
    args = p.parse_args()
    policy = LinearPolicy.load(args.weights)
    _fly(lambda: PolicyHunter(policy, args.neighbours, args.obstacles))


if __name__ == "__main__":
    main()


__all__ = ["LinearPolicy", "PolicyHunter"]

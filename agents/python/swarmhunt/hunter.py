"""The hunter base class: the protocol of a hunter process, so that user code is one ``step``.

Per tick (SPEC §3): the world publishes tick k; the hunter computes it from its observation of
k, its neighbours' states of k-1 and the coordinator's assignment of k-1, then publishes its
state and its command for k and wakes the world. In lockstep the world waits for that command
(up to its deadline), so the run is deterministic when ``step`` is.
"""

import ctypes
import json
import math
import os
import signal
import sys
import time
from dataclasses import dataclass

import iceoryx2 as iox2

from . import messages as m
from .run import Join, JoinError, Ports, monotonic_ns
from .scenario import Limits
from .view import Orders, Peer, Seen

#: How long a hunter waits for a tick before it checks that the world is still there (s).
WORLD_CHECK_AFTER_S = 0.2
#: Neighbour states and assignments kept, in ticks behind the tick in progress.
KEEP_TICKS = 8


@dataclass
class Attitude:
    """What ``step`` returns: the attitude command (rad, N) and, for the neighbours, where the
    hunter is heading (``waypoint``, m; its position if not given)."""

    roll: float
    pitch: float
    yaw: float
    thrust_n: float
    waypoint: tuple = None


@dataclass
class Stats:
    """``agents/hunter-<i>.json``: as a Rust hunter leaves it."""

    ticks: int = 0
    observations: int = 0
    states: int = 0
    assignments: int = 0
    rejected_ticks: int = 0

    def as_json(self):
        rejected = self.observations + self.states + self.assignments + self.rejected_ticks
        return {
            "ticks": self.ticks,
            "rejected": rejected,
            "rejected_by_port": {
                "observations": self.observations,
                "states": self.states,
                "assignments": self.assignments,
                "ticks": self.rejected_ticks,
            },
        }


def _die_with_parent():
    """Asks Linux to kill this process when its parent (the launcher) dies, as the launcher's
    own agents do: a killed launcher leaves no hunter flying."""
    try:
        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _finite(*values):
    return all(math.isfinite(v) for v in values)


def _one_way(sent_ns):
    """``now - sent`` on the shared clock; 0 when the stamp is missing or implausible."""
    now = monotonic_ns()
    if sent_ns > 0 and now >= sent_ns and now - sent_ns < 60_000_000_000:
        return now - sent_ns
    return 0


class Hunter:
    """A hunter process of a swarmhunt run. Subclass it, write :meth:`step`, call :meth:`run`."""

    def __init__(self, join=None):
        self.join = join or Join.from_env()
        agent = self.join.agent
        if not agent.startswith("hunter-") or not agent[7:].isdigit():
            raise JoinError(f"{agent}: a Hunter runs as hunter-<i>")
        self.id = int(agent[7:])
        if self.id >= self.join.hunters:
            raise JoinError(f"{agent}: the run has {self.join.hunters} hunters")
        self.scenario = self.join.scenario()
        self.limits = Limits.of(self.scenario)
        self._say_what_is_left_out()
        self.stats = Stats()
        self._stop = False
        self._heartbeat = 0
        self._states = {}  # hunter j -> {tick: HunterState}
        self._orders = []  # Assignments, oldest first
        self._assign_delivery_ns = 0
        self._warned_non_finite = False

    def _say_what_is_left_out(self):
        """The scenario's keys a Rust hunter applies on its own side and this base class does
        not: said once, on stderr (agents/<agent>.log)."""
        links = self.scenario.get("links", {})
        if any(links.get(k, 0) for k in ("state_loss", "state_delay_s", "assign_loss", "assign_delay_s")):
            print(
                f"warning: {self.join.agent}: [links] loss and delay are applied by a Rust hunter "
                "as it receives; this hunter hears every state and assignment at once",
                file=sys.stderr,
            )
        me = self.scenario["hunters"][self.id]
        if me.get("compute_delay_ms", 0):
            print(f"warning: {self.join.agent}: hunters[{self.id}].compute_delay_ms is not applied", file=sys.stderr)

    # -- what a user writes ------------------------------------------------------------------

    def step(self, seen, neighbours, orders):
        """The decision for one tick: ``seen`` (:class:`Seen`, this hunter's observation),
        ``neighbours`` (:class:`Peer` list, their states of the tick before) and ``orders``
        (:class:`Orders` of the coordinator, or None before its first). Returns an
        :class:`Attitude`."""
        raise NotImplementedError

    # -- the protocol ------------------------------------------------------------------------

    def run(self):
        """Joins the run, flies until it ends, leaves the statistics; returns the exit code."""
        _die_with_parent()
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, self._on_signal)
        try:
            self.join.check_wire()
            self._open()
            self._loop()
        except JoinError as e:
            print(f"error: {self.join.agent}: {e}", file=sys.stderr)
            return 1
        self._write_stats()
        return 0

    def _on_signal(self, *_):
        self._stop = True

    def _open(self):
        p = Ports(self.join)
        self._ports = p
        inbox = p.event("world/inbox")
        self._inbox = inbox.notifier_builder().create()
        tick = p.pubsub("world/tick", m.TickMsg)
        self._tick = tick.subscriber_builder().create()
        self._tick_wake = p.event("world/tick").listener_builder().create()
        self._obs = p.pubsub(f"world/obs/{self.id}", m.Observation).subscriber_builder().create()
        self._states_in = []
        for j in range(self.join.hunters):
            s = p.pubsub(f"hunter/{j}/state", m.HunterState)
            if j == self.id:
                self._state_out = s.publisher_builder().create()
            else:
                self._states_in.append((j, s.subscriber_builder().create()))
        self._cmd = p.pubsub(f"hunter/{self.id}/cmd", m.Command).publisher_builder().create()
        self._assign = p.pubsub("coord/assign", m.Assignment).subscriber_builder().create()
        self._hello = p.pubsub("run/hello", m.Hello).publisher_builder().create()
        print(
            f"{self.join.agent} joined run {self.join.run_id} ({self.join.hunters} hunters, "
            f"{self.join.ticks} ticks, pid {os.getpid()})",
            file=sys.stderr,
        )

    def _wake_world(self, event_id):
        self._inbox.notify_with_custom_event_id(iox2.EventId.new(event_id))

    def _say_hello(self):
        self._hello.send_copy(m.Hello(role=m.ROLE_HUNTER, id=self.id, pid=os.getpid()))
        self._wake_world(m.EVENT_HELLO)

    @staticmethod
    def _drain(sub, payload):
        out = []
        while True:
            sample = sub.receive()
            if sample is None:
                return out
            out.append(payload.from_buffer_copy(sample.payload().contents))

    def _newest_tick(self, wait_s):
        ticks = self._drain(self._tick, m.TickMsg)
        if not ticks:
            self._tick_wake.timed_wait(iox2.Duration.from_secs_f64(wait_s))
            ticks = self._drain(self._tick, m.TickMsg)
        return ticks[-1] if ticks else None

    def _loop(self):
        last, started = None, False
        quiet_since = time.monotonic()
        # Once at least, even if a tick is there already: the hello tells the world a new
        # process has taken this slot over.
        self._say_hello()
        while not self._stop:
            t = self._newest_tick(0.1 if started else 0.02)
            if t is None:
                if not started:
                    self._say_hello()
                elif time.monotonic() - quiet_since >= WORLD_CHECK_AFTER_S:
                    if not self._ports.world_alive():
                        raise JoinError("the world is gone; stopping")
                    quiet_since = time.monotonic()
                continue
            if t.run_state == m.RUN_HOLDING:
                continue
            fresh = _finite(t.sim_time_s) and t.tick <= self.join.ticks
            fresh = fresh and (last is None or t.tick > last)
            if not (fresh or t.run_state == m.RUN_STOPPING):
                self.stats.rejected_ticks += 1
                continue
            last, started = t.tick, True
            quiet_since = time.monotonic()
            if t.run_state == m.RUN_STOPPING:
                return
            self._on_tick(t)

    def _absorb(self, k):
        lo, hi = max(k - KEEP_TICKS, 0), k + 1
        for j, sub in self._states_in:
            for s in self._drain(sub, m.HunterState):
                ok = s.id == j and lo <= s.tick <= hi
                ok = ok and _finite(*s.position, *s.velocity, *s.next_waypoint)
                if not ok:
                    self.stats.states += 1
                    continue
                kept = self._states.setdefault(j, {})
                kept[s.tick] = s
                for old in [x for x in kept if x < lo]:
                    del kept[old]
        for a in self._drain(self._assign, m.Assignment):
            newer = not self._orders or a.tick > self._orders[-1].tick
            flags = (a.go, a.valid, a.target_valid)
            ok = newer and lo <= a.tick <= hi and a.n_hunters == self.join.hunters
            ok = ok and all(f <= 1 for f in flags)
            ok = ok and _finite(*a.target_position, *a.target_velocity)
            ok = ok and all(_finite(*a.offsets[i]) for i in range(self.join.hunters))
            if not ok:
                self.stats.assignments += 1
                continue
            # A restarted coordinator still gathering states: keep flying the last orders.
            if a.valid == 1:
                self._orders.append(a)
                del self._orders[:-4]

    def _observation(self, k):
        obs = self._drain(self._obs, m.Observation)
        if not obs:
            return None
        o = obs[-1]
        ok = o.tick == k and o.hunter_id == self.id and o.target_visible <= 1
        ok = ok and o.n_uavs <= len(o.uavs) and o.n_obstacles <= len(o.obstacles)
        ok = ok and _finite(*o.position, *o.velocity, *o.attitude, o.thrust_n)
        if not ok:
            self.stats.observations += 1
            return None
        return o

    def _on_tick(self, t):
        k = t.tick
        # The tick and the observation (published just before it) are delivered on this
        # wake-up: stamped now, not when the hunter gets round to them.
        tick_delivery = _one_way(t.t_send_ns)
        t0 = monotonic_ns()
        o = self._observation(k)
        obs_delivery = _one_way(o.t_send_ns) if o is not None else 0
        self._absorb(k)
        if o is None:
            return
        seen = Seen.of(o)
        neighbours = []
        for j, kept in sorted(self._states.items()):
            before = [x for x in kept if x < k]
            if before:
                neighbours.append(Peer.of(kept[max(before)]))
        orders = next((a for a in reversed(self._orders) if a.tick < k), None)
        # Not a delivery: the orders wait in their queue until a tick wakes the hunter (the
        # world, which they wake, measures their delivery). How old the orders flown are.
        self._assign_delivery_ns = _one_way(orders.t_send_ns) if orders is not None else 0
        orders = Orders.of(orders, self.id) if orders is not None else None
        t1 = monotonic_ns()
        decision = self.step(seen, neighbours, orders)
        t2 = monotonic_ns()
        self._publish(k, o, decision, orders, (t1 - t0, t2 - t1), (tick_delivery, obs_delivery))
        self.stats.ticks += 1

    def _limited(self, d):
        """The command cut to the vehicle's limits; a non-finite number goes out as it is (the
        world rejects it and counts it, as it would a Rust hunter's)."""
        values = (d.roll, d.pitch, d.yaw, d.thrust_n)
        if not _finite(*values):
            if not self._warned_non_finite:
                print(f"warning: {self.join.agent}: step returned {values}", file=sys.stderr)
                self._warned_non_finite = True
            return values
        tilt = self.limits.max_tilt_rad
        return (
            min(max(d.roll, -tilt), tilt),
            min(max(d.pitch, -tilt), tilt),
            d.yaw,
            min(max(d.thrust_n, 0.0), self.limits.max_thrust_n),
        )

    def _publish(self, k, o, decision, orders, stages, stamps):
        self._heartbeat += 1
        waypoint = decision.waypoint if decision.waypoint is not None else tuple(o.position)
        state = m.HunterState(
            id=self.id,
            epoch=(orders.epoch if orders else 0) & 0xFFFF_FFFF,
            tick=k,
            heartbeat=self._heartbeat,
        )
        state.position[:] = list(o.position)
        state.velocity[:] = list(o.velocity)
        state.next_waypoint[:] = [float(x) for x in waypoint]
        state.t_send_ns = monotonic_ns()
        self._state_out.send_copy(state)
        roll, pitch, yaw, thrust = self._limited(decision)
        cmd = m.Command(
            id=self.id,
            pid=os.getpid(),
            tick=k,
            roll=roll,
            pitch=pitch,
            yaw=yaw,
            thrust_n=thrust,
        )
        cmd.stage_ns[m.STAGE_SENSING] = max(stages[0], 0)
        cmd.stage_ns[m.STAGE_PLANNING] = max(stages[1], 0)
        # The one-way latencies this hunter saw, for the world's latency.json.
        cmd.tick_delivery_ns, cmd.obs_delivery_ns = stamps
        cmd.assign_delivery_ns, self._assign_delivery_ns = self._assign_delivery_ns, 0
        cmd.t_send_ns = monotonic_ns()
        self._cmd.send_copy(cmd)
        self._wake_world(m.EVENT_COMMAND)

    def _write_stats(self):
        path = os.path.join(self.join.run_dir, "agents", f"{self.join.agent}.json")
        os.makedirs(os.path.dirname(path), exist_ok=True)
        tmp = path + ".tmp"
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(self.stats.as_json(), f, indent=2)
        os.replace(tmp, path)


def main(cls):
    """Runs hunter class ``cls`` as this process and exits with its code."""
    try:
        hunter = cls()
    except JoinError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    sys.exit(hunter.run())


__all__ = ["Attitude", "Hunter", "main"]

#!/usr/bin/env python3
"""A coordinator in Python for the end-to-end tests: every tick, every hunter on a fixed
horizontal ring around the target (no Hungarian, no gate). It speaks the coordinator's side of
the wire with the package's ports and messages."""

import math
import os
import sys

import iceoryx2 as iox2

from swarmhunt import Join
from swarmhunt import messages as m
from swarmhunt.run import Ports, monotonic_ns


def main():
    join = Join.from_env()
    join.check_wire()
    n = join.hunters
    radius = join.scenario()["formation"]["radius_m"]
    p = Ports(join)
    inbox = p.event("world/inbox").notifier_builder().create()
    ticks = p.pubsub("world/tick", m.TickMsg).subscriber_builder().create()
    wake = p.event("world/tick").listener_builder().create()
    target = p.pubsub("world/target", m.TargetMsg).subscriber_builder().create()
    assign = p.pubsub("coord/assign", m.Assignment).publisher_builder().create()
    hello = p.pubsub("run/hello", m.Hello).publisher_builder().create()
    print(f"coordinator joined run {join.run_id} (resume: {join.resume})", file=sys.stderr)

    def say_hello():
        hello.send_copy(m.Hello(role=m.ROLE_COORDINATOR, id=0, pid=os.getpid()))
        inbox.notify_with_custom_event_id(iox2.EventId.new(m.EVENT_HELLO))

    def newest(sub, payload):
        last = None
        while (s := sub.receive()) is not None:
            last = payload.from_buffer_copy(s.payload().contents)
        return last

    say_hello()
    last, seen_target = None, None
    while True:
        t = newest(ticks, m.TickMsg)
        if t is None:
            wake.timed_wait(iox2.Duration.from_millis(20))
            if last is None:
                say_hello()
            continue
        if t.run_state == m.RUN_STOPPING:
            return 0
        if t.run_state == m.RUN_HOLDING or (last is not None and t.tick <= last):
            continue
        last, got = t.tick, monotonic_ns()
        seen_target = newest(target, m.TargetMsg) or seen_target
        a = m.Assignment(tick=t.tick, epoch=1, go=1, n_hunters=n, valid=1)
        if seen_target is not None:
            a.target_valid = 1
            a.target_position[:] = list(seen_target.position)
            a.target_velocity[:] = list(seen_target.velocity)
        for i in range(n):
            angle = 2.0 * math.pi * i / n
            a.live[i] = 1
            a.offsets[i][:] = [radius * math.cos(angle), radius * math.sin(angle), 0.0]
        a.compute_ns = monotonic_ns() - got
        a.t_send_ns = monotonic_ns()
        assign.send_copy(a)
        inbox.notify_with_custom_event_id(iox2.EventId.new(m.EVENT_ASSIGNMENT))


if __name__ == "__main__":
    sys.exit(main())

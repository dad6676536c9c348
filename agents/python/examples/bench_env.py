#!/usr/bin/env python3
"""How fast swarmhunt.env steps: hunter-steps per second (one hunter, one control period) for
teams of 4, 8 and 20, one process on one core, with learned actions (a stand-in policy: the
expert's action plus noise, so episodes last as a trained policy's would) and with the built-in
hunters' own (``EXPERT``); and several
environments stepped in turn from one process. Build the extension in release first:

    pip install ./agents/python ./agents/python/native      # a release build
    taskset -c 0 python agents/python/examples/bench_env.py

Every step computes every built-in hunter (PSO*, flocking, the cascade PI): their decisions are
the expert actions and their states are what the neighbours and the coordinator hear.
"""

import argparse
import time

import numpy as np

from swarmhunt.env import EXPERT, parallel_env

TEAMS = [("scenario2", 4), ("team-8", 8), ("team-20", 20)]


def bench(envs, steps, learned, rng):
    """Steps every env of ``envs`` in turn until ``steps`` env steps are done; hunter-steps/s."""
    for e in envs:
        e.reset(seed=int(rng.integers(1 << 31)))
    hunter_steps, done = 0, 0
    start = time.perf_counter()
    while done < steps:
        for e in envs:
            if not e.agents:
                e.reset(seed=int(rng.integers(1 << 31)))
            if learned:
                expert = e.expert_actions()
                noise = rng.normal(0.0, 0.3, size=(len(e.agents), 3))
                actions = {a: expert[a] + noise[k] for k, a in enumerate(e.agents)}
            else:
                actions = {a: EXPERT for a in e.agents}
            hunter_steps += len(e.agents)
            e.step(actions)
            done += 1
    return hunter_steps / (time.perf_counter() - start)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=3000, help="env steps per measurement")
    p.add_argument("--envs", type=int, default=4, help="environments stepped in turn, last table")
    args = p.parse_args()
    rng = np.random.default_rng(0)
    print(f"{'scenario':<10} {'hunters':>7} {'learned':>14} {'expert':>14}   (hunter-steps/s)")
    for scenario, n in TEAMS:
        env = parallel_env(scenario, stop_at_capture=False)
        assert len(env.possible_agents) == n
        learned = bench([env], args.steps, True, rng)
        expert = bench([env], args.steps, False, rng)
        print(f"{scenario:<10} {n:>7} {learned:>14,.0f} {expert:>14,.0f}")
    envs = [parallel_env("scenario2", stop_at_capture=False) for _ in range(args.envs)]
    several = bench(envs, args.steps, True, rng)
    print(f"{args.envs} x scenario2 in turn, learned: {several:,.0f} hunter-steps/s")


if __name__ == "__main__":
    main()

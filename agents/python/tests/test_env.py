"""swarmhunt.env against PettingZoo's and Gymnasium's own checks, the CLI's in-process run, a
second process, and bad arguments. Run by tests/e2e/learn_env.rs (which builds the extension
with maturin and passes the swarmhunt binary as SWARMHUNT_BIN); by hand:

    pip install ./agents/python ./agents/python/native && pytest agents/python/tests
"""

import hashlib
import os
import subprocess
import sys
import tempfile

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test

from swarmhunt.env import EXPERT, parallel_env, single_agent_env

#: scenario2, a clutter family (walking cylinders, `[randomise]`) and a 20-hunter team.
SCENARIOS = ["scenario2", "clutter-move05", "team-20"]


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_pettingzoo_parallel_api(scenario):
    parallel_api_test(parallel_env(scenario, seed=11), num_cycles=1000)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_pettingzoo_seed(scenario):
    parallel_seed_test(lambda: parallel_env(scenario, seed=11))


def test_a_family_draws_per_seed_and_repeats_a_seed():
    env = parallel_env("clutter-move05")
    first = env.reset(seed=5)[0]["hunter-0"]
    other = env.reset(seed=6)[0]["hunter-0"]
    again = env.reset(seed=5)[0]["hunter-0"]
    assert first.tobytes() == again.tobytes()
    assert first.tobytes() != other.tobytes(), "the jittered starts did not change with the seed"


def test_reset_without_a_seed_flies_the_constructors_first_then_the_next():
    env = parallel_env("clutter-move05", seed=30)
    env.reset()
    assert env.core.seed == 30
    env.reset()
    assert env.core.seed == 31
    env.reset(seed=5)
    env.reset()
    assert env.core.seed == 6
    first = parallel_env("clutter-move05", seed=30).reset()[0]["hunter-0"]
    assert first.tobytes() == parallel_env("clutter-move05").reset(seed=30)[0]["hunter-0"].tobytes()


def test_gymnasium_single_agent_wrapper_passes_check_env():
    env = single_agent_env("scenario2", hunter=1, seed=4)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=4)
    assert env.observation_space.contains(obs)


def test_the_spaces_are_documented_sizes():
    env = parallel_env("scenario2", neighbours=3, obstacles=2)
    names = env.obs_names
    assert env.observation_space("hunter-0").shape == (len(names),)
    assert len(names) == 10 + 8 + 7 + 3 * 8 + 2 * 10
    assert names[:3] == ["own.x", "own.y", "own.z"] and names[-1] == "obstacle[1].radius"
    box = env.action_space("hunter-0")
    assert box.shape == (3,) and box.dtype == np.float64
    assert np.all(box.high == env.core.accel_limit) and np.all(box.low == -env.core.accel_limit)


def fly_expert(scenario, seed):
    env = parallel_env(scenario, seed=seed, stop_at_capture=False, record=True)
    env.reset(seed=seed)
    steps = 0
    while env.agents:
        _, _, _, _, infos = env.step(env.expert_actions())
        steps += 1
    return env, steps, infos


@pytest.mark.parametrize("scenario,seed", [("scenario2", 3), ("clutter-move05", 8)])
def test_the_expert_flies_the_cli_inproc_run_to_the_bit(scenario, seed):
    binary = os.environ.get("SWARMHUNT_BIN")
    if not binary:
        pytest.skip("SWARMHUNT_BIN (the swarmhunt binary) not given")
    env, steps, infos = fly_expert(scenario, seed)
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "run")
        cmd = [binary, "run", scenario, "--transport", "inproc", "--seed", str(seed)]
        cmd += ["--out", out, "-q", "--no-report"]
        subprocess.run(cmd, check=True, capture_output=True, timeout=300)
        with open(os.path.join(out, "trajectory.csv"), encoding="utf-8") as f:
            cli = f.read()
    mine = env.trajectory_csv()
    assert steps == env.core.ticks
    first_difference = next(
        (i for i, (a, b) in enumerate(zip(mine.splitlines(), cli.splitlines())) if a != b), None
    )
    assert first_difference is None, (
        f"row {first_difference}: env {mine.splitlines()[first_difference]!r} "
        f"cli {cli.splitlines()[first_difference]!r}"
    )
    assert mine == cli
    assert infos["hunter-0"]["metrics"]["sim_time_s"] > 0


def test_the_expert_sentinel_flies_the_same_commands_as_the_expert_actions():
    a, _, _ = fly_expert("scenario2", 3)
    env = parallel_env("scenario2", seed=3, stop_at_capture=False, record=True)
    env.reset(seed=3)
    while env.agents:
        env.step({agent: EXPERT for agent in env.agents})
    assert env.trajectory_csv() == a.trajectory_csv()


DIGEST = r"""
import hashlib, sys
import numpy as np
from swarmhunt.env import parallel_env
scenario, seed, steps = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
env = parallel_env(scenario, seed=seed)
obs, _ = env.reset(seed=seed)
rng = np.random.default_rng(seed)
h = hashlib.sha256()
for _ in range(steps):
    for a in sorted(obs):
        h.update(a.encode()); h.update(obs[a].tobytes())
    if not env.agents:
        break
    actions = {a: rng.uniform(-2.0, 2.0, size=3) + np.array([0.0, 0.0, 0.5]) for a in env.agents}
    obs, rewards, _, _, _ = env.step(actions)
    for a in sorted(rewards):
        h.update(np.float64(rewards[a]).tobytes())
print(h.hexdigest())
"""


def test_same_seed_same_actions_same_observations_across_two_processes():
    run = lambda seed: subprocess.run(  # noqa: E731
        [sys.executable, "-c", DIGEST, "clutter-move05", str(seed), "300"],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    ).stdout.strip()
    first, second = run(21), run(21)
    assert len(first) == 64
    assert first == second
    assert run(22) != first


def vertex_seeker(env):
    """A hand-made LinearPolicy: towards the assigned vertex, damped."""
    from swarmhunt.policy import LinearPolicy

    names = env.obs_names
    W = np.zeros((3, len(names)))
    for j, axis in enumerate("xyz"):
        W[j, names.index(f"vertex.d{axis}")] = 1.5
        W[j, names.index(f"own.v{axis}")] = -2.0
    return LinearPolicy(W, [0.0, 0.0, 0.0], env.core.accel_limit)


def fly_policy(scenario, seed, python_agents):
    """hunter-1 flown by :func:`vertex_seeker`, the others by their built-in hunters."""
    env = parallel_env(scenario, seed=seed, stop_at_capture=False, record=True, python_agents=python_agents)
    policy = vertex_seeker(env)
    obs, _ = env.reset(seed=seed)
    while env.agents:
        actions = {a: EXPERT for a in env.agents}
        if "hunter-1" in env.agents:
            actions["hunter-1"] = policy(obs["hunter-1"])
        obs, _, _, _, _ = env.step(actions)
    return env, policy


def test_a_policy_flies_the_same_in_the_env_and_as_a_hunter_process_of_a_swarm():
    binary = os.environ.get("SWARMHUNT_BIN")
    if not binary:
        pytest.skip("SWARMHUNT_BIN (the swarmhunt binary) not given")
    # Noisy sensing: a Python process tells its neighbours its sensed state, a built-in hunter
    # its filtered one, and here the neighbours notice.
    scenario, seed = "noisy-clutter", 5
    env, policy = fly_policy(scenario, seed, ["hunter-1"])
    mine = env.trajectory_csv()
    with tempfile.TemporaryDirectory() as tmp:
        weights = os.path.join(tmp, "policy.npz")
        policy.save(weights)
        out = os.path.join(tmp, "run")
        agent = f"hunter-1={sys.executable} -m swarmhunt.policy {weights}"
        cmd = [binary, "run", scenario, "--seed", str(seed), "--agent", agent]
        cmd += ["--out", out, "-q", "--no-report"]
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stderr[-3000:]
        with open(os.path.join(out, "trajectory.csv"), encoding="utf-8") as f:
            swarm = f.read()
    rows = lambda text, who: [r for r in text.splitlines() if f",{who}," in r]  # noqa: E731
    assert len(rows(mine, "hunter-1")) == env.core.ticks + 1
    first = next(
        (i for i, (a, b) in enumerate(zip(rows(mine, "hunter-1"), rows(swarm, "hunter-1"))) if a != b), None
    )
    assert first is None, f"tick {first}: env {rows(mine, 'hunter-1')[first]!r} swarm {rows(swarm, 'hunter-1')[first]!r}"
    assert mine == swarm
    # The policy did fly it, and not as the built-in hunter does.
    expert, _, _ = fly_expert(scenario, seed)
    assert rows(expert.trajectory_csv(), "hunter-1") != rows(mine, "hunter-1")
    # Without python_agents the env's hunter-1 tells the built-in hunter's state, and the
    # swarm's run is not the env's.
    other, _ = fly_policy(scenario, seed, [])
    assert other.trajectory_csv() != swarm


def test_learned_actions_change_the_flight():
    env = parallel_env("scenario2", seed=2)
    obs, _ = env.reset(seed=2)
    up = {a: np.array([0.0, 0.0, 3.0]) for a in env.agents}
    for _ in range(10):
        obs, _, _, _, _ = env.step(up)
    names = env.obs_names
    z, vz = names.index("own.z"), names.index("own.vz")
    assert all(obs[a][vz] > 0.5 and obs[a][z] > 0.2 for a in obs), obs["hunter-0"][:6]


def test_rewards_follow_the_weights():
    base = parallel_env("scenario2", seed=2, reward={"progress": 0.0, "downwash": 0.0, "time": -1.0})
    base.reset(seed=2)
    _, r, _, _, _ = base.step(base.expert_actions())
    assert all(v == -1.0 for v in r.values()), r
    shaped = parallel_env("scenario2", seed=2, reward={"time": 0.0, "downwash": 0.0})
    shaped.reset(seed=2)
    total = {a: 0.0 for a in shaped.agents}
    for _ in range(100):
        _, r, _, _, _ = shaped.step(shaped.expert_actions())
        for a in r:
            total[a] += r[a]
    # The built-in hunters close in on their vertices: progress is positive.
    assert all(v > 0.0 for v in total.values()), total


def test_a_crash_terminates_its_hunter_only():
    weights = {"crash": -5.0, "time": 0.0, "progress": 0.0, "downwash": 0.0}
    env = parallel_env("scenario2", seed=2, reward=weights)
    obs, _ = env.reset(seed=2)
    names = env.obs_names
    o = names.index("obstacle[0].mask")
    crashed = None
    for _ in range(200):
        actions = env.expert_actions()
        mine = obs["hunter-0"]
        # Into the nearest obstacle it senses (against its surface's normal), else towards them.
        if mine[o] > 0:
            actions["hunter-0"] = -5.0 * mine[o + 2 : o + 5].astype(np.float64)
        else:
            actions["hunter-0"] = np.array([-3.0, -3.0, 1.0])
        obs, r, terms, _, infos = env.step(actions)
        if terms.get("hunter-0"):
            crashed = (r["hunter-0"], infos["hunter-0"]["status"])
            break
    assert crashed is not None, "hunter-0 never crashed"
    assert crashed[1] == "crashed" and crashed[0] <= -5.0, crashed
    assert "hunter-0" not in env.agents and "hunter-1" in env.agents
    assert "hunter-0" not in env.step(env.expert_actions())[0]


def test_capture_terminates_everyone():
    env = parallel_env("scenario2", seed=3)
    env.reset(seed=3)
    while env.agents:
        _, r, terms, truncs, infos = env.step(env.expert_actions())
    assert all(terms.values()) and not any(truncs.values())
    assert infos["hunter-0"]["metrics"]["captured"]
    assert env.core.tick < env.core.ticks


@pytest.mark.parametrize(
    "make,match",
    [
        (lambda: parallel_env("no-such-scenario"), "no such file and not a built-in scenario"),
        (lambda: parallel_env("scenario2", set=["vehicle.no_such_key=1"]), "no_such_key"),
        (lambda: parallel_env("scenario2", set=["oops"]), "oops"),
        (lambda: parallel_env("scenario2", reward={"speed": 1.0}), "unknown weight"),
        (lambda: parallel_env("scenario2", reward={"time": float("nan")}), "not finite"),
        (lambda: parallel_env("scenario2", seed=-1), "seed"),
        (lambda: parallel_env("scenario2", neighbours=-1), "neighbours"),
        (lambda: single_agent_env("scenario2", hunter=9), "4 hunters"),
    ],
)
def test_bad_arguments_raise_a_value_error_naming_them(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize(
    "action,match",
    [
        (np.zeros(2), r"shape \(2,\)"),
        (np.zeros((3, 1)), r"shape \(3, 1\)"),
        (np.array([0.0, np.nan, 0.0]), "not finite"),
        (np.array([np.inf, 0.0, 0.0]), "not finite"),
        ("fast", "not an array"),
    ],
)
def test_bad_actions_raise_a_value_error_naming_the_agent(action, match):
    env = parallel_env("scenario2", seed=1)
    env.reset(seed=1)
    actions = env.expert_actions()
    actions["hunter-2"] = action
    with pytest.raises(ValueError, match=match) as e:
        env.step(actions)
    assert "hunter-2" in str(e.value)
    # Nothing was applied: the env still steps.
    env.step(env.expert_actions())


def test_missing_and_unknown_agents_are_named():
    env = parallel_env("scenario2", seed=1)
    env.reset(seed=1)
    actions = env.expert_actions()
    del actions["hunter-3"]
    with pytest.raises(ValueError, match="no action for hunter-3"):
        env.step(actions)
    actions = env.expert_actions()
    actions["hunter-7"] = np.zeros(3)
    with pytest.raises(ValueError, match="unknown agent 'hunter-7'"):
        env.step(actions)


def test_the_native_engine_checks_its_own_arguments():
    core = parallel_env("scenario2", seed=1).core
    with pytest.raises(ValueError, match="bytes"):
        core.step(b"\0" * 7, [False] * 4)
    with pytest.raises(ValueError, match="flags"):
        core.step(np.zeros(12).tobytes(), [False] * 3)
    with pytest.raises(ValueError, match="not finite"):
        core.step(np.full(12, np.nan).tobytes(), [False] * 4)
    with pytest.raises(ValueError, match="hunter-9"):
        core.status(9)


def test_stepping_past_the_end_is_an_error():
    env = parallel_env("fig21", seed=1, stop_at_capture=False)
    env.reset(seed=1)
    while env.agents:
        env.step({a: EXPERT for a in env.agents})
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    with pytest.raises(RuntimeError, match="reset"):
        env.core.step(np.zeros(12).tobytes(), [True] * 4)


def test_without_the_compiled_part_the_import_says_how_to_get_it():
    code = "import sys; sys.modules['swarmhunt._native'] = None; import swarmhunt.env"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode != 0
    assert "pip install ./agents/python ./agents/python/native" in out.stderr, out.stderr
    # The agent door needs nothing compiled.
    code = "import sys; sys.modules['swarmhunt._native'] = None; import swarmhunt; print(swarmhunt.Hunter)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr


def test_digest_is_stable_within_a_process():
    # The same as the two processes, here: a sanity check that the script flies something.
    env = parallel_env("scenario2", seed=1)
    obs, _ = env.reset(seed=1)
    h = hashlib.sha256(obs["hunter-0"].tobytes()).hexdigest()
    obs, _ = env.reset(seed=1)
    assert hashlib.sha256(obs["hunter-0"].tobytes()).hexdigest() == h


# -- faults: a hunter's process killed mid-episode ([[faults]], --kill, env.kill) --------------

#: hunter-1 killed at 5 s (tick 50 of scenario2).
KILL = ["hunter-1@5"]


def fly_faults(seed=3, actions=None, **kwargs):
    """One episode of scenario2 to its duration, recording; returns the env and, per step, the
    agents after it and the dicts it returned."""
    env = parallel_env("scenario2", seed=seed, stop_at_capture=False, record=True, **kwargs)
    env.reset(seed=seed)
    steps = []
    while env.agents:
        a = env.expert_actions() if actions is None else actions(env)
        out = env.step(a)
        steps.append((list(env.agents), out))
    return env, steps


def test_a_killed_hunter_leaves_at_its_tick_and_the_failsafe_flies_its_drone():
    env, steps = fly_faults(faults=KILL)
    # The step that closes tick 49 opens tick 50, where the kill is: that step is its last.
    for n, (agents, (obs, _, terms, _, infos)) in enumerate(steps[:60], start=1):
        if n < 50:
            assert "hunter-1" in agents and not terms["hunter-1"], n
        elif n == 50:
            assert terms["hunter-1"] and infos["hunter-1"]["status"] == "failsafe"
            assert infos["hunter-1"]["killed"] and "hunter-1" not in agents
            assert agents == ["hunter-0", "hunter-2", "hunter-3"]
        else:
            assert "hunter-1" not in obs and "hunter-1" not in terms, n
    assert len(steps) == env.core.ticks
    # The world's failsafe flew it (hover, then descend and land), as it flies a lost hunter's.
    statuses = [r.rsplit(",", 1)[1] for r in env.trajectory_csv().splitlines() if ",hunter-1," in r]
    seen = [s for i, s in enumerate(statuses) if i == 0 or s != statuses[i - 1]]
    # Whether it lands or is hit on its way down depends on the flight (the swarm's run of this
    # fault flies the same, see test_faults_fly_as_in_a_multi_process_swarm); it ends one or the
    # other. Tick 50's row is written before the kill.
    assert seen[:2] == ["alive", "failsafe"] and seen[2:] in (["landed"], ["crashed"]), seen
    assert statuses.index("failsafe") == 51
    assert env.core.gone() == [False, True, False, False]
    # The coordinator re-formed the three others: before the kill the flight is the faultless
    # run's, row for row; after it the others fly elsewhere.
    clean, _ = fly_faults()
    rows = lambda e: e.trajectory_csv().splitlines()  # noqa: E731
    first = next(i for i, (a, b) in enumerate(zip(rows(env), rows(clean))) if a != b)
    assert int(rows(env)[first].split(",")[1]) == 51, rows(env)[first]
    late = lambda e, who: [r for r in rows(e) if f",{who}," in r][100]  # noqa: E731
    assert late(env, "hunter-0") != late(clean, "hunter-0")
    assert env.metrics()["captured"]


def test_pettingzoo_parallel_api_with_a_kill():
    parallel_api_test(parallel_env("scenario2", seed=11, faults=["hunter-1@3"]), num_cycles=1000)
    parallel_seed_test(lambda: parallel_env("scenario2", seed=11, faults=["hunter-1@3"]))


def test_an_episode_with_a_kill_repeats_for_its_seed():
    def noisy(env):
        rng = np.random.default_rng(env.core.tick)
        return {a: e + rng.normal(0, 0.5, 3) for a, e in env.expert_actions().items()}

    a, steps_a = fly_faults(seed=4, actions=noisy, faults=KILL)
    b, steps_b = fly_faults(seed=4, actions=noisy, faults=KILL)
    assert a.trajectory_csv() == b.trajectory_csv()
    assert [s[0] for s in steps_a] == [s[0] for s in steps_b]
    c, _ = fly_faults(seed=5, actions=noisy, faults=KILL)
    assert c.trajectory_csv() != a.trajectory_csv()


def test_a_respawned_hunter_comes_back_at_its_tick():
    env, steps = fly_faults(faults=[{"agent": "hunter-1", "at_s": 5.0, "respawn_after_s": 3.0}])
    gone = [n for n, (agents, _) in enumerate(steps[:-1], start=1) if "hunter-1" not in agents]
    # Out after the step that opened tick 50, back after the one that opened tick 80.
    assert gone == list(range(50, 80)), (gone[0], gone[-1])
    agents, (obs, rew, terms, truncs, infos) = steps[79]
    assert "hunter-1" in agents and "hunter-1" in obs
    assert rew["hunter-1"] == 0.0 and not terms["hunter-1"] and not truncs["hunter-1"]
    assert not infos["hunter-1"]["killed"]
    # A new hunter process took over its drone: the failsafe's until its first command is in.
    assert infos["hunter-1"]["status"] == "failsafe"
    assert steps[80][1][4]["hunter-1"]["status"] == "alive"
    assert len(steps) == env.core.ticks and set(steps[-1][1][3]) == set(env.possible_agents)
    # The run's default respawn (--respawn-after) gives the same.
    same, _ = fly_faults(faults=KILL, respawn_after_s=3.0)
    assert same.trajectory_csv() == env.trajectory_csv()


def test_kill_mid_episode_is_a_kill_at_the_next_tick():
    env = parallel_env("scenario2", seed=3, stop_at_capture=False, record=True)
    env.reset(seed=3)
    for _ in range(49):
        env.step(env.expert_actions())
    env.kill("hunter-1", respawn_after_s=3.0)
    _, _, terms, _, _ = env.step(env.expert_actions())
    assert terms["hunter-1"] and "hunter-1" not in env.agents
    with pytest.raises(ValueError, match="not in the episode"):
        env.kill("hunter-1")
    while env.agents:
        env.step(env.expert_actions())
    planned, _ = fly_faults(faults=[{"agent": "hunter-1", "at_s": 5.0, "respawn_after_s": 3.0}])
    assert env.trajectory_csv() == planned.trajectory_csv()
    env.reset(seed=3)
    with pytest.raises(ValueError, match="unknown agent"):
        env.kill("hunter-9")
    with pytest.raises(ValueError, match="respawn_after_s"):
        env.kill("hunter-0", respawn_after_s=-1)


@pytest.mark.parametrize(
    "faults,match",
    [
        (["world@5"], "world"),
        (["hunter-7@5"], "faults"),
        (["hunter-1@99"], "at_s"),
        (["hunter-1"], "AGENT@SECONDS"),
        ([{"agent": "hunter-1"}], "at_s"),
    ],
)
def test_bad_faults_raise_a_value_error_naming_them(faults, match):
    with pytest.raises(ValueError, match=match):
        parallel_env("scenario2", faults=faults)


@pytest.mark.parametrize(
    "faults",
    [
        ["hunter-1@5"],
        [{"agent": "hunter-2", "at_s": 3.0, "respawn_after_s": 1.0}, "coordinator@7", "hunter-0@12"],
    ],
)
def test_faults_fly_as_in_a_multi_process_swarm(faults, tmp_path):
    """The env's kills and respawns are the lockstep swarm's, where the launcher SIGKILLs the
    hunter's process and restarts it: the same trajectory, to the bit."""
    binary = os.environ.get("SWARMHUNT_BIN")
    if not binary:
        pytest.skip("SWARMHUNT_BIN (the swarmhunt binary) not given")
    env, _ = fly_faults(faults=faults)
    # The env's resolved scenario holds the faults: the swarm reads the same plan.
    scenario = tmp_path / "faults.toml"
    scenario.write_text(env.core.scenario_toml(), encoding="utf-8")
    out = tmp_path / "run"
    cmd = [binary, "run", str(scenario), "--seed", "3", "--out", str(out), "-q", "--no-report"]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    swarm = (out / "trajectory.csv").read_text(encoding="utf-8")
    events = (out / "events.jsonl").read_text(encoding="utf-8")
    assert '"event":"kill"' in events
    mine = env.trajectory_csv()
    first = next((i for i, (a, b) in enumerate(zip(mine.splitlines(), swarm.splitlines())) if a != b), None)
    assert first is None, f"row {first}: env {mine.splitlines()[first]!r} swarm {swarm.splitlines()[first]!r}"
    assert mine == swarm

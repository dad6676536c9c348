"""swarmhunt as a PettingZoo ``ParallelEnv``: the in-process engine of ``swarmhunt run
--transport inproc``, one step a control period, each hunter flown by an acceleration.

    from swarmhunt.env import parallel_env
    env = parallel_env("scenario2", seed=7)
    obs, infos = env.reset(seed=7)
    while env.agents:
        obs, rewards, terms, truncs, infos = env.step(env.expert_actions())

The spaces, the reward and a training recipe: docs/guide/12-learning-to-hunt.md.

Needs the compiled part ``swarmhunt._native`` (``pip install ./agents/python
./agents/python/native``); the pure-Python install (``pip install ./agents/python``) has the agent
door only, and importing this module then says how to get the rest.
"""

import json

try:
    from . import _native
except ImportError as e:  # the pure-Python install
    raise ImportError(
        "swarmhunt.env needs the compiled engine swarmhunt._native, which the pure-Python install "
        "(pip install ./agents/python) leaves out: install it beside the package, "
        "`pip install ./agents/python ./agents/python/native` (needs Rust; maturin comes from PyPI) "
        f"({e})"
    ) from e

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv


class _Expert:
    """The action that flies a hunter's built-in hunter (the paper's method) for one step."""

    def __repr__(self):
        return "swarmhunt.env.EXPERT"


#: Pass as an agent's action to fly its built-in hunter this step, command for command.
EXPERT = _Expert()

#: The reward's parts and their default weights (see ``reward=`` of :func:`parallel_env`).
REWARD_WEIGHTS = {"progress": 1.0, "capture": 10.0, "crash": -10.0, "downwash": -0.1, "time": -0.01}


def _agent(i):
    return f"hunter-{i}"


def _fault(f):
    """One fault of ``faults=``: ``"AGENT@SECONDS"`` (as ``--kill``) or a ``[[faults]]`` table
    as a dict (``agent``, ``at_s``, optional ``respawn_after_s``), as (agent, at_s, respawn)."""
    if isinstance(f, str):
        agent, at_sign, at = f.partition("@")
        try:
            if not at_sign:
                raise ValueError
            return (agent, float(at), None)
        except ValueError:
            raise ValueError(f"faults: {f!r}, want AGENT@SECONDS (hunter-1@5) or a dict") from None
    if isinstance(f, dict):
        unknown = sorted(set(f) - {"agent", "at_s", "respawn_after_s"})
        if unknown or "agent" not in f or "at_s" not in f:
            raise ValueError(f"faults: {f!r}, want keys agent, at_s and optionally respawn_after_s")
        try:
            r = f.get("respawn_after_s")
            return (str(f["agent"]), float(f["at_s"]), None if r is None else float(r))
        except (TypeError, ValueError):
            raise ValueError(f"faults: {f!r}: at_s and respawn_after_s are seconds") from None
    raise ValueError(f"faults: {f!r}, want AGENT@SECONDS (hunter-1@5) or a dict")


class SwarmHuntEnv(ParallelEnv):
    """One scenario's episodes. Agents ``hunter-0`` … ``hunter-{n-1}``; see :func:`parallel_env`."""

    metadata = {"name": "swarmhunt_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(
        self,
        scenario="scenario2",
        seed=None,
        set=(),
        neighbours=4,
        obstacles=4,
        reward=None,
        stop_at_capture=True,
        record=False,
        python_agents=(),
        faults=(),
        respawn_after_s=None,
    ):
        weights = dict(reward or {})
        unknown = sorted(k for k in weights if k not in REWARD_WEIGHTS)
        if unknown:
            raise ValueError(f"reward: unknown weight(s) {unknown} (known: {sorted(REWARD_WEIGHTS)})")
        for name, value in [("neighbours", neighbours), ("obstacles", obstacles)]:
            if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value <= 64:
                raise ValueError(f"{name}: {value!r}, want an int from 0 to 64")
        if seed is not None and (not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63):
            raise ValueError(f"seed: {seed!r}, want an int from 0 to 2^63 - 1")
        if isinstance(set, str):
            set = [set]
        door = []
        for a in [python_agents] if isinstance(python_agents, str) else python_agents:
            if not (isinstance(a, str) and a.startswith("hunter-") and a[7:].isdigit()):
                raise ValueError(f"python_agents: {a!r}, want hunter-<i>")
            door.append(int(a[7:]))
        planned = [_fault(f) for f in ([faults] if isinstance(faults, (str, dict)) else faults)]
        if respawn_after_s is not None:
            try:
                respawn_after_s = float(respawn_after_s)
            except (TypeError, ValueError):
                raise ValueError(f"respawn_after_s: {respawn_after_s!r}, want seconds") from None
        self._core = _native.Env(
            str(scenario),
            seed=None if seed is None else int(seed),
            set=[str(s) for s in set],
            neighbours=neighbours,
            obstacles=obstacles,
            weights=[(k, float(v)) for k, v in weights.items()],
            stop_at_capture=bool(stop_at_capture),
            record=bool(record),
            python_agents=door,
            faults=planned,
            respawn_after_s=respawn_after_s,
        )
        self.render_mode = None
        self._spaces()
        self.agents = []
        self._killed = []

    def _spaces(self):
        core = self._core
        self.possible_agents = [_agent(i) for i in range(core.hunters)]
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        limit = core.accel_limit
        # float64 actions: the built-in hunter's acceleration crosses unrounded, so flying
        # expert_actions() gives `swarmhunt run`'s trajectory to the bit.
        self._action_space = spaces.Box(-limit, limit, shape=(3,), dtype=np.float64)
        self._observation_space = spaces.Box(-np.inf, np.inf, shape=(core.obs_dim,), dtype=np.float32)
        self.observation_spaces = {a: self._observation_space for a in self.possible_agents}
        self.action_spaces = {a: self._action_space for a in self.possible_agents}

    # -- the spaces ----------------------------------------------------------------------------

    def observation_space(self, agent):
        return self._observation_space

    def action_space(self, agent):
        return self._action_space

    @property
    def obs_names(self):
        """The name of each observation entry, in order."""
        return self._core.obs_names()

    @property
    def core(self):
        """The compiled engine (``swarmhunt._native.Env``): tick, metrics, trajectory rows."""
        return self._core

    # -- the episode ---------------------------------------------------------------------------

    def reset(self, seed=None, options=None):
        """A new episode: scenario seed ``seed`` (a family draws per seed), or else the
        constructor's seed the first time and the last episode's seed + 1 after that."""
        if seed is not None and (not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63):
            raise ValueError(f"seed: {seed!r}, want an int from 0 to 2^63 - 1")
        self._core.reset(None if seed is None else int(seed))
        if self._core.hunters != len(self.possible_agents):
            self._spaces()
        self.agents = list(self.possible_agents)
        self._killed = []
        return self._observations_of(self.agents), self._infos_of(self.agents)

    def _infos_of(self, agents):
        tick, status, gone = self._core.tick, self._core.statuses(), self._core.gone()
        return {
            a: {"tick": tick, "status": status[self._index[a]], "killed": gone[self._index[a]]} for a in agents
        }

    def expert_actions(self):
        """The built-in hunters' actions of this step (the paper's method: PSO*, flocking, the
        cascade PI), for the live agents: accelerations (m/s², float64). Flown back they give
        the built-in hunters' commands to the bit."""
        e = np.frombuffer(self._core.expert_actions(), dtype=np.float64).reshape(self._core.hunters, 3)
        return {a: e[self._index[a]].copy() for a in self.agents}

    def step(self, actions):
        """One control period: ``actions[agent]`` for every live agent, an acceleration (3
        numbers, m/s²) or :data:`EXPERT`; actions of agents already done are ignored. A bad action
        raises a ``ValueError`` naming its agent, and nothing is stepped."""
        core = self._core
        if not self.agents:
            raise RuntimeError("step() after the episode ended: call reset()")
        n = core.hunters
        accel = np.zeros((n, 3), dtype=np.float64)
        expert = [True] * n
        for agent in actions:
            if agent not in self._index:
                raise ValueError(f"actions: unknown agent {agent!r} (agents: {self.possible_agents[0]} …)")
        for agent in self.agents:
            if agent not in actions:
                raise ValueError(f"actions: no action for {agent}")
            a = actions[agent]
            i = self._index[agent]
            if a is EXPERT:
                continue
            try:
                a = np.asarray(a, dtype=np.float64)
            except (TypeError, ValueError) as e:
                raise ValueError(f"actions[{agent!r}]: not an array of 3 numbers ({e})") from None
            if a.shape != (3,):
                raise ValueError(f"actions[{agent!r}]: shape {a.shape}, want (3,) (an acceleration, m/s²)")
            accel[i] = a
            expert[i] = False
        if not np.isfinite(accel).all():
            i = int(np.flatnonzero(~np.isfinite(accel).all(axis=1))[0])
            raise ValueError(f"actions[{self.possible_agents[i]!r}]: not finite: {accel[i].tolist()}")
        stepped = list(self.agents)
        rewards, terminated, truncated = core.step(accel.tobytes(), expert)
        gone = core.gone()
        # A hunter killed by a fault ([[faults]] or kill()) and respawned at this step's new tick
        # is back: an agent again, in every dict of this step (reward 0, not done).
        back = [a for a in self._killed if not gone[self._index[a]]] if not truncated else []
        for a in back:
            self._killed.remove(a)
        for a in stepped:
            if gone[self._index[a]]:
                self._killed.append(a)
        live = stepped + back
        obs = self._observations_of(live)
        rew = {a: rewards[self._index[a]] if a in stepped else 0.0 for a in live}
        terms = {a: bool(terminated[self._index[a]]) and a not in back for a in live}
        truncs = {a: bool(truncated) and not terms[a] for a in live}
        infos = self._infos_of(live)
        self.agents = sorted(
            (a for a in live if not (terms[a] or truncs[a])), key=self._index.__getitem__
        )
        if not self.agents:
            metrics = json.loads(core.metrics_json())
            for a in live:
                infos[a]["metrics"] = metrics
        return obs, rew, terms, truncs, infos

    def _observations_of(self, agents):
        core = self._core
        # One writable copy per step; each agent's observation is a row of it.
        o = np.frombuffer(bytearray(core.observations()), dtype=np.float32)
        o = o.reshape(core.hunters, core.obs_dim)
        return {a: o[self._index[a]] for a in agents}

    def kill(self, agent, respawn_after_s=None):
        """Kills ``agent``'s hunter process mid-episode, as a ``[[faults]]`` kill at the next
        tick: the next step is its last (it comes back terminated) and the world flies its
        drone as it flies a lost hunter's (the failsafe: hover, descend, land); the coordinator
        re-forms the others. With ``respawn_after_s`` it comes back that much later (whole
        control periods), a new hunter process taking over its drone."""
        if agent not in self._index:
            raise ValueError(f"kill: unknown agent {agent!r} (agents: {self.possible_agents[0]} …)")
        if agent not in self.agents:
            raise ValueError(f"kill: {agent} is not in the episode (env.agents)")
        if respawn_after_s is not None:
            respawn_after_s = float(respawn_after_s)
        self._core.kill(self._index[agent], respawn_after_s)

    def metrics(self):
        """The run's metrics so far, as summary.json's ``metrics``."""
        return json.loads(self._core.metrics_json())

    def trajectory_csv(self):
        """trajectory.csv of the episode so far, as ``swarmhunt run`` writes it (``record=True``)."""
        return self._core.trajectory_csv()

    def render(self):
        return None

    def close(self):
        pass


def parallel_env(scenario="scenario2", seed=None, **kwargs):
    """The environment of ``scenario``: a built-in name (``scenario2``, …), a scenario file, or a
    family (``[randomise]``), exactly as ``swarmhunt run`` takes it.

    - ``seed``: the first episode's scenario seed (else the file's); ``reset(seed=…)`` sets it.
    - ``set``: ``--set`` overrides, e.g. ``["vehicle.max_speed_mps=2.5"]``.
    - ``neighbours``, ``obstacles``: how many of the nearest sensed drones and obstacles the
      observation holds (padded, with masks).
    - ``reward``: weights laid over :data:`REWARD_WEIGHTS`.
    - ``stop_at_capture``: terminate every agent on capture (else fly to the duration).
    - ``record``: keep trajectory.csv rows (``env.trajectory_csv()``).
    - ``python_agents``: hunters that tell their neighbours what a ``swarmhunt.Hunter`` process
      tells (its sensed position and velocity) instead of the built-in hunter's estimate and
      plan, and whose commands are cut as that base class cuts them: fly a policy here so, and
      as ``--agent`` with :class:`swarmhunt.policy.PolicyHunter`, and the two trajectories agree.
    - ``faults``: kills added to the scenario's ``[[faults]]``, each ``"hunter-1@5"`` (as
      ``--kill``) or a dict ``{"agent": "hunter-1", "at_s": 5, "respawn_after_s": 3}``; a
      killed hunter's agent leaves (terminated), and comes back at its respawn.
    - ``respawn_after_s``: the respawn delay of hunters' faults without one (``--respawn-after``).
    """
    return SwarmHuntEnv(scenario, seed=seed, **kwargs)


class SingleHunterEnv(gymnasium.Env):
    """A Gymnasium ``Env`` of one hunter (``hunter``), every other flown by its built-in hunter."""

    metadata = {"render_modes": []}

    def __init__(self, scenario="scenario2", hunter=0, seed=None, **kwargs):
        self._env = SwarmHuntEnv(scenario, seed=seed, **kwargs)
        if not isinstance(hunter, int) or not 0 <= hunter < len(self._env.possible_agents):
            raise ValueError(f"hunter: {hunter!r}, the team has {len(self._env.possible_agents)} hunters")
        self.agent = _agent(hunter)
        self.observation_space = self._env.observation_space(self.agent)
        self.action_space = self._env.action_space(self.agent)
        self.render_mode = None
        self._seed = seed

    @property
    def parallel(self):
        return self._env

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        obs, infos = self._env.reset(seed=seed)
        return obs[self.agent], infos[self.agent]

    def step(self, action):
        actions = {a: EXPERT for a in self._env.agents}
        actions[self.agent] = action
        obs, rew, terms, truncs, infos = self._env.step(actions)
        a = self.agent
        # The others may end before it (a crash): they keep flying their built-in hunter.
        return obs[a], float(rew[a]), terms[a], truncs[a], infos[a]


def single_agent_env(scenario="scenario2", hunter=0, seed=None, **kwargs):
    """:class:`SingleHunterEnv`: one hunter learns, the rest fly the paper's method."""
    return SingleHunterEnv(scenario, hunter=hunter, seed=seed, **kwargs)


__all__ = ["EXPERT", "REWARD_WEIGHTS", "SingleHunterEnv", "SwarmHuntEnv", "parallel_env", "single_agent_env"]

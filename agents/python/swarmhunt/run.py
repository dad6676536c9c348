"""Joining a run: the join file the launcher hands over, the run's iceoryx2 config, and the
services opened as a Rust agent opens them.

``swarmhunt run --agent hunter-1=COMMAND`` starts COMMAND with two variables: ``SWARMHUNT_JOIN``,
the path of the run's join.json (run id, iceoryx2 prefix and root, resolved scenario, the wire
contract), and ``SWARMHUNT_AGENT``, the agent it is (``hunter-1``).
"""

import json
import os
import time

import iceoryx2 as iox2

from . import scenario as _scenario

JOIN_ENV = "SWARMHUNT_JOIN"
AGENT_ENV = "SWARMHUNT_AGENT"
RESUME_ENV = "SWARMHUNT_RESUME"
#: The join file's format this package reads.
JOIN_VERSION = 1
#: How long to keep trying to open a service the others have not created yet (s).
OPEN_WAIT_S = 30.0


class JoinError(RuntimeError):
    """This process cannot join the run: said in one line."""


def monotonic_ns():
    """CLOCK_MONOTONIC in ns: the clock every stamp of a run is on, across processes."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


class Join:
    """Where the run is and who this process is in it."""

    def __init__(self, info, agent):
        if info.get("version") != JOIN_VERSION:
            raise JoinError(
                f"join file version {info.get('version')}; this package reads {JOIN_VERSION}"
            )
        self.info = info
        self.agent = agent
        self.run_id = info["run_id"]
        self.run_dir = info["run_dir"]
        self.scenario_path = info["scenario"]
        self.hunters = info["hunters"]
        self.mode = info["mode"]
        self.ticks = info["ticks"]
        self.prefix = info["iceoryx2"]["prefix"]
        self.root = info["iceoryx2"]["root"]
        self.wire = info["wire"]
        self.resume = os.environ.get(RESUME_ENV) == "1"

    @classmethod
    def from_env(cls):
        """The run this process was started in, from ``SWARMHUNT_JOIN`` and ``SWARMHUNT_AGENT``."""
        path, agent = os.environ.get(JOIN_ENV), os.environ.get(AGENT_ENV)
        if not path or not agent:
            raise JoinError(
                f"{JOIN_ENV} and {AGENT_ENV} are not set: start this program through "
                "`swarmhunt run --agent hunter-<i>=COMMAND`"
            )
        try:
            with open(path, encoding="utf-8") as f:
                info = json.load(f)
        except (OSError, ValueError) as e:
            raise JoinError(f"{JOIN_ENV}={path}: {e}") from e
        return cls(info, agent)

    def scenario(self):
        """The resolved scenario of the run, as a dict."""
        return _scenario.load(self.scenario_path)

    def check_wire(self):
        """Refuses to go on if this package's messages differ from the run's (the build that
        runs it): one line per difference."""
        from . import wire

        problems = wire.check(self.wire)
        if problems:
            raise JoinError(
                "this swarmhunt package's messages differ from the run's: " + "; ".join(problems)
            )

    def config(self):
        """The run's iceoryx2 config: its prefix and root, so no file lands elsewhere."""
        cfg = iox2.config.default()
        cfg.global_cfg.prefix = iox2.FileName.new(self.prefix)
        cfg.global_cfg.root_path = iox2.Path.new(self.root)
        return cfg


class Ports:
    """One node of the run, named as the agent (the world and the coordinator watch that name's
    liveness), and openers for the run's services."""

    def __init__(self, join):
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.join = join
        self.cfg = join.config()
        self.node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(join.agent))
            .config(self.cfg)
            .create(iox2.ServiceType.Ipc)
        )

    def _retry(self, name, open_it):
        # The world, the coordinator and the launcher's own hunters create the services; a
        # program of the user's own only opens them, once they are there.
        deadline = time.monotonic() + OPEN_WAIT_S
        delay = 0.005
        while True:
            try:
                return open_it()
            except Exception as e:  # iceoryx2 raises its own error types
                if time.monotonic() > deadline:
                    raise JoinError(f"cannot open {name}: {type(e).__name__} {e}") from e
                time.sleep(delay)
                delay = min(delay * 2, 0.1)

    def pubsub(self, name, payload):
        service = iox2.ServiceName.new(name)
        return self._retry(
            name, lambda: self.node.service_builder(service).publish_subscribe(payload).open()
        )

    def event(self, name):
        service = iox2.ServiceName.new(name)
        return self._retry(name, lambda: self.node.service_builder(service).event().open())

    def world_alive(self):
        """Is the world's node alive? (Unknown counts as alive.)"""
        try:
            states = iox2.Node.list(iox2.ServiceType.Ipc, self.cfg)
        except Exception:
            return True
        for s in states:
            if type(s).__name__ != "Alive":
                continue
            details = s._0.details
            if details is not None and details.name.as_str() == "world":
                return True
        return False

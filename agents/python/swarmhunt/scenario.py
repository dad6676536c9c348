"""The run's scenario, as the launcher resolved it (every default filled in): a dict of the TOML
file, and the vehicle's limits the world holds every command to."""

import math
from dataclasses import dataclass

try:
    import tomllib as _toml
except ModuleNotFoundError:  # Python 3.10 and older
    try:
        import tomli as _toml
    except ModuleNotFoundError:
        _toml = None

#: Gravity (m/s²), as the simulator has it.
GRAVITY = 9.81


def load(path):
    """The scenario TOML at ``path`` as a dict (the keys of docs/reference/scenario-keys.md)."""
    if _toml is None:
        raise RuntimeError("reading the scenario needs Python 3.11+ (tomllib) or `pip install tomli`")
    with open(path, "rb") as f:
        return _toml.load(f)


@dataclass(frozen=True)
class Limits:
    """What the vehicle can do: a command beyond it is cut to it by the base class (the world's
    own attitude loop and thrust limit would cut it anyway)."""

    mass_kg: float
    max_tilt_rad: float
    max_thrust_n: float
    max_speed_mps: float
    max_accel_mps2: float
    body_radius_m: float
    control_dt_s: float

    @classmethod
    def of(cls, scenario):
        v = scenario["vehicle"]
        return cls(
            mass_kg=v["mass_kg"],
            max_tilt_rad=math.radians(v["max_tilt_deg"]),
            max_thrust_n=v["max_thrust_ratio"] * v["mass_kg"] * GRAVITY,
            max_speed_mps=v["max_speed_mps"],
            max_accel_mps2=v["max_accel_mps2"],
            body_radius_m=v["body_radius_m"],
            control_dt_s=scenario["control_dt_s"],
        )

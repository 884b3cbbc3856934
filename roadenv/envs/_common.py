"""What the three env layers share: spaces and the info fields, built from RideCore arrays."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from roadenv.envs import core as ec
from roadenv.vehicle import core as vc


def action_space() -> spaces.Box:
    """Four normalised damper commands (FL, FR, RL, RR) in [-1, 1]."""
    return spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)


#: Observation bounds by unit: a physical envelope no car on any ISO road leaves
#: (Gymnasium warns on infinite bounds); the damper state is exactly [-1, 1].
UNIT_BOUNDS: dict[str, float] = {
    "m/s^2": 1000.0,
    "m/s": 50.0,
    "m": 10.0,
    "rad": float(np.pi),
    "rad/s": 50.0,
    "1": 1.0,
}


def observation_space(core: ec.RideCore) -> spaces.Box:
    """float32 Box with the bounds of :data:`UNIT_BOUNDS` per channel."""
    high = np.array([UNIT_BOUNDS[unit] for _, unit, _ in core.channels], dtype=np.float32)
    return spaces.Box(-high, high, dtype=np.float32)


def observation_names(core: ec.RideCore) -> tuple[str, ...]:
    """Name of every observation entry, in order."""
    return tuple(name for name, _, _ in core.channels)


#: Info entries: name -> (source array attribute, column or slice). Scalars per env
#: unless the slice spans four corners (then an array of 4, order FL FR RL RR).
_OUT = "out"
_TERMS = "terms"
INFO_FIELDS: dict[str, tuple[str, int | slice]] = {
    # weighted reward terms (coefficients applied; reward = -sum)
    "reward_comfort": (_TERMS, ec.T_COMFORT),
    "reward_roll": (_TERMS, ec.T_ROLL),
    "reward_tyre": (_TERMS, ec.T_TYRE),
    "reward_travel": (_TERMS, ec.T_TRAVEL),
    "reward_bump": (_TERMS, ec.T_BUMP),
    "reward_terminal": (_TERMS, ec.T_TERMINAL),
    # raw signals at the end of the step
    "weighted_acc": (_TERMS, ec.T_WEIGHTED_ACC),  # Wk-weighted heave acc [m/s^2]
    "body_acc": (_OUT, vc.OUT_HEAVE_ACC),  # heave acc at the c.o.g. [m/s^2]
    "pitch": ("state", vc.STATE_PITCH),  # [rad]
    "roll": ("state", vc.STATE_ROLL),  # [rad]
    "tire_force": (_OUT, slice(vc.OUT_TYRE_FORCE, vc.OUT_TYRE_FORCE + 4)),  # dynamic [N]
    "deflection": (_OUT, slice(vc.OUT_DEFLECTION, vc.OUT_DEFLECTION + 4)),  # [m]
    "bump_force": (_OUT, slice(vc.OUT_BUMP_FORCE, vc.OUT_BUMP_FORCE + 4)),  # [N]
    "damper_energy": (_OUT, vc.OUT_DAMPER_ENERGY),  # dissipated this step [J]
    "damping": ("c_act", slice(0, 4)),  # actual coefficients [N s/m]
}


#: ``info["road_class"]`` of an episode on a measured road (``road_file``).
MEASURED_ROAD = "measured"


def info_arrays(core: ec.RideCore) -> dict[str, np.ndarray]:
    """Every info field for all envs, as arrays with a leading batch axis (copies)."""
    info = {name: getattr(core, src)[:, col].copy() for name, (src, col) in INFO_FIELDS.items()}
    info["speed_kmh"] = core.pos[:, 1] * 3.6
    info["payload_kg"] = core.payload.copy()
    info["liftoff"] = core.flags[:, ec.F_LIFTOFF].copy()
    info["overtravel"] = core.flags[:, ec.F_OVERTRAVEL].copy()
    return info


def info_row(core: ec.RideCore, b: int) -> dict[str, Any]:
    """Every info field of env ``b`` (floats, and arrays of four for the corners)."""
    info: dict[str, Any] = {}
    for name, (src, col) in INFO_FIELDS.items():
        v = getattr(core, src)[b, col]
        info[name] = v.copy() if isinstance(col, slice) else float(v)
    info["speed_kmh"] = float(core.pos[b, 1] * 3.6)
    info["payload_kg"] = float(core.payload[b])
    info["road_class"] = (
        MEASURED_ROAD
        if core.measured is not None
        else core.config.road_classes[int(core.road_class_index[b])]
    )
    info["liftoff"] = bool(core.flags[b, ec.F_LIFTOFF])
    info["overtravel"] = bool(core.flags[b, ec.F_OVERTRAVEL])
    return info

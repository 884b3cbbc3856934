"""What the three env layers share: spaces and the info fields, built from RideCore arrays."""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from gymnasium import spaces

from roadenv.envs import core as ec
from roadenv.envs.config import ROAD_CLASSES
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


#: Info entries computed from the core's per-env arrays (not a column of one array).
#: With :data:`INFO_FIELDS` these are every key of ``info``, in order.
INFO_EXTRA: tuple[str, ...] = (
    "speed_kmh",  # forward speed this episode [km/h]
    "payload_kg",  # added sprung mass this episode [kg]
    "road_class_index",  # ISO 8608 class this episode: 0 = A, ..., 7 = H; -1 on a road_file
    "liftoff",  # a wheel has been airborne for liftoff_seconds (terminates)
    "overtravel",  # a deflection past the bump stop by more than overtravel (terminates)
)
#: The boolean flags among them.
FLAG_KEYS: tuple[str, ...] = ("liftoff", "overtravel")
#: Every info key, in order.
INFO_KEYS: tuple[str, ...] = (*INFO_FIELDS, *INFO_EXTRA)


#: ``info["road_class_index"]`` of an episode on a measured road (``road_file``).
MEASURED_ROAD_INDEX = -1


@functools.lru_cache(maxsize=64)
def _iso_class_indices(classes: tuple[str, ...]) -> np.ndarray:
    """ISO 8608 class index (0 = A, ..., 7 = H) of each of a config's road classes."""
    return np.array([ROAD_CLASSES.index(c) for c in classes], dtype=np.int64)


def _info_values(core: ec.RideCore, at: int | slice) -> dict[str, Any]:
    """Every info field of env ``at`` (an index) or of the envs ``at`` (a slice).

    The one source of ``info`` for every layer: float64 for the signals, int64 for the
    class index, bool for the flags; a corner field is an array of four (FL FR RL RR).
    For a slice every value is a new array with a leading env axis; for an index the
    scalars are numpy scalars and the corner arrays new arrays of four.
    """
    info = {name: getattr(core, src)[at, col] for name, (src, col) in INFO_FIELDS.items()}
    info["speed_kmh"] = core.pos[at, 1] * 3.6
    info["payload_kg"] = core.payload[at]
    index = _iso_class_indices(core.config.road_classes)[core.road_class_index[at]]
    # A measured road has no ISO class (the same type: a numpy int64 or an int64 array).
    info["road_class_index"] = (
        index * 0 + MEASURED_ROAD_INDEX if core.measured is not None else index
    )
    info["liftoff"] = core.flags[at, ec.F_LIFTOFF]
    info["overtravel"] = core.flags[at, ec.F_OVERTRAVEL]
    for name, v in info.items():
        if isinstance(v, np.ndarray):
            info[name] = v.copy()
    return info


def info_arrays(core: ec.RideCore, mask: np.ndarray | None = None) -> dict[str, Any]:
    """The info of a vector env: every field for all envs, with Gymnasium's ``_key`` masks.

    Laid out exactly as ``gymnasium.vector.SyncVectorEnv`` batches the single env's
    :func:`info_row`: ``info[key]`` has a leading env axis and ``info["_" + key]`` is a
    bool array that is True for the envs that report ``key``. With ``mask`` (bool, one
    per env) only those envs report: the others' values are zero, as in a
    ``SyncVectorEnv``'s ``final_info``.
    """
    values = _info_values(core, slice(None))
    n = core.batch_size
    has = np.ones(n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    info: dict[str, Any] = {}
    for name, v in values.items():
        if mask is not None:
            v[~has] = 0
        info[name] = v
        info["_" + name] = has.copy()
    return info


def info_row(core: ec.RideCore, b: int) -> dict[str, Any]:
    """The info of env ``b`` as a single env reports it: :func:`info_arrays`'s values of
    one env, numbers only, each with a numpy dtype.

    A float is a ``numpy.float64`` (a subclass of Python's float), the class index a
    ``numpy.int64``, a corner field a float64 array of four, and a flag a 0-d bool
    array: ``gymnasium.vector.SyncVectorEnv`` batches a numpy bool scalar as an object
    array, and TorchRL's info reader needs a ``dtype`` (a Python bool has none), so a
    0-d array is the one form both batch as bool.
    """
    info = _info_values(core, int(b))
    for name in FLAG_KEYS:
        info[name] = np.array(info[name])
    return info


def info_rows(core: ec.RideCore) -> list[dict[str, Any]]:
    """:func:`info_row` of every env, from one batched read of the core (an SB3 VecEnv's
    ``infos``): the same keys, values and types, at a fraction of the cost of one
    :func:`info_row` per env. A corner field is the env's row of a new array, so it
    never aliases the core's state."""
    values = _info_values(core, slice(None))
    return [
        {name: np.array(v[i]) if name in FLAG_KEYS else v[i] for name, v in values.items()}
        for i in range(core.batch_size)
    ]

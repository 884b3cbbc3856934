"""What the three env layers share: spaces and the info fields, built from RideCore arrays."""

from __future__ import annotations

import functools
import operator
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

    The definition of ``info`` for every layer: float64 for the signals, int64 for the
    class index, bool for the flags; a corner field is an array of four (FL FR RL RR).
    For a slice every value is a new array with a leading env axis; for an index the
    scalars are numpy scalars and the corner arrays new arrays of four. The vector
    envs read it; the single env reads the same fields of :data:`INFO_FIELDS` through
    :class:`InfoRow`, faster (tests/envs check that the two agree bit for bit).
    """
    info = {name: getattr(core, src)[at, col] for name, (src, col) in INFO_FIELDS.items()}
    info["speed_kmh"] = core.pos[at, 1] * 3.6
    info["payload_kg"] = core.payload[at]
    # A measured road has no ISO class (the same type: a numpy int64 or an int64 array).
    info["road_class_index"] = _class_indices(core)[core.road_class_index[at]]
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
    one env, numbers only, each with a numpy dtype (:class:`InfoRow`, which a single env
    builds once and calls every step).

    A float is a ``numpy.float64`` (a subclass of Python's float), the class index a
    ``numpy.int64``, a corner field a float64 array of four, and a flag a 0-d bool
    array: ``gymnasium.vector.SyncVectorEnv`` batches a numpy bool scalar as an object
    array, and TorchRL's info reader needs a ``dtype`` (a Python bool has none), so a
    0-d array is the one form both batch as bool.
    """
    return InfoRow(core)(int(b))


#: The core's arrays that :data:`INFO_FIELDS` reads, in the order :class:`InfoRow` joins
#: their rows.
_ROW_SOURCES: tuple[str, ...] = (_TERMS, _OUT, "state", "c_act")
assert {src for src, _ in INFO_FIELDS.values()} <= set(_ROW_SOURCES)
_SCALAR_KEYS = tuple(k for k, (_, col) in INFO_FIELDS.items() if not isinstance(col, slice))
_CORNER_KEYS = tuple(k for k, (_, col) in INFO_FIELDS.items() if isinstance(col, slice))
_EXTRA_KEYS = ("speed_kmh", "payload_kg", "road_class_index", *FLAG_KEYS)
assert INFO_EXTRA == _EXTRA_KEYS
#: Puts the values InfoRow gathers (scalars, corners, extras) in the order of INFO_KEYS.
_IN_KEY_ORDER = operator.itemgetter(
    *((*_SCALAR_KEYS, *_CORNER_KEYS, *_EXTRA_KEYS).index(k) for k in INFO_KEYS)
)


class InfoRow:
    """:func:`info_row` of ``core``, read in one pass: ``InfoRow(core)(b)`` is the info of
    env ``b``, the values of :func:`_info_values` for one env with the flags as 0-d
    arrays, bit for bit; :meth:`lazy` is the same info, assembled when first read.

    Made once per core (the single env makes one), it knows where each field lies in
    the core's arrays (:data:`_ROW_SOURCES`, side by side) and each road class's ISO
    index. Reading env ``b`` copies those arrays whole (:meth:`snapshot`, the one read
    of the core: a single env's core holds one env, so that is its rows), and the info
    is built from the copy (:meth:`build`): a corner field is a row of four of a new
    array, so nothing aliases the core.
    """

    def __init__(self, core: ec.RideCore) -> None:
        self.core = core
        offsets: dict[str, int] = {}
        width = 0
        for src in _ROW_SOURCES:
            offsets[src] = width
            width += getattr(core, src).shape[1]
        take: list[int] = []
        for key in (*_SCALAR_KEYS, *_CORNER_KEYS):
            src, col = INFO_FIELDS[key]
            cols = range(col.start, col.stop) if isinstance(col, slice) else (col,)
            take += [offsets[src] + c for c in cols]
        self._width = width
        self._take = np.array(take)
        self._n_scalars = len(_SCALAR_KEYS)
        self._classes = _class_indices(core)

    def snapshot(self, b: int, flags: list[bool] | None = None) -> tuple[Any, ...]:
        """Env ``b``'s values, copied: what :meth:`build` makes its info from (the core's
        arrays of :data:`_ROW_SOURCES`, each copied whole, with the env's index, speed,
        payload, class and flags; ``flags``: ``core.flags[b].tolist()`` if the caller
        has it)."""
        core = self.core
        if flags is None:
            flags = core.flags[b].tolist()
        return (
            (core.terms.copy(), core.out.copy(), core.state.copy(), core.c_act.copy()),
            b,
            core.pos[b, 1],
            core.payload[b],
            core.road_class_index[b],
            flags[ec.F_LIFTOFF],
            flags[ec.F_OVERTRAVEL],
        )

    def build(self, snapshot: tuple[Any, ...]) -> dict[str, Any]:
        """The info of a :meth:`snapshot`, in the order of :data:`INFO_KEYS`."""
        arrays, b, speed, payload, class_index, liftoff, overtravel = snapshot
        rows = np.concatenate(arrays, axis=1)
        values = rows.take(self._take + b * self._width if b else self._take)
        n = self._n_scalars
        gathered = (
            *values[:n],  # numpy.float64 scalars
            *values[n:].reshape(-1, 4),  # the corner fields: rows of the new array
            speed * 3.6,
            payload,
            self._classes[class_index],
            np.array(liftoff),  # 0-d bool arrays
            np.array(overtravel),
        )
        return dict(zip(INFO_KEYS, _IN_KEY_ORDER(gathered), strict=True))

    def __call__(self, b: int) -> dict[str, Any]:
        return self.build(self.snapshot(b))

    def lazy(self, b: int, flags: list[bool] | None = None) -> StepInfo:
        """Env ``b``'s info as a :class:`StepInfo`: its values copied now, the dict built
        when it is first read (``flags`` as for :meth:`snapshot`)."""
        info = _new_step_info(StepInfo)
        info._source = (self, self.snapshot(b, flags))
        return info


class StepInfo(dict):  # type: ignore[type-arg]
    """The info of one step of the single env: a dict whose items are built when it is
    first read, from a copy of the env's values taken when the step ended
    (:meth:`InfoRow.lazy`).

    Most steps' infos are never read (a training loop drops them), and building one
    costs about as much as the physics step. Reading it any way (an item, a key test,
    iteration, ``len``, ``items``, printing, comparing, copying, pickling, setting a
    key) builds every item first, so it holds exactly the items of :func:`info_row`,
    in the order of :data:`INFO_KEYS`; ``dict(info)`` is a plain dict of them. Only C
    code that reads a dict's storage directly (``json``, a C extension's
    ``PyDict_Next``) would see it empty before it is read.
    """

    __slots__ = ("_source",)
    _source: tuple[InfoRow, tuple[Any, ...]] | None

    def __init__(self, reader: InfoRow, snapshot: tuple[Any, ...]) -> None:
        self._source = (reader, snapshot)

    def _fill(self) -> None:
        source = self._pending()
        if source is not None:
            self._source = None
            dict.update(self, source[0].build(source[1]))

    def _pending(self) -> tuple[InfoRow, tuple[Any, ...]] | None:
        try:
            return self._source
        except AttributeError:  # made by copy or pickle (without __init__): built already
            return None

    def __getstate__(self) -> None:
        """Nothing besides the items (built before pickling): a copy is a built StepInfo."""
        return None


#: A StepInfo without running __init__ (the hot path of :meth:`InfoRow.lazy`).
_new_step_info = dict.__new__


def _reads_first(name: str) -> Any:
    method = getattr(dict, name)

    def read(self: StepInfo, *args: Any, **kwargs: Any) -> Any:
        self._fill()
        return method(self, *args, **kwargs)

    read.__name__ = read.__qualname__ = name
    read.__doc__ = method.__doc__
    return read


# Every dict method that reads or changes the items builds them first.
for _name in (
    "__getitem__", "__setitem__", "__delitem__", "__contains__", "__iter__", "__reversed__",
    "__len__", "__repr__", "__eq__", "__ne__", "__or__", "__ror__", "__ior__", "__reduce_ex__",
    "get", "keys", "values", "items", "copy", "pop", "popitem", "setdefault", "update", "clear",
):  # fmt: skip
    setattr(StepInfo, _name, _reads_first(_name))
del _name


def _class_indices(core: ec.RideCore) -> np.ndarray:
    """``info["road_class_index"]`` of each of the core's road classes: its ISO 8608
    index, or :data:`MEASURED_ROAD_INDEX` for all on a measured road."""
    index = _iso_class_indices(core.config.road_classes)
    return index * 0 + MEASURED_ROAD_INDEX if core.measured is not None else index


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

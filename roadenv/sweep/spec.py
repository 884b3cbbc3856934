"""The sweep specification: a TOML file, checked whole before any trial starts.

A spec names what every trial trains (``[train]``, the options of ``train.py`` named
as in its ``config.json``; ``[train.env]``, the RoadRide-v0 options), the axes that
vary (``[grid]``: every combination; ``[space]``: sampled by ``random`` or
``optuna``), the seeds every configuration runs with, and how trials are scheduled::

    seeds = [0, 1]          # every configuration runs once per seed
    search = "grid"         # grid | random | optuna
    samples = 1             # configurations drawn by random / optuna
    metric = "reward"       # reward | comfort | tyre, on the validation roads
    scheduler = "fifo"      # fifo | asha (stops trials early on the validation metric)

    [train]
    preset = "ppo-fast"
    timesteps = 20000
    eval_episodes = 4

    [train.env]
    obs_mode = "full"

    [grid]
    "env.reward.tyre" = [0.3, 0.6]

    [space]
    learning_rate = { low = 1e-4, high = 1e-3, log = true }

Swept keys are named as in ``[train]``: ``algo``, ``preset``, ``timesteps``,
``n_envs``, any hyperparameter of the preset (``learning_rate``, ``gamma``,
``net_arch``, ...), ``residual.FIELD`` for a field of its residual section
(``[train.residual]``), and ``env.OPTION`` / ``env.reward.FIELD`` /
``env.vehicle.FIELD`` for the env. How a run is watched (``eval_freq``,
``eval_episodes``, ...) is set in ``[train]`` and never swept. ``[train] preset_file``
names a preset file (:mod:`roadenv.training.preset_file`, relative to the spec's
folder) whose presets ``preset`` may name.

Every check raises :class:`SpecError` (a ``ValueError``) with one line naming the
file, the key and the valid values. :meth:`SweepSpec.build` turns a configuration
and a seed into the :class:`~roadenv.training.TrainConfig` and
:class:`~roadenv.training.RunOptions` of one ordinary ``train.py`` run; the same
function checks the spec (every grid configuration, every sampled axis at its ends)
and builds each trial inside a Ray worker.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from roadenv._io import read_toml

#: Top-level keys of a spec.
SPEC_KEYS = (
    "seeds",
    "search",
    "samples",
    "metric",
    "scheduler",
    "search_seed",
    "asha",
    "train",
    "grid",
    "space",
)
SEARCHES = ("grid", "random", "optuna")
SCHEDULERS = ("fifo", "asha")
#: metric -> (validation column, Tune mode, results column). The validation runs the
#: deterministic policy on the validation roads (900,000 + i) with the training reward.
METRICS: dict[str, tuple[str, str, str]] = {
    "reward": ("mean_reward", "max", "reward"),
    "comfort": ("body_acc_weighted_rms", "min", "comfort_pct"),
    "tyre": ("tire_force_rms", "min", "tyre_pct"),
}
#: ``[train]`` keys of the TrainConfig (besides the hyperparameters and ``env``).
CONFIG_KEYS = ("algo", "preset", "timesteps", "n_envs")
#: ``[train]`` key of a preset file (relative to the spec's folder) whose presets
#: ``preset`` may name, as ``train.py --preset-file``.
PRESET_FILE = "preset_file"
#: ``[train]`` keys of the RunOptions: how a trial is watched; never swept.
RUN_KEYS = (
    "checkpoint_freq",
    "eval_freq",
    "eval_val_episodes",
    "eval_episodes",
    "eval_seed",
    "baselines",
)
#: Preset fields that are not hyperparameters a spec may set by name.
_NOT_HYPER = ("name", "timesteps", "n_envs", "normalize", "residual")
#: The table of the preset's residual section (``[train.residual]``; swept as ``residual.FIELD``).
RESIDUAL = "residual"
ASHA_KEYS = ("grace_period", "reduction_factor")
AXIS_KEYS = ("low", "high", "log", "integer", "values")
#: Env options that take a value or a list (a set or range to draw from).
_TUPLE_ENV = ("road_class", "speed_kmh", "payload_kg")
#: Env sub-tables a dotted key may reach into.
_NESTED_ENV = ("reward", "vehicle")


class SpecError(ValueError):
    """A sweep spec that cannot run (one line: file, key, what is valid)."""


class SweepError(ValueError):
    """A sweep that cannot start as asked (output directory, resume, Ray missing)."""


def _hyperparameter_defaults() -> dict[str, dict[str, Any]]:
    """algo -> {hyperparameter: default} of the preset classes."""
    from roadenv.training.presets import PPOPreset, SACPreset

    out: dict[str, dict[str, Any]] = {}
    for algo, cls in (("ppo", PPOPreset), ("sac", SACPreset)):
        out[algo] = {
            f.name: f.default
            for f in dataclasses.fields(cls)
            if f.name not in _NOT_HYPER and f.default is not dataclasses.MISSING
        }
    return out


def _residual_defaults() -> dict[str, Any]:
    """Field -> default of the preset's residual section a spec may set (not its ``env``:
    a table of env options; ``law`` has no default and is typed as a name)."""
    from roadenv.training.presets import ResidualPreset

    return {
        f.name: "" if f.default is dataclasses.MISSING else f.default
        for f in dataclasses.fields(ResidualPreset)
        if f.name != "env"
    }


def _env_defaults() -> dict[str, Any]:
    """RoadRide-v0 option -> default (nested tables as dicts of their fields)."""
    from roadenv.envs.config import RideConfig

    base = RideConfig()
    out: dict[str, Any] = {}
    for f in dataclasses.fields(RideConfig):
        v = getattr(base, f.name)
        if f.name in _NESTED_ENV:
            out[f.name] = {g.name: getattr(v, g.name) for g in dataclasses.fields(v)}
        else:
            out[f.name] = v
    return out


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _coerce(where: str, value: Any, default: Any, list_ok: bool = False) -> Any:
    """``value`` (from TOML) as the option's type, the type of its ``default``.

    A list becomes a tuple where the option takes one (``net_arch``; ``list_ok``:
    ``road_class``, ``speed_kmh``, ``payload_kg``). A ``default`` of None (no default,
    or PPO and SAC type it differently) keeps the value as given; the preset or the
    env then checks it. SpecError for a value of the wrong type.
    """
    if isinstance(value, dict):
        raise SpecError(f"{where}: expected a value, got a table")
    if isinstance(value, list):
        if not (list_ok or isinstance(default, tuple)):
            raise SpecError(f"{where}: expected a single value, got the list {value!r}")
        if isinstance(default, tuple) and default and _is_number(default[0]):
            if not all(_is_number(x) for x in value):
                raise SpecError(f"{where}: expected a list of numbers, got {value!r}")
        return tuple(value)
    if default is None:
        return value
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise SpecError(f"{where}: expected true or false, got {value!r}")
        return value
    if isinstance(default, int):
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if not (isinstance(value, int) and not isinstance(value, bool)):
            raise SpecError(f"{where}: expected an integer, got {value!r}")
        return value
    if isinstance(default, float):
        if not _is_number(value):
            raise SpecError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if isinstance(default, str):
        # A few string options also take numbers (SAC's target_entropy: "auto" or -4.0).
        if isinstance(value, bool) or not isinstance(value, (str, int, float)):
            raise SpecError(f"{where}: expected a string, got {value!r}")
        return value
    return value


@dataclass(frozen=True)
class Axis:
    """One sampled axis of ``[space]``: a range (``low``, ``high``, ``log``, ``integer``)
    or a set of ``values``."""

    key: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    integer: bool = False
    values: tuple[Any, ...] | None = None

    def sample(self, rng: np.random.Generator) -> Any:
        """One value drawn with ``rng`` (uniform; log-uniform with ``log``)."""
        if self.values is not None:
            return self.values[int(rng.integers(len(self.values)))]
        assert self.low is not None and self.high is not None
        if self.integer:
            return int(rng.integers(int(self.low), int(self.high) + 1))
        if self.log:
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        return float(rng.uniform(self.low, self.high))

    def ends(self) -> tuple[Any, ...]:
        """The values a spec check builds a trial with: both ends, or every value."""
        if self.values is not None:
            return self.values
        assert self.low is not None and self.high is not None
        if self.integer:
            return (int(self.low), int(self.high))
        return (float(self.low), float(self.high))

    def to_tune(self) -> Any:
        """The Ray Tune search-space domain of this axis."""
        from ray import tune

        if self.values is not None:
            return tune.choice(list(self.values))
        lo, hi = self.ends()
        if self.integer:
            return tune.randint(lo, hi + 1)  # Tune's upper bound is exclusive
        if self.log:
            return tune.loguniform(lo, hi)
        return tune.uniform(lo, hi)


@dataclass(frozen=True)
class Trial:
    """One trial: one configuration (``point``: swept key -> value) with one seed."""

    name: str
    seed: int
    point: dict[str, Any]
    config: int | None = None  # index of the configuration (grid / random)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "seed": self.seed, "point": self.point, "config": self.config}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Trial:
        return cls(name=d["name"], seed=int(d["seed"]), point=dict(d["point"]), config=d["config"])


def point_digest(point: Mapping[str, Any]) -> str:
    """A short hash of a configuration (names optuna's trials, whose points are not known ahead)."""
    return hashlib.sha256(json.dumps(point, sort_keys=True).encode()).hexdigest()[:8]


def _label(point: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in point.items()) or "the [train] configuration"


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep spec (see the module docstring). Build it with :func:`load_spec`."""

    seeds: tuple[int, ...]
    search: str
    samples: int
    metric: str
    scheduler: str
    search_seed: int
    grace_period: int | None
    reduction_factor: int
    train: dict[str, Any]
    env: dict[str, Any]
    grid: dict[str, tuple[Any, ...]]
    space: dict[str, Axis]
    source: str = "spec"
    document: dict[str, Any] = field(default_factory=dict, compare=False)
    #: The presets of ``[train] preset_file`` by name (``preset`` may name them).
    presets: dict[str, Any] = field(default_factory=dict, compare=False)

    # --- what is swept ------------------------------------------------------------
    @property
    def swept_keys(self) -> list[str]:
        """The swept keys, as named in the spec: the grid's, then the space's."""
        return [*self.grid, *self.space]

    @property
    def metric_mode(self) -> str:
        """``max`` or ``min``: how the validation metric is optimised."""
        return METRICS[self.metric][1]

    @property
    def tune_metric(self) -> str:
        """The name of the validation metric in the results Ray Tune sees."""
        return f"val_{self.metric}"

    @property
    def result_field(self) -> str:
        """The results column that ranks finished trials (on the test roads)."""
        return METRICS[self.metric][2]

    def points(self) -> list[dict[str, Any]]:
        """The configurations of a grid or random search, in order (not for optuna)."""
        if self.search == "optuna":
            raise ValueError("optuna proposes its configurations while it runs")
        combos = [
            dict(zip(self.grid, values, strict=True))
            for values in itertools.product(*self.grid.values())
        ]
        if self.search == "grid":
            return combos
        rng = np.random.default_rng(self.search_seed)
        draws = [{k: ax.sample(rng) for k, ax in self.space.items()} for _ in range(self.samples)]
        return [{**combo, **draw} for draw in draws for combo in combos]

    def trials(self) -> list[Trial]:
        """Every trial of a grid or random search: each configuration with each seed."""
        return [
            Trial(name=f"c{i:03d}-s{s}", seed=s, point=p, config=i)
            for i, p in enumerate(self.points())
            for s in self.seeds
        ]

    def optuna_trial(self, point: Mapping[str, Any], seed_index: int) -> Trial:
        """The trial of an optuna configuration and the seed of Ray's ``__trial_index__``."""
        seed = self.seeds[seed_index]
        return Trial(name=f"o{point_digest(point)}-s{seed}", seed=seed, point=dict(point))

    def max_timesteps(self) -> int:
        """The largest budget of any trial (Ray Tune ASHA's ``max_t``)."""
        if "timesteps" in self.space:
            return int(max(self.space["timesteps"].ends()))
        if "timesteps" in self.grid:
            return int(max(self.grid["timesteps"]))
        cfg, _ = self.build({}, self.seeds[0])
        return cfg.timesteps

    # --- one trial ----------------------------------------------------------------
    def build(self, point: Mapping[str, Any], seed: int) -> tuple[Any, Any]:
        """The (TrainConfig, RunOptions) of configuration ``point`` with ``seed``.

        Raises:
            SpecError: the combination is not a valid run (naming the configuration).
        """
        from roadenv.training import PRESETS, RunOptions, get_preset, make_train_config

        values = dict(self.train)
        env = copy.deepcopy(self.env)
        for key, v in point.items():
            if key.startswith("env."):
                parts = key.split(".")[1:]
                target = env
                for p in parts[:-1]:
                    target = target.setdefault(p, {})
                target[parts[-1]] = v
            else:
                values[key] = v
        where = f"{self.source}: {_label(point)}"
        residual = dict(values.pop(RESIDUAL, {}))
        for key in [k for k in values if k.startswith(f"{RESIDUAL}.")]:
            residual[key.split(".", 1)[1]] = values.pop(key)
        run = {k: values.pop(k) for k in RUN_KEYS if k in values}
        if "baselines" in run:
            b = run["baselines"]
            run["baselines"] = (b,) if isinstance(b, str) else tuple(b)
        algo = values.pop("algo", None)
        preset: Any = values.pop("preset", None)
        timesteps = values.pop("timesteps", None)
        n_envs = values.pop("n_envs", None)
        try:
            if preset is not None:
                preset = get_preset(preset, {**PRESETS, **self.presets})
            cfg = make_train_config(
                algo, preset, env_kwargs=env, seed=seed, timesteps=timesteps, n_envs=n_envs
            )
        except (TypeError, ValueError) as exc:
            raise SpecError(f"{where}: {exc}") from exc
        if values:
            defaults = _hyperparameter_defaults()[cfg.algo]
            bad = sorted(set(values) - set(defaults))
            if bad:
                raise SpecError(
                    f"{where}: {', '.join(bad)} is not a {cfg.algo} hyperparameter of preset "
                    f"{cfg.preset.name!r}; valid: {', '.join(defaults)}"
                )
            try:
                cfg = dataclasses.replace(cfg, preset=dataclasses.replace(cfg.preset, **values))
            except (TypeError, ValueError) as exc:
                raise SpecError(f"{where}: {exc}") from exc
        if residual:
            cfg = dataclasses.replace(cfg, preset=_with_residual(where, cfg.preset, residual))
        try:
            options = RunOptions(progress_bar=False, **run)
        except (TypeError, ValueError) as exc:
            raise SpecError(f"{where}: {exc}") from exc
        return cfg, options

    def to_json(self) -> str:
        """The spec document as JSON, with its preset file's presets (what a Ray worker
        rebuilds the spec from, without the files)."""
        from roadenv.training.presets import preset_to_dict

        presets = {
            name: {"algo": p.algo, "hyperparameters": preset_to_dict(p)}
            for name, p in self.presets.items()
        }
        return json.dumps({"source": self.source, "document": self.document, "presets": presets})


def _with_residual(where: str, preset: Any, fields: Mapping[str, Any]) -> Any:
    """``preset`` with ``fields`` over its residual section (a new section if it has none)."""
    from roadenv.training.presets import ResidualPreset

    try:
        if preset.residual is None:
            if "law" not in fields:
                raise ValueError(
                    f"preset {preset.name!r} has no residual law: set residual.law to add one"
                )
            section = ResidualPreset(**fields)
        else:
            section = dataclasses.replace(preset.residual, **fields)
        return dataclasses.replace(preset, residual=section)
    except (TypeError, ValueError) as exc:
        raise SpecError(f"{where}: {exc}") from exc


# --- parsing -------------------------------------------------------------------------
def _unknown(where: str, keys: Sequence[str], valid: Sequence[str]) -> None:
    bad = [k for k in keys if k not in valid]
    if bad:
        raise SpecError(f"{where}: unknown key {bad[0]!r}; valid keys: {', '.join(valid)}")


def _int(where: str, v: Any, lo: int, hi: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo or (hi is not None and v >= hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi})"
        raise SpecError(f"{where} must be an integer {rng}, got {v!r}")
    return v


def _choice(where: str, v: Any, choices: Sequence[str]) -> str:
    if v not in choices:
        raise SpecError(f"{where} must be one of {', '.join(choices)}; got {v!r}")
    return str(v)


def _env_table(where: str, table: Any, env_defaults: dict[str, Any]) -> dict[str, Any]:
    """The ``[train.env]`` table, checked and typed (sub-tables ``reward`` and ``vehicle``)."""
    if not isinstance(table, dict):
        raise SpecError(f"{where}: [train.env] must be a table")
    out: dict[str, Any] = {}
    for k, v in table.items():
        if k in _NESTED_ENV:
            sub = env_defaults[k]
            if not isinstance(v, dict):
                raise SpecError(f"{where}: [train.env.{k}] must be a table of its fields")
            _unknown(f"{where}: [train.env.{k}]", list(v), list(sub))
            out[k] = {f: _coerce(f"{where}: train.env.{k}.{f}", x, sub[f]) for f, x in v.items()}
            continue
        if k not in env_defaults:
            _unknown(f"{where}: [train.env]", [k], list(env_defaults))
        out[k] = _coerce(f"{where}: train.env.{k}", v, env_defaults[k], k in _TUPLE_ENV)
    return out


def _axis(where: str, key: str, raw: Any, default: Any) -> Axis:
    if not isinstance(raw, dict):
        raise SpecError(
            f"{where}: [space] {key!r} must be a table such as {{ low = 1e-4, high = 1e-3, "
            "log = true } or { values = [...] }"
        )
    _unknown(f"{where}: [space] {key!r}", list(raw), AXIS_KEYS)
    if "values" in raw:
        if set(raw) - {"values"}:
            raise SpecError(f"{where}: [space] {key!r}: give either values or low/high, not both")
        vals = raw["values"]
        if not isinstance(vals, list) or not vals:
            raise SpecError(f"{where}: [space] {key!r}: values must be a non-empty list")
        return Axis(key, values=tuple(vals))
    if "low" not in raw or "high" not in raw:
        raise SpecError(f"{where}: [space] {key!r} needs both low and high (or values)")
    lo, hi = raw["low"], raw["high"]
    log, integer = raw.get("log", False), raw.get("integer", False)
    if not isinstance(log, bool) or not isinstance(integer, bool):
        raise SpecError(f"{where}: [space] {key!r}: log and integer must be true or false")
    if integer is False and isinstance(default, int) and not isinstance(default, bool):
        integer = True  # an integer option is sampled as integers
    if not (_is_number(lo) and _is_number(hi)) or not lo < hi:
        raise SpecError(
            f"{where}: [space] {key!r}: low and high must be numbers with low < high, "
            f"got {lo!r}, {hi!r}"
        )
    if integer and not (float(lo).is_integer() and float(hi).is_integer()):
        raise SpecError(f"{where}: [space] {key!r}: an integer axis needs integer low and high")
    if log and integer:
        raise SpecError(f"{where}: [space] {key!r}: log applies to real-valued axes only")
    if log and lo <= 0:
        raise SpecError(f"{where}: [space] {key!r}: a log axis needs low > 0, got {lo!r}")
    if isinstance(default, (bool, str, tuple)):
        raise SpecError(
            f"{where}: [space] {key!r} is not a number: give it as {{ values = [...] }}"
        )
    return Axis(key, low=lo, high=hi, log=log, integer=integer)


@dataclass(frozen=True)
class _Keys:
    """What a spec's keys may name, each with its default (which types its values):
    the preset hyperparameters, the RoadRide-v0 options, the residual section's fields."""

    hyper: dict[str, Any]
    env: dict[str, Any]
    residual: dict[str, Any]

    @classmethod
    def load(cls) -> _Keys:
        hyper: dict[str, Any] = {}
        for defaults in _hyperparameter_defaults().values():
            for k, v in defaults.items():
                if k in hyper and type(hyper[k]) is not type(v):
                    hyper[k] = None  # typed differently by PPO and SAC: checked by the preset
                else:
                    hyper.setdefault(k, v)
        return cls(hyper=hyper, env=_env_defaults(), residual=_residual_defaults())

    def swept(self, src: str, key: str) -> tuple[Any, bool]:
        """(default, takes-a-list) of a swept key; SpecError for an unknown or
        unsweepable key."""
        if key.startswith("env."):
            return self._env_key(src, key)
        if key in RUN_KEYS:
            raise SpecError(
                f"{src}: {key!r} says how a trial is watched and cannot be swept; set it in [train]"
            )
        if key == "seed":
            raise SpecError(f"{src}: seeds are swept by the top-level 'seeds' list, not as a key")
        if key == "action_repeat":
            raise SpecError(
                f"{src}: 'action_repeat' cannot be swept: a trial's budget counts the policy's "
                "decisions, action_repeat env steps each, so trials with different values would "
                "train on unequal budgets; set it in [train]"
            )
        if key in ("algo", "preset"):
            return "", False
        if key in ("timesteps", "n_envs"):
            return 1, False
        if key in self.hyper:
            return self.hyper[key], False
        field_name = key.split(".", 1)[1] if key.startswith(f"{RESIDUAL}.") else None
        if field_name in self.residual:
            return self.residual[field_name], False
        valid = [
            *CONFIG_KEYS,
            *self.hyper,
            *(f"{RESIDUAL}.{f}" for f in self.residual),
            "env.OPTION",
            "env.reward.FIELD",
            "env.vehicle.FIELD",
        ]
        raise SpecError(f"{src}: unknown key {key!r}; valid keys: {', '.join(valid)}")

    def _env_key(self, src: str, key: str) -> tuple[Any, bool]:
        parts = key.split(".")[1:]
        if len(parts) == 2 and parts[0] in _NESTED_ENV:
            table = self.env[parts[0]]
            if parts[1] not in table:
                raise SpecError(
                    f"{src}: unknown key {key!r}; valid env.{parts[0]} fields: {', '.join(table)}"
                )
            return table[parts[1]], False
        if len(parts) != 1 or parts[0] not in self.env or parts[0] in _NESTED_ENV:
            opts = [f"env.{k}" for k in self.env if k not in _NESTED_ENV]
            raise SpecError(
                f"{src}: unknown key {key!r}; valid env keys: {', '.join(opts)}, "
                "env.reward.FIELD, env.vehicle.FIELD"
            )
        return self.env[parts[0]], parts[0] in _TUPLE_ENV


def _top_level(src: str, doc: Mapping[str, Any]) -> dict[str, Any]:
    """The spec's top-level keys: the seeds and how trials are searched and scheduled."""
    from roadenv.training.config import MAX_SEED

    _unknown(src, list(doc), SPEC_KEYS)
    seeds_raw = doc.get("seeds", [0])
    if not isinstance(seeds_raw, list) or not seeds_raw:
        raise SpecError(f"{src}: seeds must be a non-empty list of integers, got {seeds_raw!r}")
    seeds = tuple(_int(f"{src}: seeds", s, 0, MAX_SEED) for s in seeds_raw)
    if len(set(seeds)) != len(seeds):
        raise SpecError(f"{src}: seeds must be distinct, got {list(seeds)}")
    search = _choice(f"{src}: search", doc.get("search", "grid"), SEARCHES)
    samples = _int(f"{src}: samples", doc.get("samples", 1), 1)
    if search == "grid" and samples != 1:
        raise SpecError(
            f"{src}: samples applies to search = 'random' or 'optuna'; a grid runs every "
            f"combination once per seed (got samples = {samples})"
        )
    return {
        "seeds": seeds,
        "search": search,
        "samples": samples,
        "metric": _choice(f"{src}: metric", doc.get("metric", "reward"), list(METRICS)),
        "scheduler": _choice(f"{src}: scheduler", doc.get("scheduler", "fifo"), SCHEDULERS),
        "search_seed": _int(f"{src}: search_seed", doc.get("search_seed", 0), 0),
    }


def _asha_table(src: str, asha: Any, scheduler: str) -> dict[str, Any]:
    """``[asha]``: the grace period and the reduction factor of ASHA."""
    if not isinstance(asha, dict):
        raise SpecError(f"{src}: [asha] must be a table")
    if asha and scheduler != "asha":
        raise SpecError(f"{src}: [asha] is given but scheduler = {scheduler!r}")
    _unknown(f"{src}: [asha]", list(asha), ASHA_KEYS)
    grace = asha.get("grace_period")
    return {
        "grace_period": None if grace is None else _int(f"{src}: asha.grace_period", grace, 1),
        "reduction_factor": _int(
            f"{src}: asha.reduction_factor", asha.get("reduction_factor", 2), 2
        ),
    }


def _baselines(src: str, value: Any) -> list[str]:
    """``train.baselines``: ``"auto"`` or a list of law names."""
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise SpecError(f"{src}: train.baselines must be 'auto' or a list of law names")
    from agents import check_agent_name

    for n in names:
        if n != "auto":
            try:
                check_agent_name(n)
            except ValueError as exc:
                raise SpecError(f"{src}: train.baselines: {exc}") from exc
    return names


def _train_value(src: str, k: str, v: Any, keys: _Keys) -> Any:
    """One key of ``[train]`` (not ``env`` or ``preset_file``), checked and typed."""
    where = f"{src}: train.{k}"
    if k == "seed":
        raise SpecError(f"{where}: give the seeds as the top-level 'seeds' list")
    if k in ("algo", "preset"):
        if not isinstance(v, str):
            raise SpecError(f"{where} must be a string, got {v!r}")
        return v
    if k in ("timesteps", "n_envs"):
        return _int(where, v, 1)
    if k in ("checkpoint_freq", "eval_freq", "eval_seed"):
        return _int(where, v, 0)
    if k in ("eval_val_episodes", "eval_episodes"):
        return _int(where, v, 1)
    if k == "baselines":
        return _baselines(src, v)
    if k == RESIDUAL:
        if not isinstance(v, dict):
            raise SpecError(f"{src}: [train.residual] must be a table of its fields")
        _unknown(f"{src}: [train.residual]", list(v), list(keys.residual))
        return {f: _coerce(f"{where}.{f}", x, keys.residual[f]) for f, x in v.items()}
    if k in keys.hyper:
        return _coerce(where, v, keys.hyper[k])
    valid = [*CONFIG_KEYS, PRESET_FILE, *RUN_KEYS, "env", RESIDUAL, *keys.hyper]
    raise SpecError(f"{src}: unknown key 'train.{k}'; valid keys: {', '.join(valid)}")


def _train_table(
    src: str, raw: Any, keys: _Keys, presets: Mapping[str, Any] | None
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """``[train]``: (its keys, its ``env`` table, the presets of its ``preset_file``)."""
    if not isinstance(raw, dict):
        raise SpecError(f"{src}: [train] must be a table")
    train: dict[str, Any] = {}
    env: dict[str, Any] = {}
    file_presets = dict(presets or {})
    for k, v in raw.items():
        if k == PRESET_FILE:
            if not isinstance(v, str):
                raise SpecError(f"{src}: train.{k} must be a path, got {v!r}")
            if presets is None:
                from roadenv.training.preset_file import load_preset_file

                try:
                    file_presets = load_preset_file(Path(src).parent / v)
                except ValueError as exc:
                    raise SpecError(f"{src}: train.{k}: {exc}") from exc
        elif k == "env":
            env = _env_table(src, v, keys.env)
        else:
            train[k] = _train_value(src, k, v, keys)
    return train, env, file_presets


def _check_not_fixed(
    src: str, key: str, table: str, train: Mapping[str, Any], env: Mapping[str, Any]
) -> None:
    """SpecError if swept ``key`` is also set in ``[train]`` (or its tables)."""
    if key.startswith("env."):
        node: Any = env
        for p in key.split(".")[1:]:
            if not isinstance(node, dict) or p not in node:
                return
            node = node[p]
        raise SpecError(f"{src}: {key!r} is both set in [train.env] and swept in [{table}]")
    if key.startswith(f"{RESIDUAL}.") and key.split(".", 1)[1] in train.get(RESIDUAL, {}):
        raise SpecError(f"{src}: {key!r} is both set in [train.residual] and swept in [{table}]")
    if key in train:
        raise SpecError(f"{src}: {key!r} is both set in [train] and swept in [{table}]")


def _grid_table(
    src: str, raw: Any, keys: _Keys, train: Mapping[str, Any], env: Mapping[str, Any]
) -> dict[str, tuple[Any, ...]]:
    """``[grid]``: swept key -> its values, typed."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise SpecError(f"{src}: [grid] must be a table of KEY = [values]")
    if not raw:
        raise SpecError(f"{src}: [grid] is empty: give at least one KEY = [values]")
    grid: dict[str, tuple[Any, ...]] = {}
    for key, vals in raw.items():
        default, list_ok = keys.swept(src, key)
        if not isinstance(vals, list):
            raise SpecError(f"{src}: [grid] {key!r} must be a list of values, got {vals!r}")
        if not vals:
            raise SpecError(f"{src}: [grid] {key!r} is empty: the grid has no configuration")
        _check_not_fixed(src, key, "grid", train, env)
        grid[key] = tuple(_coerce(f"{src}: [grid] {key!r}", v, default, list_ok) for v in vals)
        if len(set(map(repr, grid[key]))) != len(grid[key]):
            raise SpecError(f"{src}: [grid] {key!r} lists a value twice: {vals!r}")
    return grid


def _space_table(
    src: str,
    raw: Any,
    keys: _Keys,
    train: Mapping[str, Any],
    env: Mapping[str, Any],
    *,
    search: str,
    grid: Mapping[str, Any],
) -> dict[str, Axis]:
    """``[space]``: swept key -> its sampled axis, typed."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise SpecError(f"{src}: [space] must be a table of KEY = {{ low, high }} axes")
    if not raw:
        raise SpecError(f"{src}: [space] is empty: give at least one axis")
    space: dict[str, Axis] = {}
    for key, value in raw.items():
        default, list_ok = keys.swept(src, key)
        if key in grid:
            raise SpecError(f"{src}: {key!r} is both in [grid] and in [space]")
        _check_not_fixed(src, key, "space", train, env)
        ax = _axis(src, key, value, default)
        if ax.values is not None:
            where = f"{src}: [space] {key!r}"
            ax = dataclasses.replace(
                ax, values=tuple(_coerce(where, v, default, list_ok) for v in ax.values)
            )
            if search == "optuna" and not all(
                isinstance(v, (str, int, float, bool)) for v in ax.ends()
            ):
                raise SpecError(
                    f"{where}: optuna takes single values (numbers, strings, booleans) as "
                    "categorical values, not lists"
                )
        space[key] = ax
    return space


def _check_search(src: str, search: str, grid: Mapping[str, Any], space: Mapping[str, Any]) -> None:
    """The axes a search needs: a grid none of [space]; random and optuna a [space]."""
    if search == "grid" and space:
        raise SpecError(f"{src}: [space] is sampled by search = 'random' or 'optuna', not 'grid'")
    if search != "grid" and not space:
        raise SpecError(f"{src}: search = {search!r} needs a [space] of axes to sample")
    if search == "optuna" and grid:
        raise SpecError(
            f"{src}: optuna proposes every value; give the [grid] axes as [space] "
            "axes with values = [...]"
        )


def parse_spec(
    document: Mapping[str, Any],
    source: str = "spec",
    *,
    check: bool = True,
    presets: Mapping[str, Any] | None = None,
) -> SweepSpec:
    """Check a parsed TOML document and build its :class:`SweepSpec`.

    Every configuration of a grid (and every sampled axis at both ends, and every
    categorical value) is built into a run configuration here, so a spec that
    passes has no trial that fails on its options (``check=False`` skips that, for a
    spec that was checked before, as in a Ray worker). ``[train] preset_file`` is read
    relative to the folder of ``source`` unless ``presets`` gives its presets (as
    :func:`spec_from_json` does).

    Raises:
        SpecError: one line naming ``source``, the key and what is valid.
    """
    src = str(source)
    doc = dict(document)
    top = _top_level(src, doc)
    asha = _asha_table(src, doc.get("asha", {}), top["scheduler"])
    keys = _Keys.load()
    train, env, file_presets = _train_table(src, doc.get("train", {}), keys, presets)
    grid = _grid_table(src, doc.get("grid"), keys, train, env)
    space = _space_table(src, doc.get("space"), keys, train, env, search=top["search"], grid=grid)
    _check_search(src, top["search"], grid, space)
    spec = SweepSpec(
        **top,
        **asha,
        train=train,
        env=env,
        grid=grid,
        space=space,
        source=src,
        document=copy.deepcopy(doc),
        presets=file_presets,
    )
    if check:
        _check_configurations(spec)
    return spec


def _check_configurations(spec: SweepSpec) -> None:
    """Build every configuration a trial can have (SpecError names the first bad one)."""
    src = spec.source
    points = [] if spec.search == "optuna" else spec.points()
    if spec.space:
        # Every axis at both ends (and every categorical value), so that a range that
        # reaches past an option's valid values is an error, not a draw that may fail.
        axes = list(spec.space.values())
        first = {k: v[0] for k, v in spec.grid.items()}
        base = {**first, **{ax.key: ax.ends()[0] for ax in axes}}
        points += [base] + [{**base, ax.key: v} for ax in axes for v in ax.ends()[1:]]
        points.append({**first, **{ax.key: ax.ends()[-1] for ax in axes}})
    built = [spec.build(p, spec.seeds[0]) for p in points]
    from roadenv.evaluation.seeds import check_evaluation_seeds

    for cfg, opts in built:
        if opts.eval_episodes < 1:
            raise SpecError(f"{src}: train.eval_episodes must be >= 1 (a trial's test roads)")
        try:
            check_evaluation_seeds(opts.eval_seed, opts.eval_episodes)
        except ValueError as exc:
            raise SpecError(f"{src}: train.eval_seed: {exc}") from exc
        needs_validation = spec.scheduler == "asha" or spec.search == "optuna"
        if needs_validation and opts.eval_freq < 1:
            why = "ASHA stops" if spec.scheduler == "asha" else "optuna ranks"
            raise SpecError(
                f"{src}: train.eval_freq must be > 0 with scheduler = {spec.scheduler!r} and "
                f"search = {spec.search!r}: {why} trials on the validation {spec.metric}"
            )
        if needs_validation and opts.eval_freq > cfg.timesteps:
            raise SpecError(
                f"{src}: train.eval_freq ({opts.eval_freq}) must be at most the budget "
                f"({cfg.timesteps} steps) so that every trial reports a validation {spec.metric}"
            )


def load_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and check the TOML spec at ``path`` (see :func:`parse_spec`)."""
    return parse_spec(read_toml(path, SpecError, "spec file"), source=str(path))


def spec_from_json(text: str) -> SweepSpec:
    """The spec of :meth:`SweepSpec.to_json` (in a Ray worker)."""
    from roadenv.training.presets import preset_from_dict

    d = json.loads(text)
    presets = {
        name: preset_from_dict(p["algo"], p["hyperparameters"])
        for name, p in d.get("presets", {}).items()
    }
    return parse_spec(d["document"], source=d["source"], check=False, presets=presets)

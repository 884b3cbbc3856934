"""The configuration of a training run, its seeds, and the typed ``KEY=VALUE`` parser.

A run is fully described by a :class:`TrainConfig` (what is trained: algorithm,
hyperparameters, env options, seed, budget; it must match on ``--resume``) and a
:class:`RunOptions` (how the run is watched: checkpoints, evaluation, logging; these
may change on resume). Both are written to ``config.json`` with the library versions.

Seeds policy (see ``docs/training.md``):

- training roads: env i of a run with ``--seed s`` is seeded
  ``TRAIN_SEED_BASE + s * MAX_ENVS + i`` (1,000,000 and up);
- validation roads of the periodic evaluation (``--eval-freq``): ``VALIDATION_SEED``
  + i (900,000 and up);
- test roads of the final evaluation: ``--eval-seed`` + i, by default 0..49, the
  seeds of ``roadenv evaluate`` (the harness refuses its tuning seeds 1000..1999).

The three blocks never overlap, so a policy is never scored on a road it trained on.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import platform
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from roadenv.envs.config import RewardWeights, RideConfig, make_config, merge_env_kwargs
from roadenv.road.iso8608 import iso_class
from roadenv.rundir import ALGOS
from roadenv.training.presets import (
    DEFAULT_PRESET,
    Preset,
    get_preset,
    legacy_hyperparameters,
    preset_defaults,
    preset_from_dict,
    preset_to_dict,
)
from roadenv.vehicle.params import VehicleParams

#: Training env i of a run with seed s is seeded TRAIN_SEED_BASE + s * MAX_ENVS + i.
TRAIN_SEED_BASE = 1_000_000
#: Largest number of training envs (each seed owns a block of MAX_ENVS road seeds).
MAX_ENVS = 1_000
#: Validation env i of the periodic evaluation is seeded VALIDATION_SEED + i.
VALIDATION_SEED = 900_000
#: Largest run seed (keeps training seeds below 2**31).
MAX_SEED = 1_000_000
#: Version of the config.json layout.
CONFIG_VERSION = 1

#: Nested dataclasses an ``--env-kwarg`` may reach into with a dotted key.
_NESTED: dict[str, type] = {"vehicle": VehicleParams, "reward": RewardWeights}
#: RideConfig fields that take a single value or a tuple (comma-separated on the CLI).
_TUPLE_FIELDS = ("road_class", "speed_kmh", "payload_kg")


def train_env_seed(seed: int) -> int:
    """Seed of training env 0 of a run with ``seed`` (env i: this + i)."""
    return TRAIN_SEED_BASE + seed * MAX_ENVS


# --- typed KEY=VALUE parsing ------------------------------------------------------------
def _parse_bool(key: str, raw: str) -> bool:
    text = raw.strip().lower()
    if text in ("1", "true", "yes", "on"):
        return True
    if text in ("0", "false", "no", "off"):
        return False
    raise ValueError(f"--env-kwarg {key}: expected a boolean (true/false), got {raw!r}")


def _parse_scalar(key: str, raw: str, like: Any) -> Any:
    """``raw`` parsed as the type of the default value ``like`` (bool, int, float, str)."""
    text = raw.strip()
    if isinstance(like, bool):
        return _parse_bool(key, text)
    if isinstance(like, int):
        try:
            return int(text)
        except ValueError as exc:
            raise ValueError(f"--env-kwarg {key}: expected an integer, got {raw!r}") from exc
    if isinstance(like, float):
        try:
            return float(text)
        except ValueError as exc:
            raise ValueError(f"--env-kwarg {key}: expected a number, got {raw!r}") from exc
    if isinstance(like, str):
        return text
    raise ValueError(f"--env-kwarg {key}: options of type {type(like).__name__} cannot be set here")


def parse_env_value(key: str, raw: str) -> Any:
    """The typed value of RoadRide-v0 option ``key`` from its text.

    The type is the field's default's: booleans accept true/false/1/0/yes/no/on/off,
    numbers are parsed with ``int``/``float``, strings are kept. ``road_class``,
    ``speed_kmh`` and ``payload_kg`` take a comma-separated list for a range or a
    set to draw from (``B,C,D``; ``40,100``). ``vehicle.FIELD`` and ``reward.FIELD``
    set one field of the nested parameters. Nothing is evaluated as code.

    Raises:
        TypeError: unknown option (listing the valid ones).
        ValueError: a value of the wrong type.
    """
    parts = key.split(".")
    defaults = RideConfig()
    if len(parts) == 2 and parts[0] in _NESTED:
        cls = _NESTED[parts[0]]
        names = [f.name for f in dataclasses.fields(cls)]
        if parts[1] not in names:
            raise TypeError(
                f"unknown RoadRide-v0 option {key!r}; valid {parts[0]} fields: {', '.join(names)}"
            )
        return _parse_scalar(key, raw, getattr(getattr(defaults, parts[0]), parts[1]))
    if len(parts) != 1:
        raise TypeError(f"unknown RoadRide-v0 option {key!r}")
    names = [f.name for f in dataclasses.fields(RideConfig)]
    if key not in names:
        raise TypeError(f"unknown RoadRide-v0 option {key!r}; valid options: {', '.join(names)}")
    if key in _NESTED:
        raise ValueError(f"--env-kwarg {key}: set one field at a time, e.g. {key}.FIELD=VALUE")
    default = getattr(defaults, key)
    if key in _TUPLE_FIELDS:
        like: Any = 1.0 if key != "road_class" else "C"
        items = [x for x in raw.split(",")]
        values = [_parse_scalar(key, x, like) for x in items]
        if key == "road_class":
            values = [iso_class(v) for v in values]
        return values[0] if len(values) == 1 else tuple(values)
    return _parse_scalar(key, raw, default)


def parse_env_kwargs(items: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """``["KEY=VALUE", ...]`` -> env kwargs (dotted keys grouped into nested dicts)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--env-kwarg must be KEY=VALUE, got {item!r}")
        value = parse_env_value(key, raw)
        if "." in key:
            group, sub = key.split(".", 1)
            out.setdefault(group, {})[sub] = value
        else:
            out[key] = value
    return out


def check_env_kwargs(env_kwargs: Mapping[str, Any]) -> RideConfig:
    """Validate env kwargs with the env's own checks (TypeError/ValueError naming the field)."""
    kwargs = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in env_kwargs.items()}
    return make_config(**kwargs)


def _jsonable(v: Any) -> Any:
    if isinstance(v, tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_jsonable(x) for x in v]
    return v


# --- the configuration -------------------------------------------------------------------
@dataclass(frozen=True)
class TrainConfig:
    """What a run trains. Every field must match the saved one on ``--resume``.

    Attributes:
        algo: ``ppo``, ``sac``, ``tqc`` or ``crossq`` (:data:`roadenv.rundir.ALGOS`).
        preset: the hyperparameter preset (its name is ``preset.name``).
        env_kwargs: RoadRide-v0 options of the training env (JSON-ready values).
        seed: run seed: the SB3/torch seed and the block of training road seeds.
        timesteps: the training budget in env steps (over all envs).
        n_envs: parallel training episodes in the native SB3 VecEnv.
    """

    algo: str
    preset: Preset
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    timesteps: int = 0
    n_envs: int = 1

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {', '.join(ALGOS)}, got {self.algo!r}")
        if self.preset.algo != self.algo:
            raise ValueError(
                f"preset {self.preset.name!r} is for {self.preset.algo}, not for {self.algo}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError(f"seed must be an integer, got {self.seed!r}")
        if not 0 <= self.seed < MAX_SEED:
            raise ValueError(f"seed must be in [0, {MAX_SEED}), got {self.seed}")
        if isinstance(self.timesteps, bool) or not isinstance(self.timesteps, int):
            raise ValueError(f"timesteps must be an integer, got {self.timesteps!r}")
        if self.timesteps < 1:
            raise ValueError(f"timesteps must be >= 1, got {self.timesteps}")
        if not 1 <= self.n_envs <= MAX_ENVS:
            raise ValueError(f"n_envs must be in [1, {MAX_ENVS}], got {self.n_envs}")
        check_env_kwargs(self.env_kwargs)

    @property
    def env_seed(self) -> int:
        """Seed of training env 0 (env i: ``env_seed + i``)."""
        return train_env_seed(self.seed)

    @property
    def ride_config(self) -> RideConfig:
        """The RoadRide-v0 configuration of the training env."""
        return check_env_kwargs(self.env_kwargs)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (``hyperparameters`` holds every preset field)."""
        return {
            "algo": self.algo,
            "preset": self.preset.name,
            "hyperparameters": preset_to_dict(self.preset),
            "env_kwargs": _jsonable(self.env_kwargs),
            "seed": self.seed,
            "train_env_seed": self.env_seed,
            "timesteps": self.timesteps,
            "n_envs": self.n_envs,
        }

    def digest(self) -> str:
        """A short hash of :meth:`to_dict` (stored with every checkpoint)."""
        return _digest(self.to_dict())

    def digests(self, saved_keys: Iterable[str] | None = None) -> set[str]:
        """The digests a checkpoint of this config may carry: :meth:`digest`, and, for
        a run whose ``config.json`` holds other hyperparameters (``saved_keys``: the ones
        it holds), the digest of what it held, where the difference is no difference:
        fields added since, at their defaults; the residual as flat ``residual_*``
        fields and the retired fields at their inert values, as written before the
        residual section (:func:`~roadenv.training.presets.legacy_hyperparameters`)."""
        out = {self.digest()}
        if saved_keys is None:
            return out
        keep = set(saved_keys)
        doc = self.to_dict()
        defaults = preset_defaults(type(self.preset))
        forms = (
            (doc["hyperparameters"], defaults),
            (legacy_hyperparameters(doc["hyperparameters"]), legacy_hyperparameters(defaults)),
        )
        for hyper, default in forms:
            later = [k for k in hyper if k not in keep]
            if all(k in default and default[k] == hyper[k] for k in later):
                saved = {k: v for k, v in hyper.items() if k in keep}
                out.add(_digest({**doc, "hyperparameters": saved}))
        return out


def _digest(doc: dict[str, Any]) -> str:
    text = json.dumps(doc, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class RunOptions:
    """How a run is watched and evaluated; may differ on ``--resume``.

    Attributes:
        checkpoint_freq: env steps between checkpoints (0: only at the end / on a signal).
        eval_freq: env steps between validation evaluations (0: none).
        eval_val_episodes: validation roads per periodic evaluation.
        eval_episodes: test roads of the final evaluation (0: skip it).
        eval_seed: road seed of the first test episode (episode i: eval_seed + i).
        baselines: classical laws in the final evaluation; ``"auto"`` = the best
            classical law by mean reward on the test roads.
        tensorboard: also log to TensorBoard under ``RUN_DIR/tensorboard``.
        progress_bar: the training's progress (a bar on a terminal, plain lines in a
            log: :class:`~roadenv.training.callbacks.TrainingProgress`).
        verbose: SB3 verbosity (0 or 1).
    """

    checkpoint_freq: int = 100_000
    eval_freq: int = 0
    eval_val_episodes: int = 16
    eval_episodes: int = 50
    eval_seed: int = 0
    baselines: tuple[str, ...] = ("auto",)
    tensorboard: bool = False
    progress_bar: bool = True
    verbose: int = 0

    def __post_init__(self) -> None:
        for name in ("checkpoint_freq", "eval_freq", "eval_episodes", "eval_seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {v!r}")
        if self.eval_val_episodes < 1:
            raise ValueError(f"eval_val_episodes must be >= 1, got {self.eval_val_episodes}")

    def to_dict(self) -> dict[str, Any]:
        return _jsonable(dataclasses.asdict(self))


def make_train_config(
    algo: str | None = None,
    preset: str | Preset | None = None,
    *,
    env_kwargs: Mapping[str, Any] | None = None,
    seed: int = 0,
    timesteps: int | None = None,
    n_envs: int | None = None,
) -> TrainConfig:
    """A TrainConfig from an algorithm and/or a preset, defaults from the preset.

    ``preset`` is a shipped preset's name or a preset itself (a variant, or one of a
    preset file's: :mod:`roadenv.training.preset_file`). ``algo`` defaults to the
    preset's, ``preset`` to :data:`DEFAULT_PRESET` of the algo (``ppo`` if neither is
    given); ``timesteps`` and ``n_envs`` to the preset's. The env options are the
    preset's recipe (``preset.env``) with ``env_kwargs`` over them.
    """
    if algo is not None and algo not in ALGOS:
        raise ValueError(f"--algo must be one of {', '.join(ALGOS)}, got {algo!r}")
    if preset is None:
        preset = DEFAULT_PRESET[algo or "ppo"]
    p = get_preset(preset) if isinstance(preset, str) else preset
    if algo is None:
        algo = p.algo
    elif p.algo != algo:
        raise ValueError(f"--preset {p.name} is a {p.algo} preset, but --algo is {algo}")
    return TrainConfig(
        algo=algo,
        preset=p,
        env_kwargs=merge_env_kwargs(p.env, dict(env_kwargs or {})),
        seed=seed,
        timesteps=int(timesteps if timesteps is not None else p.timesteps),
        n_envs=int(n_envs if n_envs is not None else p.n_envs),
    )


def versions() -> dict[str, str]:
    """Versions of Python and the libraries a run depends on."""
    import gymnasium
    import numpy
    import stable_baselines3
    import torch

    import roadenv

    return {
        "python": platform.python_version(),
        "roadenv": getattr(roadenv, "__version__", "unknown"),
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "numpy": numpy.__version__,
    }


def config_document(
    config: TrainConfig, options: RunOptions, extra: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The content of ``config.json``: the train config, the options, digest and versions."""
    doc: dict[str, Any] = {"config_version": CONFIG_VERSION}
    doc.update(config.to_dict())
    doc["config_digest"] = config.digest()
    doc["options"] = options.to_dict()
    doc["versions"] = versions()
    doc["torch_threads"] = 1
    if extra:
        doc.update(_jsonable(dict(extra)))
    return doc


def train_config_from_document(doc: Mapping[str, Any], source: str) -> TrainConfig:
    """Rebuild the TrainConfig saved in a ``config.json`` document.

    The hyperparameters are the saved values (``hyperparameters``), not the preset's
    current definition, so a run resumes with exactly what it started with.

    Raises:
        ValueError: a missing or malformed field, naming ``source`` and the field.
    """
    try:
        algo = str(doc["algo"])
        preset_name = str(doc["preset"])
        hyper = doc["hyperparameters"]
        env_kwargs = doc.get("env_kwargs", {})
        seed = int(doc["seed"])
        timesteps = int(doc["timesteps"])
        n_envs = int(doc["n_envs"])
    except KeyError as exc:
        raise ValueError(f"{source}: missing field {exc.args[0]!r}") from exc
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{source}: malformed field: {exc}") from exc
    if not isinstance(hyper, dict):
        raise ValueError(f"{source}: field 'hyperparameters' must be an object")
    if hyper.get("name") != preset_name:
        raise ValueError(
            f"{source}: field 'preset' is {preset_name!r} but hyperparameters.name is "
            f"{hyper.get('name')!r}"
        )
    try:
        preset = preset_from_dict(algo, hyper)
    except ValueError as exc:
        raise ValueError(f"{source}: field 'hyperparameters': {exc}") from exc
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"{source}: field 'env_kwargs' must be an object")
    try:
        return TrainConfig(
            algo=algo,
            preset=preset,
            env_kwargs=env_kwargs,
            seed=seed,
            timesteps=timesteps,
            n_envs=n_envs,
        )
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{source}: {exc}") from exc


def config_mismatch(saved: TrainConfig, wanted: TrainConfig) -> list[str]:
    """The fields where ``wanted`` differs from ``saved``, with both values.

    Env options are compared as the RoadRide-v0 configurations they make (a default
    given explicitly is no difference); hyperparameters field by field.
    """
    out = []
    for key in ("algo", "seed", "timesteps", "n_envs"):
        a, b = getattr(saved, key), getattr(wanted, key)
        if a != b:
            out.append(f"{key} (saved {a!r}, given {b!r})")
    ha, hb = preset_to_dict(saved.preset), preset_to_dict(wanted.preset)
    for key in ha:
        if ha[key] != hb.get(key):
            label = "preset" if key == "name" else f"hyperparameters.{key}"
            out.append(f"{label} (saved {ha[key]!r}, given {hb.get(key)!r})")
    ra, rb = saved.ride_config, wanted.ride_config
    for f in dataclasses.fields(ra):
        a, b = getattr(ra, f.name), getattr(rb, f.name)
        if a != b:
            out.append(f"env option {f.name} (saved {a!r}, given {b!r})")
    return out

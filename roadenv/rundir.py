"""The files of a training run directory and the one reader of its ``config.json``.

``train.py`` writes a run directory; ``agents.load_policy`` and ``train.py --resume``
read it. Both go through :func:`read_run_config`, so a malformed file gets the same
error wherever it is read. An RL Baselines3 Zoo run folder (``python -m rl_zoo3.train``)
is read by :func:`find_zoo_run`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

CONFIG_JSON = "config.json"
MODEL_ZIP = "model.zip"
VECNORMALIZE = "vecnormalize.pkl"
COMMAND_TXT = "command.txt"
#: The algorithms a run may name (the SB3 classes that load them: ``agents.policy``).
ALGOS: tuple[str, ...] = ("ppo", "sac", "tqc", "crossq")


class RunDirError(ValueError):
    """A run directory that cannot be used as asked (missing or inconsistent files)."""


def read_run_config(run_dir: str | Path) -> dict[str, Any]:
    """The document in ``run_dir/config.json``, checked: a JSON object with a known ``algo``
    and an ``env_kwargs`` object (the RoadRide-v0 options of the training env).

    Raises:
        RunDirError: the file is missing, not JSON, not an object, or its ``algo`` or
            ``env_kwargs`` are malformed (naming the file and the field).
    """
    path = Path(run_dir) / CONFIG_JSON
    if not path.is_file():
        raise RunDirError(f"{path} does not exist")
    try:
        doc = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RunDirError(f"{path} is not valid JSON: {exc}") from exc
    return check_run_document(doc, str(path))


def check_run_document(doc: Any, where: str) -> dict[str, Any]:
    """``doc`` as a run's config document: a JSON object with a known ``algo`` (lower
    case) and an ``env_kwargs`` object (``{}`` if absent); RunDirError naming ``where``
    and the field otherwise. The checks of :func:`read_run_config`, for a document
    given another way (a model zip's options on the command line)."""
    if not isinstance(doc, dict):
        raise RunDirError(f"{where} must hold a JSON object")
    algo = doc.get("algo")
    if not isinstance(algo, str) or algo.lower() not in ALGOS:
        raise RunDirError(f"{where}: 'algo' must be one of {', '.join(ALGOS)}, got {algo!r}")
    env_kwargs = doc.get("env_kwargs", {})
    if not isinstance(env_kwargs, dict):
        raise RunDirError(f"{where}: 'env_kwargs' must be an object of RoadRide-v0 options")
    return {**doc, "algo": algo.lower(), "env_kwargs": env_kwargs}


def bare_model_zip(path: str | Path) -> bool:
    """Whether ``path`` is a model zip with no ``config.json`` beside it (a plain SB3
    ``model.save()`` file, which needs its algorithm and env options from elsewhere);
    an rl-zoo3 run's zip is not bare."""
    p = Path(path)
    if not (p.is_file() and p.suffix.lower() == ".zip") or (p.parent / CONFIG_JSON).is_file():
        return False
    try:
        return find_zoo_run(p) is None
    except RunDirError:
        return False  # a broken rl-zoo3 run: its own check names the fault


def normalises_observations(doc: dict[str, Any]) -> bool:
    """Whether the run trained on VecNormalize-d observations (``hyperparameters.normalize``)."""
    norm = (doc.get("hyperparameters") or {}).get("normalize") or {}
    return bool(norm.get("norm_obs", False)) if isinstance(norm, dict) else False


def frame_stack_of(doc: dict[str, Any]) -> int:
    """How many observations the run's policy sees at once (``hyperparameters.frame_stack``)."""
    value = (doc.get("hyperparameters") or {}).get("frame_stack", 1)
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise RunDirError(
            f"config.json: hyperparameters.frame_stack must be an integer >= 1, got {value!r}"
        )
    return value


#: The largest ``action_repeat`` (100 control steps: 1 s at 100 Hz).
MAX_ACTION_REPEAT = 100


def check_action_repeat(value: Any, frame_stack: int = 1) -> int:
    """``value`` if it is an integer in [1, MAX_ACTION_REPEAT], and 1 where the policy
    stacks frames (``frame_stack`` above 1); else ValueError."""
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_ACTION_REPEAT:
        raise ValueError(
            f"action_repeat must be an integer in [1, {MAX_ACTION_REPEAT}], got {value!r}"
        )
    if value > 1 and frame_stack > 1:
        raise ValueError(
            f"action_repeat {value} and frame_stack {frame_stack}: a frame stack needs the "
            "policy to act at every control step (action_repeat 1)"
        )
    return value


def action_repeat_of(doc: dict[str, Any]) -> int:
    """Every how many control steps the run's network acts (``hyperparameters.action_repeat``;
    1 for a run saved before the field)."""
    value = (doc.get("hyperparameters") or {}).get("action_repeat", 1)
    frame_stack = frame_stack_of(doc)
    try:
        return check_action_repeat(value, frame_stack)
    except ValueError as exc:
        raise RunDirError(f"config.json: hyperparameters.{exc}") from exc


#: The residual section's fields as a ``config.json`` held them before the section:
#: flat hyperparameters beside ``residual``, which then held the law's name (or null).
LEGACY_RESIDUAL_FIELDS: dict[str, str] = {
    "residual_scale": "scale",
    "residual_env": "env",
    "residual_observe": "observe",
    "residual_baseline": "baseline",
    "residual_roughness": "roughness",
}


def residual_hyperparameters(hyper: Mapping[str, Any]) -> dict[str, Any]:
    """``hyperparameters`` with the residual as one section: ``residual`` an object
    (``law``, ``scale``, ``env``, ``observe``, ``baseline``, ``roughness``) or null.

    A document written before the section (``residual`` the law's name, the
    ``residual_*`` fields of :data:`LEGACY_RESIDUAL_FIELDS` beside it) is folded into
    it; one written with the section is returned as it is (a copy).
    """
    out = dict(hyper)
    if isinstance(out.get("residual"), Mapping):
        return out
    legacy = {field: out.pop(key) for key, field in LEGACY_RESIDUAL_FIELDS.items() if key in out}
    law = out.get("residual")
    out["residual"] = None if law is None else {"law": law, **legacy}
    return out


def residual_section(doc: Mapping[str, Any]) -> dict[str, Any] | None:
    """The residual section of a run's ``hyperparameters`` (see
    :func:`residual_hyperparameters`), or None for a policy without a law. Fields the
    document does not hold are left out (the law's own defaults apply); the values are
    checked where the law is built (:class:`agents.residual.ResidualBase`).

    Raises:
        RunDirError: the section or its ``env`` is not an object.
    """
    section = residual_hyperparameters(doc.get("hyperparameters") or {})["residual"]
    if section is None:
        return None
    if not isinstance(section, Mapping):
        raise RunDirError(
            f"config.json: hyperparameters.residual must be an object or null, got {section!r}"
        )
    design = section.get("env", {})
    if not isinstance(design, Mapping):
        raise RunDirError(
            f"config.json: hyperparameters.residual.env must be an object, got {design!r}"
        )
    return {**section, "env": dict(design)}


# --- RL Baselines3 Zoo runs ------------------------------------------------------------
#: The algorithms of an rl-zoo3 run that ``agents.load_policy`` loads (TQC from sb3-contrib).
ZOO_ALGOS: tuple[str, ...] = ("ppo", "sac", "tqc")
#: The env ids an rl-zoo3 run of this project may name.
ZOO_ENV_IDS: tuple[str, ...] = ("RoadRide-v0",)
#: rl-zoo3 hyperparameters that change what the policy observes; a run that used one
#: cannot be evaluated on the bare env.
ZOO_OBSERVATION_WRAPPERS: tuple[str, ...] = ("env_wrapper", "frame_stack", "vec_env_wrapper")
ZOO_CONFIG = "config.yml"
ZOO_ARGS = "args.yml"


@dataclass(frozen=True)
class ZooRun:
    """An RL Baselines3 Zoo run folder, as ``python -m rl_zoo3.train`` writes it::

        LOG/ALGO/ENV_N/ENV.zip              the final model (or another zip given)
        LOG/ALGO/ENV_N/ENV/config.yml       the hyperparameters (env_kwargs, normalize)
        LOG/ALGO/ENV_N/ENV/args.yml         the command-line arguments (algo, env)
        LOG/ALGO/ENV_N/ENV/vecnormalize.pkl VecNormalize statistics (with normalize)

    Attributes:
        run_dir: ``LOG/ALGO/ENV_N``; params_dir: ``run_dir/ENV``; model: the zip.
        env_id, algo: from ``args.yml``.
        env_kwargs: the RoadRide-v0 options it trained with (the command line's
            ``--env-kwargs`` if given, else ``config.yml``'s, as rl-zoo3 applies them).
        normalize: the VecNormalize options, or None without normalisation.
    """

    run_dir: Path
    params_dir: Path
    model: Path
    env_id: str
    algo: str
    env_kwargs: dict[str, Any]
    normalize: dict[str, Any] | None

    @property
    def vecnormalize(self) -> Path:
        return self.params_dir / VECNORMALIZE

    @property
    def normalises_observations(self) -> bool:
        """VecNormalize normalises observations unless ``norm_obs=False`` is given."""
        return self.normalize is not None and bool(self.normalize.get("norm_obs", True))

    def document(self) -> dict[str, Any]:
        """The run as a config document like :func:`read_run_config`'s."""
        return {
            "source": "rl-zoo3",
            "algo": self.algo,
            "env_id": self.env_id,
            "env_kwargs": dict(self.env_kwargs),
            "hyperparameters": {
                "normalize": dict(self.normalize or {}, norm_obs=self.normalises_observations)
            },
        }


def _zoo_params_dir(run_dir: Path) -> Path | None:
    """The one ``ENV`` folder of ``run_dir`` holding config.yml and args.yml, if any."""
    found = [
        c
        for c in sorted(run_dir.iterdir())
        if c.is_dir() and (c / ZOO_CONFIG).is_file() and (c / ZOO_ARGS).is_file()
    ]
    if len(found) > 1:
        raise RunDirError(
            f"{run_dir}: more than one rl-zoo3 params folder ({', '.join(c.name for c in found)})"
        )
    return found[0] if found else None


def find_zoo_run(path: str | Path) -> ZooRun | None:
    """The rl-zoo3 run at ``path`` (its run folder, its params folder or a model zip in it),
    or None if ``path`` is not laid out as one (e.g. a ``train.py`` run directory).

    Raises:
        RunDirError: the folder is an rl-zoo3 run but its files are missing or malformed
            (naming the file and the field).
    """
    p = Path(path)
    if p.is_dir() and (p / ZOO_CONFIG).is_file() and (p / ZOO_ARGS).is_file():
        params, run_dir, model = p, p.parent, None
    elif p.is_dir():
        run_dir, model = p, None
        found = _zoo_params_dir(p)
        if found is None:
            return None
        params = found
    elif p.is_file() and p.suffix.lower() == ".zip":
        run_dir, model = p.parent, p
        found = _zoo_params_dir(p.parent)
        if found is None:
            return None
        params = found
    else:
        return None
    args = _read_zoo_yaml(params / ZOO_ARGS)
    config = _read_zoo_yaml(params / ZOO_CONFIG)
    env_id, algo = args.get("env"), args.get("algo")
    if env_id not in ZOO_ENV_IDS:
        raise RunDirError(
            f"{params / ZOO_ARGS}: env must be one of {', '.join(ZOO_ENV_IDS)}, got {env_id!r}"
        )
    if not isinstance(algo, str) or algo.lower() not in ZOO_ALGOS:
        raise RunDirError(
            f"{params / ZOO_ARGS}: algo must be one of {', '.join(ZOO_ALGOS)}, got {algo!r}"
        )
    wrappers = [k for k in ZOO_OBSERVATION_WRAPPERS if config.get(k)]
    if wrappers:
        raise RunDirError(
            f"{params / ZOO_CONFIG}: the run wrapped its env ({', '.join(wrappers)}), so the "
            "policy saw another observation than RoadRide-v0's; it cannot be evaluated on the env"
        )
    env_kwargs = args.get("env_kwargs") or config.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict):
        raise RunDirError(f"{params}: env_kwargs must be a mapping of RoadRide-v0 options")
    if model is None:
        model = run_dir / f"{env_id}.zip"
    if not model.is_file():
        raise FileNotFoundError(f"no model {model.name} in the rl-zoo3 run folder {str(run_dir)!r}")
    return ZooRun(
        run_dir=run_dir,
        params_dir=params,
        model=model,
        env_id=str(env_id),
        algo=algo.lower(),
        env_kwargs=dict(env_kwargs),
        normalize=_zoo_normalize(params / ZOO_CONFIG, config.get("normalize", False)),
    )


def _read_zoo_yaml(path: Path) -> dict[str, Any]:
    """A YAML file rl-zoo3 wrote (an OrderedDict dumped by PyYAML), read without running code."""
    try:
        import yaml
    except ImportError as exc:  # pragma: no cover - PyYAML comes with the zoo extra
        raise RunDirError(f"reading {path} needs PyYAML: pip install 'roadenv[zoo]'") from exc

    class _Loader(yaml.SafeLoader):
        pass

    def _ordered(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
        (pairs,) = loader.construct_sequence(node, deep=True)
        return {str(k): v for k, v in pairs}

    _Loader.add_constructor(
        "tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered
    )
    try:
        doc = yaml.load(path.read_text(), Loader=_Loader)  # noqa: S506 - a SafeLoader
    except (yaml.YAMLError, ValueError, TypeError) as exc:
        raise RunDirError(f"{path} is not an rl-zoo3 YAML file: {exc}") from exc
    if not isinstance(doc, dict):
        raise RunDirError(f"{path} must hold a mapping")
    return doc


def _zoo_normalize(path: Path, value: Any) -> dict[str, Any] | None:
    """rl-zoo3's ``normalize`` hyperparameter (a bool, a mapping, or a string holding a
    dict literal or ``dict(key=value, ...)``) as VecNormalize options, or None."""
    if value is False or value is None:
        return None
    if value is True:
        return {}
    if isinstance(value, dict):
        return dict(value)
    if isinstance(value, str):
        import ast

        try:
            tree = ast.parse(value, mode="eval").body
            if (
                isinstance(tree, ast.Call)
                and isinstance(tree.func, ast.Name)
                and tree.func.id == "dict"
                and not tree.args
            ):
                out = {str(kw.arg): ast.literal_eval(kw.value) for kw in tree.keywords}
            else:
                out = ast.literal_eval(tree)
        except (SyntaxError, ValueError) as exc:
            raise RunDirError(
                f"{path}: normalize must be a bool or a dict of literals, got {value!r}"
            ) from exc
        if isinstance(out, dict):
            return out
    raise RunDirError(f"{path}: normalize must be a bool or a dict of literals, got {value!r}")

"""The files of a training run directory and the one reader of its ``config.json``.

``train.py`` writes a run directory; ``agents.load_policy`` and ``train.py --resume``
read it. Both go through :func:`read_run_config`, so a malformed file gets the same
error wherever it is read.
"""

from __future__ import annotations

import json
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
    if not isinstance(doc, dict):
        raise RunDirError(f"{path} must hold a JSON object")
    algo = doc.get("algo")
    if not isinstance(algo, str) or algo.lower() not in ALGOS:
        raise RunDirError(f"{path}: 'algo' must be one of {', '.join(ALGOS)}, got {algo!r}")
    env_kwargs = doc.get("env_kwargs", {})
    if not isinstance(env_kwargs, dict):
        raise RunDirError(f"{path}: 'env_kwargs' must be an object of RoadRide-v0 options")
    return {**doc, "algo": algo.lower(), "env_kwargs": env_kwargs}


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

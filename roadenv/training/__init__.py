"""Training PPO and SAC on RoadRide-v0: presets, run configuration, checkpoints, callbacks.

    from roadenv.training import make_train_config, RunOptions, train
    cfg = make_train_config("ppo", "ppo-fast", timesteps=50_000)
    train(cfg, RunOptions(eval_episodes=0), "runs/quick")

``train.py`` is the command line over :func:`roadenv.training.cli.main`; the run
directory layout, the seeds policy and the resume semantics are in
``docs/training.md``. Importing this package imports none of its modules: each name
below is imported from its module when it is first used (``train.py --help`` stays
fast; torch and SB3 come with the trainer).
"""

from __future__ import annotations

import importlib
from typing import Any

#: Each public name -> the module that defines it.
_NAMES: dict[str, str] = {
    "CheckpointError": "roadenv.training.checkpoint",
    "latest_checkpoint": "roadenv.training.checkpoint",
    "MAX_ENVS": "roadenv.training.config",
    "TRAIN_SEED_BASE": "roadenv.training.config",
    "VALIDATION_SEED": "roadenv.training.config",
    "RunOptions": "roadenv.training.config",
    "TrainConfig": "roadenv.training.config",
    "make_train_config": "roadenv.training.config",
    "parse_env_kwargs": "roadenv.training.config",
    "train_env_seed": "roadenv.training.config",
    "DEFAULT_PRESET": "roadenv.training.presets",
    "PRESETS": "roadenv.training.presets",
    "NormalizePreset": "roadenv.training.presets",
    "PPOPreset": "roadenv.training.presets",
    "SACPreset": "roadenv.training.presets",
    "get_preset": "roadenv.training.presets",
    "RunDirError": "roadenv.training.run",
    "TrainResult": "roadenv.training.run",
    "train": "roadenv.training.run",
}

__all__ = sorted(_NAMES)


def __getattr__(name: str) -> Any:
    if name not in _NAMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_NAMES[name]), name)
    globals()[name] = value  # imported once
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_NAMES})

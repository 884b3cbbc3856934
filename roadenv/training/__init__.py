"""Training PPO, SAC, TQC and CrossQ on RoadRide-v0, then evaluating the policy.

    from roadenv.training import make_train_config, RunOptions, train, train_and_evaluate
    cfg = make_train_config("ppo", "ppo-fast", timesteps=50_000)
    train(cfg, RunOptions(eval_episodes=0), "runs/quick")         # train only
    train_and_evaluate(cfg, RunOptions(), "runs/quick-eval")      # as train.py does

Its modules: :mod:`~roadenv.training.presets` (the typed presets),
:mod:`~roadenv.training.preset_file` (more presets from a TOML file),
:mod:`~roadenv.training.config` (a run's configuration and seeds),
:mod:`~roadenv.training.run` (the trainer: fresh runs, resume, signals),
:mod:`~roadenv.training.checkpoint` and :mod:`~roadenv.training.callbacks`, the
training env's wrappers (:mod:`~roadenv.training.residual`,
:mod:`~roadenv.training.baseline`, :mod:`~roadenv.training.repeat`),
:mod:`~roadenv.training.final_evaluation` (the policy against passive and the best
classical law), :mod:`~roadenv.training.train_and_evaluate`,
:mod:`~roadenv.training.plots` (the learning curve) and :mod:`~roadenv.training.cli`
(``train.py``), :mod:`~roadenv.training.imitation` and
:mod:`~roadenv.training.imitation_cli` (learning the MPC by DAgger),
:mod:`~roadenv.training.export` (ONNX, Minari). The run directory layout, the seeds policy and the resume semantics
are in ``docs/training.md``. Importing this package imports none of its modules: each name below is imported
from its module when it is first used (``train.py --help`` stays fast; torch and SB3
come with the trainer).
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
    "BasePreset": "roadenv.training.presets",
    "ResidualPreset": "roadenv.training.presets",
    "RunReport": "roadenv.training.train_and_evaluate",
    "train_and_evaluate": "roadenv.training.train_and_evaluate",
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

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
(``train.py``). The run directory layout, the seeds policy and the resume semantics
are in ``docs/training.md``. Importing this package does not import torch or SB3
beyond what the presets need.
"""

from __future__ import annotations

from roadenv.training.checkpoint import CheckpointError, latest_checkpoint
from roadenv.training.config import (
    MAX_ENVS,
    TRAIN_SEED_BASE,
    VALIDATION_SEED,
    RunOptions,
    TrainConfig,
    make_train_config,
    parse_env_kwargs,
    train_env_seed,
)
from roadenv.training.presets import (
    DEFAULT_PRESET,
    PRESETS,
    BasePreset,
    NormalizePreset,
    PPOPreset,
    ResidualPreset,
    SACPreset,
    get_preset,
)
from roadenv.training.run import RunDirError, TrainResult, train
from roadenv.training.train_and_evaluate import RunReport, train_and_evaluate

__all__ = [
    "DEFAULT_PRESET",
    "MAX_ENVS",
    "PRESETS",
    "TRAIN_SEED_BASE",
    "VALIDATION_SEED",
    "BasePreset",
    "CheckpointError",
    "NormalizePreset",
    "PPOPreset",
    "ResidualPreset",
    "RunDirError",
    "RunOptions",
    "RunReport",
    "SACPreset",
    "TrainConfig",
    "TrainResult",
    "get_preset",
    "latest_checkpoint",
    "make_train_config",
    "parse_env_kwargs",
    "train",
    "train_and_evaluate",
    "train_env_seed",
]

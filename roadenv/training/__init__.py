"""Training PPO and SAC on RoadRide-v0: presets, run configuration, checkpoints, callbacks.

    from roadenv.training import make_train_config, RunOptions, train
    cfg = make_train_config("ppo", "ppo-fast", timesteps=50_000)
    train(cfg, RunOptions(eval_episodes=0), "runs/quick")

``train.py`` is the command line over :func:`roadenv.training.cli.main`; the run
directory layout, the seeds policy and the resume semantics are in
``docs/training.md``. Importing this package does not import torch or SB3 beyond
what the presets need.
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

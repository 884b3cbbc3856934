"""Tiny training runs for the tests: a budget of a few thousand steps on 4 envs, quiet."""

from __future__ import annotations

from roadenv.training import RunOptions, TrainConfig, make_train_config

#: No final evaluation, no progress, a checkpoint only at the end.
QUIET = RunOptions(eval_episodes=0, progress_bar=False, checkpoint_freq=0)


def tiny(algo: str, steps: int, **kw: object) -> TrainConfig:
    """``algo``'s fast preset on 4 envs for ``steps`` steps (``kw``: more TrainConfig fields)."""
    preset = "ppo-fast" if algo == "ppo" else "sac-fast"
    return make_train_config(algo, preset, timesteps=steps, n_envs=4, **kw)  # type: ignore[arg-type]

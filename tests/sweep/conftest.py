"""Fixtures of the sweep tests: tiny specs, and one local Ray instance per module."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

#: A trial that takes seconds: ppo-fast on 4 envs, 2 rollouts of 1,024 steps, 1 s
#: episodes, 2 test roads, LQR as the only classical law of the evaluation.
TINY_TRAIN = """
[train]
preset = "ppo-fast"
timesteps = {timesteps}
n_envs = 4
checkpoint_freq = 1024
eval_episodes = 2
eval_val_episodes = 2
baselines = ["lqr"]
{extra}
[train.env]
episode_seconds = 1.0
"""


def write_spec(
    path: Path, head: str, extra_train: str = "", tail: str = "", timesteps: int = 2048
) -> Path:
    """A spec file: ``head`` (top-level keys), the tiny [train] table, then ``tail``."""
    train = TINY_TRAIN.format(extra=extra_train, timesteps=timesteps)
    path.write_text(head.strip() + "\n" + train + tail)
    return path


@pytest.fixture(scope="module")
def local_ray() -> Iterator[None]:
    """One local Ray instance with 2 CPUs for every test of a module (starting one costs ~6 s)."""
    ray = pytest.importorskip("ray")
    from roadenv.sweep.driver import init_local_ray

    init_local_ray(num_cpus=2)  # as run_sweep starts one: on 127.0.0.1 only
    try:
        yield
    finally:
        ray.shutdown()

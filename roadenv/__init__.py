"""roadenv: a reinforcement-learning benchmark for semi-active vehicle ride control.

``import roadenv`` registers ``RoadRide-v0`` with Gymnasium::

    import gymnasium as gym
    import roadenv

    env = gym.make("RoadRide-v0")                      # single env
    venv = gym.make_vec("RoadRide-v0", num_envs=1024,
                        vectorization_mode="vector_entry_point")  # native batched env
    sb3_env = roadenv.make_sb3_vec_env(16, seed=0)     # native SB3 VecEnv
    mo_env = gym.make("MORoadRide-v0")                 # vector reward (MO-Gymnasium)

Layers, each a subpackage, from the physics up to the command line (the import
contracts of ``pyproject.toml``):

- :mod:`roadenv.road` - ISO 8608 spectra, four-wheel coherent random roads with the
  seed paper's frequency compensation, estimators, IRI, obstacles, road files.
- :mod:`roadenv.comfort` - ISO 2631-1 frequency weightings and ride metrics.
- :mod:`roadenv.vehicle` - the seed paper's 7-DOF full-vehicle ride model as one
  batched core.
- :mod:`roadenv.envs` - the ``RoadRide-v0`` (and ``MORoadRide-v0``) Gymnasium
  environment, its batched core, its vector and SB3 forms and its adjoint.
- :mod:`roadenv.plots` - figures of the roads and of the vehicle model.
- :mod:`roadenv.evaluation` - the evaluation harness (every agent on the same roads,
  statistics against passive), the non-causal oracle, seed groups, reports, the gain
  search of the classical laws.
- :mod:`roadenv.training` - ``train.py``: presets and preset files, run configuration,
  training PPO, SAC, TQC and CrossQ with checkpoints and resume, the final evaluation.
- :mod:`roadenv.sweep` - sweeps of training runs on Ray Tune.
- :mod:`roadenv.cli` - the ``roadenv`` command line.

Beside them, :mod:`roadenv.rundir` holds the files of a training run directory and the
one reader of its ``config.json``. The controllers (classical laws, trained policies)
are the top-level package :mod:`agents`, between the envs and the evaluation.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from gymnasium.envs.registration import register, registry

if TYPE_CHECKING:
    from stable_baselines3.common.vec_env import VecEnv

__version__ = "0.1.0"

ENV_ID = "RoadRide-v0"
#: The same env with a vector reward (MO-Gymnasium's conventions; see roadenv.envs.mo_env).
MO_ENV_ID = "MORoadRide-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="roadenv.envs.ride_env:RoadRideEnv",
        vector_entry_point="roadenv.envs.vector:RoadRideVectorEnv",
    )
if MO_ENV_ID not in registry:
    # Gymnasium's env checker expects a scalar reward; mo_gymnasium.make disables it too.
    register(
        id=MO_ENV_ID,
        entry_point="roadenv.envs.mo_env:MORoadRideEnv",
        disable_env_checker=True,
    )


def make_sb3_vec_env(n_envs: int, seed: int | None = None, **env_kwargs: Any) -> VecEnv:
    """The native SB3 VecEnv of RoadRide-v0 (see :func:`roadenv.envs.sb3.make_sb3_vec_env`)."""
    from roadenv.envs.sb3 import make_sb3_vec_env as _make

    return _make(n_envs, seed=seed, **env_kwargs)

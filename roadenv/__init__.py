"""roadenv: a reinforcement-learning benchmark for semi-active vehicle ride control.

``import roadenv`` registers ``RoadRide-v0`` with Gymnasium::

    import gymnasium as gym
    import roadenv

    env = gym.make("RoadRide-v0")                      # single env
    venv = gym.make_vec("RoadRide-v0", num_envs=1024,
                        vectorization_mode="vector_entry_point")  # native batched env
    sb3_env = roadenv.make_sb3_vec_env(16, seed=0)     # native SB3 VecEnv
    mo_env = gym.make("MORoadRide-v0")                 # vector reward (MO-Gymnasium)

Layers, each a subpackage:

- :mod:`roadenv.road` - ISO 8608 spectra, four-wheel coherent random roads with the
  seed paper's frequency compensation, estimators, IRI, road files.
- :mod:`roadenv.vehicle` - the seed paper's 7-DOF full-vehicle ride model as one
  batched core.
- :mod:`roadenv.comfort` - ISO 2631-1 frequency weightings and ride metrics.
- :mod:`roadenv.envs` - the ``RoadRide-v0`` Gymnasium environment and its vector forms.
- :mod:`roadenv.cli` - the ``roadenv`` command line.
"""

from __future__ import annotations

from typing import Any

from gymnasium.envs.registration import register, registry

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


def make_sb3_vec_env(n_envs: int, seed: int | None = None, **env_kwargs: Any) -> Any:
    """The native SB3 VecEnv of RoadRide-v0 (see :func:`roadenv.envs.sb3.make_sb3_vec_env`)."""
    from roadenv.envs.sb3 import make_sb3_vec_env as _make

    return _make(n_envs, seed=seed, **env_kwargs)

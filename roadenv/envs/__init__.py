"""The RoadRide-v0 Gymnasium environment, its batched core and vector adapters.

Importing this package compiles nothing; the numba kernels compile (or load from
the on-disk cache) the first time an env is made.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from roadenv.envs.config import ObstacleSpec, RewardWeights, RideConfig, make_config

if TYPE_CHECKING:
    from roadenv.envs.core import RideCore
    from roadenv.envs.ride_env import RoadRideEnv
    from roadenv.envs.sb3 import RoadRideSB3VecEnv, make_sb3_vec_env
    from roadenv.envs.vector import RoadRideVectorEnv

__all__ = [
    "ObstacleSpec",
    "RewardWeights",
    "RideConfig",
    "RideCore",
    "RoadRideEnv",
    "RoadRideSB3VecEnv",
    "RoadRideVectorEnv",
    "make_config",
    "make_sb3_vec_env",
]

_LAZY = {
    "RideCore": "roadenv.envs.core",
    "RoadRideEnv": "roadenv.envs.ride_env",
    "RoadRideVectorEnv": "roadenv.envs.vector",
    "RoadRideSB3VecEnv": "roadenv.envs.sb3",
    "make_sb3_vec_env": "roadenv.envs.sb3",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'roadenv.envs' has no attribute {name!r}")

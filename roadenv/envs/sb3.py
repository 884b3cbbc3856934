"""RoadRide-v0 as a Stable-Baselines3 VecEnv over one RideCore.

Follows SB3's VecEnv contract: ``reset()`` returns only the observations; ``step``
auto-resets finished envs in the same step, putting the last observation of the
episode in ``infos[i]["terminal_observation"]`` and
``infos[i]["TimeLimit.truncated"] = truncated and not terminated``; after
``seed(s)`` env i is seeded ``s + i`` at the next reset, exactly as DummyVecEnv does.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env import VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from roadenv.envs import _common
from roadenv.envs import core as ec
from roadenv.envs.config import RideConfig, make_config
from roadenv.envs.core import RideCore


class RoadRideSB3VecEnv(VecEnv):
    """``n_envs`` RoadRide-v0 episodes as one SB3 VecEnv (see :func:`make_sb3_vec_env`)."""

    def __init__(
        self,
        n_envs: int,
        config: RideConfig | None = None,
        render_mode: str | None = None,
        **options: Any,
    ) -> None:
        if isinstance(n_envs, bool) or not isinstance(n_envs, (int, np.integer)) or n_envs < 1:
            raise ValueError(f"n_envs must be an integer >= 1, got {n_envs!r}")
        self.config = make_config(config, **options)
        self.core = RideCore(self.config, int(n_envs))
        self.render_mode = render_mode
        super().__init__(int(n_envs), _common.observation_space(self.core), _common.action_space())
        self._actions = np.zeros((self.num_envs, 4))
        self.observation_names = _common.observation_names(self.core)
        self._renderer: Any = None

    # --- SB3 VecEnv API ---------------------------------------------------------------
    def reset(self) -> np.ndarray:
        given = sorted({k for opts in self._options for k in (opts or {})})
        if given:
            raise ValueError(
                f"unknown reset option(s) {', '.join(map(repr, given))}; RoadRide-v0's "
                "reset takes no options (set env options when the VecEnv is made)"
            )
        for i, s in enumerate(self._seeds):
            if s is not None:
                self.core.rngs[i], _ = seeding.np_random(s)
        self._reset_seeds()
        self._reset_options()
        self.core.reset()
        self.reset_infos = _common.info_rows(self.core)
        return self.core.obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 4):
            raise ValueError(
                f"actions must have shape ({self.num_envs}, 4), one row of four damper "
                f"commands (FL, FR, RL, RR) per env; got shape {a.shape}"
            )
        self._actions = a

    def step_wait(self) -> VecEnvStepReturn:
        core = self.core
        core.step(self._actions)
        rewards = core.terms[:, ec.T_REWARD].astype(np.float32)
        terminated = core.flags[:, ec.F_TERMINATED].copy()
        truncated = core.flags[:, ec.F_TRUNCATED].copy()
        dones = terminated | truncated
        infos = _common.info_rows(core)
        if dones.any():
            idx = np.flatnonzero(dones)
            for i in idx:
                infos[i]["terminal_observation"] = core.obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            core.reset(idx)
        return core.obs.copy(), rewards, dones, infos

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self._renderer is None:
            from roadenv.envs.render import RideRenderer

            self._renderer = RideRenderer(self.config)
        return [self._renderer.draw(self.core, i) for i in range(self.num_envs)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"RoadRideSB3VecEnv shares one config across its envs; cannot set {attr_name!r} per env"
        )

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        fn = getattr(self, method_name)
        return [fn(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


def make_sb3_vec_env(
    n_envs: int,
    seed: int | None = None,
    *,
    monitor: bool = True,
    config: RideConfig | None = None,
    **env_kwargs: Any,
) -> VecEnv:
    """The native SB3 VecEnv of RoadRide-v0: ``n_envs`` envs in one batched core.

    Env i is seeded ``seed + i`` at the first reset (as SB3's ``make_vec_env`` does).
    With ``monitor=True`` (default) it is wrapped in SB3's ``VecMonitor``, which
    records episode returns and lengths for SB3's logger. ``env_kwargs`` are
    RoadRide-v0 options (fields of :class:`roadenv.envs.RideConfig`).
    """
    venv: VecEnv = RoadRideSB3VecEnv(n_envs, config=config, **env_kwargs)
    if seed is not None:
        venv.seed(seed)
    if monitor:
        venv = VecMonitor(venv)
    return venv


def native_vec_env(venv: VecEnv, who: str = "this") -> RoadRideSB3VecEnv:
    """The native RoadRide-v0 SB3 VecEnv under ``venv``'s wrappers (``venv.unwrapped``).

    Raises:
        TypeError: ``venv`` wraps another VecEnv (``who`` names what needs the native one).
    """
    native = venv.unwrapped
    if not isinstance(native, RoadRideSB3VecEnv):
        raise TypeError(
            f"{who} needs the native RoadRide-v0 SB3 VecEnv underneath, got {type(native).__name__}"
        )
    return native

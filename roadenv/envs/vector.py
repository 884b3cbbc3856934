"""RoadRide-v0 as a native Gymnasium VectorEnv: N episodes in one RideCore.

``gym.make_vec("RoadRide-v0", num_envs=N, vectorization_mode="vector_entry_point")``
returns this class. Autoreset follows Gymnasium's default ``NEXT_STEP`` mode: the
step after an episode ends resets that env (its action is ignored, its reward is
0 and both flags are False). Infos are a dict of arrays with a leading env axis.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from roadenv.envs import _common
from roadenv.envs import core as ec
from roadenv.envs.config import RideConfig, make_config
from roadenv.envs.core import RideCore


class RoadRideVectorEnv(VectorEnv):
    """N RoadRide-v0 envs stepped together; env i seeded ``seed + i`` equals a single env
    seeded ``seed + i``. See :class:`roadenv.envs.RoadRideEnv` for the env card."""

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 25,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        config: RideConfig | None = None,
        **options: Any,
    ) -> None:
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, (int, np.integer))
            or num_envs < 1
        ):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None and render_mode != "rgb_array":
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.config = make_config(config, **options)
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.core = RideCore(self.config, self.num_envs)
        self.single_action_space = _common.action_space()
        self.single_observation_space = _common.observation_space(self.core)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.observation_names = _common.observation_names(self.core)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._renderer: Any = None

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            seeds = (
                [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            )
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be an int or a list of {self.num_envs} seeds")
            for i, s in enumerate(seeds):
                if s is not None:
                    self.core.rngs[i], _ = seeding.np_random(s)
        self.core.reset()
        self._autoreset[:] = False
        return self.core.obs.copy(), _common.info_arrays(self.core)

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        core = self.core
        core.step(np.asarray(actions, dtype=np.float64))
        reward = core.terms[:, ec.T_REWARD].copy()
        terminated = core.flags[:, ec.F_TERMINATED].copy()
        truncated = core.flags[:, ec.F_TRUNCATED].copy()
        if self._autoreset.any():
            idx = np.flatnonzero(self._autoreset)
            core.reset(idx)
            reward[idx] = 0.0
            terminated[idx] = False
            truncated[idx] = False
        info = _common.info_arrays(core)
        self._autoreset = terminated | truncated
        return core.obs.copy(), reward, terminated, truncated, info

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from roadenv.envs.render import RideRenderer

            self._renderer = RideRenderer(self.config)
        return tuple(self._renderer.draw(self.core, i) for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

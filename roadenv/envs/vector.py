"""RoadRide-v0 as a native Gymnasium VectorEnv: N episodes in one RideCore.

``gym.make_vec("RoadRide-v0", num_envs=N, vectorization_mode="vector_entry_point")``
returns this class. Autoreset follows any of Gymnasium's three modes (``NEXT_STEP`` by default,
``SAME_STEP``, ``DISABLED``). Infos are a dict of arrays with a leading env axis and
Gymnasium's ``_key`` masks, the same keys, dtypes and values as a ``SyncVectorEnv`` of
single envs gives (:func:`roadenv.envs._common.info_arrays`).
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
    seeded ``seed + i``. See :class:`roadenv.envs.RoadRideEnv` for the env card.

    ``autoreset_mode`` is one of Gymnasium's :class:`~gymnasium.vector.AutoresetMode`
    (or its value, ``"NextStep"``, or ``"next-step"``, ``"same-step"``, ``"disabled"``
    in any case):

    - ``NEXT_STEP`` (default): the step after an episode ends resets that env (its
      action is ignored, its reward is 0 and both flags are False);
    - ``SAME_STEP``: an env that ends is reset within the same step; the returned
      observation is the new episode's first, the last one is in
      ``info["final_obs"]`` (an object array, None for envs that did not end) and its
      info in ``info["final_info"]`` (zero, and masked out, for envs that did not end);
    - ``DISABLED``: no autoreset; reset ended envs with
      ``reset(options={"reset_mask": mask})`` before stepping them again.

    ``reset(options={"reset_mask": mask})`` (a bool array of shape (N,)) resets only the
    masked envs, in every mode.
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 100,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        config: RideConfig | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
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
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.config = make_config(config, **options)
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.metadata = {
            **type(self).metadata,
            "autoreset_mode": self.autoreset_mode,
            "render_fps": self.config.control_hz,
        }
        self.core = RideCore(self.config, self.num_envs)
        self.single_action_space = _common.action_space()
        self.single_observation_space = _common.observation_space(self.core)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.observation_names = _common.observation_names(self.core)
        self._ended = np.zeros(self.num_envs, dtype=bool)
        self._renderer: Any = None

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        opts = dict(options or {})
        unknown = sorted(set(opts) - {"reset_mask"})
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {', '.join(map(repr, unknown))}; the RoadRide-v0 "
                "vector env takes only 'reset_mask' (a bool array of shape (num_envs,))"
            )
        mask = self._reset_mask(opts.get("reset_mask"))
        if seed is not None:
            seeds = (
                [seed + i for i in range(self.num_envs)]
                if isinstance(seed, (int, np.integer))
                else list(seed)
            )
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be an int or a list of {self.num_envs} seeds")
            for i, s in enumerate(seeds):
                if s is not None and mask[i]:
                    self.core.rngs[i], _ = seeding.np_random(int(s))
        self.core.reset(np.flatnonzero(mask))
        self._ended[mask] = False
        return self.core.obs.copy(), _common.info_arrays(self.core, mask=mask)

    def _reset_mask(self, mask: Any) -> np.ndarray:
        if mask is None:
            return np.ones(self.num_envs, dtype=bool)
        arr = np.asarray(mask)
        if arr.shape != (self.num_envs,) or arr.dtype != np.bool_:
            raise ValueError(
                f"options['reset_mask'] must be a bool array of shape ({self.num_envs},), "
                f"got {arr.dtype} of shape {arr.shape}"
            )
        if not arr.any():
            raise ValueError("options['reset_mask'] must select at least one env")
        return arr.copy()

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        core = self.core
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._ended.any():
            raise ValueError(
                f"env(s) {np.flatnonzero(self._ended).tolist()} ended and autoreset is "
                "disabled: reset them with reset(options={'reset_mask': mask}) first"
            )
        core.step(np.asarray(actions, dtype=np.float64))
        reward = core.terms[:, ec.T_REWARD].copy()
        terminated = core.flags[:, ec.F_TERMINATED].copy()
        truncated = core.flags[:, ec.F_TRUNCATED].copy()
        done = terminated | truncated
        if mode == AutoresetMode.NEXT_STEP:
            if self._ended.any():
                idx = np.flatnonzero(self._ended)
                core.reset(idx)
                reward[idx] = 0.0
                terminated[idx] = False
                truncated[idx] = False
                done[idx] = False
            info = _common.info_arrays(core)
        elif mode == AutoresetMode.SAME_STEP and done.any():
            idx = np.flatnonzero(done)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in idx:
                final_obs[i] = core.obs[i].copy()
            final_info = _common.info_arrays(core, mask=done)
            core.reset(idx)
            info = _common.info_arrays(core)
            info["final_obs"], info["_final_obs"] = final_obs, done.copy()
            info["final_info"], info["_final_info"] = final_info, done.copy()
            done[:] = False
        else:
            info = _common.info_arrays(core)
        self._ended = done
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


def _autoreset_mode(mode: str | AutoresetMode) -> AutoresetMode:
    """An :class:`AutoresetMode` from itself, its value (``NextStep``, ``SameStep``,
    ``Disabled``) or its name, in any case and with ``-`` or ``_`` between the words
    (``next-step``, ``same_step``, ``DISABLED``)."""
    if isinstance(mode, AutoresetMode):
        return mode
    if isinstance(mode, str):
        key = mode.replace("-", "").replace("_", "").lower()
        for m in AutoresetMode:
            if key == m.value.lower():
                return m
    raise ValueError(
        f"autoreset_mode must be one of {', '.join(m.value for m in AutoresetMode)} "
        "(gymnasium.vector.AutoresetMode; also next-step, same-step, disabled in any "
        f"case), got {mode!r}"
    )

"""The training side of a residual policy: an SB3 VecEnv wrapper around the law.

:class:`ResidualVecEnv` sits between the native SB3 VecEnv and ``VecNormalize``. The
network's action is the residual ``r``; the wrapper steps the env with
:meth:`agents.residual.ResidualBase.combine` of the law's command and ``r``, and
returns the observation with the law's next command appended
(:meth:`~agents.residual.ResidualBase.augment`). The law's memory restarts where an
episode ends. The terminal observation SB3 bootstraps a truncated episode from is
augmented with the command the law would have given there (from its memory of the
ended episode), so the value of the last state is the one the policy would see.

It is the same :class:`~agents.residual.ResidualBase` that :class:`agents.SB3Policy`
uses to drive an env, so training and evaluation compose the command identically
(``tests/training/test_residual.py`` checks it step for step).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from agents.residual import ResidualBase


class ResidualVecEnv(VecEnvWrapper):
    """``venv`` seen by a residual network: observation + law command in, residual out.

    Args:
        venv: the env the law drives (its layout must be the law's).
        base: the law and the residual scale.
    """

    def __init__(self, venv: VecEnv, base: ResidualBase) -> None:
        base.check_layout(venv)
        inner = venv.observation_space
        width = int(inner.shape[0]) + len(base.extra_names)
        space = spaces.Box(-np.inf, np.inf, shape=(width,), dtype=np.float32)
        super().__init__(venv, observation_space=space)
        self.base = base
        self._law_state: Any = None
        self._law_actions = np.zeros((self.num_envs, venv.action_space.shape[0]), dtype=np.float32)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        start = np.ones(self.num_envs, dtype=bool)
        self._law_actions, self._law_state = self.base.law_actions(obs, None, start)
        return self.base.augment(obs, self._law_actions, self._law_state)

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(self.base.combine(self._law_actions, actions))

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, dones, infos = self.venv.step_wait()
        dones = np.asarray(dones, dtype=bool)
        if dones.any():
            self._augment_terminal(obs, dones, infos)
        self._law_actions, self._law_state = self.base.law_actions(obs, self._law_state, dones)
        return self.base.augment(obs, self._law_actions, self._law_state), rewards, dones, infos

    def _augment_terminal(
        self, obs: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]]
    ) -> None:
        """Append the law's command on each terminal observation (on a copy of its memory)."""
        ended = [
            i for i in np.flatnonzero(dones) if infos[i].get("terminal_observation") is not None
        ]
        last = np.array(obs, dtype=np.float32, copy=True)
        for i in ended:
            last[i] = infos[i]["terminal_observation"]
        law, state = self.base.law_actions(
            last, copy.deepcopy(self._law_state), np.zeros(self.num_envs, dtype=bool)
        )
        augmented = self.base.augment(last, law, state)
        for i in ended:
            infos[i]["terminal_observation"] = augmented[i]

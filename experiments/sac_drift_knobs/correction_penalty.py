"""A price on the residual's correction in the training reward (retired from the presets).

The trials ``sac-bl-chg-pen0.02`` and ``sac-bl-chg-pen0.1`` (README.md here) trained
residual SAC on the reward minus ``w * mean(r^2)``, ``r`` the network's correction,
with this wrapper between the VecMonitor and VecNormalize of the training env (the
preset field ``residual_penalty = w`` put it there). The product's presets no longer
have the field; the wrapper is kept here with the trials as their record.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper


class CorrectionPenaltyVecEnv(VecEnvWrapper):
    """``venv``'s training reward minus ``weight`` times the mean squared correction.

    The correction is the network's action ``r`` clipped to [-1, 1] (what
    :meth:`~agents.residual.ResidualBase.combine` scales), so the reward prices a move
    away from the law: ``r_t - weight * mean_i(r_i^2)`` over the four dampers. It sits
    above the VecMonitor, so ``episodes.csv``, validation and evaluation keep the true
    reward. A learner whose estimate of the gain from a correction is in error is then
    held nearer the law, where the error cannot take it far.
    """

    def __init__(self, venv: VecEnv, weight: float) -> None:
        super().__init__(venv)
        self.weight = float(weight)
        self._cost = np.zeros(self.num_envs, dtype=np.float32)

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_async(self, actions: np.ndarray) -> None:
        r = np.clip(np.asarray(actions, dtype=np.float32), -1.0, 1.0)
        self._cost = (self.weight * np.mean(r * r, axis=1)).astype(np.float32)
        self.venv.step_async(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, dones, infos = self.venv.step_wait()
        return obs, np.asarray(rewards, dtype=np.float32) - self._cost, dones, infos

"""An input-driven reward baseline for residual training: the law's reward on the same road.

Most of the spread of a RoadRide-v0 return is the road's, not the policy's: a rough
stretch costs every controller, so a 1 % better policy hides under a road-to-road
spread many times larger. In an input-driven environment (the road is an exogenous
input the actions cannot change) the baseline may depend on that input (Mao et al.
2019, "Variance Reduction for Reinforcement Learning in Input-Driven Environments").

:class:`LawBaselineVecEnv` runs a shadow copy of the native env's batched core, driven
by the residual's law alone, on the very same roads and sensor noise: it is a copy of
the core taken at reset (road buffers, RNG streams and all) and reset at the same
steps for the same envs, so both draw the same next roads. The training reward becomes

    r_t - b_t,   b_t = the law's reward at step t on the same road,

and ``b_t`` depends on the road and the law only, never on the policy's actions. While
the policy does not end its episodes early, the return then changes by a
policy-independent amount and the best policy is unchanged (the law's own terminal
penalty, should the law alone fail, is left out of ``b_t``). An episode the policy
ends early (a wheel off the road, a bump stop overrun) also drops the remaining
``-b_t``: the shaped return prices that end at the env's terminal penalty plus the
law's cost of the remaining steps, so it discourages early ends more than the true
reward does. On roads where the law's cost per step exceeds the terminal penalty
(class E, or D at high speed with the law designed for C) the two objectives differ;
at the default condition (C, 70 km/h) no episode ends early.
What the learner sees per step is the policy's gain over the law, free of most of the
road's spread. Evaluation, validation and the logged training episodes
(``episodes.csv``, which the VecMonitor inside this wrapper records) use the true reward.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from agents.residual import ResidualBase
from roadenv.envs import core as ec
from roadenv.envs.sb3 import native_vec_env


class LawBaselineVecEnv(VecEnvWrapper):
    """``venv``'s rewards minus the reward ``base``'s law earns on the same roads.

    Args:
        venv: a wrapped native RoadRide-v0 SB3 VecEnv (``venv.unwrapped`` must be a
            :class:`roadenv.envs.sb3.RoadRideSB3VecEnv`).
        base: the residual's law (:class:`agents.residual.ResidualBase`), which drives
            the shadow core.
    """

    def __init__(self, venv: VecEnv, base: ResidualBase) -> None:
        native = native_vec_env(venv, "LawBaselineVecEnv")
        base.check_layout(native)
        super().__init__(venv)
        self.base = base
        self._native = native
        self._shadow: Any = None
        self._law_state: Any = None
        self._law_actions: np.ndarray | None = None

    @property
    def shadow(self) -> Any:
        """The shadow core (the law alone on the training roads); None before reset."""
        return self._shadow

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self._shadow = copy.deepcopy(self._native.core)
        start = np.ones(self.num_envs, dtype=bool)
        self._law_actions, self._law_state = self.base.law_actions(self._shadow.obs, None, start)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._shadow is None:
            raise RuntimeError("LawBaselineVecEnv: reset() must be called before step()")
        self.venv.step_async(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, dones, infos = self.venv.step_wait()
        dones = np.asarray(dones, dtype=bool)
        return obs, self._shaped(rewards, dones), dones, infos

    def _shaped(self, rewards: np.ndarray, dones: np.ndarray) -> np.ndarray:
        """Step the shadow core one step with the law's commands and return ``rewards``
        minus its reward; reset it where ``dones`` (as the native env just did)."""
        shadow = self._shadow
        shadow.step(np.asarray(self._law_actions, dtype=np.float64))
        # T_REWARD is minus the terms' sum, the terminal penalty included: add it back.
        # In float32, as the native env gives its rewards (the law alone then earns 0).
        baseline = (shadow.terms[:, ec.T_REWARD] + shadow.terms[:, ec.T_TERMINAL]).astype(
            np.float32
        )
        if dones.any():
            shadow.reset(np.flatnonzero(dones))
        self._law_actions, self._law_state = self.base.law_actions(
            shadow.obs, self._law_state, dones
        )
        return np.asarray(rewards, dtype=np.float32) - baseline

"""MORoadRide-v0: RoadRide-v0 with a vector reward, in MO-Gymnasium's conventions.

The same environment (dynamics, roads, observations, episode end, options) as
:class:`roadenv.envs.RoadRideEnv`, whose reward is minus a weighted sum of five
terms. Here ``step`` returns the five terms before their weights, negated, as a
float64 vector (higher is better in each, as MO-Gymnasium expects):

====  ===========  ==================================================================
 i    objective    component (per step)
====  ===========  ==================================================================
 0    comfort      -(a_w / comfort_ref)^2, a_w the ISO 2631-1 Wk-weighted heave acc.
 1    roll         -(roll / roll_ref)^2
 2    tyre         -mean_i (F_dyn,i / F_static,i)^2 / tyre_ref^2
 3    travel       -mean_i (d_i / travel_limit)^2 / travel_ref^2
 4    bump         -(number of wheels on a bump stop)
====  ===========  ==================================================================

``env.unwrapped.reward_space`` is a ``Box(-inf, 0, (5,), float64)`` and
``env.unwrapped.reward_weights`` the env's :class:`~roadenv.envs.RewardWeights`
weights in that order (default ``(0.5, 0.1, 0.3, 0.1, 1.0)``), so that
``mo_gymnasium.wrappers.LinearReward(env, weight=env.unwrapped.reward_weights)``
gives RoadRide-v0's scalar reward step for step.

Terminal penalty. RoadRide-v0 charges 3 per remaining control step on a terminating
step (three times the passive cost per step, so that ending early never pays).
Every continuous objective (comfort, roll, tyre, travel) is normalised so that
nominal passive dampers score about -1 per step in it at the default condition; an
episode that terminates early is charged -3 per remaining step in each of these
four, three times the passive level of that objective, and nothing in ``bump``
(a count, not normalised). With weights w the linear scalarisation then charges
``3 (w_comfort + w_roll + w_tyre + w_travel)`` per remaining step: RoadRide-v0's 3
exactly when the continuous weights sum to 1, as the default ones do. No objective
can be bought by ending an episode early, whatever the weights.

Built on the one batched core: the env's :class:`~roadenv.envs.core.RideCore` runs
with every weight set to 1 (the references unchanged), so ``RideCore.terms`` holds
the unweighted terms the scalar env multiplies by its weights; there is no second
implementation of the reward. Accordingly the ``reward_*`` entries of this env's
``info`` are the unweighted terms (minus the vector's components, and the terminal
penalty in ``reward_terminal``); every other info entry is RoadRide-v0's.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from gymnasium import spaces

from roadenv.envs import core as ec
from roadenv.envs.config import RewardWeights, RideConfig
from roadenv.envs.ride_env import RoadRideEnv

#: The objectives, in the order of the reward vector.
OBJECTIVES: tuple[str, ...] = ("comfort", "roll", "tyre", "travel", "bump")
#: Columns of ``RideCore.terms`` in that order.
_TERM_COLUMNS = np.array([ec.T_COMFORT, ec.T_ROLL, ec.T_TYRE, ec.T_TRAVEL, ec.T_BUMP])
#: Share of the terminal penalty each objective carries (the continuous ones).
TERMINAL_SHARE = np.array([1.0, 1.0, 1.0, 1.0, 0.0])
_UNIT_WEIGHTS = {name: 1.0 for name in OBJECTIVES}


def reward_weight_vector(weights: RewardWeights) -> np.ndarray:
    """The weights of :data:`OBJECTIVES` in a :class:`RewardWeights`, as a float64 vector."""
    return np.array([getattr(weights, name) for name in OBJECTIVES], dtype=np.float64)


def vector_reward(terms: np.ndarray) -> np.ndarray:
    """The reward vectors (n, 5) from rows of unit-weight ``RideCore.terms`` (n, N_TERMS)."""
    t = np.asarray(terms)
    return -(t[..., _TERM_COLUMNS] + t[..., ec.T_TERMINAL, None] * TERMINAL_SHARE)


class MORoadRideEnv(RoadRideEnv):
    """RoadRide-v0 with a vector reward (see the module docstring; the env card is
    :class:`~roadenv.envs.RoadRideEnv`'s).

    Attributes:
        reward_space: ``Box(-inf, 0, (5,), float64)``, objectives :data:`OBJECTIVES`.
        reward_dim: 5.
        reward_weights: the configured :class:`RewardWeights` weights, in objective
            order: ``LinearReward`` with them gives RoadRide-v0's reward.
        config: the env's configuration, with the weights as given (controllers bound
            to this env see them; only the core runs with unit weights).
    """

    def __init__(
        self,
        render_mode: str | None = None,
        config: RideConfig | None = None,
        **options: Any,
    ) -> None:
        super().__init__(render_mode=render_mode, config=config, **options)
        self.reward_dim = len(OBJECTIVES)
        self.reward_space = spaces.Box(
            low=-np.inf, high=0.0, shape=(self.reward_dim,), dtype=np.float64
        )
        self.reward_weights = reward_weight_vector(self.config.reward)
        self.objective_names = OBJECTIVES

    def _core_config(self) -> RideConfig:
        unit = dataclasses.replace(self.config.reward, **_UNIT_WEIGHTS)
        return dataclasses.replace(self.config, reward=unit)

    def step(self, action: Any) -> tuple[np.ndarray, np.ndarray, bool, bool, dict[str, Any]]:  # type: ignore[override]
        obs, _, terminated, truncated, info = super().step(action)
        return obs, vector_reward(self.core.terms[0]), terminated, truncated, info

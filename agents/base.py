"""The controller interface shared by every agent: SB3's ``predict`` over damper coefficients.

A controller computes four damper coefficients [N s/m] (FL, FR, RL, RR) from a batch
of observations; :class:`Controller` turns them into RoadRide-v0 actions with the
env's own linear mapping ``c = c_min + (a + 1) / 2 (c_max - c_min)``, so any object
here can be handed to ``stable_baselines3.common.evaluation.evaluate_policy`` or to
:func:`roadenv.evaluation.evaluate`.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from roadenv.envs import core as ec
from roadenv.vehicle.params import VehicleParams

#: Observation entries every ``sensors``-mode law reads (indices 0-17 of the env card).
N_SENSOR_ENTRIES = ec.OBS_ROLL_RATE + 1


@runtime_checkable
class Policy(Protocol):
    """Anything with SB3's ``predict`` and the env options its observation needs."""

    name: str
    env_options: dict[str, Any]

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...


def damping_to_action(damping: np.ndarray, params: VehicleParams) -> np.ndarray:
    """The normalised action in [-1, 1] that commands ``damping`` [N s/m] (float32).

    The inverse of the env's ``c = c_min + (a + 1) / 2 (c_max - c_min)``, clipped to
    the box (a coefficient outside [c_min, c_max] gives the nearest end).
    """
    span = params.c_max - params.c_min
    if span <= 0:
        return np.zeros(np.shape(damping), dtype=np.float32)
    a = 2.0 * (np.asarray(damping, dtype=np.float64) - params.c_min) / span - 1.0
    return np.clip(a, -1.0, 1.0).astype(np.float32)


def action_to_damping(action: np.ndarray, params: VehicleParams) -> np.ndarray:
    """The coefficient [N s/m] an action in [-1, 1] commands (the env's mapping)."""
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return params.c_min + 0.5 * (a + 1.0) * (params.c_max - params.c_min)


class Controller:
    """Base class of the classical laws: subclasses implement :meth:`damping`.

    Attributes:
        name: registry name of the law.
        params: the vehicle whose damper range ``[c_min, c_max]`` the law commands.
        env_options: RoadRide-v0 options the law's observation needs
            (``{"obs_mode": "sensors"}`` unless a subclass says otherwise).
    """

    name: str = "controller"
    #: Observation entries the law reads at least (checked in :meth:`predict`).
    min_obs_dim: int = N_SENSOR_ENTRIES

    def __init__(self, params: VehicleParams | None = None) -> None:
        self.params = params if params is not None else VehicleParams()
        if not isinstance(self.params, VehicleParams):
            raise ValueError("params must be a roadenv.vehicle.VehicleParams")
        self.env_options: dict[str, Any] = {"obs_mode": "sensors"}

    @property
    def c_min(self) -> float:
        return self.params.c_min

    @property
    def c_max(self) -> float:
        return self.params.c_max

    def gains(self) -> dict[str, Any]:
        """The law's tunable parameters (empty for fixed laws)."""
        return {}

    def damping(self, obs: np.ndarray) -> np.ndarray:
        """Damper coefficients (n, 4) [N s/m] for observations (n, obs_dim), float64."""
        raise NotImplementedError

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3-style prediction: actions (4,) or (n, 4) float32 in [-1, 1], and ``state``.

        ``observation`` is one observation (obs_dim,) or a batch (n, obs_dim). The laws
        are memoryless and deterministic, so ``state``, ``episode_start`` and
        ``deterministic`` are accepted for compatibility and ignored.
        """
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs[None, :] if single else obs
        if batch.ndim != 2 or batch.shape[1] < self.min_obs_dim:
            raise ValueError(
                f"{self.name}: observation must have shape (obs_dim,) or (n, obs_dim) with "
                f"obs_dim >= {self.min_obs_dim} (env options {self.env_options}), "
                f"got {np.shape(observation)}"
            )
        actions = damping_to_action(self.damping(batch), self.params)
        return (actions[0] if single else actions), state

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.gains().items())
        return f"{type(self).__name__}({args})"


def sensor_signals(obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(a_s, v_s, x_r, v_r), each (n, 4), from a batch of ``sensors`` observations."""
    a_s = obs[:, ec.OBS_BODY_ACC : ec.OBS_BODY_ACC + 4]
    v_s = obs[:, ec.OBS_BODY_VEL : ec.OBS_BODY_VEL + 4]
    x_r = obs[:, ec.OBS_DEFLECTION : ec.OBS_DEFLECTION + 4]
    v_r = obs[:, ec.OBS_DEFLECTION_RATE : ec.OBS_DEFLECTION_RATE + 4]
    return a_s, v_s, x_r, v_r


def clipped_ratio(
    force: np.ndarray, v_r: np.ndarray, c_min: float, c_max: float, active: np.ndarray
) -> np.ndarray:
    """``clip(force / v_r, c_min, c_max)`` where ``active``, else ``c_min``.

    ``force`` is a desired strut force in the damper's own sign (``f = c v_r``), so a
    dissipative demand has ``force / v_r >= 0``. Where v_r = 0 and the demand is
    active the ratio is unbounded and gives c_max.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(v_r != 0.0, force / np.where(v_r != 0.0, v_r, 1.0), np.inf)
    return np.where(active, np.clip(ratio, c_min, c_max), c_min)

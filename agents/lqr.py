"""Clipped-optimal control: an LQR on the linear 7-DOF model, clipped to what a damper can do.

Model (:mod:`roadenv.vehicle.model`, the Jacobian of ``roadenv.vehicle.core.derivative``):
``M q'' + C q' + K q = [0; K_t] z_r + B_F F`` with ``q = [z, pitch, roll, z_u (4)]``,
``z_r`` the road under the four wheels and ``F`` (4) a force *on the body* at each
corner, positive up, with its reaction on the wheel: ``B_F = [T^T; -I]`` (T the corner
matrix of eq. 21). A damper gives ``F = -c v_r`` (the strut force ``f = c v_r`` pulls
the body down in extension), so a desired force is realisable only where ``F v_r <= 0``.

The road enters as a disturbance. With ``G = K^-1 [0; K_t]`` the static response to
the road heights (the equilibrium the env starts from), the state relative to the
road ``x = [xi, q']``, ``xi = q - G z_r``, obeys ``xi' = q' - G z_r'`` and
``M q'' = -K xi - C q' + B_F F``: the same A as the plain model, with the road
velocity ``z_r'`` as the disturbance (white noise for an ISO 8608 road of waviness 2).
The design model has no passive damping (C = 0): the damper force is the whole input.

Cost (the env reward's terms, each over its passive reference):
``J = int comfort_gain w_c (z''/ref_c)^2 + w_r (roll_xi/ref_r)^2
+ w_t mean_i (k_t xi_u,i / F_static,i)^2 / ref_t^2 + w_tr mean_i (d_i / limit)^2 / ref_tr^2
+ control_weight sum_i (F_i / 1 kN)^2 dt``. The heave acceleration depends on F
directly, which gives the cross term N; the control weight keeps R positive definite.
The gain ``K_lqr = R^-1 (B^T P + N^T)`` solves the continuous algebraic Riccati
equation (:func:`scipy.linalg.solve_continuous_are`); the desired force is
``F* = -K_lqr x`` and ``c = clip(-F*/v_r, c_min, c_max)`` where ``F* v_r < 0``,
else ``c_min`` (Tseng & Hrovat 1990's clipped-optimal law).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import solve_continuous_are

from agents.base import Controller, LayoutSource, clipped_ratio, corner_channels
from roadenv._validation import check_nonnegative, check_positive
from roadenv.envs.config import RewardWeights
from roadenv.envs.observation import STATE_NAMES
from roadenv.vehicle.model import corner_matrix, mass_matrix, state_space, static_road_gain
from roadenv.vehicle.params import VehicleParams

#: Force scale of the control weight [N].
FORCE_SCALE = 1000.0


@dataclass(frozen=True)
class LQRDesign:
    """The LQR design of the clipped-optimal law: matrices, cost and gain.

    ``A`` (14, 14), ``B`` (14, 4) force input, ``E`` (14, 4) road-velocity input,
    ``Q`` (14, 14), ``R`` (4, 4), ``N`` (14, 4) cross weight, ``P`` the Riccati
    solution and ``K`` (4, 14) the gain (``F* = -K x``); ``static_gain`` G (7, 4).
    """

    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    N: np.ndarray
    P: np.ndarray
    K: np.ndarray
    static_gain: np.ndarray

    def riccati_residual(self) -> np.ndarray:
        """``A^T P + P A - (P B + N) R^-1 (B^T P + N^T) + Q`` (zero at the solution)."""
        a, b, p, n = self.A, self.B, self.P, self.N
        pbn = p @ b + n
        return a.T @ p + p @ a - pbn @ np.linalg.solve(self.R, pbn.T) + self.Q

    def closed_loop(self) -> np.ndarray:
        """``A - B K``: stable (every eigenvalue in the left half-plane) at the solution."""
        return self.A - self.B @ self.K


def force_input_matrix(p: VehicleParams) -> np.ndarray:
    """B_F (7, 4): generalised forces of a body force F_i (+ up) at corner i and its reaction.

    The damper's strut force f = c v_r enters ``derivative`` as ``-f`` on the body corner
    and ``+f`` on the wheel, i.e. F = -f.
    """
    t = corner_matrix(p)
    return np.vstack([t.T, -np.eye(4)])


def force_model(p: VehicleParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The design model of the force laws: ``x' = A x + B F + E z_r'`` (module docstring).

    ``A`` (14, 14) is the plain model without passive damping (C = 0: the damper force
    is the input), ``B`` (14, 4) = ``[0; M^-1 B_F]`` and ``E`` (14, 4) = ``[-G; 0]`` with
    ``G`` the static road gain, for the state relative to the road.
    """
    a = state_space(p, damping=np.zeros(4)).A
    b = np.zeros((14, 4))
    b[7:, :] = np.linalg.inv(mass_matrix(p)) @ force_input_matrix(p)
    e = np.zeros((14, 4))
    e[:7, :] = -static_road_gain(p)
    return a, b, e


@dataclass(frozen=True)
class RewardOutputs:
    """The reward's quadratic terms as linear outputs of the car, the road and the force.

    ``y = Cx x + Cz z_r + Du F`` with ``x = [xi, q']`` the state relative to the static
    equilibrium on the road under the wheels ``z_r`` (4) and ``F`` (4) the body force per
    corner; the cost is ``y^T diag(weights) y``. Rows: heave acceleration [m/s^2], roll
    [rad], the four dynamic tyre loads over the static ones [-], the four deflections
    over the travel limit [-]. ``Cz`` holds the road's part of the absolute roll, tyre
    load and deflection (the reward's terms); without it (``Cz`` ignored) they are
    relative to the static equilibrium on the current road (the terms of
    :func:`design_lqr`). The heave acceleration has no road part: ``M q'' = -K xi + B_F F``.
    """

    Cx: np.ndarray
    Cz: np.ndarray
    Du: np.ndarray
    weights: np.ndarray

    #: Row of each reward term (the comfort row is the heave acceleration, Wk-weighted by
    #: the env before squaring).
    TERMS = {
        "comfort": slice(0, 1),
        "roll": slice(1, 2),
        "tyre": slice(2, 6),
        "travel": slice(6, 10),
    }


def reward_outputs(
    p: VehicleParams,
    reward: RewardWeights,
    travel_limit: float,
    comfort_gain: float = 1.0,
) -> RewardOutputs:
    """The outputs and weights of the reward's quadratic terms (the env's ``_end_of_step``).

    ``comfort_gain`` multiplies the comfort weight ``w_c / ref_c^2``; the other weights
    are the reward's: ``w_r / ref_r^2`` on the roll and ``w / 4 / ref^2`` on each of the
    four tyre loads and deflections (the reward's mean over the corners).
    """
    check_positive("travel_limit", travel_limit)
    check_nonnegative("comfort_gain", comfort_gain)
    t = corner_matrix(p)
    a, b, _ = force_model(p)
    g = static_road_gain(p)
    cx = np.zeros((10, 14))
    cz = np.zeros((10, 4))
    du = np.zeros((10, 4))
    cx[0] = a[7]  # heave acceleration [m/s^2]
    du[0] = b[7]
    cx[1, 2] = 1.0  # roll = xi_roll + (G z_r)_roll
    cz[1] = g[2]
    f0 = p.static_tyre_load
    kt = p.tyre_stiffness
    for i in range(4):
        # Dynamic tyre load k_t (z_r - z_u) / F_static, z_u = xi_u + (G z_r)_u.
        cx[2 + i, 3 + i] = -kt[i] / f0[i]
        cz[2 + i] = kt[i] / f0[i] * (np.eye(4)[i] - g[3 + i])
        # Deflection d = T q_b - z_u over the limit.
        cx[6 + i, :3] = t[i] / travel_limit
        cx[6 + i, 3 + i] = -1.0 / travel_limit
        cz[6 + i] = (t[i] @ g[:3] - g[3 + i]) / travel_limit
    weights = np.array(
        [comfort_gain * reward.comfort / reward.comfort_ref**2, reward.roll / reward.roll_ref**2]
        + [0.25 * reward.tyre / reward.tyre_ref**2] * 4
        + [0.25 * reward.travel / reward.travel_ref**2] * 4
    )
    return RewardOutputs(cx, cz, du, weights)


def design_lqr(
    p: VehicleParams | None = None,
    reward: RewardWeights | None = None,
    travel_limit: float = 0.10,
    comfort_gain: float = 1.0,
    control_weight: float = 0.01,
) -> LQRDesign:
    """Solve the LQR of the module docstring for vehicle ``p`` and the reward's weights.

    Args:
        p: vehicle (default Table 1).
        reward: reward weights and references (default the env's).
        travel_limit: suspension travel to the bump stop [m] (the env's, 0.10).
        comfort_gain: extra factor on the heave-acceleration weight (a stand-in for the
            Wk weighting's emphasis, about 0.5 at 1 Hz and 1 at 4-8 Hz).
        control_weight: weight of ``(F / 1 kN)^2`` per corner.
    """
    p = p if p is not None else VehicleParams()
    w = reward if reward is not None else RewardWeights()
    check_positive("travel_limit", travel_limit)
    check_nonnegative("comfort_gain", comfort_gain)
    check_positive("control_weight", control_weight)
    a, b, e = force_model(p)
    g = static_road_gain(p)
    # Cost outputs y = Cy x + Dy F with weights W, relative to the static equilibrium.
    out = reward_outputs(p, w, travel_limit, comfort_gain)
    cy, dy, wy = out.Cx, out.Du, np.diag(out.weights)
    q = cy.T @ wy @ cy
    n = cy.T @ wy @ dy
    r = dy.T @ wy @ dy + control_weight / FORCE_SCALE**2 * np.eye(4)
    q = 0.5 * (q + q.T)
    r = 0.5 * (r + r.T)
    pmat = solve_continuous_are(a, b, q, r, s=n)
    gain = np.linalg.solve(r, b.T @ pmat + n.T)
    return LQRDesign(a, b, e, q, r, n, pmat, gain, g)


def clipped_optimal(force: np.ndarray, v_r: np.ndarray, c_min: float, c_max: float) -> np.ndarray:
    """Damper coefficients (n, 4) for desired body forces ``force`` (+ up) at rates ``v_r``.

    The damper's strut force is ``f = -F = c v_r``: ``c = clip(-F / v_r, c_min, c_max)``
    where ``F v_r < 0`` (the force is dissipative), else ``c_min`` (Tseng & Hrovat 1990).
    """
    return clipped_ratio(-force, v_r, c_min, c_max, force * v_r < 0.0)


class ClippedOptimalLaw(Controller):
    """A law that asks the damper for a desired body force ``F*`` (Tseng & Hrovat 1990).

    Subclasses give :meth:`desired_force` and read the 14 states first (``heave`` ..
    ``wheel_rate_RR``); ``self._t`` is the corner matrix of the car.
    """

    _t: np.ndarray

    def desired_force(self, read: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def damper_rate(self, read: np.ndarray) -> np.ndarray:
        """v_r = T q_b' - z_u' (n, 4) [m/s], + in extension."""
        rates = read[:, 7:14]
        return rates[:, :3] @ self._t.T - rates[:, 3:7]

    def damping(self, read: np.ndarray) -> np.ndarray:
        return clipped_optimal(
            self.desired_force(read), self.damper_rate(read), self.c_min, self.c_max
        )


class ClippedLQR(ClippedOptimalLaw):
    """Clipped-optimal semi-active law from an LQR on the linear model (``obs_mode="full"``).

    Reads the 14 states of the full observation (``heave`` .. ``wheel_rate_RR``) and the
    road under the wheels (``road_FL..RR``); forms the state relative to the road
    ``x = [q - G z_r, q']``, the desired body force ``F* = -K x`` and the damper rate
    ``v_r = T q_b' - z_u'``, and commands ``c = clip(-F*/v_r, c_min, c_max)`` where
    ``F* v_r < 0``, else c_min. The design follows the bound env's car, reward weights
    and travel limit.

    Args:
        env: what the controller is bound to.
        comfort_gain: factor on the heave-acceleration weight (see :func:`design_lqr`).
        control_weight: weight of the squared corner force in kN.
    """

    name = "lqr"
    reads = (*STATE_NAMES, *corner_channels("road"))
    default_env_options: dict[str, Any] = {"obs_mode": "full"}

    def __init__(
        self, env: LayoutSource, comfort_gain: float = 1.0, control_weight: float = 0.01
    ) -> None:
        super().__init__(env)
        self.comfort_gain = float(comfort_gain)
        self.control_weight = float(control_weight)
        cfg = self.design_config
        self.design = design_lqr(
            self.params,
            cfg.reward,
            travel_limit=cfg.travel_limit,
            comfort_gain=comfort_gain,
            control_weight=control_weight,
        )
        self._t = corner_matrix(self.params)

    def gains(self) -> dict[str, Any]:
        return {"comfort_gain": self.comfort_gain, "control_weight": self.control_weight}

    def relative_state(self, read: np.ndarray) -> np.ndarray:
        """x = [q - G z_r, q'] (n, 14) from the channels the law reads (n, 18)."""
        x = read[:, :14].copy()
        x[:, :7] -= read[:, 14:18] @ self.design.static_gain.T
        return x

    def desired_force(self, read: np.ndarray) -> np.ndarray:
        """F* = -K x (n, 4): the LQR's body force at each corner [N], + up."""
        return -self.relative_state(read) @ self.design.K.T

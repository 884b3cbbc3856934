"""Optimal preview control at the control rate: the car, the Wk filter and a road register.

The discrete-time design model of the model-based laws (``preview_lqr`` here, the
Kalman-filtered laws of :mod:`agents.kalman`, the active limit of :mod:`agents.active_limit`).
One control step is ``dt = 1 / control_hz``; the car moves ``dx = V dt`` along the road.

**Car.** The linear 7-DOF model without passive damping (:mod:`agents.lqr`), in the
state relative to the static equilibrium on the road under the wheels ``z``:
``x = [q - G z, q']``, ``x' = A x + B F - [G; 0] z'``. Over a step the force is held
(``F_k``, zero-order hold) or linear between ``F_k`` and ``F_k+1`` (first-order hold, the
Kalman filter's measured damper force), and the road under each wheel is linear between
its heights at ``t_k`` and ``t_k+1`` (first-order hold: the env interpolates its road
linearly). The exact discretisation (one matrix exponential) is::

    x_k+1 = Phi x_k + Gamma_0 F_k + Gamma_1 F_k+1 + Gamma_z (z_k+1 - z_k)

(zero-order hold: ``Gamma_0 + Gamma_1`` on ``F_k``).

**Road register** (Tomizuka 1976's preview as a shift register; one per side, left and
right, of the front wheels' track). The register holds the front track's heights at
the times ``t_k + j dt``, ``j = -H .. N``: ``N`` steps of preview ahead of the front
wheels, ``H = ceil(L / dx)`` steps of the track already passed, which the rear wheels
(one wheelbase L behind, a delay ``L / V``, paper eq. 10) still have to drive. Heights
between register points are linear. The design keeps the increments
``delta[j] = r[j + 1] - r[j]`` (the absolute height of the road is irrelevant to the
car's relative state and to every reward term; see :func:`reward_outputs
<agents.lqr.reward_outputs>`), so ``H + N`` states per side. Each step the register
shifts by one and a new increment enters at the horizon. The rear wheels' road is the
register at the fractional index ``-L / dx``. With ``H = 0`` (no rear preview in the
observation of a memoryless law) the rear wheels are outside the register and their
road increments are white noise, as are the front wheels' with ``N = 0``.

**New increments at the horizon.** Either *held road* (``road=None``): the increment
is white noise, the road beyond the preview is predicted by its last previewed height,
as a random walk of ISO 8608's waviness 2 (white road velocity) predicts it; or the
*ISO shaping filter* of :mod:`agents.road_model`: half-sum and half-difference of the
two tracks, which brings the half-difference of the front wheels ``d0`` and the
half-sum's lag state ``y`` into the state (needed to price the absolute roll, and to
model the road in the Kalman filter).

**Wk filter.** The reward's comfort term is the ISO 2631-1 Wk-weighted heave
acceleration of the env's digital filter at the control rate
(:func:`roadenv.comfort.weighting_sos`, run per sample by
:func:`roadenv.comfort.streaming.sos_filter_sample`); its 6 states (the ``full``
observation's ``comfort_filter_*`` channels) enter the state when ``wk=True``: its
state-space matrices are read off the env's own kernel.

**Cost** per step, the reward's quadratic terms at the end of the step
(``roadenv.envs.core._end_of_step``): ``y^T W y + rho |F / 1 kN|^2`` with the outputs of
:func:`agents.lqr.reward_outputs` (heave acceleration, or its Wk-weighted value; roll;
four tyre loads; four deflections), relative to the static equilibrium on the road
under the wheels (``absolute=False``, the terms of ``lqr``) or absolute (the reward's).
The discrete Riccati equation with the cross term (``scipy.linalg.solve_discrete_are``)
gives the optimal force ``F* = -K X`` on the whole state ``X`` (car, Wk, register):
the preview gains act on the previewed road increments.

``preview_lqr`` clips ``F*`` to what the damper can give, as ``lqr`` does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from agents.base import LayoutSource, corner_channels, resolve_layout
from agents.lqr import (
    FORCE_SCALE,
    ClippedOptimalLaw,
    force_model,
    reward_outputs,
)
from agents.road_model import RoadModel, fixed_speed, road_model_for
from roadenv._validation import check_choice, check_nonnegative, check_positive
from roadenv.comfort.iso2631 import weighting_sos
from roadenv.comfort.streaming import sos_filter_batch
from roadenv.envs.config import RewardWeights, RideConfig
from roadenv.envs.observation import PREVIEW_SIDES, STATE_NAMES, n_filter_states
from roadenv.vehicle.model import corner_matrix, static_road_gain
from roadenv.vehicle.params import VehicleParams

# ======================================================================================
# Pieces of the model
# ======================================================================================


def wk_state_space(control_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(A, B, C, D) of the env's Wk filter: ``w' = A w + B a``, ``a_w = C w + D a``.

    Read off :func:`roadenv.comfort.streaming.sos_filter_batch` itself (the filter is
    linear): one sample of zero input from each unit state, one of unit input from the
    zero state. The state is ordered as the ``full`` observation's ``comfort_filter_*``
    channels (section j's two transposed-direct-form-II states at 2j, 2j + 1).
    """
    sos = np.ascontiguousarray(weighting_sos("k", control_hz))
    n_sec = sos.shape[0]
    n = 2 * n_sec
    state = np.zeros((n + 1, n_sec, 2))
    for j in range(n):
        state[j].flat[j] = 1.0
    x = np.zeros(n + 1)
    x[n] = 1.0
    y = np.empty(n + 1)
    sos_filter_batch(sos, state, x, y)
    flat = state.reshape(n + 1, n)
    return flat[:n].T.copy(), flat[n].copy(), y[:n].copy(), float(y[n])


@dataclass(frozen=True)
class CarDiscrete:
    """The car over one control step (module docstring): ``x_k+1 = Phi x_k + Gamma_0 F_k +
    Gamma_1 F_k+1 + Gamma_z dz``; ``A``, ``B`` the continuous model (relative state)."""

    dt: float
    A: np.ndarray
    B: np.ndarray
    Phi: np.ndarray
    Gamma_0: np.ndarray
    Gamma_1: np.ndarray
    Gamma_z: np.ndarray


def car_discrete(p: VehicleParams, dt: float) -> CarDiscrete:
    """Exact discretisation of ``x' = A x + B F - [G; 0] z'`` with a linear F and road over dt.

    One matrix exponential of the model extended by ``[F, F', z']`` (F' and z'
    constant over the step).
    """
    dt = check_positive("dt", dt)
    a, b, e = force_model(p)
    big = np.zeros((26, 26))
    big[:14, :14] = a
    big[:14, 14:18] = b
    big[14:18, 18:22] = np.eye(4)  # F' = F-dot
    big[:14, 22:26] = e
    ex = expm(big * dt)
    g1, g2, g3 = ex[:14, 14:18], ex[:14, 18:22], ex[:14, 22:26]
    # x(dt) = Phi x + g1 F_k + g2 (F_k+1 - F_k) / dt + g3 (z_k+1 - z_k) / dt
    return CarDiscrete(dt, a, b, ex[:14, :14], g1 - g2 / dt, g2 / dt, g3 / dt)


@dataclass(frozen=True)
class RoadRegister:
    """Geometry of the road register (module docstring).

    Attributes:
        dx: road travelled per control step ``V dt`` [m].
        ahead: N, register steps ahead of the front wheels.
        behind: H, steps behind them (0: the rear wheels are not in the register).
        rear_lag: ``L / dx``, the rear wheels' (fractional) index behind the front.
    """

    dx: float
    ahead: int
    behind: int
    rear_lag: float

    @property
    def n_increments(self) -> int:
        """Increments per side, ``delta[j]`` for ``j = -H .. N - 1``."""
        return self.ahead + self.behind

    @property
    def rear_in_register(self) -> bool:
        return self.behind > 0

    @property
    def positions(self) -> np.ndarray:
        """Distance of register points ``j = -H .. N`` ahead of the front wheels [m]."""
        return np.arange(-self.behind, self.ahead + 1) * self.dx

    def offsets(self, index: float) -> np.ndarray:
        """``c`` with ``r(index) - r[0] = c . delta`` (n_increments,), ``r`` linear between points.

        Beyond the horizon the last height holds; behind ``-H`` the first segment is
        extended.
        """
        c = np.zeros(self.n_increments)
        h, n = self.behind, self.ahead
        if index >= 0.0:
            if index >= n:
                c[h : h + n] = 1.0
                return c
            j0 = math.floor(index)
            c[h : h + j0] = 1.0
            c[h + j0] += index - j0
            return c
        if h == 0:
            raise ValueError("the register has no points behind the front wheels (behind=0)")
        j0 = max(math.floor(index), -h)
        c[h + j0 : h] = -1.0
        c[h + j0] += index - j0
        return c


def road_register(
    speed: float, dt: float, wheelbase: float, preview_distance: float, rear: bool
) -> RoadRegister:
    """The register for a speed [m/s], a preview reach [m] (0: none) and the rear wheels.

    ``N = ceil(preview_distance / dx)`` (the last point holds the last previewed height),
    ``H = ceil(wheelbase / dx)`` with ``rear`` (the rear wheels in the register), else 0.
    """
    v = check_positive("speed", speed)
    dt = check_positive("dt", dt)
    d = check_nonnegative("preview_distance", preview_distance)
    dx = v * dt
    lag = wheelbase / dx
    if lag < 1.0:
        raise ValueError(
            f"the rear wheels must be at least one control step behind the front ones: "
            f"wheelbase / (V dt) = {lag:g} < 1"
        )
    ahead = math.ceil(d / dx - 1e-9) if d > 0.0 else 0
    behind = math.ceil(lag - 1e-9) if rear else 0
    return RoadRegister(dx, ahead, behind, lag)


# ======================================================================================
# The augmented model
# ======================================================================================
@dataclass(frozen=True)
class Affine:
    """Rows of a linear map of ``(X_k, F_k, F_k+1, e_k)``: ``x @ X + f0 @ F_k + f1 @ F_k+1 + e @ e``."""

    x: np.ndarray
    f0: np.ndarray
    f1: np.ndarray
    e: np.ndarray

    __array_ufunc__ = None  # ``matrix @ affine`` and ``float * affine`` come here, not to numpy

    @classmethod
    def zeros(cls, rows: int, n: int, ne: int) -> Affine:
        return cls(
            np.zeros((rows, n)), np.zeros((rows, 4)), np.zeros((rows, 4)), np.zeros((rows, ne))
        )

    def __add__(self, other: Affine) -> Affine:
        return Affine(self.x + other.x, self.f0 + other.f0, self.f1 + other.f1, self.e + other.e)

    def __sub__(self, other: Affine) -> Affine:
        return self + (-1.0) * other

    def __rmul__(self, s: float) -> Affine:
        s = float(s)
        return Affine(self.x * s, self.f0 * s, self.f1 * s, self.e * s)

    def __rmatmul__(self, m: np.ndarray) -> Affine:
        m = np.atleast_2d(m)
        return Affine(m @ self.x, m @ self.f0, m @ self.f1, m @ self.e)

    @property
    def u(self) -> np.ndarray:
        """The part of a held force ``F_k = F_k+1 = u`` (zero-order hold)."""
        return self.f0 + self.f1

    @staticmethod
    def stack(parts: list[Affine]) -> Affine:
        return Affine(*(np.vstack([getattr(p, k) for p in parts]) for k in ("x", "f0", "f1", "e")))


@dataclass(frozen=True)
class RideModel:
    """The augmented discrete model ``X_k+1 = next(X_k, F_k, F_k+1, e_k)``, ``E[e e^T] = Se``.

    State ``X = [x (14) | w (Wk, 6 if wk) | delta_L (H+N) | delta_R (H+N) | d0, y (ISO
    road)]``; ``e`` the road's innovations: held road ``[nu_L, nu_R]`` (plus
    ``[nu_RL, nu_RR]`` with the rear wheels outside the register), ISO road
    ``[e_m, e_y, e_d]`` of :class:`agents.road_model.DiscreteRoad`.

    Attributes:
        next: the next state.
        xi_next, zeta_next, acc_next: the car's relative state, the wheels' road height
            relative to the front wheels' mean height at ``t_k`` (ISO road only) and the
            heave acceleration at ``t_k+1``.
        zeta: the wheels' road heights at ``t_k`` relative to that mean (ISO road only).
        wk: the Wk filter's (A, B, C, D), or None.
    """

    p: VehicleParams
    car: CarDiscrete
    register: RoadRegister
    road: RoadModel | None
    n: int
    ne: int
    Se: np.ndarray | None
    next: Affine
    xi_next: Affine
    acc_next: Affine
    zeta: np.ndarray | None
    zeta_next: Affine | None
    wk: tuple[np.ndarray, np.ndarray, np.ndarray, float] | None
    index: dict[str, slice] = field(default_factory=dict)

    @property
    def F(self) -> np.ndarray:
        return self.next.x


def build_model(
    p: VehicleParams,
    dt: float,
    register: RoadRegister,
    road: RoadModel | None = None,
    wk: bool = False,
) -> RideModel:
    """Assemble the model of the module docstring (see :class:`RideModel`).

    Raises:
        ValueError: an ISO road with the rear wheels outside the register (the shaping
            filter models the front track; the rear wheels drive it a wheelbase later).
    """
    if road is not None and not register.rear_in_register:
        raise ValueError("an ISO road model needs the rear wheels in the register (behind > 0)")
    car = car_discrete(p, dt)
    h, nn, ni = register.behind, register.ahead, register.n_increments
    wkm = wk_state_space(1.0 / dt) if wk else None
    nw = 0 if wkm is None else wkm[0].shape[0]
    index: dict[str, slice] = {"x": slice(0, 14)}
    k = 14
    index["w"] = slice(k, k + nw)
    k += nw
    index["delta_L"] = slice(k, k + ni)
    index["delta_R"] = slice(k + ni, k + 2 * ni)
    k += 2 * ni
    if road is not None:
        index["d0"] = slice(k, k + 1)
        index["y"] = slice(k + 1, k + 2)
        k += 2
    n = k
    ne = 3 if road is not None else (2 if register.rear_in_register else 4)

    def state(i: int) -> Affine:
        a = Affine.zeros(1, n, ne)
        a.x[0, i] = 1.0
        return a

    def noise(i: int) -> Affine:
        a = Affine.zeros(1, n, ne)
        a.e[0, i] = 1.0
        return a

    def delta(side: int, j: int) -> Affine:  # delta_side[j], j = -H .. N-1
        return state(index["delta_L" if side == 0 else "delta_R"].start + j + h)

    def deltas(side: int, coeff: np.ndarray) -> Affine:
        a = Affine.zeros(1, n, ne)
        a.x[0, index["delta_L" if side == 0 else "delta_R"]] = coeff
        return a

    # New increments at the horizon.
    se: np.ndarray | None
    if road is None:
        nu = [noise(0), noise(1)]
        se = None
    else:
        dr = road.discrete(register.dx)
        d_n = state(index["d0"].start)
        for j in range(nn):
            d_n = d_n + 0.5 * (delta(0, j) - delta(1, j))
        nu_m = dr.increment_lag * state(index["y"].start) + noise(0)
        nu_d = (dr.difference_decay - 1.0) * d_n + noise(2)
        nu = [nu_m + nu_d, nu_m - nu_d]
        se = dr.Q
    # Road increments under the wheels over the step, and heights at t_k (ISO road).
    dz_front = [delta(s, 0) if nn >= 1 else nu[s] for s in (0, 1)]
    if register.rear_in_register:
        c0 = register.offsets(-register.rear_lag)
        c1 = register.offsets(1.0 - register.rear_lag)
        dz_rear = [deltas(s, c1 - c0) for s in (0, 1)]
    else:
        dz_rear = [noise(2), noise(3)]
    dz = Affine.stack([dz_front[0], dz_front[1], dz_rear[0], dz_rear[1]])
    zeta = zeta_next = None
    if road is not None:
        d0 = state(index["d0"].start)
        c0 = register.offsets(-register.rear_lag)
        z_now = Affine.stack([d0, -1.0 * d0, d0 + deltas(0, c0), deltas(1, c0) - d0])
        zeta = z_now.x
        zeta_next = z_now + dz
    # The car.
    x_now = Affine.zeros(14, n, ne)
    x_now.x[:, :14] = np.eye(14)
    xi_next = car.Phi @ x_now + car.Gamma_z @ dz
    xi_next = Affine(xi_next.x, car.Gamma_0.copy(), car.Gamma_1.copy(), xi_next.e)
    acc_next = car.A[7] @ xi_next
    acc_next = Affine(acc_next.x, acc_next.f0, acc_next.f1 + car.B[7][None, :], acc_next.e)
    rows: list[Affine] = [xi_next]
    if wkm is not None:
        aw, bw, _, _ = wkm
        w_now = Affine.zeros(nw, n, ne)
        w_now.x[:, index["w"]] = np.eye(nw)
        rows.append(aw @ w_now + bw[:, None] @ acc_next)
    for s in (0, 1):
        rows.extend(delta(s, j + 1) for j in range(-h, nn - 1))
        if ni:
            rows.append(nu[s])
    if road is not None:
        dr = road.discrete(register.dx)
        rows.append(state(index["d0"].start) + 0.5 * (dz_front[0] - dz_front[1]))
        rows.append(dr.lag_decay * state(index["y"].start) + noise(1))
    nxt = Affine.stack(rows)
    assert nxt.x.shape == (n, n)
    return RideModel(
        p, car, register, road, n, ne, se, nxt, xi_next, acc_next, zeta, zeta_next, wkm, index
    )


# ======================================================================================
# Cost and the discrete Riccati equation
# ======================================================================================
def cost_outputs(
    model: RideModel,
    reward: RewardWeights,
    travel_limit: float,
    comfort_gain: float = 1.0,
    absolute: bool = False,
) -> tuple[Affine, np.ndarray]:
    """The reward's outputs at the end of a step (10 rows of :func:`agents.lqr.reward_outputs`)
    as a map of ``(X_k, F_k, F_k+1, e_k)``, and their weights.

    ``absolute``: roll, tyre loads and deflections absolute (the reward's), which needs
    the ISO road model; else relative to the static equilibrium on the road under the
    wheels (``lqr``'s). With the model's Wk filter, the comfort row is the Wk-weighted
    heave acceleration (the reward's), else the heave acceleration.
    """
    out = reward_outputs(model.p, reward, travel_limit, comfort_gain)
    y = out.Cx @ model.xi_next
    y = Affine(y.x, y.f0, y.f1 + out.Du, y.e)
    if absolute:
        if model.zeta_next is None:
            raise ValueError("absolute reward terms need the ISO road model (road=RoadModel)")
        y = y + out.Cz @ model.zeta_next
    if model.wk is not None:
        _, _, cw, dw = model.wk
        w_now = Affine.zeros(1, model.n, model.ne)
        w_now.x[0, model.index["w"]] = cw
        acc = Affine(y.x[:1], y.f0[:1], y.f1[:1], y.e[:1])
        aw = w_now + dw * acc
        y = Affine(
            np.vstack([aw.x, y.x[1:]]),
            np.vstack([aw.f0, y.f0[1:]]),
            np.vstack([aw.f1, y.f1[1:]]),
            np.vstack([aw.e, y.e[1:]]),
        )
    return y, out.weights


@dataclass(frozen=True)
class PreviewDesign:
    """A discrete-time LQR on a :class:`RideModel`: ``F* = -K X`` [N], ``X`` the model's state.

    Attributes:
        model: the design model.
        outputs: the cost outputs (:func:`cost_outputs`); ``weights`` their weights.
        control_weight: weight of ``|F / 1 kN|^2`` per step.
        P: the Riccati solution (force in kN); K: the gain (4, n) in N per state unit.
    """

    model: RideModel
    outputs: Affine
    weights: np.ndarray
    control_weight: float
    P: np.ndarray
    K: np.ndarray

    @property
    def B(self) -> np.ndarray:
        """Input matrix of a held force [per N]."""
        return self.model.next.u

    def closed_loop(self) -> np.ndarray:
        """``F - B K``: every eigenvalue inside the unit circle at the solution."""
        return self.model.F - self.B @ self.K

    def riccati_residual(self) -> np.ndarray:
        """The discrete Riccati equation's residual (zero at the solution), force in kN."""
        a, b, q, r, s = self._kn_problem()
        p = self.P
        g = b.T @ p @ a + s.T
        return a.T @ p @ a - p - g.T @ np.linalg.solve(r + b.T @ p @ b, g) + q

    def _kn_problem(self) -> tuple[np.ndarray, ...]:
        return _lq_problem(self.model, self.outputs, self.weights, self.control_weight)

    def state_covariance(self) -> np.ndarray:
        """Stationary covariance of X in closed loop (discrete Lyapunov equation)."""
        m = self.model
        if m.Se is None:
            raise ValueError("the held-road model has no road spectrum; use road=RoadModel")
        ge = m.next.e
        a = self.closed_loop()
        return _lyapunov(a, ge @ m.Se @ ge.T)

    def expected_terms(self) -> dict[str, float]:
        """Expected weighted cost per step of each reward term in closed loop, and of the force.

        ``E[w y^2]`` summed over each term's rows, from the Lyapunov solution: the
        state's part ``(H_x - H_u K) S (H_x - H_u K)^T`` and the current innovation's
        part ``H_e Se H_e^T``. ``control`` is ``rho E|F / 1 kN|^2`` (not a reward term).
        """
        from agents.lqr import RewardOutputs

        sigma = self.state_covariance()
        se = self.model.Se
        assert se is not None  # state_covariance refused the held road
        h = self.outputs.x - self.outputs.u @ self.K
        var = np.einsum("ij,jk,ik->i", h, sigma, h) + np.einsum(
            "ij,jk,ik->i", self.outputs.e, se, self.outputs.e
        )
        wv = self.weights * var
        terms = {name: float(wv[rows].sum()) for name, rows in RewardOutputs.TERMS.items()}
        kk = self.K / FORCE_SCALE
        terms["control"] = float(self.control_weight * np.trace(kk @ sigma @ kk.T))
        return terms

    def average_cost(self) -> float:
        """Expected cost per step from the Riccati solution: ``tr(P Ge Se Ge^T) + tr(W He Se He^T)``.

        Equals the sum of :meth:`expected_terms` (the reward's terms and the force's).
        """
        m = self.model
        if m.Se is None:
            raise ValueError("the held-road model has no road spectrum; use road=RoadModel")
        ge, he = m.next.e, self.outputs.e
        return float(
            np.trace(self.P @ ge @ m.Se @ ge.T) + np.trace(np.diag(self.weights) @ he @ m.Se @ he.T)
        )


def _lq_problem(
    model: RideModel, outputs: Affine, weights: np.ndarray, control_weight: float
) -> tuple[np.ndarray, ...]:
    """(A, B, Q, R, S) of the LQ problem, the force in kN (better conditioned)."""
    w = np.diag(weights)
    hx, hu = outputs.x, outputs.u * FORCE_SCALE
    q = hx.T @ w @ hx
    r = hu.T @ w @ hu + control_weight * np.eye(4)
    s = hx.T @ w @ hu
    return model.F, model.next.u * FORCE_SCALE, 0.5 * (q + q.T), 0.5 * (r + r.T), s


def _lyapunov(a: np.ndarray, q: np.ndarray, max_doublings: int = 64) -> np.ndarray:
    """``S = a S a^T + q`` for a stable ``a``, by doubling (Smith's method).

    ``S = sum_k a^k q a^T^k``; each step doubles the terms summed (``S <- S + A S A^T``,
    ``A <- A^2``) until they no longer change it. Unlike a transform to the continuous
    equation it stays accurate when eigenvalues of ``a`` approach -1 or 0.
    """
    rho = float(np.abs(np.linalg.eigvals(a)).max())
    if not rho < 1.0:
        raise ValueError(f"the closed loop is not stable (spectral radius {rho:.6g} >= 1)")
    s = 0.5 * (q + q.T)
    ak = a
    for _ in range(max_doublings):
        step = ak @ s @ ak.T
        s = s + step
        ak = ak @ ak
        if np.abs(step).max() <= 1e-15 * np.abs(s).max():
            return 0.5 * (s + s.T)
    raise RuntimeError(f"the Lyapunov doubling did not converge in {max_doublings} steps")


def design_preview_lqr(
    model: RideModel,
    reward: RewardWeights | None = None,
    travel_limit: float = 0.10,
    comfort_gain: float = 1.0,
    control_weight: float = 0.01,
    absolute: bool = False,
) -> PreviewDesign:
    """Solve the discrete Riccati equation of the module docstring on ``model``.

    Args:
        model: from :func:`build_model`.
        reward: the reward's weights and references (default the env's).
        travel_limit: the env's travel limit [m].
        comfort_gain: factor on the comfort weight.
        control_weight: weight ``rho`` of ``|F / 1 kN|^2`` per step (>= 0; 0 only if the
            outputs alone make the force's weight positive definite).
        absolute: absolute reward terms (see :func:`cost_outputs`).
    """
    w = reward if reward is not None else RewardWeights()
    check_nonnegative("comfort_gain", comfort_gain)
    check_nonnegative("control_weight", control_weight)
    outputs, weights = cost_outputs(model, w, travel_limit, comfort_gain, absolute)
    a, b, q, r, s = _lq_problem(model, outputs, weights, control_weight)
    p = solve_discrete_are(a, b, q, r, s=s)
    p = 0.5 * (p + p.T)
    gain = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a + s.T) * FORCE_SCALE
    return PreviewDesign(model, outputs, weights, float(control_weight), p, gain)


# ======================================================================================
# The law
# ======================================================================================
def preview_channel_names(names: tuple[str, ...]) -> tuple[str, ...]:
    """The layout's preview channels, in layout order."""
    return tuple(n for n in names if n.startswith("preview_"))


def interpolation_matrix(points: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """W (targets, points): heights at ``targets`` linear between the ``points`` [m].

    Beyond the last point the last height holds (the road predicted by its last
    previewed height); before the first, the first segment is extended.
    """
    points = np.asarray(points, dtype=np.float64)
    order = np.argsort(points, kind="stable")
    xs = points[order]
    keep = np.concatenate([[True], np.diff(xs) > 1e-9])
    xs, cols = xs[keep], order[keep]
    w = np.zeros((len(targets), len(points)))
    for i, t in enumerate(np.asarray(targets, dtype=np.float64)):
        if t >= xs[-1] or len(xs) == 1:
            w[i, cols[-1]] = 1.0
            continue
        k = 0 if t <= xs[0] else int(np.searchsorted(xs, t, side="right") - 1)
        f = (t - xs[k]) / (xs[k + 1] - xs[k])
        w[i, cols[k]] += 1.0 - f
        w[i, cols[k + 1]] += f
    return w


#: Design costs of :class:`PreviewLQR`: the reward's terms, or those of ``lqr``.
PREVIEW_COSTS = ("reward", "lqr")


class PreviewLQR(ClippedOptimalLaw):
    """Clipped optimal preview control (Tomizuka 1976; Hac 1992) on the ``full`` observation.

    Reads the car's 14 states, the road under the wheels, the Wk filter's states and
    every preview channel of the bound layout. The previewed heights are sampled in
    space, ``preview_distance (j + 1) / preview_points`` ahead of each wheel; the
    register runs in time at the control rate, ``dx = V dt`` apart, so the law
    interpolates the preview onto the register (linear between points, the last one
    held beyond the horizon) at the bound env's speed. The rear wheels' road and
    preview fill the register behind the front wheels down to the rear wheels, whose
    future road is the front track's past (the delay).

    Design (``cost="reward"``): :func:`design_preview_lqr` on the model of
    :func:`build_model` with the Wk filter and the ISO road model of the bound env's
    class (:func:`agents.road_model.road_model_for`), on the reward's own terms
    (Wk-weighted heave acceleration, absolute roll, tyre loads and deflections); the
    road model's lag state ``y``, which a memoryless law cannot know, is taken at its
    mean 0 (estimating it from the register changes the tuning objective by 4e-4).
    ``cost="lqr"``: ``lqr``'s terms (heave acceleration, the rest relative to the static
    equilibrium on the road under the wheels) with the road beyond the preview held;
    without preview this is the discrete-time ``lqr`` (the two gains converge as the
    control rate grows, ``tests/agents/test_preview_lqr.py``), and it also runs without
    ``preview_rear`` (the rear wheels outside the register). The desired force is
    clipped as ``lqr`` clips it (:func:`agents.lqr.clipped_optimal`).

    Args:
        env: what the law is bound to (a fixed speed, see
            :func:`agents.road_model.fixed_speed`; one road class for the reward cost).
        comfort_gain: factor on the comfort weight.
        control_weight: weight of ``|F / 1 kN|^2`` per step.
        cost: ``"reward"`` or ``"lqr"``.

    Raises:
        ValueError: a speed drawn from a range, a layout without the full state, or
            (reward cost) without the rear preview or with several road classes.
    """

    name = "preview_lqr"
    speed_dependent = True
    reads = (*STATE_NAMES, *corner_channels("road"))
    default_env_options: dict[str, Any] = {
        "obs_mode": "full",
        "preview_points": 10,
        "preview_distance": 3.0,
        "preview_rear": True,
    }

    def __init__(
        self,
        env: LayoutSource,
        comfort_gain: float = 1.0,
        control_weight: float = 0.01,
        cost: str = "reward",
    ) -> None:
        self.cost = check_choice("cost", cost, PREVIEW_COSTS)
        names, config = resolve_layout(env)
        hz = config.control_hz if config is not None else RideConfig().control_hz
        wk = tuple(f"comfort_filter_{k}" for k in range(n_filter_states(hz)))
        self.reads = (
            *type(self).reads,
            *(wk if self.cost == "reward" else ()),
            *preview_channel_names(names),
        )
        super().__init__(env)
        self.comfort_gain = check_nonnegative("comfort_gain", comfort_gain)
        self.control_weight = check_positive("control_weight", control_weight)
        cfg = self.design_config
        self.register = self.bound_register(names)
        reward_cost = self.cost == "reward"
        if reward_cost and not self.register.rear_in_register:
            raise ValueError(
                f"{self.name} (cost='reward'): needs the rear wheels' road in its register, "
                "i.e. the rear preview (preview_points >= 1, preview_rear=True); cost='lqr' "
                "works without it"
            )
        road = road_model_for(cfg, self.name) if reward_cost else None
        model = build_model(self.params, cfg.dt, self.register, road, wk=reward_cost)
        self.design = design_preview_lqr(
            model,
            cfg.reward,
            cfg.travel_limit,
            self.comfort_gain,
            self.control_weight,
            absolute=reward_cost,
        )
        self._t = corner_matrix(self.params)
        self._to_state = self._state_map(names)
        self._gain = self._to_state @ self.design.K.T  # F* = -read @ gain

    def gains(self) -> dict[str, Any]:
        return {"comfort_gain": self.comfort_gain, "control_weight": self.control_weight}

    def bind(self, env: LayoutSource) -> PreviewLQR:
        """The same law (gains and cost) bound to ``env``'s layout, car and speed."""
        return type(self)(env, cost=self.cost, **self.gains())

    def bound_register(self, names: tuple[str, ...]) -> RoadRegister:
        """The register of the bound layout and speed (rear wheels in it with ``preview_rear``)."""
        cfg = self.design_config
        points = sum(1 for n in names if n.startswith("preview_left_"))
        rear = any(n.startswith("preview_rear_left_") for n in names)
        return road_register(
            fixed_speed(cfg, self.name),
            cfg.dt,
            self.params.wheelbase,
            cfg.preview_distance if points else 0.0,
            rear,
        )

    def _points(self, side: int) -> tuple[list[int], np.ndarray]:
        """Slots (in :attr:`reads`) and positions [m ahead of the front wheels] of one side's heights."""
        names = self.observation_names
        corner, rear_corner = ("FL", "FR")[side], ("RL", "RR")[side]
        prefix, rear_prefix = PREVIEW_SIDES[side], PREVIEW_SIDES[2 + side]
        npts = sum(1 for n in names if n.startswith("preview_left_"))
        step = self.design_config.preview_distance / npts if npts else 0.0
        slots = [self._slot[f"road_{corner}"]]
        pos = [0.0]
        for j in range(npts):
            slots.append(self._slot[f"preview_{prefix}_{j}"])
            pos.append(step * (j + 1))
        if self.register.rear_in_register:
            lw = self.params.wheelbase
            slots.append(self._slot[f"road_{rear_corner}"])
            pos.append(-lw)
            for j in range(npts):
                slots.append(self._slot[f"preview_{rear_prefix}_{j}"])
                pos.append(step * (j + 1) - lw)
        return slots, np.array(pos)

    def register_heights(self, read: np.ndarray) -> np.ndarray:
        """The register's heights (n, 2, H + N + 1) [m], left and right, from the channels read."""
        out = []
        for side in (0, 1):
            slots, pos = self._points(side)
            w = interpolation_matrix(pos, self.register.positions)
            out.append(read[:, slots] @ w.T)
        return np.stack(out, axis=1)

    def _state_map(self, names: tuple[str, ...]) -> np.ndarray:
        """M (len(reads), n): the design state ``X = read @ M``."""
        m = self.design.model
        cols = np.arange(m.n)
        mat = np.zeros((len(self.reads), m.n))
        mat[:14, :14] = np.eye(14)
        road = [self._slot[f"road_{c}"] for c in ("FL", "FR", "RL", "RR")]
        mat[road, :7] -= static_road_gain(self.params).T  # xi = q - G z_r
        if m.wk is not None:
            w_slots = [self._slot[f"comfort_filter_{k}"] for k in range(m.wk[0].shape[0])]
            mat[np.ix_(np.array(w_slots), cols[m.index["w"]])] = np.eye(len(w_slots))
        if self.register.n_increments:
            for side, key in ((0, "delta_L"), (1, "delta_R")):
                slots, pos = self._points(side)
                w = interpolation_matrix(pos, self.register.positions)
                mat[np.ix_(np.array(slots), cols[m.index[key]])] += np.diff(w, axis=0).T
        if m.road is not None:  # d0 = (z_FL - z_FR) / 2; the lag state y at its mean, 0
            mat[road[0], m.index["d0"].start] += 0.5
            mat[road[1], m.index["d0"].start] -= 0.5
        return mat

    def design_state(self, read: np.ndarray) -> np.ndarray:
        """X (n, design states) from the channels read."""
        return read @ self._to_state

    def desired_force(self, read: np.ndarray) -> np.ndarray:
        """F* = -K X (n, 4) [N], + up."""
        return -read @ self._gain

"""Steady-state Kalman filters on the ``sensors`` observation, and the laws they feed.

A production car measures accelerations, velocities and suspension travel, not its
state or the road. ``lqr_kf`` and ``preview_lqr_kf`` are ``lqr`` and ``preview_lqr``
fed by a steady-state Kalman filter of the :mod:`agents.preview` model (the car
relative to the road under its wheels, the road register, the ISO 8608 road model of
:mod:`agents.road_model`) from the ``sensors`` channels.

**Model.** ``X = [x (14) | delta_L, delta_R (register increments) | d0, y]`` of
:func:`agents.preview.build_model` with the road's shaping filter: road velocity white
(waviness 2), left/right coherence through the independent half-sum and half-difference
of the two tracks (the half-difference ``d`` prices roll and warp, ``d0`` being its value
under the front wheels), and the rear delay through the register, which holds the
front track from the rear wheels (one wheelbase behind, ``H = ceil(L / dx)`` steps) to
the preview horizon: the rear wheels' road is the front wheels' past, so what the filter
learns about the road from the front wheels' response it knows for the rear ones
``L / V`` later. The damper force ``F = -c v_r`` is a measured input: the coefficient is
the ``damping_*`` channel, the rate the ``deflection_rate_*`` channel, and the force is
linear between two observations (first-order hold).

**Measurements** at ``t_k`` (``y = C X + D F``): corner accelerations ``T q_b''`` (they
depend on the damper force), corner velocities, deflections ``T q_b - z_u`` (they depend
on the road's warp under the car, through ``d0`` and the register), deflection rates,
pitch and roll rates; with a preview, the previewed heights are measurements of the
register (linear between its points) less the mean of the first front pair: the road's
absolute height is not in the state (nothing the car does depends on it), its
half-difference is.

**Noise.** Process: the road's innovations with their exact covariance (Van Loan), and
a white error of the held damper force, ``force_noise`` [N] per corner (the force is
not linear over a step). Measurement: the env's noise (``sensor_noise`` times each
channel's scale, :mod:`roadenv.envs.observation`) with a floor of
:data:`NOISE_FLOOR` of the scale (the env is noiseless by default); a previewed height
has the error of the register's linear interpolation under the road model (a Brownian
bridge: ``2 pi^2 a dx f (1 - f)`` at the fraction ``f`` between two register points)
plus 0.1 mm, plus the preview sensor's own error (the env's ``preview_noise``).

The steady-state gain is the dual discrete Riccati solution (``L = P C^T (C P C^T +
R)^-1``, ``P`` the predicted covariance). The env starts each episode at rest in
static equilibrium (``x = 0``) with the road unknown: an episode's first steps use the
time-varying gains of the Riccati recursion from that start (:func:`start_gains`) until
they reach the steady one. Each env of a batch has its own estimate and step count,
carried in SB3's ``state`` argument of ``predict`` and reset where ``episode_start`` is
True.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import solve_discrete_are

from agents.base import Controller, LayoutSource, corner_channels, resolve_layout, restart_flags
from agents.lqr import ClippedLQR, clipped_optimal, reward_outputs
from agents.preview import (
    RideModel,
    _lyapunov,
    build_model,
    design_preview_lqr,
    preview_channel_names,
    road_register,
    wk_state_space,
)
from agents.road_model import fixed_speed, road_model_for
from roadenv._validation import check_nonnegative, check_positive
from roadenv.envs.config import RideConfig
from roadenv.envs.observation import PREVIEW_SIDES, SENSOR_CHANNELS
from roadenv.vehicle.damper import action_to_damping
from roadenv.vehicle.model import corner_matrix

#: Measurement noise floor, as a fraction of each channel's noise scale.
NOISE_FLOOR = 0.01
#: Floor of a previewed height's measurement noise [m].
PREVIEW_NOISE_FLOOR = 1e-4
#: Default white error of the held damper force per corner [N].
FORCE_NOISE = 30.0

#: The ``sensors`` channels the filter measures (the ``damping_*`` ones give the force).
MEASURED = (
    *corner_channels("body_acc", "body_vel", "deflection", "deflection_rate"),
    "pitch_rate",
    "roll_rate",
)
_SCALE = {name: scale for name, _, scale in SENSOR_CHANNELS}


@dataclass(frozen=True)
class KalmanDesign:
    """A steady-state Kalman filter of the :mod:`agents.preview` model on a ``sensors`` layout.

    Attributes:
        model: the design model (ISO road, rear wheels in the register, no Wk filter).
        channels: the observation channels measured, in the order of ``C``'s rows
            before the preview transform (``MEASURED``, then the preview channels).
        C, D: ``y = C X + D F`` of the transformed measurements (the previewed heights
            less the mean of the first front pair; that pair's right one dropped).
        T: the transform (rows of ``y``) of the measured channels.
        Qw, R: process and measurement noise covariances.
        P: the predicted (a priori) steady-state covariance; L: the gain (n, m).
        L_start: the gains of an episode's first steps (k, n, m), from the known start
            (:func:`start_gains`); step ``k >= len(L_start)`` uses ``L``.
    """

    model: RideModel
    channels: tuple[str, ...]
    C: np.ndarray
    D: np.ndarray
    T: np.ndarray
    Qw: np.ndarray
    R: np.ndarray
    P: np.ndarray
    L: np.ndarray
    L_start: np.ndarray

    @property
    def updated_covariance(self) -> np.ndarray:
        """The a posteriori covariance ``(I - L C) P``."""
        n = self.P.shape[0]
        s = (np.eye(n) - self.L @ self.C) @ self.P
        return 0.5 * (s + s.T)


def _preview_layout(names: tuple[str, ...], config: RideConfig) -> list[tuple[str, int, float]]:
    """(channel, side 0/1, position ahead of the front wheels [m]) of every preview channel."""
    npts = sum(1 for n in names if n.startswith("preview_left_"))
    step = config.preview_distance / npts if npts else 0.0
    out = []
    for name in preview_channel_names(names):
        side_name, _, j = name[len("preview_") :].rpartition("_")
        k = PREVIEW_SIDES.index(side_name)
        pos = step * (int(j) + 1) - (config.vehicle.wheelbase if k >= 2 else 0.0)
        out.append((name, k % 2, pos))
    return out


def design_kalman(
    config: RideConfig, names: tuple[str, ...], force_noise: float = FORCE_NOISE
) -> KalmanDesign:
    """The filter of the module docstring for an env configuration and its ``sensors`` layout.

    Raises:
        ValueError: a speed range, several road classes, an uncompensated road, or a
            layout without a measured channel.
    """
    force_noise = check_nonnegative("force_noise", force_noise)
    owner = "Kalman filter"
    missing = [n for n in MEASURED if n not in names]
    if missing:
        raise ValueError(f"{owner}: the observation has no channel(s) {', '.join(missing)}")
    p = config.vehicle
    preview = _preview_layout(names, config)
    register = road_register(
        fixed_speed(config, owner),
        config.dt,
        p.wheelbase,
        config.preview_distance if preview else 0.0,
        True,
    )
    road = road_model_for(config, owner)
    model = build_model(p, config.dt, register, road)
    n = model.n
    x = np.zeros((14, n))
    x[:, :14] = np.eye(14)
    t = corner_matrix(p)
    car = model.car
    out = reward_outputs(p, config.reward, config.travel_limit)
    rows_c: list[np.ndarray] = []
    rows_d: list[np.ndarray] = []
    acc = car.A[7:10] @ x  # pitch and roll accelerations with the heave one
    rows_c.append(t @ acc)
    rows_d.append(t @ car.B[7:10])
    rows_c.append(t @ x[7:10])
    rows_d.append(np.zeros((4, 4)))
    travel = out.Cx[6:10] @ x + out.Cz[6:10] @ model.zeta
    rows_c.append(travel * config.travel_limit)
    rows_d.append(np.zeros((4, 4)))
    rows_c.append(t @ x[7:10] - x[10:14])
    rows_d.append(np.zeros((4, 4)))
    rows_c.append(x[8:10])
    rows_d.append(np.zeros((2, 4)))
    c_raw = np.vstack(rows_c)
    d_raw = np.vstack(rows_d)
    sigma = [max(config.sensor_noise, NOISE_FLOOR) * _SCALE[n_] for n_ in MEASURED]
    channels = list(MEASURED)
    if preview:
        heights = []
        bridge = []
        slope2 = 2.0 * math.pi**2 * road.a  # track slope intensity [m]
        for name, side, pos in preview:
            key = "delta_L" if side == 0 else "delta_R"
            row = np.zeros(n)
            row[model.index[key]] = register.offsets(pos / register.dx)
            row[model.index["d0"].start] = 1.0 if side == 0 else -1.0
            heights.append(row)
            f = pos / register.dx - math.floor(pos / register.dx)
            bridge.append(
                slope2 * register.dx * f * (1.0 - f)
                + PREVIEW_NOISE_FLOOR**2
                + config.preview_noise**2
            )
            channels.append(name)
        c_raw = np.vstack([c_raw, np.array(heights)])
        d_raw = np.vstack([d_raw, np.zeros((len(preview), 4))])
    m_raw = len(channels)
    r_raw = np.diag(np.r_[np.square(sigma), bridge if preview else []])
    tr = np.eye(m_raw)
    if preview:
        first = [channels.index(f"preview_{s}_0") for s in PREVIEW_SIDES[:2]]
        k0 = len(MEASURED)
        tr[k0:, first[0]] -= 0.5
        tr[k0:, first[1]] -= 0.5
        tr = np.delete(tr, first[1], axis=0)
    c = tr @ c_raw
    d = tr @ d_raw
    r = tr @ r_raw @ tr.T
    gu = model.next.u
    qw = model.next.e @ model.Se @ model.next.e.T + force_noise**2 * gu @ gu.T
    imp = intra_step_impulse(config, road.a, register.dx / config.dt)
    qw[10:14, 10:14] += np.diag(imp**2)
    qw = 0.5 * (qw + qw.T)
    pmat = solve_discrete_are(model.F.T, c.T, qw, r)
    pmat = 0.5 * (pmat + pmat.T)
    gain = np.linalg.solve(c @ pmat @ c.T + r, c @ pmat).T
    start = start_gains(model, c, qw, r, gain)
    return KalmanDesign(model, tuple(channels), c, d, tr, qw, r, pmat, gain, start)


def start_gains(
    model: RideModel,
    c: np.ndarray,
    qw: np.ndarray,
    r: np.ndarray,
    steady: np.ndarray,
    tol: float = 1e-3,
    max_steps: int = 500,
) -> np.ndarray:
    """The Kalman gains of an episode's first steps, until they reach the steady one.

    Each episode starts at rest in static equilibrium on its road: the car's relative
    state is known (0), the road is not; its prior is the road model's stationary
    covariance (the road states are an autonomous part of the model). The Riccati
    recursion from that prior gives the gains ``L_k``; they are kept until they are
    within ``tol`` (relative, largest entry) of the steady gain, at most ``max_steps``.
    """
    n = model.n
    road = np.arange(14, n)  # no Wk states in the filter's model
    f_rr = model.F[np.ix_(road, road)]
    g_r = model.next.e[road]
    p = np.zeros((n, n))
    p[np.ix_(road, road)] = _lyapunov(f_rr, g_r @ model.Se @ g_r.T)
    scale = np.abs(steady).max()
    gains = []
    for _ in range(max_steps):
        gain = np.linalg.solve(c @ p @ c.T + r, c @ p).T
        if np.abs(gain - steady).max() <= tol * scale:
            break
        gains.append(gain)
        p_upd = p - gain @ c @ p
        p = model.F @ p_upd @ model.F.T + qw
        p = 0.5 * (p + p.T)
    return np.array(gains).reshape(len(gains), n, c.shape[0])


def intra_step_impulse(config: RideConfig, a: float, speed: float) -> np.ndarray:
    """Std of each wheel's velocity impulse [m/s] from the road's deviation from linear over a step.

    The model's road is linear between two control steps; the env's is not (its band
    reaches n_max = 2.83 cycles/m, 55 Hz at 70 km/h). The deviation ``e(t)`` pushes the
    wheel with ``k_t e``: over a step its velocity changes by ``k_t / m_u int e dt``,
    whose variance is ``(k_t / m_u)^2 int G(n) |L(2 pi n V)|^2 dn`` over the ISO band,
    ``L(w) = (e^{jw dt} - 1) / (jw) - dt (1 + e^{jw dt}) / 2`` (the integral less the
    trapezoid). Added to the filter's process noise on the wheel velocities.
    """
    from scipy.integrate import quad

    from roadenv.road.iso8608 import N_MAX_DEFAULT, N_MIN_DEFAULT

    dt = config.dt

    def integrand(n: float) -> float:
        w = 2.0 * math.pi * n * speed
        e = complex(math.cos(w * dt), math.sin(w * dt))
        ell = (e - 1.0) / (1j * w) - dt * (1.0 + e) / 2.0
        return a / n**2 * abs(ell) ** 2

    var = quad(integrand, N_MIN_DEFAULT, N_MAX_DEFAULT, limit=400)[0]
    p = config.vehicle
    return p.tyre_stiffness / p.unsprung_mass * math.sqrt(var)


@functools.lru_cache(maxsize=64)  # two speed schedules' designs (agents.schedule)
def _cached_kalman(config: RideConfig, names: tuple[str, ...], force_noise: float) -> KalmanDesign:
    return design_kalman(config, names, force_noise)


@dataclass
class FilterState:
    """Per-env memory of a Kalman law (SB3's ``state``): the estimate, the last measured
    damper force [N], the step of the episode and (``preview_lqr_kf``) the Wk filter's
    state."""

    x: np.ndarray
    force: np.ndarray
    step: np.ndarray
    w: np.ndarray


class KalmanLaw(Controller):
    """Base of the Kalman-filtered laws: a stateful ``predict`` over a batched filter.

    Reads the ``sensors`` channels of :data:`MEASURED`, the ``damping_*`` channels and
    every preview channel of the bound layout; the filter is :func:`design_kalman` for
    the bound env (cached per configuration and layout).
    """

    reads = (*MEASURED, *corner_channels("damping"))
    default_env_options: dict[str, Any] = {"obs_mode": "sensors"}
    speed_dependent = True
    #: Whether the law follows the reward's Wk filter itself (:meth:`comfort_filter_step`),
    #: driven by the heave acceleration the corner accelerations give (``T^+ a``).
    tracks_comfort_filter = False

    def __init__(self, env: LayoutSource, comfort_gain: float, control_weight: float) -> None:
        names, _ = resolve_layout(env)
        self.reads = (*type(self).reads, *preview_channel_names(names))
        super().__init__(env)
        self.comfort_gain = check_nonnegative("comfort_gain", comfort_gain)
        self.control_weight = check_positive("control_weight", control_weight)
        self.kalman = _cached_kalman(self.design_config, names, FORCE_NOISE)
        kf = self.kalman
        self._meas = np.array([self._slot[c] for c in kf.channels])
        self._damp = np.array([self._slot[f"damping_{c}"] for c in ("FL", "FR", "RL", "RR")])
        self._rate = np.array(
            [self._slot[f"deflection_rate_{c}"] for c in ("FL", "FR", "RL", "RR")]
        )
        self._acc = np.array([self._slot[f"body_acc_{c}"] for c in ("FL", "FR", "RL", "RR")])
        n = kf.model.n
        self._prior = kf.model.F.T  # X- = X F^T + F_prev G0^T + F G1^T
        self._g0 = kf.model.next.f0.T
        self._g1 = kf.model.next.f1.T
        self._meas_t = kf.T.T  # y = raw @ T^T
        self._lt = kf.L.T
        self._l_start = kf.L_start
        self._dt = kf.D.T
        self._ct = kf.C.T
        self._n = n
        if self.tracks_comfort_filter:
            aw, bw, _, _ = wk_state_space(self.design_config.control_hz)
            self._aw_t = aw.T
            self._bw = bw
            self._heave = np.linalg.pinv(corner_matrix(self.params))[0]  # z'' from corner acc.

    def gains(self) -> dict[str, Any]:
        return {"comfort_gain": self.comfort_gain, "control_weight": self.control_weight}

    # --- the filter -------------------------------------------------------------------
    def measured_force(self, read: np.ndarray) -> np.ndarray:
        """The damper force on the body F = -c v_r (n, 4) [N] from the damping and rate channels."""
        c = action_to_damping(read[:, self._damp], self.c_min, self.c_max)
        return -c * read[:, self._rate]

    def new_state(self, batch: int) -> FilterState:
        """The memory of ``batch`` envs at the start of their episodes."""
        return FilterState(
            np.zeros((batch, self._n)),
            np.zeros((batch, 4)),
            np.zeros(batch, dtype=np.int64),
            np.zeros((batch, self._aw_t.shape[0] if self.tracks_comfort_filter else 0)),
        )

    def comfort_filter_step(
        self, read: np.ndarray, state: FilterState, start: np.ndarray
    ) -> np.ndarray:
        """The Wk filter's state after this sample (n, 2 sections), ``state.w`` updated:
        driven by the heave acceleration of the measured corner accelerations, at zero
        where an episode starts (the env's filter has had no sample yet)."""
        acc = read[:, self._acc] @ self._heave
        w = state.w @ self._aw_t + acc[:, None] * self._bw[None, :]
        w[start] = 0.0
        state.w = w
        return w

    def filter_step(
        self, read: np.ndarray, state: FilterState, start: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The updated estimates (n, design states) and the measured force; ``state`` updated.

        Where ``start`` is True the prior is the static equilibrium at rest (X = 0);
        elsewhere the model's prediction from the last estimate and the two forces.
        """
        force = self.measured_force(read)
        prior = state.x @ self._prior + state.force @ self._g0 + force @ self._g1
        prior[start] = 0.0
        state.step[start] = 0
        y = read[:, self._meas] @ self._meas_t
        innovation = y - prior @ self._ct - force @ self._dt
        x = prior + innovation @ self._lt
        early = state.step < len(self._l_start)
        for k in np.unique(state.step[early]):  # an episode's first steps: their own gains
            rows = state.step == k
            x[rows] = prior[rows] + innovation[rows] @ self._l_start[k].T
        state.x = x
        state.force = force
        state.step += 1
        return x, force

    def filter_state(
        self, state: Any, batch: int, episode_start: Any
    ) -> tuple[FilterState, np.ndarray]:
        """``state`` checked (or a new one) and the boolean restart mask."""
        if state is None:
            return self.new_state(batch), np.ones(batch, dtype=bool)
        if not isinstance(state, FilterState) or state.x.shape[0] != batch:
            raise ValueError(
                f"{self.name}: state must be the FilterState this law returned for a batch of "
                f"{batch} (or None at the first step), got {type(state).__name__}"
            )
        return state, restart_flags(self.name, episode_start, batch)

    def damping_from_estimate(
        self, x: np.ndarray, read: np.ndarray, state: FilterState, start: np.ndarray
    ) -> np.ndarray:
        """Damper coefficients (n, 4) from the filter's estimate (subclasses)."""
        raise NotImplementedError

    def damping(self, read: np.ndarray) -> np.ndarray:
        raise TypeError(
            f"{self.name} has memory (a Kalman filter): call predict(observation, state, "
            "episode_start), which carries it"
        )

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3-style prediction with memory: actions (4,) or (n, 4) and the filter's state.

        ``state`` is None at the first call (every env starts an episode) or the
        :class:`FilterState` the previous call returned; ``episode_start`` (n,) marks the
        envs whose observation is the first of an episode (SB3's convention), whose
        filter restarts.
        """
        from roadenv.vehicle.damper import damping_to_action

        batch, single = self.check_observation(observation)
        read = batch[:, self._columns]
        st, start = self.filter_state(state, read.shape[0], episode_start)
        x, _ = self.filter_step(read, st, start)
        c = self.damping_from_estimate(x, read, st, start)
        a = damping_to_action(c, self.c_min, self.c_max).astype(np.float32)
        return (a[0] if single else a), st


class LQRKF(KalmanLaw):
    """``lqr`` fed by the Kalman filter: ``F* = -K [xi^, q'^]``, clipped at the measured v_r.

    The gain is :class:`agents.lqr.ClippedLQR`'s (continuous design, same gains); the
    filter estimates the car's state relative to the road under the wheels, which
    ``lqr`` reads from the ``full`` observation.
    """

    name = "lqr_kf"

    def __init__(
        self, env: LayoutSource, comfort_gain: float = 1.0, control_weight: float = 0.01
    ) -> None:
        super().__init__(env, comfort_gain, control_weight)
        cfg = self.design_config
        # The continuous design of lqr, on the bound env's car and reward.
        self.lqr = ClippedLQR(
            RideConfig(
                vehicle=cfg.vehicle,
                reward=cfg.reward,
                travel_limit=cfg.travel_limit,
                obs_mode="full",
            ),
            comfort_gain=comfort_gain,
            control_weight=control_weight,
        )
        self._k = self.lqr.design.K.T

    def damping_from_estimate(
        self, x: np.ndarray, read: np.ndarray, state: FilterState, start: np.ndarray
    ) -> np.ndarray:
        force = -x[:, :14] @ self._k
        return clipped_optimal(force, read[:, self._rate], self.c_min, self.c_max)


class PreviewLQRKF(KalmanLaw):
    """``preview_lqr`` (reward cost) fed by the Kalman filter, on the ``sensors`` observation.

    The design is :func:`agents.preview.design_preview_lqr` on the filter's model with
    the Wk filter added (the reward's terms, absolute): the filter estimates the car,
    the register (preview and the road already passed, down to the rear wheels) and the
    road model's states ``d0`` and ``y``; the Wk filter's states follow the heave
    acceleration at the centre of gravity, which the four corner accelerations give
    exactly (``T^+ a``). Without preview channels it is the reward-cost ``lqr`` with a
    filter (the rear wheels still see the front wheels' past).
    """

    name = "preview_lqr_kf"
    tracks_comfort_filter = True
    default_env_options: dict[str, Any] = {
        "obs_mode": "sensors",
        "preview_points": 10,
        "preview_distance": 3.0,
        "preview_rear": True,
    }

    def __init__(
        self, env: LayoutSource, comfort_gain: float = 1.0, control_weight: float = 0.01
    ) -> None:
        super().__init__(env, comfort_gain, control_weight)
        cfg = self.design_config
        kf = self.kalman.model
        model = build_model(self.params, cfg.dt, kf.register, kf.road, wk=True)
        self.design = design_preview_lqr(
            model, cfg.reward, cfg.travel_limit, comfort_gain, control_weight, absolute=True
        )
        k = self.design.K
        idx = model.index
        keep = np.r_[
            np.arange(14),
            np.arange(model.n)[idx["delta_L"]],
            np.arange(model.n)[idx["delta_R"]],
            np.arange(model.n)[idx["d0"]],
            np.arange(model.n)[idx["y"]],
        ]
        self._kx = k[:, keep].T  # on the filter's state (same order without w)
        self._kw = k[:, idx["w"]].T

    def damping_from_estimate(
        self, x: np.ndarray, read: np.ndarray, state: FilterState, start: np.ndarray
    ) -> np.ndarray:
        w = self.comfort_filter_step(read, state, start)
        force = -x @ self._kx - w @ self._kw
        return clipped_optimal(force, read[:, self._rate], self.c_min, self.c_max)

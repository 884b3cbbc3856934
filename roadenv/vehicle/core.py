"""The batched 7-DOF integration core: B cars at once, compiled with numba.

This module holds the only implementation of the equations of motion (seed paper
eqs. 21-23). The linear state-space matrices of :mod:`roadenv.vehicle.model`, the
simulator, the environment and the CLI all use what is here or are tested equal to it.

State of one car, 14 entries (``STATE_*`` indices)::

    q  = [z, alpha, beta, z_u FL, z_u FR, z_u RL, z_u RR]      (m, rad, rad, m...)
    x  = [q, dq/dt]

measured from static equilibrium (gravity appears only through the static tyre
loads, which bound the unilateral tyre). Sign conventions are the paper's eq. (21):
the body corner height is ``z + x_i alpha + y_i beta`` with ``x_i = -l_f`` front,
``+l_r`` rear and ``y_i = +w/2`` left, ``-w/2`` right; the suspension deflection
``d_i = z_corner - z_u`` is positive in extension (rebound); the suspension force
on the body is ``-(k_s d + c d' + F_bump)``; the dynamic tyre force on the wheel is
``k_t (z_road - z_u)`` (positive pushing the wheel up, eq. 22).

Integration: classical fourth-order Runge-Kutta with a fixed step ``h``. Road heights
are supplied at the RK4 stage times (start, middle and end of every sub-step), so
the caller decides how the road is sampled (exact sinusoids in tests, linear
interpolation of a road file or of the environment's road buffer). The damper
coefficient follows its command through a first-order lag of time constant tau,
solved exactly at each stage time (``c(t) = c_cmd + (c0 - c_cmd) exp(-t / tau)``);
with tau = 0 it equals the command. The energy dissipated in the dampers is
integrated with the same RK4 weights.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba as nb
import numpy as np

from roadenv.vehicle.params import ModelOptions, VehicleParams

N_STATE = 14
STATE_HEAVE, STATE_PITCH, STATE_ROLL = 0, 1, 2
STATE_WHEEL = 3  # 3..6
STATE_HEAVE_RATE, STATE_PITCH_RATE, STATE_ROLL_RATE = 7, 8, 9
STATE_WHEEL_RATE = 10  # 10..13

# --- per-car parameter vector --------------------------------------------------------
P_MASS, P_PITCH_INERTIA, P_ROLL_INERTIA = 0, 1, 2
P_UNSPRUNG = 3  # 3..6
P_SPRING = 7  # 7..10
P_TYRE = 11  # 11..14
P_CORNER_X = 15  # 15..18
P_CORNER_Y = 19  # 19..22
P_STATIC_LOAD = 23  # 23..26
# Reciprocals, so that the inner loop multiplies instead of dividing.
P_INV_MASS, P_INV_PITCH_INERTIA, P_INV_ROLL_INERTIA = 27, 28, 29
P_INV_UNSPRUNG = 30  # 30..33
N_PARAM = 34

# --- options vector (shared by the batch) --------------------------------------------
O_UNILATERAL, O_BUMP, O_LIMIT, O_BUMP_K, O_LAG = 0, 1, 2, 3, 4
N_OPTION = 5

# --- outputs of one advance (one row per car) ----------------------------------------
OUT_HEAVE_ACC = 0  # body heave acceleration at the centre of gravity [m/s^2]
OUT_PITCH_ACC = 1  # [rad/s^2]
OUT_ROLL_ACC = 2  # [rad/s^2]
OUT_TYRE_FORCE = 3  # 3..6 dynamic tyre force k_t (z_road - z_u), after lift-off clipping [N]
OUT_DEFLECTION = 7  # 7..10 suspension deflection d, + in extension [m]
OUT_DEFLECTION_RATE = 11  # 11..14 [m/s]
OUT_DAMPER_FORCE = 15  # 15..18 c d' [N]
OUT_CORNER_ACC = 19  # 19..22 body vertical acceleration above each wheel [m/s^2]
OUT_CORNER_VEL = 23  # 23..26 body vertical velocity above each wheel [m/s]
OUT_BUMP_FORCE = 27  # 27..30 bump-stop force (0 when clear) [N]
OUT_WHEEL_ACC = 31  # 31..34 [m/s^2]
OUT_ROAD = 35  # 35..38 road height under each wheel [m]
OUT_DAMPER_ENERGY = 39  # energy dissipated by the four dampers over the advance [J]
N_OUT = 40


def pack_params(params: VehicleParams | Sequence[VehicleParams], batch_size: int) -> np.ndarray:
    """Parameter rows (batch_size, N_PARAM) for one car or one car per row."""
    rows = [params] * batch_size if isinstance(params, VehicleParams) else list(params)
    if len(rows) != batch_size:
        raise ValueError(f"params must hold batch_size={batch_size} cars, got {len(rows)}")
    out = np.empty((batch_size, N_PARAM))
    for b, p in enumerate(rows):
        out[b, :] = param_row(p)
    return out


def param_row(p: VehicleParams) -> np.ndarray:
    """The parameter vector of one car."""
    row = np.empty(N_PARAM)
    row[P_MASS] = p.sprung_mass
    row[P_PITCH_INERTIA] = p.pitch_inertia
    row[P_ROLL_INERTIA] = p.roll_inertia
    row[P_UNSPRUNG : P_UNSPRUNG + 4] = p.unsprung_mass
    row[P_SPRING : P_SPRING + 4] = p.spring_stiffness
    row[P_TYRE : P_TYRE + 4] = p.tyre_stiffness
    row[P_CORNER_X : P_CORNER_X + 4] = p.corner_x
    row[P_CORNER_Y : P_CORNER_Y + 4] = p.corner_y
    row[P_STATIC_LOAD : P_STATIC_LOAD + 4] = p.static_tyre_load
    row[P_INV_MASS] = 1.0 / p.sprung_mass
    row[P_INV_PITCH_INERTIA] = 1.0 / p.pitch_inertia
    row[P_INV_ROLL_INERTIA] = 1.0 / p.roll_inertia
    row[P_INV_UNSPRUNG : P_INV_UNSPRUNG + 4] = 1.0 / p.unsprung_mass
    return row


def pack_options(options: ModelOptions) -> np.ndarray:
    """The options vector shared by a batch."""
    o = np.zeros(N_OPTION)
    o[O_UNILATERAL] = 1.0 if options.tyre == "unilateral" else 0.0
    o[O_BUMP] = 1.0 if options.bump_stops else 0.0
    o[O_LIMIT] = options.travel_limit
    o[O_BUMP_K] = options.bump_stiffness
    o[O_LAG] = options.damper_lag
    return o


# ======================================================================================
# Equations of motion
# ======================================================================================
@nb.njit(cache=True, inline="always")
def _suspension_forces(x, p, c, zr, o, i):  # type: ignore[no-untyped-def]
    """Deflection, its rate, damper force, bump force and tyre force at corner i."""
    xi = p[P_CORNER_X + i]
    yi = p[P_CORNER_Y + i]
    d = x[0] + xi * x[1] + yi * x[2] - x[STATE_WHEEL + i]  # eq. (21)
    dd = x[7] + xi * x[8] + yi * x[9] - x[STATE_WHEEL_RATE + i]  # eq. (21)
    fd = c[i] * dd  # eq. (23), damper
    fb = 0.0
    if o[O_BUMP] != 0.0:
        lim = o[O_LIMIT]
        if d > lim:
            fb = o[O_BUMP_K] * (d - lim)
        elif d < -lim:
            fb = o[O_BUMP_K] * (d + lim)
    ft = p[P_TYRE + i] * (zr[i] - x[STATE_WHEEL + i])  # dynamic tyre force
    if o[O_UNILATERAL] != 0.0:
        f0 = p[P_STATIC_LOAD + i]
        if ft < -f0:  # the tyre cannot pull: the wheel is in the air
            ft = -f0
    return d, dd, fd, fb, ft


@nb.njit(cache=True, inline="always")
def _equations(x, p, c, zr, o, dx, out, fill):  # type: ignore[no-untyped-def]
    """dx/dt of one car (eqs. 21-23); with ``fill`` also the outputs row ``out``.

    Returns the power dissipated by the dampers [W].
    """
    fz = 0.0
    m_pitch = 0.0
    m_roll = 0.0
    power = 0.0
    for i in range(4):
        d, dd, fd, fb, ft = _suspension_forces(x, p, c, zr, o, i)
        f = p[P_SPRING + i] * d + fd + fb  # eq. (23): force of the strut, + pulls body down
        fz -= f
        m_pitch -= p[P_CORNER_X + i] * f
        m_roll -= p[P_CORNER_Y + i] * f
        power += fd * dd
        dx[STATE_WHEEL + i] = x[STATE_WHEEL_RATE + i]
        dx[STATE_WHEEL_RATE + i] = (f + ft) * p[P_INV_UNSPRUNG + i]  # eq. (22), wheels
        if fill:
            out[OUT_TYRE_FORCE + i] = ft
            out[OUT_DEFLECTION + i] = d
            out[OUT_DEFLECTION_RATE + i] = dd
            out[OUT_DAMPER_FORCE + i] = fd
            out[OUT_BUMP_FORCE + i] = fb
            out[OUT_ROAD + i] = zr[i]
    dx[0] = x[7]
    dx[1] = x[8]
    dx[2] = x[9]
    dx[7] = fz * p[P_INV_MASS]  # eq. (22), heave
    dx[8] = m_pitch * p[P_INV_PITCH_INERTIA]  # eq. (22), pitch
    dx[9] = m_roll * p[P_INV_ROLL_INERTIA]  # eq. (22), roll
    return power


@nb.njit(cache=True)
def derivative(x, p, c, zr, o, dx):  # type: ignore[no-untyped-def]
    """dx/dt of one car (eqs. 21-23). Returns the power dissipated by the dampers [W].

    x: state (14,); p: parameters (N_PARAM,); c: damper coefficients (4,) [N s/m];
    zr: road heights under the wheels (4,) [m]; o: options (N_OPTION,); dx: out (14,).
    """
    return _equations(x, p, c, zr, o, dx, dx, False)


@nb.njit(cache=True, inline="always")
def _lagged(c0, c_cmd, decay, out):  # type: ignore[no-untyped-def]
    for i in range(4):
        out[i] = c_cmd[i] + (c0[i] - c_cmd[i]) * decay


@nb.njit(cache=True)
def advance_one(x, c_act, p, o, c_cmd, road, h, n_sub, scratch, out):  # type: ignore[no-untyped-def]
    """Advance one car by ``n_sub`` RK4 sub-steps of ``h`` seconds, in place.

    x (14,) state, updated; c_act (4,) actual damper coefficients, updated through the
    lag; c_cmd (4,) commanded coefficients, held over the advance; road (2 n_sub + 1, 4)
    road heights at t0, t0 + h/2, t0 + h, ..., t0 + n_sub h; scratch (7, 14) work space;
    out (N_OUT,) outputs at the end of the advance.
    """
    k1 = scratch[0]
    k2 = scratch[1]
    k3 = scratch[2]
    k4 = scratch[3]
    xs = scratch[4]
    c_mid = scratch[5, 0:4]
    c_end = scratch[5, 4:8]
    c0 = scratch[5, 8:12]
    tau = o[O_LAG]
    if tau > 0.0:
        dec_half = math.exp(-0.5 * h / tau)
    else:
        dec_half = 0.0
    dec_full = dec_half * dec_half
    energy = 0.0
    for s in range(n_sub):
        z0 = road[2 * s]
        zm = road[2 * s + 1]
        z1 = road[2 * s + 2]
        for i in range(4):
            # With a lag the coefficient is continuous; without one it jumps to the command.
            c0[i] = c_act[i] if tau > 0.0 else c_cmd[i]
        _lagged(c0, c_cmd, dec_half, c_mid)
        _lagged(c0, c_cmd, dec_full, c_end)
        p1 = _equations(x, p, c0, z0, o, k1, k1, False)
        for j in range(N_STATE):
            xs[j] = x[j] + 0.5 * h * k1[j]
        p2 = _equations(xs, p, c_mid, zm, o, k2, k2, False)
        for j in range(N_STATE):
            xs[j] = x[j] + 0.5 * h * k2[j]
        p3 = _equations(xs, p, c_mid, zm, o, k3, k3, False)
        for j in range(N_STATE):
            xs[j] = x[j] + h * k3[j]
        p4 = _equations(xs, p, c_end, z1, o, k4, k4, False)
        for j in range(N_STATE):
            x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        energy += h / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
        for i in range(4):
            c_act[i] = c_end[i]
    outputs(x, c_act, p, o, road[2 * n_sub], k1, out)
    out[OUT_DAMPER_ENERGY] = energy


@nb.njit(cache=True)
def outputs(x, c, p, o, zr, dx, out):  # type: ignore[no-untyped-def]
    """Fill ``out`` (N_OUT,) from state x, coefficients c and road zr; dx is work space."""
    _equations(x, p, c, zr, o, dx, out, True)
    out[OUT_HEAVE_ACC] = dx[7]
    out[OUT_PITCH_ACC] = dx[8]
    out[OUT_ROLL_ACC] = dx[9]
    for i in range(4):
        xi = p[P_CORNER_X + i]
        yi = p[P_CORNER_Y + i]
        out[OUT_CORNER_ACC + i] = dx[7] + xi * dx[8] + yi * dx[9]
        out[OUT_CORNER_VEL + i] = x[7] + xi * x[8] + yi * x[9]
        out[OUT_WHEEL_ACC + i] = dx[STATE_WHEEL_RATE + i]
    out[OUT_DAMPER_ENERGY] = 0.0


# ======================================================================================
# Batched entry points
# ======================================================================================
@nb.njit(cache=True)
def _advance_serial(state, c_act, params, o, c_cmd, road, h, n_sub, scratch, out):  # type: ignore[no-untyped-def]
    for b in range(state.shape[0]):
        advance_one(
            state[b], c_act[b], params[b], o, c_cmd[b], road[b], h, n_sub, scratch[b], out[b]
        )


@nb.njit(cache=True, parallel=True)
def _advance_parallel(state, c_act, params, o, c_cmd, road, h, n_sub, scratch, out):  # type: ignore[no-untyped-def]
    for b in nb.prange(state.shape[0]):
        advance_one(
            state[b], c_act[b], params[b], o, c_cmd[b], road[b], h, n_sub, scratch[b], out[b]
        )


#: Batches at least this large are spread over threads.
PARALLEL_MIN_BATCH = 64


def advance(
    state: np.ndarray,
    c_act: np.ndarray,
    params: np.ndarray,
    options: np.ndarray,
    c_cmd: np.ndarray,
    road: np.ndarray,
    h: float,
    n_sub: int,
    scratch: np.ndarray,
    out: np.ndarray,
) -> None:
    """Advance B cars in place; see :func:`advance_one` for the arrays (with a batch axis)."""
    fn = _advance_parallel if state.shape[0] >= PARALLEL_MIN_BATCH else _advance_serial
    fn(state, c_act, params, options, c_cmd, road, h, n_sub, scratch, out)


def new_scratch(batch_size: int) -> np.ndarray:
    """Work space for :func:`advance`."""
    return np.zeros((batch_size, 7, N_STATE))


@nb.njit(cache=True)
def simulate_series(x, c_act, p, o, c_cmd, road, t, scratch, out):  # type: ignore[no-untyped-def]
    """Drive one car along a sampled road with one RK4 step per sample interval.

    road (N, 4) heights at the sample times t (N,); c_cmd (N, 4) damper commands held
    over each interval; the road at the middle of an interval is the mean of its ends
    (linear interpolation). out (N, N_OUT) receives the outputs at every sample; row 0
    is the initial condition.
    """
    n = t.shape[0]
    stages = np.empty((3, 4))
    outputs(x, c_act, p, o, road[0], scratch[0], out[0])
    for k in range(n - 1):
        for i in range(4):
            stages[0, i] = road[k, i]
            stages[1, i] = 0.5 * (road[k, i] + road[k + 1, i])
            stages[2, i] = road[k + 1, i]
        advance_one(x, c_act, p, o, c_cmd[k], stages, t[k + 1] - t[k], 1, scratch, out[k + 1])

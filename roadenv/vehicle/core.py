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

Integration: classical fourth-order Runge-Kutta with a fixed step ``h``. Cars are
processed in blocks of :data:`BLOCK`, each quantity a row over the block's cars, so
that the compiler vectorises every equation across cars (SIMD); a single car is a
block of one. Road heights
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

from roadenv._numba import serial_and_parallel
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
#: Cars per SIMD block: the kernels hold a block's states as (quantity, car) arrays so
#: that every equation runs as a vectorised loop over the cars of the block.
BLOCK = 32

# Rows of a block's work array.
_W_K1, _W_K2, _W_K3, _W_K4, _W_XS = 0, 14, 28, 42, 56
_W_C0, _W_CM, _W_CE = 70, 74, 78
_W_P1, _W_P2, _W_P3, _W_P4, _W_ENERGY = 82, 83, 84, 85, 86
N_WORK = 87


@nb.njit(cache=True, inline="always")
def _equations(x, p, c, zr, o, dx, power, out, fill, n):  # type: ignore[no-untyped-def]
    """dx/dt of a block of n cars (eqs. 21-23), one column per car.

    x (14, n) state; p (N_PARAM, n) parameters; c (4, n) damper coefficients [N s/m];
    zr (4, n) road heights under the wheels [m]; o (N_OPTION,) options. Writes dx
    (14, n) and the damper power power (n,) [W]; with ``fill`` also the corner outputs
    of ``out`` (N_OUT, n). The only implementation of the equations of motion.
    """
    bump = o[O_BUMP] != 0.0
    unilateral = o[O_UNILATERAL] != 0.0
    lim = o[O_LIMIT]
    k_bump = o[O_BUMP_K]
    for j in range(n):
        dx[0, j] = x[7, j]
        dx[1, j] = x[8, j]
        dx[2, j] = x[9, j]
        dx[7, j] = 0.0
        dx[8, j] = 0.0
        dx[9, j] = 0.0
        power[j] = 0.0
    for i in range(4):
        for j in range(n):
            xi = p[P_CORNER_X + i, j]
            yi = p[P_CORNER_Y + i, j]
            d = x[0, j] + xi * x[1, j] + yi * x[2, j] - x[STATE_WHEEL + i, j]  # eq. (21)
            dd = x[7, j] + xi * x[8, j] + yi * x[9, j] - x[STATE_WHEEL_RATE + i, j]  # eq. (21)
            fd = c[i, j] * dd  # eq. (23), damper
            fb = 0.0
            if bump:  # stiff spring beyond +-lim
                fb = k_bump * (max(d - lim, 0.0) + min(d + lim, 0.0))
            ft = p[P_TYRE + i, j] * (zr[i, j] - x[STATE_WHEEL + i, j])  # dynamic tyre force
            if unilateral:  # the tyre cannot pull: the wheel leaves the ground
                ft = max(ft, -p[P_STATIC_LOAD + i, j])
            f = p[P_SPRING + i, j] * d + fd + fb  # eq. (23): strut force, + pulls the body down
            dx[7, j] -= f
            dx[8, j] -= xi * f
            dx[9, j] -= yi * f
            power[j] += fd * dd
            dx[STATE_WHEEL + i, j] = x[STATE_WHEEL_RATE + i, j]
            dx[STATE_WHEEL_RATE + i, j] = (f + ft) * p[P_INV_UNSPRUNG + i, j]  # eq. (22), wheels
            if fill:
                out[OUT_TYRE_FORCE + i, j] = ft
                out[OUT_DEFLECTION + i, j] = d
                out[OUT_DEFLECTION_RATE + i, j] = dd
                out[OUT_DAMPER_FORCE + i, j] = fd
                out[OUT_BUMP_FORCE + i, j] = fb
                out[OUT_ROAD + i, j] = zr[i, j]
    for j in range(n):
        dx[7, j] *= p[P_INV_MASS, j]  # eq. (22), heave
        dx[8, j] *= p[P_INV_PITCH_INERTIA, j]  # eq. (22), pitch
        dx[9, j] *= p[P_INV_ROLL_INERTIA, j]  # eq. (22), roll


@nb.njit(cache=True, inline="always")
def _outputs_block(x, c, p, o, zr, w, out, n):  # type: ignore[no-untyped-def]
    """Outputs (N_OUT, n) of a block from its state, coefficients and road."""
    dx = w[_W_K1 : _W_K1 + 14]
    _equations(x, p, c, zr, o, dx, w[_W_P1], out, True, n)
    for j in range(n):
        out[OUT_HEAVE_ACC, j] = dx[7, j]
        out[OUT_PITCH_ACC, j] = dx[8, j]
        out[OUT_ROLL_ACC, j] = dx[9, j]
        out[OUT_DAMPER_ENERGY, j] = 0.0
    for i in range(4):
        for j in range(n):
            xi = p[P_CORNER_X + i, j]
            yi = p[P_CORNER_Y + i, j]
            out[OUT_CORNER_ACC + i, j] = dx[7, j] + xi * dx[8, j] + yi * dx[9, j]
            out[OUT_CORNER_VEL + i, j] = x[7, j] + xi * x[8, j] + yi * x[9, j]
            out[OUT_WHEEL_ACC + i, j] = dx[STATE_WHEEL_RATE + i, j]


@nb.njit(cache=True, inline="always")
def advance_block(x, c_act, p, o, c_cmd, road, h, n_sub, w, out, n):  # type: ignore[no-untyped-def]
    """Advance a block of n cars by n_sub RK4 steps of h seconds, in place.

    x (14, n), c_act (4, n) actual coefficients (through the lag), p (N_PARAM, n),
    c_cmd (4, n) commands held over the advance, road (2 n_sub + 1, 4, n) heights at
    t0, t0 + h/2, t0 + h, ..., w (N_WORK, n) work space, out (N_OUT, n) outputs at
    the end (with the energy dissipated by the dampers over the advance).
    """
    k1 = w[_W_K1 : _W_K1 + 14]
    k2 = w[_W_K2 : _W_K2 + 14]
    k3 = w[_W_K3 : _W_K3 + 14]
    k4 = w[_W_K4 : _W_K4 + 14]
    xs = w[_W_XS : _W_XS + 14]
    c0 = w[_W_C0 : _W_C0 + 4]
    cm = w[_W_CM : _W_CM + 4]
    ce = w[_W_CE : _W_CE + 4]
    p1 = w[_W_P1]
    p2 = w[_W_P2]
    p3 = w[_W_P3]
    p4 = w[_W_P4]
    energy = w[_W_ENERGY]
    tau = o[O_LAG]
    dec_half = math.exp(-0.5 * h / tau) if tau > 0.0 else 0.0
    dec_full = dec_half * dec_half
    for j in range(n):
        energy[j] = 0.0
    for s in range(n_sub):
        # Damper coefficient at the stage times: exact first-order lag (continuous), or a
        # jump to the command at t0 without a lag.
        for i in range(4):
            for j in range(n):
                start = c_act[i, j] if tau > 0.0 else c_cmd[i, j]
                c0[i, j] = start
                cm[i, j] = c_cmd[i, j] + (start - c_cmd[i, j]) * dec_half
                ce[i, j] = c_cmd[i, j] + (start - c_cmd[i, j]) * dec_full
        _equations(x, p, c0, road[2 * s], o, k1, p1, out, False, n)
        for m in range(N_STATE):
            for j in range(n):
                xs[m, j] = x[m, j] + 0.5 * h * k1[m, j]
        _equations(xs, p, cm, road[2 * s + 1], o, k2, p2, out, False, n)
        for m in range(N_STATE):
            for j in range(n):
                xs[m, j] = x[m, j] + 0.5 * h * k2[m, j]
        _equations(xs, p, cm, road[2 * s + 1], o, k3, p3, out, False, n)
        for m in range(N_STATE):
            for j in range(n):
                xs[m, j] = x[m, j] + h * k3[m, j]
        _equations(xs, p, ce, road[2 * s + 2], o, k4, p4, out, False, n)
        for m in range(N_STATE):
            for j in range(n):
                x[m, j] += h / 6.0 * (k1[m, j] + 2.0 * k2[m, j] + 2.0 * k3[m, j] + k4[m, j])
        for j in range(n):
            energy[j] += h / 6.0 * (p1[j] + 2.0 * p2[j] + 2.0 * p3[j] + p4[j])
        for i in range(4):
            for j in range(n):
                c_act[i, j] = ce[i, j]
    _outputs_block(x, c_act, p, o, road[2 * n_sub], w, out, n)
    for j in range(n):
        out[OUT_DAMPER_ENERGY, j] = energy[j]


@nb.njit(cache=True, inline="always")
def load_block(state, c_act, params, b0, n, xb, cb, pb):  # type: ignore[no-untyped-def]
    """Copy cars b0 .. b0+n-1 of row-per-car arrays into column-per-car block arrays."""
    for j in range(n):
        b = b0 + j
        for m in range(N_STATE):
            xb[m, j] = state[b, m]
        for i in range(4):
            cb[i, j] = c_act[b, i]
        for m in range(N_PARAM):
            pb[m, j] = params[b, m]


@nb.njit(cache=True, inline="always")
def store_block(state, c_act, out, b0, n, xb, cb, ob):  # type: ignore[no-untyped-def]
    """Copy a block's state, coefficients and outputs back to row-per-car arrays."""
    for j in range(n):
        b = b0 + j
        for m in range(N_STATE):
            state[b, m] = xb[m, j]
        for i in range(4):
            c_act[b, i] = cb[i, j]
        for m in range(N_OUT):
            out[b, m] = ob[m, j]


@nb.njit(cache=True, inline="always")
def new_block(n_stages):  # type: ignore[no-untyped-def]
    """Work arrays of one block: state, coefficients, params, command, road, outputs, work."""
    return (
        np.empty((N_STATE, BLOCK)),
        np.empty((4, BLOCK)),
        np.empty((N_PARAM, BLOCK)),
        np.empty((4, BLOCK)),
        np.empty((n_stages, 4, BLOCK)),
        np.empty((N_OUT, BLOCK)),
        np.empty((N_WORK, BLOCK)),
    )


@nb.njit(cache=True, inline="always")
def _advance_range(state, c_act, params, o, c_cmd, road, h, n_sub, out, blk):  # type: ignore[no-untyped-def]
    b0 = blk * BLOCK
    n = min(BLOCK, state.shape[0] - b0)
    xb, cb, pb, ccb, rb, ob, w = new_block(2 * n_sub + 1)
    load_block(state, c_act, params, b0, n, xb, cb, pb)
    for j in range(n):
        for i in range(4):
            ccb[i, j] = c_cmd[b0 + j, i]
            for s in range(2 * n_sub + 1):
                rb[s, i, j] = road[b0 + j, s, i]
    advance_block(xb, cb, pb, o, ccb, rb, h, n_sub, w, ob, n)
    store_block(state, c_act, out, b0, n, xb, cb, ob)


def _advance_blocks(state, c_act, params, o, c_cmd, road, h, n_sub, out):  # type: ignore[no-untyped-def]
    """Every block of the batch; compiled serially and threaded by ``serial_and_parallel``."""
    for blk in nb.prange((state.shape[0] + BLOCK - 1) // BLOCK):
        _advance_range(state, c_act, params, o, c_cmd, road, h, n_sub, out, blk)


_advance_serial, _advance_parallel = serial_and_parallel(_advance_blocks)


#: Batches at least this large are spread over threads.
PARALLEL_MIN_BATCH = 4 * BLOCK


def advance(
    state: np.ndarray,
    c_act: np.ndarray,
    params: np.ndarray,
    options: np.ndarray,
    c_cmd: np.ndarray,
    road: np.ndarray,
    h: float,
    n_sub: int,
    out: np.ndarray,
) -> None:
    """Advance B cars by ``n_sub`` RK4 steps of ``h`` seconds, in place.

    state (B, 14), c_act (B, 4) actual damper coefficients (updated through the lag),
    params (B, N_PARAM) rows of :func:`param_row`, options of :func:`pack_options`,
    c_cmd (B, 4) commands held over the advance, road (B, 2 n_sub + 1, 4) heights at
    the stage times t0, t0 + h/2, t0 + h, ..., t0 + n_sub h; out (B, N_OUT) outputs
    at the end. All float64, C-contiguous.
    """
    fn = _advance_parallel if state.shape[0] >= PARALLEL_MIN_BATCH else _advance_serial
    fn(state, c_act, params, options, c_cmd, road, h, n_sub, out)


@nb.njit(cache=True)
def advance_one(x, c_act, p, o, c_cmd, road, h, n_sub, out):  # type: ignore[no-untyped-def]
    """:func:`advance` for one car: x (14,), c_act (4,), p (N_PARAM,), c_cmd (4,),
    road (2 n_sub + 1, 4), out (N_OUT,), all C-contiguous."""
    _advance_serial(
        x.reshape((1, N_STATE)),
        c_act.reshape((1, 4)),
        p.reshape((1, N_PARAM)),
        o,
        c_cmd.reshape((1, 4)),
        road.reshape((1, road.shape[0], 4)),
        h,
        n_sub,
        out.reshape((1, N_OUT)),
    )


@nb.njit(cache=True)
def derivative(x, p, c, zr, o, dx):  # type: ignore[no-untyped-def]
    """dx/dt (14,) of one car into ``dx``; returns the power dissipated by the dampers [W].

    x (14,) state, p (N_PARAM,) parameters, c (4,) coefficients [N s/m], zr (4,) road
    heights [m], o options. (The block kernel with a block of one car.)
    """
    power = np.empty(1)
    out = np.empty((N_OUT, 1))
    _equations(
        np.ascontiguousarray(x).reshape((N_STATE, 1)),
        np.ascontiguousarray(p).reshape((N_PARAM, 1)),
        np.ascontiguousarray(c).reshape((4, 1)),
        np.ascontiguousarray(zr).reshape((4, 1)),
        o,
        dx.reshape((N_STATE, 1)),
        power,
        out,
        False,
        1,
    )
    return power[0]


@nb.njit(cache=True)
def outputs(x, c, p, o, zr, out):  # type: ignore[no-untyped-def]
    """Outputs (N_OUT,) of one car from state x (14,), coefficients c (4,), road zr (4,)."""
    w = np.empty((N_WORK, 1))
    _outputs_block(
        np.ascontiguousarray(x).reshape((N_STATE, 1)),
        np.ascontiguousarray(c).reshape((4, 1)),
        np.ascontiguousarray(p).reshape((N_PARAM, 1)),
        o,
        np.ascontiguousarray(zr).reshape((4, 1)),
        w,
        out.reshape((N_OUT, 1)),
        1,
    )


@nb.njit(cache=True)
def simulate_series(x, c_act, p, o, c_cmd, road, t, out, states):  # type: ignore[no-untyped-def]
    """Drive one car along a sampled road with one RK4 step per sample interval.

    road (N, 4) heights at the sample times t (N,); c_cmd (N, 4) damper commands held
    over each interval; the road at the middle of an interval is the mean of its ends
    (linear interpolation). out (N, N_OUT) receives the outputs and states (N, 14) the
    state at every sample; row 0 is the initial condition. x and c_act are updated.
    """
    n = t.shape[0]
    stages = np.empty((3, 4))
    outputs(x, c_act, p, o, road[0], out[0])
    states[0] = x
    for k in range(n - 1):
        for i in range(4):
            stages[0, i] = road[k, i]
            stages[1, i] = 0.5 * (road[k, i] + road[k + 1, i])
            stages[2, i] = road[k + 1, i]
        advance_one(x, c_act, p, o, c_cmd[k], stages, t[k + 1] - t[k], 1, out[k + 1])
        states[k + 1] = x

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


# Not inlined into the loops below (as ``roadenv.envs.core._step_block``): one compiled
# block for the serial and the threaded loop.
@nb.njit(cache=True)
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
        # prange's index is unsigned in the threaded loop: cast, for one block signature.
        _advance_range(state, c_act, params, o, c_cmd, road, h, n_sub, out, np.int64(blk))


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


# ======================================================================================
# Derivatives (the adjoint of an episode: roadenv.envs.adjoint)
# ======================================================================================
@nb.njit(cache=True)
def derivative_jacobian(x, p, c, zr, o, jx, jc, jt, jd):  # type: ignore[no-untyped-def]
    """Jacobians of :func:`derivative` (eqs. 21-23) and of the corner outputs, one car.

    Writes jx (14, 14) = d(dx/dt)/dx, jc (14, 4) = d(dx/dt)/dc, jt (4, 14) = dF_t/dx
    (the dynamic tyre force after the lift-off clip, OUT_TYRE_FORCE) and jd (4, 14) =
    dd/dx (the deflection, OUT_DEFLECTION); x (14,), p (N_PARAM,), c (4,), zr (4,).
    Row 7 of jx and jc is the derivative of the heave acceleration OUT_HEAVE_ACC.

    The equations are smooth but for two switches: a bump stop engages at |d| = travel
    limit and a unilateral tyre leaves the road at F_t = -F_static. Between switches this
    is the exact Jacobian; on a switch (a set of measure zero) it is the derivative of
    the branch :func:`_equations` takes there (spring inactive at |d| = limit exactly,
    tyre in contact at F_t = -F_static exactly).
    """
    bump = o[O_BUMP] != 0.0
    unilateral = o[O_UNILATERAL] != 0.0
    lim = o[O_LIMIT]
    k_bump = o[O_BUMP_K]
    jx[:, :] = 0.0
    jc[:, :] = 0.0
    jt[:, :] = 0.0
    jd[:, :] = 0.0
    for m in range(7):
        jx[m, 7 + m] = 1.0  # dq/dt = q'
    inv_m = p[P_INV_MASS]
    inv_ip = p[P_INV_PITCH_INERTIA]
    inv_ir = p[P_INV_ROLL_INERTIA]
    for i in range(4):
        xi = p[P_CORNER_X + i]
        yi = p[P_CORNER_Y + i]
        d = x[0] + xi * x[1] + yi * x[2] - x[STATE_WHEEL + i]  # eq. (21)
        dd = x[7] + xi * x[8] + yi * x[9] - x[STATE_WHEEL_RATE + i]
        k_d = p[P_SPRING + i]  # df/dd: spring, plus the bump stop beyond +-lim
        if bump and (d - lim > 0.0 or d + lim < 0.0):
            k_d += k_bump
        ci = c[i]  # df/dd'
        inv_mu = p[P_INV_UNSPRUNG + i]
        w = STATE_WHEEL + i
        wr = STATE_WHEEL_RATE + i
        # df/dx of the strut force f = k_s d + c d' + F_bump (eq. 23) on the four DOFs it
        # touches: body heave, pitch, roll (lever arms 1, x_i, y_i) and its wheel (-1).
        for lever_col, lever in ((0, 1.0), (1, xi), (2, yi)):
            for row, arm, inv in ((7, 1.0, inv_m), (8, xi, inv_ip), (9, yi, inv_ir)):
                jx[row, lever_col] -= arm * k_d * lever * inv
                jx[row, 7 + lever_col] -= arm * ci * lever * inv
            jx[wr, lever_col] += k_d * lever * inv_mu
            jx[wr, 7 + lever_col] += ci * lever * inv_mu
            jd[i, lever_col] = lever
        for row, arm, inv in ((7, 1.0, inv_m), (8, xi, inv_ip), (9, yi, inv_ir)):
            jx[row, w] += arm * k_d * inv
            jx[row, wr] += arm * ci * inv
            jc[row, i] = -arm * dd * inv
        jx[wr, w] -= k_d * inv_mu
        jx[wr, wr] -= ci * inv_mu
        jc[wr, i] = dd * inv_mu
        jd[i, w] = -1.0
        # Tyre: F_t = k_t (z_r - z_u), clipped at -F_static when unilateral.
        kt = p[P_TYRE + i]
        ft = kt * (zr[i] - x[w])
        if not (unilateral and ft < -p[P_STATIC_LOAD + i]):
            jt[i, w] = -kt
            jx[wr, w] -= kt * inv_mu


@nb.njit(cache=True, inline="always")
def _lag_stages(c_act, c_cmd, tau, dec_half, dec_full, c0, cm, ce):  # type: ignore[no-untyped-def]
    """The damper coefficients at the three stage times of one RK4 step, as in advance_block."""
    for i in range(4):
        start = c_act[i] if tau > 0.0 else c_cmd[i]
        c0[i] = start
        cm[i] = c_cmd[i] + (start - c_cmd[i]) * dec_half
        ce[i] = c_cmd[i] + (start - c_cmd[i]) * dec_full


@nb.njit(cache=True, inline="always")
def _vjp_add(jx, jc, lam, gx, gc):  # type: ignore[no-untyped-def]
    """gx += jx^T lam, gc += jc^T lam."""
    for col in range(N_STATE):
        acc = 0.0
        for row in range(N_STATE):
            acc += jx[row, col] * lam[row]
        gx[col] += acc
    for col in range(4):
        acc = 0.0
        for row in range(N_STATE):
            acc += jc[row, col] * lam[row]
        gc[col] += acc


@nb.njit(cache=True)
def advance_vjp(x, c_act, p, o, c_cmd, road, h, n_sub, gx, gc, gu):  # type: ignore[no-untyped-def]
    """Reverse-mode derivative of :func:`advance_one` (``n_sub`` RK4 steps with the lag).

    x (14,), c_act (4,) are the state and actual coefficients *before* the advance,
    c_cmd (4,) the commands, road (2 n_sub + 1, 4) the stage heights (as for
    :func:`advance_one`). On entry gx (14,) and gc (4,) hold the adjoints (gradients of a
    scalar) of the state and actual coefficients *after* the advance; on return they hold
    those of the values before it, and the adjoint of the commands is added to gu (4,).

    The discrete adjoint of exactly the arithmetic of :func:`advance_block`: with
    stages ``k1 = f(x, c0)``, ``k2 = f(x + h/2 k1, cm)``, ``k3 = f(x + h/2 k2, cm)``,
    ``k4 = f(x + h k3, ce)`` and ``x+ = x + h/6 (k1 + 2 k2 + 2 k3 + k4)``, the reverse
    sweep is ``l4 = h/6 g``, ``l3 = h/3 g + h J4^T l4``, ``l2 = h/3 g + h/2 J3^T l3``,
    ``l1 = h/6 g + h/2 J2^T l2``, ``g <- g + J1^T l1 + J2^T l2 + J3^T l3 + J4^T l4``
    (J the state Jacobians of :func:`derivative_jacobian` at the stage points), and
    the coefficient adjoints collect ``Jc^T l`` at each stage and flow back through the
    exact lag ``c = c_cmd + (c0 - c_cmd) exp(-t / tau)``. The stage points are
    recomputed from x with :func:`_equations` (the forward values are not stored).
    """
    tau = o[O_LAG]
    dec_half = math.exp(-0.5 * h / tau) if tau > 0.0 else 0.0
    dec_full = dec_half * dec_half
    # Forward: the stage points and coefficients of every sub-step.
    xs = np.empty((n_sub, 4, N_STATE, 1))
    cs = np.empty((n_sub, 3, 4, 1))
    ca = np.empty(4)
    kk = np.empty((4, N_STATE, 1))
    power = np.empty(1)
    out = np.empty((N_OUT, 1))
    pc = p.reshape((N_PARAM, 1))
    xcur = np.empty(N_STATE)
    for m in range(N_STATE):
        xcur[m] = x[m]
    for i in range(4):
        ca[i] = c_act[i]
    for s in range(n_sub):
        _lag_stages(
            ca, c_cmd, tau, dec_half, dec_full, cs[s, 0, :, 0], cs[s, 1, :, 0], cs[s, 2, :, 0]
        )
        for m in range(N_STATE):
            xs[s, 0, m, 0] = xcur[m]
        _equations(
            xs[s, 0], pc, cs[s, 0], road[2 * s].reshape((4, 1)), o, kk[0], power, out, False, 1
        )
        for m in range(N_STATE):
            xs[s, 1, m, 0] = xcur[m] + 0.5 * h * kk[0, m, 0]
        _equations(
            xs[s, 1], pc, cs[s, 1], road[2 * s + 1].reshape((4, 1)), o, kk[1], power, out, False, 1
        )
        for m in range(N_STATE):
            xs[s, 2, m, 0] = xcur[m] + 0.5 * h * kk[1, m, 0]
        _equations(
            xs[s, 2], pc, cs[s, 1], road[2 * s + 1].reshape((4, 1)), o, kk[2], power, out, False, 1
        )
        for m in range(N_STATE):
            xs[s, 3, m, 0] = xcur[m] + h * kk[2, m, 0]
        _equations(
            xs[s, 3], pc, cs[s, 2], road[2 * s + 2].reshape((4, 1)), o, kk[3], power, out, False, 1
        )
        for m in range(N_STATE):
            xcur[m] += h / 6.0 * (kk[0, m, 0] + 2.0 * kk[1, m, 0] + 2.0 * kk[2, m, 0] + kk[3, m, 0])
        for i in range(4):
            ca[i] = cs[s, 2, i, 0]
    # Reverse sweep.
    jx = np.empty((N_STATE, N_STATE))
    jc = np.empty((N_STATE, 4))
    jt = np.empty((4, N_STATE))
    jd = np.empty((4, N_STATE))
    lam = np.empty(N_STATE)
    gs = np.empty(N_STATE)  # adjoint of the stage point
    gcs = np.zeros((3, 4))  # adjoints of c0, cm, ce
    stage_road = (0, 1, 1, 2)
    stage_coef = (0, 1, 1, 2)
    # Weight of each stage slope in x+, and the step of the next stage point from it.
    weight = (h / 6.0, h / 3.0, h / 3.0, h / 6.0)
    ahead = (0.5 * h, 0.5 * h, h)
    for s in range(n_sub - 1, -1, -1):
        for j in range(3):
            for i in range(4):
                gcs[j, i] = 0.0
        for i in range(4):
            gcs[2, i] += gc[i]  # c_act after the sub-step is ce
        g_plus = gx.copy()  # adjoint of the state after the sub-step
        g_next = np.zeros(N_STATE)  # adjoint of the stage point of the stage after j
        for j in range(3, -1, -1):
            for m in range(N_STATE):  # adjoint of the slope k_j
                lam[m] = weight[j] * g_plus[m]
                if j < 3:
                    lam[m] += ahead[j] * g_next[m]
                gs[m] = 0.0
            derivative_jacobian(
                xs[s, j, :, 0], p, cs[s, stage_coef[j], :, 0], road[2 * s + stage_road[j]], o,
                jx, jc, jt, jd,
            )  # fmt: skip
            _vjp_add(jx, jc, lam, gs, gcs[stage_coef[j]])
            for m in range(N_STATE):  # stage point j = x + a_j k_{j-1}: it reaches x
                g_next[m] = gs[m]
                gx[m] += gs[m]
        # The lag: cm = u + (c0 - u) dh, ce = u + (c0 - u) df, c0 = c_act (or u).
        for i in range(4):
            g0 = gcs[0, i] + dec_half * gcs[1, i] + dec_full * gcs[2, i]
            gu[i] += (1.0 - dec_half) * gcs[1, i] + (1.0 - dec_full) * gcs[2, i]
            if tau > 0.0:
                gc[i] = g0
            else:
                gu[i] += g0
                gc[i] = 0.0


@nb.njit(cache=True)
def simulate_series(x, c_act, p, o, c_cmd, road, t, out, states):  # type: ignore[no-untyped-def]
    """Drive one car along a sampled road with one RK4 step per sample interval.

    road (N, 4) heights at the sample times t (N,); c_cmd (N, 4) damper commands held
    over each interval; the road at the middle of an interval is the mean of its ends
    (linear interpolation). out (N, N_OUT) receives the outputs and states (N, 14) the
    state at every sample; row 0 is the initial condition. x and c_act are updated.
    """
    n = t.shape[0]
    one = np.int64(1)  # a typed count, not the literal 1: advance_one's usual signature
    stages = np.empty((3, 4))
    outputs(x, c_act, p, o, road[0], out[0])
    states[0] = x
    for k in range(n - 1):
        for i in range(4):
            stages[0, i] = road[k, i]
            stages[1, i] = 0.5 * (road[k, i] + road[k + 1, i])
            stages[2, i] = road[k + 1, i]
        advance_one(x, c_act, p, o, c_cmd[k], stages, t[k + 1] - t[k], one, out[k + 1])
        states[k + 1] = x

"""The derivatives of the equations of motion against finite differences of the core itself.

``derivative_jacobian`` is checked against central differences of ``derivative`` and
``outputs``, ``advance_vjp`` against central differences of ``advance_one``, on every
branch of the equations: tyre on the road and lifted off, bump stops clear and engaged,
with and without the damper lag. Central differences of a smooth function have an
error of order eps^2 |f'''| + u |f| / eps (u the unit round-off): with the steps used
here both are below 1e-7 of the compared values, and the tolerances are 1e-6.
"""

from __future__ import annotations

import numpy as np
import pytest

from roadenv.vehicle import core as vc
from roadenv.vehicle.params import ModelOptions, VehicleParams

P = VehicleParams()
ROW = vc.param_row(P)
OPTS = vc.pack_options(
    ModelOptions(tyre="unilateral", bump_stops=True, travel_limit=0.10, damper_lag=0.015)
)
SCALE = np.r_[0.02, 0.01, 0.01, [0.01] * 4, 0.2, 0.1, 0.1, [0.5] * 4]


def _state(rng: np.random.Generator, case: str) -> tuple[np.ndarray, np.ndarray]:
    """A state and road (x, z_r) on the branch ``case`` of the equations."""
    x = rng.normal(size=14) * SCALE
    zr = rng.normal(size=4) * 0.005
    if case == "bump":  # FL 3 cm past the bump stop in extension, RR in compression
        x[3] = x[0] - P.cg_to_front_axle * x[1] + P.track / 2 * x[2] - 0.13
        x[6] = x[0] + P.cg_to_rear_axle * x[1] - P.track / 2 * x[2] + 0.12
        zr[3] += x[6]  # its road pushes the wheel up: the tyre stays on the road
    if case == "liftoff":  # FR airborne: k_t (z_r - z_u) below -F_static
        x[4] = zr[1] + 2.0 * P.static_tyre_load[1] / P.tyre_stiffness[1]
    return x, zr


def _jacobians(x, c, zr, opts=OPTS):
    jx, jc = np.empty((14, 14)), np.empty((14, 4))
    jt, jd = np.empty((4, 14)), np.empty((4, 14))
    vc.derivative_jacobian(x, ROW, c, zr, opts, jx, jc, jt, jd)
    return jx, jc, jt, jd


def _f(x, c, zr, opts=OPTS):
    dx = np.empty(14)
    vc.derivative(x, ROW, c, zr, opts, dx)
    return dx


def _out(x, c, zr, opts=OPTS):
    out = np.empty(vc.N_OUT)
    vc.outputs(x, c, ROW, opts, zr, out)
    return out


def _central(fun, x, eps):
    return np.array([(fun(x + eps * e) - fun(x - eps * e)) / (2 * eps) for e in np.eye(x.size)]).T


@pytest.mark.parametrize("case", ["plain", "bump", "liftoff"])
def test_derivative_jacobian_matches_finite_differences(case: str) -> None:
    rng = np.random.default_rng(7)
    x, zr = _state(rng, case)
    c = rng.uniform(P.c_min, P.c_max, 4)
    jx, jc, jt, jd = _jacobians(x, c, zr)
    fd_x = _central(lambda v: _f(v, c, zr), x, 1e-6)
    fd_c = _central(lambda v: _f(x, v, zr), c, 1e-2)
    assert np.abs(jx - fd_x).max() <= 1e-6 * np.abs(jx).max()
    assert np.abs(jc - fd_c).max() <= 1e-6 * np.abs(jc).max()
    # The corner outputs: dynamic tyre force (after the lift-off clip) and deflection.
    fd_out = _central(lambda v: _out(v, c, zr), x, 1e-6)
    tyre = slice(vc.OUT_TYRE_FORCE, vc.OUT_TYRE_FORCE + 4)
    defl = slice(vc.OUT_DEFLECTION, vc.OUT_DEFLECTION + 4)
    assert np.abs(jt - fd_out[tyre]).max() <= 1e-6 * np.abs(jt).max()
    assert np.abs(jd - fd_out[defl]).max() <= 1e-6
    # Row 7 is the heave acceleration output.
    assert np.abs(jx[7] - fd_out[vc.OUT_HEAVE_ACC]).max() <= 1e-6 * np.abs(jx[7]).max()
    # The branch is the one asked for (so each case tests what it claims).
    k_bump_rows = np.abs(jx[10, 0] - P.spring_stiffness[0] / P.unsprung_mass[0])
    if case == "bump":
        assert k_bump_rows > 1.0  # the bump stop's stiffness adds to the spring's
    if case == "liftoff":
        assert jt[1, 4] == 0.0 and jt[0, 3] == -P.tyre_stiffness[0]
    else:
        assert np.all(jt[np.arange(4), 3 + np.arange(4)] == -P.tyre_stiffness)


def test_linear_tyre_without_bump_stops_is_the_state_space_matrix() -> None:
    # With the paper's linear model the Jacobian is the constant A of the linear model.
    from roadenv.vehicle.model import state_space

    opts = vc.pack_options(ModelOptions(tyre="linear", bump_stops=False))
    rng = np.random.default_rng(3)
    c = P.passive_damping
    jx, jc, _, _ = _jacobians(rng.normal(size=14) * SCALE, c, np.zeros(4), opts)
    a = state_space(P, damping=c).A
    assert np.abs(jx - a).max() <= 1e-12 * np.abs(a).max()


@pytest.mark.parametrize(
    "lag, n_sub, case",
    [(0.015, 2, "plain"), (0.0, 2, "plain"), (0.015, 1, "bump"), (0.015, 3, "liftoff")],
)
def test_advance_vjp_matches_finite_differences(lag: float, n_sub: int, case: str) -> None:
    opts = vc.pack_options(
        ModelOptions(tyre="unilateral", bump_stops=True, travel_limit=0.10, damper_lag=lag)
    )
    rng = np.random.default_rng(11)
    x, _ = _state(rng, case)
    road = rng.normal(size=(2 * n_sub + 1, 4)) * 0.005
    if case == "liftoff":
        road[:, 1] = x[4] - 2.0 * P.static_tyre_load[1] / P.tyre_stiffness[1]
    h = 0.005
    ca = rng.uniform(P.c_min, P.c_max, 4)
    u = rng.uniform(P.c_min, P.c_max, 4)
    wx, wc = rng.normal(size=14), rng.normal(size=4)

    def scalar(x0, c0, u0):
        xs, cs, out = x0.copy(), c0.copy(), np.empty(vc.N_OUT)
        vc.advance_one(xs, cs, ROW, opts, u0, road, h, n_sub, out)
        return wx @ xs + wc @ cs

    gx, gc, gu = wx.copy(), wc.copy(), np.zeros(4)
    vc.advance_vjp(x, ca, ROW, opts, u, road, h, n_sub, gx, gc, gu)
    fd_x = np.array(
        [(scalar(x + 1e-5 * e, ca, u) - scalar(x - 1e-5 * e, ca, u)) / 2e-5 for e in np.eye(14)]
    )
    fd_c = np.array([(scalar(x, ca + e, u) - scalar(x, ca - e, u)) / 2 for e in np.eye(4)])
    fd_u = np.array([(scalar(x, ca, u + e) - scalar(x, ca, u - e)) / 2 for e in np.eye(4)])
    assert np.abs(gx - fd_x).max() <= 1e-6 * np.abs(gx).max()
    assert np.abs(gu - fd_u).max() <= 1e-6 * np.abs(gu).max()
    if lag > 0.0:
        assert np.abs(gc - fd_c).max() <= 1e-6 * np.abs(gc).max()
    else:  # without the lag the coefficient jumps to the command: the old one is forgotten
        assert np.all(gc == 0.0) and np.all(fd_c == 0.0)

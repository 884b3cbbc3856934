"""The core's outputs equal the documented equations (docs/vehicle.md), computed here by hand.

Eqs. (21)-(23) with lever arms x_i = -l_f (front), +l_r (rear), y_i = +w/2 (left),
-w/2 (right); linear tyre, no bump stops: at random states, coefficients and road
heights, every output channel the issue lists is checked against its formula.
"""

from __future__ import annotations

import numpy as np
import pytest

from roadenv.vehicle import core
from roadenv.vehicle.params import ModelOptions, VehicleParams

P = VehicleParams()


def _by_hand(x: np.ndarray, c: np.ndarray, zr: np.ndarray) -> dict[str, np.ndarray]:
    lx = np.array([-P.cg_to_front_axle, -P.cg_to_front_axle, P.cg_to_rear_axle, P.cg_to_rear_axle])
    ly = np.array([1.0, -1.0, 1.0, -1.0]) * P.track / 2
    z, alpha, beta, zu = x[0], x[1], x[2], x[3:7]
    dz, dalpha, dbeta, dzu = x[7], x[8], x[9], x[10:14]
    zc = z + lx * alpha + ly * beta
    vc = dz + lx * dalpha + ly * dbeta
    ks = np.array([P.spring_stiffness_front] * 2 + [P.spring_stiffness_rear] * 2)
    kt = np.array([P.tyre_stiffness_front] * 2 + [P.tyre_stiffness_rear] * 2)
    mu = np.array([P.unsprung_mass_front] * 2 + [P.unsprung_mass_rear] * 2)
    d, dd = zc - zu, vc - dzu
    fd = c * dd
    strut = ks * d + fd
    ft = kt * (zr - zu)
    z_acc = -strut.sum() / P.sprung_mass
    a_acc = -(lx * strut).sum() / P.pitch_inertia
    b_acc = -(ly * strut).sum() / P.roll_inertia
    return {
        "heave_acc": np.array([z_acc]),
        "pitch_acc": np.array([a_acc]),
        "roll_acc": np.array([b_acc]),
        "tyre_force": ft,
        "deflection": d,
        "deflection_rate": dd,
        "damper_force": fd,
        "corner_acc": z_acc + lx * a_acc + ly * b_acc,
        "corner_vel": vc,
        "wheel_acc": (strut + ft) / mu,
    }


SLICES = {
    "heave_acc": slice(core.OUT_HEAVE_ACC, core.OUT_HEAVE_ACC + 1),
    "pitch_acc": slice(core.OUT_PITCH_ACC, core.OUT_PITCH_ACC + 1),
    "roll_acc": slice(core.OUT_ROLL_ACC, core.OUT_ROLL_ACC + 1),
    "tyre_force": slice(core.OUT_TYRE_FORCE, core.OUT_TYRE_FORCE + 4),
    "deflection": slice(core.OUT_DEFLECTION, core.OUT_DEFLECTION + 4),
    "deflection_rate": slice(core.OUT_DEFLECTION_RATE, core.OUT_DEFLECTION_RATE + 4),
    "damper_force": slice(core.OUT_DAMPER_FORCE, core.OUT_DAMPER_FORCE + 4),
    "corner_acc": slice(core.OUT_CORNER_ACC, core.OUT_CORNER_ACC + 4),
    "corner_vel": slice(core.OUT_CORNER_VEL, core.OUT_CORNER_VEL + 4),
    "wheel_acc": slice(core.OUT_WHEEL_ACC, core.OUT_WHEEL_ACC + 4),
}


@pytest.mark.parametrize("seed", range(5))
def test_outputs_equal_the_equations(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.normal(0, 0.02, 7), rng.normal(0, 0.3, 7)])
    c = rng.uniform(P.c_min, P.c_max, 4)
    zr = rng.normal(0, 0.02, 4)
    out = np.empty(core.N_OUT)
    core.outputs(x, c, core.param_row(P), core.pack_options(ModelOptions()), zr, out)
    expected = _by_hand(x, c, zr)
    for name, sl in SLICES.items():
        ref = expected[name]
        np.testing.assert_allclose(
            out[sl], ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max(), err_msg=name
        )
    np.testing.assert_allclose(out[core.OUT_ROAD : core.OUT_ROAD + 4], zr, rtol=0, atol=0)
    # the accelerations are the derivative the integrator uses
    dx = np.empty(core.N_STATE)
    core.derivative(x, core.param_row(P), c, zr, core.pack_options(ModelOptions()), dx)
    np.testing.assert_allclose(dx[7:10], out[0:3], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(dx[10:14], out[SLICES["wheel_acc"]], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(dx[:7], x[7:])  # pitch and roll rates are states 8 and 9

"""Regression tests for a fixed defect of roadenv/vehicle/core.py: without a damper lag the

coefficient must jump to the new command at the first RK4 stage of each advance.
"""

from __future__ import annotations

import numpy as np

from roadenv.vehicle import core
from roadenv.vehicle.params import ModelOptions, VehicleParams

from .helpers import drive, mechanical_energy, random_state

P = VehicleParams()
CMDS = np.random.default_rng(7).uniform(P.c_min, P.c_max, (400, 4))

NO_LAG_FIRST_STAGE = (
    "core.advance_one evaluates RK4 stage k1 of the first sub-step of every advance with "
    "c0 = c_act, the PREVIOUS command, even when damper_lag == 0 (where c must equal the "
    "new command on the whole interval). A switching command is then integrated at first "
    "order (error ratio ~2 per halving of h instead of ~16; ~2.5 % state error at h = 5 ms "
    "against 0.02 % with the right coefficient) and OUT_DAMPER_ENERGY is biased. Fix: with "
    "tau == 0 start the sub-step from c_cmd (e.g. c0 = c_cmd + (c_act - c_cmd) * "
    "(1.0 if tau > 0 else 0.0))."
)


def _road(t: np.ndarray) -> np.ndarray:
    w = 2 * np.pi * np.atleast_1d(t)[:, None]
    return 0.01 * np.sin(w * np.array([3.0, 5.0, 3.0, 7.0]) + np.array([0.0, 1.0, -1.0, 0.0]))


def _run(n_sub: int) -> np.ndarray:
    rng = np.random.default_rng(2)
    _, xs, _, _ = drive(
        random_state(rng), 100, road=_road, damping=CMDS.__getitem__, h=0.01 / n_sub, n_sub=n_sub
    )
    return xs


def test_switching_commands_without_lag_converge_at_fourth_order() -> None:
    ref = _run(128)
    errs = [
        float((np.abs(_run(n) - ref).max(axis=0) / np.abs(ref).max(axis=0)).max())
        for n in (1, 2, 4)
    ]
    assert errs[1] < 5e-4, errs  # measured 2.5e-2 (the lagged case: 2e-4)
    for coarse, fine in zip(errs[:-1], errs[1:], strict=True):
        assert 10.0 < coarse / fine < 22.0, errs  # measured ~2


def test_switching_commands_without_lag_damper_energy_balance() -> None:
    errs = []
    for n_sub in (2, 4):
        rng = np.random.default_rng(2)
        _, xs, outs, _ = drive(
            random_state(rng), 200, damping=CMDS.__getitem__, h=0.01 / n_sub, n_sub=n_sub
        )
        e = mechanical_energy(xs, P, ModelOptions())
        dissipated = np.cumsum(outs[1:, core.OUT_DAMPER_ENERGY])
        errs.append(float(np.abs(dissipated - (e[0] - e[1:])).max() / e[0]))
    assert errs[0] < 5e-4, errs  # measured 2.3e-3
    assert 10.0 < errs[0] / errs[1] < 22.0, errs  # measured ~6

"""RK4 integration of the core: equilibrium, energy, dissipation, convergence, lag, batching."""

from __future__ import annotations

import numpy as np
import pytest

from roadenv.vehicle import core
from roadenv.vehicle.params import ModelOptions, VehicleParams

from .helpers import drive, mechanical_energy, random_state

P = VehicleParams()
ALL_ON = ModelOptions(tyre="unilateral", bump_stops=True, damper_lag=0.015)
OPTION_SETS = {
    "linear": ModelOptions(),
    "unilateral": ModelOptions(tyre="unilateral"),
    "bump_stops": ModelOptions(bump_stops=True, travel_limit=0.03),
    "all_on": ModelOptions(tyre="unilateral", bump_stops=True, travel_limit=0.03, damper_lag=0.015),
}


@pytest.mark.parametrize("options", [ModelOptions(), ALL_ON], ids=["linear", "all_on"])
def test_static_equilibrium_stays_exactly_zero(options: ModelOptions) -> None:
    rng = np.random.default_rng(0)
    cmds = rng.uniform(P.c_min, P.c_max, (200, 4))
    _, xs, outs, _ = drive(np.zeros(14), 200, damping=lambda k: cmds[k], options=options)
    assert np.all(xs == 0.0)
    assert np.all(outs == 0.0)  # accelerations, forces, deflections, dissipated energy


@pytest.mark.parametrize("name", OPTION_SETS)
@pytest.mark.parametrize("switching", [False, True], ids=["passive", "switching"])
def test_mechanical_energy_never_rises_on_a_flat_road(name: str, switching: bool) -> None:
    """E = 1/2 dq^T M dq + 1/2 q^T K q (+ bump-stop and clipped-tyre potential) decreases."""
    options = OPTION_SETS[name]
    rng = np.random.default_rng(11)
    for _ in range(4):
        cmds = rng.uniform(P.c_min, P.c_max, (400, 4))
        damping = cmds.__getitem__ if switching else None
        _, xs, outs, _ = drive(random_state(rng), 400, damping=damping, options=options)
        e = mechanical_energy(xs, P, options)
        assert np.all(np.diff(e) <= 1e-12 * e[:-1])
        assert e[-1] < 0.05 * e[0]  # and it really is dissipated
    if name != "linear":  # the non-linear branch was exercised
        lifted = (xs[:, 3:7] > P.static_tyre_load / P.tyre_stiffness).any()
        bumped = np.abs(outs[:, core.OUT_BUMP_FORCE : core.OUT_BUMP_FORCE + 4]).max() > 0
        assert lifted or bumped


def _energy_balance_error(n_sub: int, damping, options: ModelOptions) -> float:
    rng = np.random.default_rng(2)
    x0 = random_state(rng)
    _, xs, outs, _ = drive(x0, 200, damping=damping, h=0.01 / n_sub, n_sub=n_sub, options=options)
    e = mechanical_energy(xs, P, options)
    dissipated = np.cumsum(outs[1:, core.OUT_DAMPER_ENERGY])
    return float(np.abs(dissipated - (e[0] - e[1:])).max() / e[0])


CMDS = np.random.default_rng(7).uniform(P.c_min, P.c_max, (400, 4))


@pytest.mark.parametrize(
    ("damping", "options"),
    [(None, ModelOptions()), (lambda k: CMDS[k], ModelOptions(damper_lag=0.015))],
    ids=["passive", "switching_lagged"],
)
def test_damper_energy_equals_loss_of_mechanical_energy(damping, options) -> None:
    """OUT_DAMPER_ENERGY integrates c d'^2 with the RK4 weights: equal to -dE to RK4 order."""
    err_h = _energy_balance_error(2, damping, options)  # h = 5 ms
    err_h2 = _energy_balance_error(4, damping, options)  # h = 2.5 ms
    assert err_h < 5e-4  # of the initial energy, over 2 s
    assert 10.0 < err_h / err_h2 < 22.0  # fourth order


def _state_error(n_sub: int, damping, options: ModelOptions, ref: np.ndarray) -> float:
    rng = np.random.default_rng(2)
    _, xs, _, _ = drive(
        random_state(rng),
        100,
        road=_road,
        damping=damping,
        h=0.01 / n_sub,
        n_sub=n_sub,
        options=options,
    )
    return float((np.abs(xs - ref).max(axis=0) / np.abs(ref).max(axis=0)).max())


def _road(t: np.ndarray) -> np.ndarray:
    w = 2 * np.pi * np.atleast_1d(t)[:, None]
    return 0.01 * np.sin(w * np.array([3.0, 5.0, 3.0, 7.0]) + np.array([0.0, 1.0, -1.0, 0.0]))


@pytest.mark.parametrize(
    ("damping", "options"),
    [(None, ModelOptions()), (lambda k: CMDS[k], ModelOptions(damper_lag=0.015))],
    ids=["passive", "switching_lagged"],
)
def test_rk4_converges_at_fourth_order(damping, options) -> None:
    """Halving h divides the error against h = 10 ms / 128 by about 2^4 = 16."""
    rng = np.random.default_rng(2)
    _, ref, _, _ = drive(
        random_state(rng),
        100,
        road=_road,
        damping=damping,
        h=0.01 / 128,
        n_sub=128,
        options=options,
    )
    errs = [_state_error(n, damping, options, ref) for n in (1, 2, 4)]  # h = 10, 5, 2.5 ms
    assert errs[1] < 5e-4  # default integration, over 1 s
    for coarse, fine in zip(errs[:-1], errs[1:], strict=True):
        assert 10.0 < coarse / fine < 22.0, errs


def test_damper_lag_is_an_exact_first_order_response() -> None:
    tau = 0.015  # [s]
    options = ModelOptions(damper_lag=tau)
    c0 = np.array([500.0, 1000.0, 4000.0, 300.0])
    c_cmd = np.array([4000.0, 300.0, 1000.0, 5000.0])
    rng = np.random.default_rng(4)
    for n_sub, h in ((2, 0.005), (1, 0.01), (5, 0.002)):
        t, _, outs, cs = drive(
            random_state(rng), 20, damping=c_cmd, c0=c0, h=h, n_sub=n_sub, options=options
        )
        expected = c_cmd + (c0 - c_cmd) * np.exp(-t[:, None] / tau)
        np.testing.assert_allclose(cs, expected, rtol=1e-12)
        # ... and it is the coefficient acting at the output: F_d = c d'.
        dd = outs[1:, core.OUT_DEFLECTION_RATE : core.OUT_DEFLECTION_RATE + 4]
        fd = outs[1:, core.OUT_DAMPER_FORCE : core.OUT_DAMPER_FORCE + 4]
        np.testing.assert_allclose(fd / dd, expected[1:], rtol=1e-9)
    # Without lag the coefficient is the command from the first interval on.
    _, _, _, cs = drive(random_state(rng), 3, damping=c_cmd, c0=c0)
    assert np.all(cs[1:] == c_cmd)


def test_batched_rows_equal_single_car_runs_bitwise() -> None:
    b = 4 * core.BLOCK + 7  # a ragged last block
    assert b >= core.PARALLEL_MIN_BATCH  # the parallel (prange) path
    rng = np.random.default_rng(9)
    options = core.pack_options(ALL_ON)
    params = core.pack_params([VehicleParams(sprung_mass=m) for m in rng.uniform(1800, 2400, b)], b)
    state = np.stack([random_state(rng) for _ in range(b)])
    c_act = rng.uniform(P.c_min, P.c_max, (b, 4))
    state1, c_act1 = state.copy(), c_act.copy()
    out = np.empty((b, core.N_OUT))
    out1 = np.empty((1, core.N_OUT))
    for _ in range(5):
        c_cmd = rng.uniform(P.c_min, P.c_max, (b, 4))
        road = rng.normal(0, 0.02, (b, 5, 4))
        core.advance(state, c_act, params, options, c_cmd, road, 0.005, 2, out)
        for i in range(b):
            s, c = state1[i : i + 1], c_act1[i : i + 1]
            core.advance(
                s,
                c,
                params[i : i + 1],
                options,
                c_cmd[i : i + 1],
                road[i : i + 1],
                0.005,
                2,
                out1,
            )
            state1[i], c_act1[i] = s[0], c[0]
            assert np.array_equal(out1[0], out[i])
    assert np.array_equal(state1, state) and np.array_equal(c_act1, c_act)

"""Clipped-optimal LQR: the model's sign convention, the Riccati solution, the clipping."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from agents import make_agent
from agents.lqr import ClippedLQR, design_lqr, force_input_matrix
from roadenv.envs.config import make_config
from roadenv.envs.observation import observation_names
from roadenv.vehicle import core as vc
from roadenv.vehicle.model import corner_matrix, state_space, stiffness_matrix
from roadenv.vehicle.params import ModelOptions, VehicleParams

P = VehicleParams()
FULL = make_config(obs_mode="full")
FULL_NAMES = observation_names(FULL)


def test_force_input_sign_matches_the_cores_damper() -> None:
    # A damper c at corner i acts on the car as a body force F = -c v_r (+ up): the
    # design's B column i times F must equal what ``derivative`` does with that damper.
    d = design_lqr(P)
    rng = np.random.default_rng(0)
    row = vc.param_row(P)
    opts = vc.pack_options(ModelOptions())
    t = corner_matrix(P)
    for _ in range(5):
        x = rng.normal(size=14) * np.r_[np.full(7, 0.01), np.full(7, 0.1)]
        v_r = t @ x[7:10] - x[10:14]
        for i in range(4):
            c = np.zeros(4)
            c[i] = 1800.0
            dx0 = np.zeros(14)
            dx1 = np.zeros(14)
            vc.derivative(x, row, np.zeros(4), np.zeros(4), opts, dx0)
            vc.derivative(x, row, c, np.zeros(4), opts, dx1)
            np.testing.assert_allclose(dx1 - dx0, d.B[:, i] * (-c[i] * v_r[i]), atol=1e-10)


def test_design_model_is_the_vehicle_model_without_damping() -> None:
    d = design_lqr(P)
    np.testing.assert_allclose(d.A, state_space(P, damping=np.zeros(4)).A, rtol=1e-12, atol=1e-9)
    b_f = force_input_matrix(P)
    assert b_f.shape == (7, 4)
    np.testing.assert_allclose(
        d.static_gain,
        np.linalg.solve(
            stiffness_matrix(P), np.vstack([np.zeros((3, 4)), np.diag(P.tyre_stiffness)])
        ),
    )


@pytest.mark.parametrize("comfort_gain, control_weight", [(1.0, 0.01), (4.0, 1e-3), (0.25, 1.0)])
def test_gain_solves_the_riccati_equation(comfort_gain: float, control_weight: float) -> None:
    d = design_lqr(P, comfort_gain=comfort_gain, control_weight=control_weight)
    res = d.riccati_residual()
    assert np.abs(res).max() < 1e-8 * max(1.0, np.abs(d.Q).max())
    # The same as an independent call of solve_continuous_are.
    p = solve_continuous_are(d.A, d.B, d.Q, d.R, s=d.N)
    np.testing.assert_allclose(d.P, p, rtol=1e-8, atol=1e-10 * np.abs(p).max())
    np.testing.assert_allclose(d.K, np.linalg.solve(d.R, d.B.T @ p + d.N.T), rtol=1e-8, atol=1e-6)
    assert np.linalg.eigvals(d.closed_loop()).real.max() < 0.0
    assert np.all(np.linalg.eigvalsh(d.R) > 0)
    assert np.linalg.eigvalsh(d.P).min() > -1e-9 * np.abs(d.P).max()


def full_obs(x: np.ndarray, z_r: np.ndarray) -> np.ndarray:
    """Full observations (n, 28) with states ``x`` and road ``z_r``, placed by channel name."""
    obs = np.zeros((x.shape[0], len(FULL_NAMES)), dtype=np.float64)
    obs[:, FULL_NAMES.index("heave") : FULL_NAMES.index("heave") + 14] = x
    obs[:, FULL_NAMES.index("road_FL") : FULL_NAMES.index("road_FL") + 4] = z_r
    return obs


def test_static_equilibrium_on_any_road_is_the_zero_relative_state() -> None:
    law = ClippedLQR(FULL)
    rng = np.random.default_rng(1)
    z_r = rng.normal(0, 0.02, size=(6, 4))
    q = z_r @ law.design.static_gain.T
    x = np.hstack([q, np.zeros((6, 7))])
    read = full_obs(x, z_r)[:, : 14 + 4]  # the channels the law reads, in its order
    np.testing.assert_allclose(law.relative_state(read), 0.0, atol=1e-15)
    np.testing.assert_allclose(law.desired_force(read), 0.0, atol=1e-9)


def test_clipped_optimal_decisions() -> None:
    law = ClippedLQR(FULL)
    k, g, t = law.design.K, law.design.static_gain, corner_matrix(P)
    rng = np.random.default_rng(2)
    n = 4000
    x = rng.normal(size=(n, 14)) * np.r_[np.full(7, 0.01), np.full(7, 0.1)]
    z_r = rng.normal(0, 0.01, size=(n, 4))
    rel = x.copy()
    rel[:, :7] -= z_r @ g.T
    f_star = -rel @ k.T  # desired body force, + up
    v_r = x[:, 7:10] @ t.T - x[:, 10:14]
    c = law.damper_coefficients(full_obs(x, z_r))
    not_dissipative = f_star * v_r >= 0.0
    assert not_dissipative.sum() > 100 and (~not_dissipative).sum() > 100
    # Not dissipative: the softest damper.
    np.testing.assert_array_equal(c[not_dissipative], P.c_min)
    # Dissipative: the damper that gives -F* at this rate, clipped to the range.
    want = np.clip(-f_star / v_r, P.c_min, P.c_max)
    np.testing.assert_allclose(c[~not_dissipative], want[~not_dissipative], rtol=1e-12)
    inside = (~not_dissipative) & (want > P.c_min) & (want < P.c_max)
    assert inside.sum() > 10
    # There the damper's body force -c v_r is exactly the LQR's.
    np.testing.assert_allclose(-c[inside] * v_r[inside], f_star[inside], rtol=1e-10)


def test_lqr_needs_the_full_observation() -> None:
    law = make_agent("lqr", FULL)
    assert law.env_options["obs_mode"] == "full"
    with pytest.raises(ValueError, match="bound to an observation of 28 channels"):
        law.predict(np.zeros(10, dtype=np.float32))
    with pytest.raises(ValueError, match=r"no channel\(s\) heave, pitch.*obs_mode='full'"):
        make_agent("lqr", make_config())


def test_lqr_follows_the_bound_envs_reward_and_car() -> None:
    heavy = make_config(obs_mode="full", reward={"tyre": 0.9}, vehicle={"sprung_mass": 2400.0})
    law = ClippedLQR(heavy)
    ref = design_lqr(heavy.vehicle, heavy.reward, travel_limit=heavy.travel_limit)
    np.testing.assert_allclose(law.design.K, ref.K)
    assert not np.allclose(law.design.K, ClippedLQR(FULL).design.K)


def test_design_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match="control_weight"):
        design_lqr(P, control_weight=0.0)
    with pytest.raises(ValueError, match="comfort_gain"):
        design_lqr(P, comfort_gain=-1.0)

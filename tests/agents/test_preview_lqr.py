"""Optimal preview control: the discrete model against integration, the register, the Riccati
solution, the zero-preview law against ``lqr``, the preview state against the env's channels."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from agents import make_agent
from agents.lqr import design_lqr
from agents.preview import (
    PreviewLQR,
    build_model,
    car_discrete,
    design_preview_lqr,
    interpolation_matrix,
    road_register,
    wk_state_space,
)
from agents.road_model import road_model
from roadenv.comfort.streaming import StreamingWeighting
from roadenv.envs.config import make_config
from roadenv.envs.observation import observation_names
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.vehicle.model import static_road_gain
from roadenv.vehicle.params import VehicleParams

P = VehicleParams()
PREVIEW = {"preview_points": 10, "preview_distance": 3.0, "preview_rear": True}


def test_wk_state_space_is_the_envs_filter() -> None:
    a, b, c, d = wk_state_space(100.0)
    rng = np.random.default_rng(0)
    x = rng.normal(size=500)
    stream = StreamingWeighting("k", 100.0, 1)
    w = np.zeros(a.shape[0])
    for xk in x:
        want = stream.step(np.array([xk]))[0]
        got = c @ w + d * xk
        w = a @ w + b * xk
        # Same algebra, another order of operations: rounding only (500 samples).
        assert got == pytest.approx(want, rel=1e-9, abs=1e-13)
    np.testing.assert_allclose(w, stream.state[0].ravel(), rtol=1e-9, atol=1e-13)


def test_car_step_is_the_integral_of_the_continuous_model() -> None:
    # x' = A x + B F(t) - [G; 0] z'(t), F linear from F0 to F1, z' constant over dt.
    dt = 0.01
    car = car_discrete(P, dt)
    e = np.zeros((14, 4))
    e[:7] = -static_road_gain(P)
    rng = np.random.default_rng(1)
    x0 = rng.normal(size=14) * np.r_[np.full(7, 0.01), np.full(7, 0.1)]
    f0, f1 = rng.normal(0, 800, 4), rng.normal(0, 800, 4)
    dz = rng.normal(0, 0.003, 4)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return car.A @ x + car.B @ (f0 + (f1 - f0) * t / dt) + e @ dz / dt

    sol = solve_ivp(rhs, (0.0, dt), x0, rtol=1e-12, atol=1e-14, method="DOP853")
    want = sol.y[:, -1]
    got = car.Phi @ x0 + car.Gamma_0 @ f0 + car.Gamma_1 @ f1 + car.Gamma_z @ dz
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


def test_register_offsets_and_interpolation_reproduce_a_linear_road() -> None:
    reg = road_register(70 / 3.6, 0.01, P.wheelbase, 3.0, True)
    slope = 0.02  # height per register step
    delta = np.full(reg.n_increments, slope)
    for index in np.linspace(-reg.behind - 2.0, reg.ahead + 2.0, 57):
        got = reg.offsets(index) @ delta
        want = slope * min(index, reg.ahead)  # held beyond the horizon, extended behind
        assert got == pytest.approx(want, abs=1e-12)
    # The heights from points 0.3 m apart, on the register's grid.
    pts = np.array([-2.97, -1.0, 0.0, 0.3, 0.6, 3.0])
    w = interpolation_matrix(pts, reg.positions)
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    heights = w @ (0.5 + 0.1 * pts)
    inside = reg.positions <= 3.0
    np.testing.assert_allclose(heights[inside], 0.5 + 0.1 * reg.positions[inside], atol=1e-12)
    np.testing.assert_allclose(heights[~inside], 0.5 + 0.1 * 3.0)  # the last point held
    # Inside the points: numpy's interpolation.
    mid = (reg.positions >= pts.min()) & inside
    vals = np.random.default_rng(2).normal(size=pts.size)
    np.testing.assert_allclose((w @ vals)[mid], np.interp(reg.positions[mid], pts, vals))


def test_zero_preview_design_converges_to_lqr_as_the_rate_grows() -> None:
    """ "Equal" for a discrete and a continuous design: the gains converge, error O(dt).

    The discrete design at rate f with no preview and lqr's cost (the road under the
    wheels held, the rear wheels outside the register) prices the reward's terms at the
    end of each step; lqr integrates them. Their gains differ by O(1/f).
    """
    for cg, cw in ((1.0, 0.01), (1.2247, 0.3)):
        kc = design_lqr(P, comfort_gain=cg, control_weight=cw).K
        errors = []
        for hz in (100.0, 1000.0, 10000.0):
            reg = road_register(70 / 3.6, 1.0 / hz, P.wheelbase, 0.0, False)
            d = design_preview_lqr(
                build_model(P, 1.0 / hz, reg), comfort_gain=cg, control_weight=cw
            )
            assert d.K.shape == (4, 14)
            errors.append(np.abs(d.K - kc).max() / np.abs(kc).max())
        assert errors[0] > errors[1] > errors[2]
        assert errors[0] / errors[1] > 5.0 and errors[1] / errors[2] > 5.0  # first order
        assert errors[2] < 0.01


@pytest.mark.parametrize("speed", [50.0, 100.0])
def test_the_feedback_part_does_not_depend_on_the_preview(speed: float) -> None:
    """The road is exogenous: the Riccati solution's car block (car and Wk filter states)
    solves the car's own equation, so the feedback gain is the zero-preview one."""
    rm = road_model("C")
    for wk, road, absolute in ((False, None, False), (True, rm, True)):
        base = road_register(speed / 3.6, 0.01, P.wheelbase, 0.0, road is not None)
        d0 = design_preview_lqr(
            build_model(P, 0.01, base, road, wk), control_weight=0.3, absolute=absolute
        )
        plant = d0.model.index["delta_L"].start  # car + Wk states come first
        for reach in (1.0, 3.0):
            reg = road_register(speed / 3.6, 0.01, P.wheelbase, reach, True)
            d = design_preview_lqr(
                build_model(P, 0.01, reg, road, wk), control_weight=0.3, absolute=absolute
            )
            assert d.model.index["delta_L"].start == plant
            np.testing.assert_allclose(
                d.K[:, :plant], d0.K[:, :plant], rtol=1e-8, atol=1e-8 * np.abs(d0.K).max()
            )
            # The preview gains act: the previewed increments have nonzero gains.
            assert np.abs(d.K[:, d.model.index["delta_L"]]).max() > 1e-3 * np.abs(d.K).max()


def test_riccati_solution_and_expected_cost() -> None:
    cfg = make_config()
    reg = road_register(70 / 3.6, cfg.dt, P.wheelbase, 3.0, True)
    d = design_preview_lqr(
        build_model(P, cfg.dt, reg, road_model("C"), wk=True), control_weight=0.3, absolute=True
    )
    res = d.riccati_residual()
    assert np.abs(res).max() < 1e-9 * np.abs(d.P).max()
    assert np.abs(np.linalg.eigvals(d.closed_loop())).max() < 1.0
    # The Riccati form of the average cost equals the Lyapunov one term by term.
    terms = d.expected_terms()
    assert sum(terms.values()) == pytest.approx(d.average_cost(), rel=1e-8)
    assert all(v > 0.0 for v in terms.values())


def _full_obs(names: tuple[str, ...], x: np.ndarray, z_r: np.ndarray) -> np.ndarray:
    obs = np.zeros((x.shape[0], len(names)))
    obs[:, names.index("heave") : names.index("heave") + 14] = x
    obs[:, names.index("road_FL") : names.index("road_FL") + 4] = z_r
    return obs


def test_preview_lqr_with_zero_preview_is_lqr() -> None:
    """The law without preview, with lqr's cost, commands lqr's force up to O(dt)."""
    rng = np.random.default_rng(3)
    x = rng.normal(size=(2000, 14)) * np.r_[np.full(7, 0.01), np.full(7, 0.1)]
    z_r = rng.normal(0, 0.01, size=(2000, 4))
    diffs = []
    for hz in (100.0, 1000.0, 10000.0):
        cfg = make_config(obs_mode="full", control_hz=hz)
        names = observation_names(cfg)
        law = PreviewLQR(cfg, comfort_gain=1.2, control_weight=0.3, cost="lqr")
        ref = make_agent("lqr", cfg, comfort_gain=1.2, control_weight=0.3)
        read = _full_obs(names, x, z_r)
        f_law = law.desired_force(read[:, law._columns])
        f_ref = ref.desired_force(read[:, ref._columns])
        diffs.append(np.abs(f_law - f_ref).max() / np.abs(f_ref).max())
        assert not law.register.n_increments  # no register: the road under the wheels only
    assert diffs[0] > diffs[1] > diffs[2]
    assert diffs[2] < 0.01


def test_preview_state_against_the_envs_channels() -> None:
    """At 108 km/h a control step is 0.3 m, the preview's spacing: the register points
    ahead are the previewed heights themselves, the register between the axles the rear
    preview, and the register at the rear wheels the road under them."""
    env = RoadRideEnv(obs_mode="full", speed_kmh=108.0, **PREVIEW)
    law = make_agent("preview_lqr", env)
    reg = law.register
    assert reg.dx == pytest.approx(0.3) and reg.ahead == 10
    names = env.observation_names
    obs, _ = env.reset(seed=4)
    for _ in range(30):
        read = np.asarray(obs, dtype=np.float64)[None, law._columns]
        h = law.register_heights(read)[0]  # (2, H + N + 1)
        for side, (corner, prefix) in enumerate((("FL", "left"), ("FR", "right"))):
            ahead = h[side, reg.behind :]
            np.testing.assert_allclose(ahead[0], obs[names.index(f"road_{corner}")], atol=1e-9)
            want = [obs[names.index(f"preview_{prefix}_{j}")] for j in range(10)]
            np.testing.assert_allclose(ahead[1:], want, atol=1e-9)
            # The register at the rear wheels (index -L / dx, linear) is the road under them.
            rear = reg.offsets(-reg.rear_lag) @ np.diff(h[side]) + ahead[0]
            np.testing.assert_allclose(rear, obs[names.index(f"road_R{corner[1]}")], atol=1e-9)
            # Between the axles: the rear preview, where a register point meets a rear point.
            for j in range(10):
                pos = 0.3 * (j + 1) - 2.97
                k = np.flatnonzero(np.isclose(reg.positions, pos))
                if k.size:
                    np.testing.assert_allclose(
                        h[side, k[0]], obs[names.index(f"preview_rear_{prefix}_{j}")], atol=1e-9
                    )
        # The design state's increments are the register's.
        x = law.design_state(read)[0]
        m = law.design.model
        np.testing.assert_allclose(x[m.index["delta_L"]], np.diff(h[0]), atol=1e-12)
        np.testing.assert_allclose(x[m.index["d0"]], 0.5 * (h[0, reg.behind] - h[1, reg.behind]))
        obs, *_ = env.step(law.predict(obs)[0])


def test_preview_lqr_refusals() -> None:
    with pytest.raises(ValueError, match=r"speed_kmh from \(60, 80\)"):
        make_agent("preview_lqr", make_config(obs_mode="full", speed_kmh=(60.0, 80.0), **PREVIEW))
    with pytest.raises(ValueError, match="needs the rear wheels' road.*preview_rear=True"):
        make_agent("preview_lqr", make_config(obs_mode="full", preview_points=10))
    with pytest.raises(ValueError, match="one ISO class"):
        make_agent("preview_lqr", make_config(obs_mode="full", road_class=("B", "C"), **PREVIEW))
    with pytest.raises(ValueError, match="cost must be one of reward, lqr"):
        PreviewLQR(make_config(obs_mode="full", **PREVIEW), cost="wk")
    with pytest.raises(ValueError, match=r"no channel\(s\) heave"):
        make_agent("preview_lqr", make_config(**PREVIEW))
    # lqr's cost needs no rear preview; the rear wheels are then outside the register.
    law = PreviewLQR(make_config(obs_mode="full", preview_points=10), cost="lqr")
    assert law.register.behind == 0 and law.register.ahead > 0
    # Re-binding keeps the cost.
    assert law.bind(make_config(obs_mode="full", preview_points=5)).cost == "lqr"

"""Semi-active MPC: its window is the env's own reward, its solver improves on its warm start,
its batch is its singles, and it beats preview_lqr on a road."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from agents import make_agent
from agents.mpc import MPCState, PlanState, RecedingHorizon, solve_window
from roadenv.envs.config import make_config
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.envs.vector import RoadRideVectorEnv
from roadenv.vehicle.model import corner_matrix

PREVIEW = {"preview_points": 10, "preview_distance": 3.0, "preview_rear": True}
C70 = {"road_class": "C", "speed_kmh": 70.0}


def _env_mid_episode(steps: int = 30, seed: int = 3, **options) -> RoadRideEnv:
    """A single env driven ``steps`` steps with random commands from its reset."""
    env = RoadRideEnv(obs_mode="full", **C70, **options)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, 4))
    return env


def _window_on_true_road(env: RoadRideEnv, plan: np.ndarray, iterations: int = 0):
    """solve_window from the env's true state on its own road buffer."""
    core = env.core
    rh = RecedingHorizon(env.config, plan.shape[0], iterations)
    grad = np.zeros_like(plan)
    out = solve_window(
        plan, core.state[0].copy(), core.c_act[0].copy(), core.wk[0].copy(),
        int(core.counters[0, 0]), core.road[0:1], float(core.pos[0, 0]), float(core.pos[0, 1]),
        rh.params, rh.opts, rh.k, rh.sos, rh.scale, iterations, 0.0, grad,
    )  # fmt: skip
    return out, grad, rh


def _env_rewards(env: RoadRideEnv, plan: np.ndarray) -> float:
    import copy

    twin = copy.deepcopy(env)
    return float(sum(twin.step(a)[1] for a in plan))


def test_the_window_reward_is_the_env_reward_and_its_gradient_the_finite_differences() -> None:
    env = _env_mid_episode()
    rng = np.random.default_rng(0)
    plan = rng.uniform(-0.9, 0.9, (20, 4))
    (value, warm, _, evals), grad, _ = _window_on_true_road(env, plan.copy())
    assert evals == 0 and value == warm
    np.testing.assert_allclose(value, _env_rewards(env, plan), rtol=1e-12)
    eps = 1e-6
    for t, i in [(0, 0), (3, 1), (7, 2), (12, 3), (19, 0)]:
        up, down = plan.copy(), plan.copy()
        up[t, i] += eps
        down[t, i] -= eps
        fd = (_window_on_true_road(env, up)[0][0] - _window_on_true_road(env, down)[0][0]) / (
            2 * eps
        )
        np.testing.assert_allclose(grad[t, i], fd, rtol=2e-5, atol=1e-7)


def test_the_window_stops_where_the_episode_does() -> None:
    env = RoadRideEnv(obs_mode="full", episode_seconds=0.2, **C70)
    env.reset(seed=1)
    for _ in range(15):
        env.step(np.zeros(4))
    plan = np.zeros((10, 4))
    (value, *_), grad, _ = _window_on_true_road(env, plan.copy())
    assert np.all(grad[5:] == 0.0) and np.any(grad[:5] != 0.0)  # 5 steps were left
    np.testing.assert_allclose(value, _env_rewards(env, plan[:5]), rtol=1e-12)


def test_a_solve_is_never_worse_than_its_warm_start() -> None:
    env = _env_mid_episode(steps=50, seed=8)
    rng = np.random.default_rng(1)
    for _ in range(5):
        warm = rng.uniform(-1, 1, (30, 4))
        plan = warm.copy()
        (value, warm_value, _, evals), _, _ = _window_on_true_road(env, plan, iterations=6)
        assert evals >= 1 and value > warm_value
        assert np.all(np.abs(plan) <= 1.0)
        np.testing.assert_allclose(value, _env_rewards(env, plan), rtol=1e-12)


def test_horizon_one_finds_the_one_step_optimum_of_a_grid() -> None:
    """Horizon one without preview: the command beats every command of a 9^4 grid."""
    env = _env_mid_episode(steps=40, seed=5)
    grid = np.linspace(-1.0, 1.0, 9)
    best = -np.inf
    for a in itertools.product(grid, repeat=4):
        (value, *_), _, _ = _window_on_true_road(env, np.array([a]))
        best = max(best, value)
    plan = np.zeros((1, 4))
    (value, *_), _, _ = _window_on_true_road(env, plan, iterations=60)
    assert value >= best - 1e-9 * abs(best)


def test_the_batched_solve_equals_single_solves() -> None:
    env3 = RoadRideVectorEnv(3, obs_mode="full", episode_seconds=0.3, **C70, **PREVIEW)
    singles = [RoadRideVectorEnv(1, obs_mode="full", episode_seconds=0.3, **C70, **PREVIEW)
               for _ in range(3)]  # fmt: skip
    mpc = make_agent("preview_mpc", env3, horizon=15, iterations=4)
    obs3, _ = env3.reset(seed=40)
    obs1 = [e.reset(seed=40 + i)[0] for i, e in enumerate(singles)]
    s3, s1 = None, [None] * 3
    for k in range(20):
        start = np.full(3, k == 0)
        a3, s3 = mpc.predict(obs3, s3, start)
        for i in range(3):
            a1, s1[i] = mpc.predict(obs1[i], s1[i], start[i : i + 1])
            np.testing.assert_array_equal(a3[i], a1[0])
            obs1[i] = singles[i].step(a1)[0]
        obs3 = env3.step(a3)[0]
    assert isinstance(s3, PlanState) and s3.step.tolist() == [20, 20, 20]


@pytest.mark.integration
@pytest.mark.parametrize("name", ["preview_mpc", "mpc"])
def test_the_mpc_beats_preview_lqr_on_a_test_road(name: str) -> None:
    env = RoadRideVectorEnv(1, obs_mode="full", **C70, **PREVIEW)
    from roadenv.evaluation.rollout import rollout

    mpc = rollout(make_agent(name, env), env, 0, record=False).metrics["mean_reward"][0]
    lqr = rollout(make_agent("preview_lqr", env), env, 0, record=False).metrics["mean_reward"][0]
    assert mpc > lqr


def test_mpc_remembers_the_front_road_for_the_rear_wheels() -> None:
    """Without the rear preview, the remembered road under the front wheels is the road
    the rear wheels drive: at every remembered distance, the env's own track there."""
    env = RoadRideEnv(obs_mode="full", **C70)
    mpc = make_agent("mpc", env, horizon=5, iterations=1)
    obs, _ = env.reset(seed=2)
    state = None
    for k in range(30):
        action, state = mpc.predict(obs, state, np.array([k == 0]))
        obs, *_ = env.step(action)
    core = env.core
    front = core.pos[0, 0] - core.pos[0, 1] * env.config.dt  # where the last predict saw it
    x = front - state.memory_x[0]
    known = np.isfinite(x)
    assert known.sum() >= 16  # 15 steps of 0.19 m cover the wheelbase
    from roadenv.road.lookup import track_profile

    for side in (0, 1):
        want = track_profile(core.road[0, side], env.config.road_dx, x[known])
        np.testing.assert_allclose(state.memory_z[0, known, side], want, atol=1e-7)


def _invariants(state: np.ndarray, road: np.ndarray, t: np.ndarray) -> np.ndarray:
    """What does not depend on the road's absolute height: pitch, roll, the suspension and
    tyre deflections, the seven rates."""
    deflection = state[:, :3] @ t.T - state[:, 3:7]
    tyre = road - state[:, 3:7]
    return np.concatenate([state[:, 1:3], deflection, tyre, state[:, 7:14]], axis=1)


@pytest.mark.integration
def test_preview_mpc_kf_estimate_converges_from_a_wrong_start() -> None:
    """The Kalman estimate, started 1 cm, 10 mrad and 0.1 m/s off, gives after 1.5 s the
    car's state within 10 % (or 10 um, 10 um/s; 20 urad of roll, whose static part the
    sensors barely observe) of a filter started right."""
    n = 3
    opts = {**C70, **PREVIEW, "episode_seconds": 2.5}

    def run(wrong: bool):
        sensors = RoadRideVectorEnv(n, **opts)
        full = RoadRideVectorEnv(n, obs_mode="full", **opts)
        law = make_agent("preview_mpc_kf", sensors, horizon=5, iterations=1)
        driver = make_agent("preview_lqr", full)
        t = corner_matrix(full.config.vehicle)[:, :3]
        obs_s, _ = sensors.reset(seed=11)
        obs_f, _ = full.reset(seed=11)
        state = None
        err = []
        for k in range(full.config.n_steps):
            _, state = law.predict(obs_s, state, np.full(n, k == 0))
            assert isinstance(state, MPCState)
            if wrong and k == 0:
                state.filter.x[:, :14] += np.r_[0.01, 0.01, np.zeros(5), np.full(7, 0.1)]
            x, _, pz = law.estimate(state.filter.x)
            rear = law.kalman.model.zeta.T
            z = state.filter.x @ rear
            est = _invariants(x, z, t)
            f = obs_f.astype(np.float64)
            true = _invariants(f[:, :14], f[:, 14:18], t)
            err.append(np.abs(est - true).max(axis=0))
            actions, _ = driver.predict(obs_f)
            obs_s, *_ = sensors.step(actions)
            obs_f, *_ = full.step(actions)
        return np.array(err), pz

    err, pz = run(True)
    ref, _ = run(False)
    assert pz.shape[1] == 2
    assert err[1].max() > 0.05  # started far off
    atol = np.full(err.shape[1], 1e-5)
    atol[1] = 2e-5  # roll
    assert np.all(np.abs(err[150:] - ref[150:]) <= atol + 0.1 * np.abs(ref[150:]))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"horizon": 0}, "horizon"),
        ({"iterations": -1}, "iterations"),
        ({"iterations": 1.5}, "iterations"),
        ({"preview": 4.0}, r"preview must be in \[0, 3\] m"),
    ],
)
def test_bad_options_are_refused_before_any_work(kwargs: dict, match: str) -> None:
    env = RoadRideVectorEnv(1, obs_mode="full", **PREVIEW)
    with pytest.raises(ValueError, match=match):
        make_agent("preview_mpc", env, **kwargs)


def test_each_refuses_an_env_without_what_it_reads() -> None:
    with pytest.raises(ValueError, match="obs_mode='full'|obs_mode"):
        make_agent("preview_mpc", make_config(obs_mode="sensors"))
    with pytest.raises(ValueError, match="preview_mpc_kf"):
        make_agent("preview_mpc_kf", make_config(obs_mode="full"))
    with pytest.raises(ValueError, match="speed"):
        make_agent("preview_mpc", make_config(obs_mode="full", speed_kmh=(40, 100)))

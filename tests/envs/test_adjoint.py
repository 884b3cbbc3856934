"""The exact gradient of an episode's reward (roadenv.envs.adjoint) against finite differences.

The forward pass is the env's own kernel: its reward and states equal a RoadRide-v0
episode's to the last bit. The gradient (the discrete adjoint) is checked against
central differences of that same reward along random directions, on episodes that
exercise every part of the model: the Wk filter and every reward term, the damper
lag or none, several sub-steps, bump stops and airborne wheels, an early
termination, a payload and a speed drawn from the seed. Central differences with
eps = 1e-6 agree with an exact derivative to about 1e-9 relative here (truncation
eps^2 and round-off 1e-16 |R| / eps); the tolerance is 1e-6.
"""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from roadenv.comfort.streaming import sos_filter_sample
from roadenv.envs import core as ec
from roadenv.envs.adjoint import EpisodeGradient
from roadenv.envs.config import make_config
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.vehicle import core as vc

RTOL = 1e-6


def _env_episode(config, seed: int, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """Per-step rewards, states and termination of the episode driven through RoadRide-v0."""
    env = RoadRideEnv(config=config)
    env.reset(seed=seed)
    rewards, states = [], [env.unwrapped.core.state[0].copy()]
    for t in range(config.n_steps):
        _, r, term, trunc, _ = env.step(actions[t])
        rewards.append(r)
        states.append(env.unwrapped.core.state[0].copy())
        if term or trunc:
            return np.array(rewards), np.array(states), term
    raise AssertionError("the episode did not end")


def test_forward_is_the_env_episode_to_the_last_bit() -> None:
    cfg = make_config(episode_seconds=1.0, payload_kg=(0.0, 300.0), speed_kmh=(50.0, 90.0))
    actions = np.random.default_rng(0).uniform(-1.2, 1.2, (cfg.n_steps, 4))  # some clipped
    problem = EpisodeGradient(cfg, 17)
    rewards, states, term = _env_episode(cfg, 17, actions)
    total = problem.reward(actions)
    assert problem.steps == len(rewards) and problem.terminated == term
    assert np.array_equal(problem.rewards, rewards)
    assert np.array_equal(problem.states(), states)
    assert total == pytest.approx(rewards.sum(), rel=1e-14, abs=0.0)  # summation order only
    assert problem.reward(actions) == total  # every call starts from the reset state


def _directional_check(cfg, seed: int, actions: np.ndarray, n_dirs: int = 3) -> EpisodeGradient:
    problem = EpisodeGradient(cfg, seed)
    reward, grad = problem.reward_and_gradient(actions)
    assert reward == problem.reward(actions)
    rng = np.random.default_rng(seed)
    eps = 1e-6
    for _ in range(n_dirs):
        v = rng.normal(size=actions.shape)
        fd = (problem.reward(actions + eps * v) - problem.reward(actions - eps * v)) / (2 * eps)
        exact = float(np.sum(grad * v))
        assert abs(exact - fd) <= RTOL * abs(fd), (exact, fd)
    # Single commands, early, middle and late in the episode.
    n = problem.steps
    for t, i in ((0, 0), (n // 2, 1), (n - 2, 2), (n - 1, 3)):
        e = np.zeros_like(actions)
        e[t, i] = 1.0
        fd = (problem.reward(actions + eps * e) - problem.reward(actions - eps * e)) / (2 * eps)
        assert abs(grad[t, i] - fd) <= RTOL * np.abs(grad).max(), (t, i, grad[t, i], fd)
    problem.reward(actions)
    return problem


@pytest.mark.parametrize(
    "options",
    [
        {},  # the default episode: C 70 km/h, lag 15 ms, 2 sub-steps
        {"damper_lag": 0.0, "substeps": 1, "control_hz": 200.0},
        {"payload_kg": (0.0, 300.0), "speed_kmh": (40.0, 120.0), "substeps": 3},
    ],
)
def test_gradient_matches_finite_differences(options: dict) -> None:
    cfg = make_config(episode_seconds=1.0, **options)
    actions = np.random.default_rng(1).uniform(-0.9, 0.9, (cfg.n_steps, 4))
    _directional_check(cfg, 3, actions)


def test_gradient_with_bump_stops_and_airborne_wheels() -> None:
    # Soft dampers on a D road at 100 km/h: wheels hit the bump stops and leave the road.
    cfg = make_config(road_class="D", speed_kmh=100.0, episode_seconds=2.0)
    actions = np.random.default_rng(2).uniform(-0.95, -0.8, (cfg.n_steps, 4))
    problem = _directional_check(cfg, 0, actions)
    out = problem._rec_out[: problem.steps]
    bump = out[:, vc.OUT_BUMP_FORCE : vc.OUT_BUMP_FORCE + 4] != 0.0
    tyre = out[:, vc.OUT_TYRE_FORCE : vc.OUT_TYRE_FORCE + 4]
    assert bump.sum() >= 10 and (tyre <= -cfg.vehicle.static_tyre_load).sum() >= 10
    assert not problem.terminated


def test_gradient_of_a_terminated_episode_stops_at_its_end() -> None:
    cfg = make_config(road_class="D", speed_kmh=100.0, episode_seconds=2.0)
    actions = np.random.default_rng(4).uniform(-0.99, -0.97, (cfg.n_steps, 4))
    problem = _directional_check(cfg, 5, actions)
    assert problem.terminated and problem.steps < cfg.n_steps
    _, grad = problem.reward_and_gradient(actions)
    assert np.all(grad[problem.steps :] == 0.0)
    assert np.all(np.any(grad[: problem.steps] != 0.0, axis=1))


def test_actions_outside_the_box_have_zero_gradient() -> None:
    cfg = make_config(episode_seconds=0.2)
    actions = np.zeros((cfg.n_steps, 4))
    actions[3, 1] = 1.5
    actions[7, 2] = -2.0
    _, grad = EpisodeGradient(cfg, 0).reward_and_gradient(actions)
    assert grad[3, 1] == 0.0 and grad[7, 2] == 0.0 and np.all(grad[:3] != 0.0)


@nb.njit
def _reward_of(
    state, pos, wk, cnt, params, opts, k, sos, road, c_act, out, obs, terms, flags, noise, scale
):  # type: ignore[no-untyped-def]  # noqa: E501
    ec._end_of_step(
        0, state, pos, wk, cnt, params, opts, k, sos, road, c_act, out, obs, terms, flags,
        noise, scale,
    )  # fmt: skip
    return terms[0, ec.T_REWARD]


def test_reward_gradient_matches_end_of_step() -> None:
    core = ec.RideCore(make_config(), 1)
    core.rngs[0] = np.random.default_rng(9)
    core.reset()
    rng = np.random.default_rng(9)
    for _ in range(60):  # a filter state and signals from a real episode
        core.step(rng.uniform(-1.0, 1.0, (1, 4)))

    def reward(out_row: np.ndarray, roll: float) -> float:
        state = core.state.copy()
        state[0, vc.STATE_ROLL] = roll
        return _reward_of(
            state, core.pos.copy(), core.wk.copy(), core.counters.copy(), core.params,
            core._opts, core._k, core._sos, core.road, core.c_act.copy(), out_row[None, :].copy(),
            core.obs.copy(), core.terms.copy(), core.flags.copy(), core.noise.copy(), core._scale,
        )  # fmt: skip

    out0 = core.out[0].copy()
    roll0 = float(core.state[0, vc.STATE_ROLL])
    # reward() filters out0's heave acceleration from the current filter state: its a_w.
    aw = sos_filter_sample(core._sos, core.wk.copy(), 0, out0[vc.OUT_HEAVE_ACC])
    g = np.empty(ec.N_GRAD)
    ec.reward_gradient(
        aw, roll0, out0[vc.OUT_TYRE_FORCE : vc.OUT_TYRE_FORCE + 4],
        out0[vc.OUT_DEFLECTION : vc.OUT_DEFLECTION + 4], core.params[0], core._opts, core._k, g,
    )  # fmt: skip
    assert np.all(g != 0.0)
    # d a_w / d acc = product of the sections' b0 (y = b0 x + s0, in cascade).
    daw = float(np.prod(core._sos[:, 0]))
    checks = [(vc.OUT_HEAVE_ACC, g[ec.G_AW] * daw, 1e-4)]
    checks += [(vc.OUT_TYRE_FORCE + i, g[ec.G_TYRE + i], 1.0) for i in range(4)]
    checks += [(vc.OUT_DEFLECTION + i, g[ec.G_DEFLECTION + i], 1e-5) for i in range(4)]
    for col, exact, eps in checks:
        up, down = out0.copy(), out0.copy()
        up[col] += eps
        down[col] -= eps
        fd = (reward(up, roll0) - reward(down, roll0)) / (2 * eps)
        assert abs(exact - fd) <= 1e-6 * abs(fd), (col, exact, fd)
    fd = (reward(out0, roll0 + 1e-7) - reward(out0, roll0 - 1e-7)) / 2e-7
    assert abs(g[ec.G_ROLL] - fd) <= 1e-6 * abs(fd)


def test_bad_input_is_refused() -> None:
    cfg = make_config(episode_seconds=0.1)
    problem = EpisodeGradient(cfg, 0)
    with pytest.raises(ValueError, match=r"shape \(10, 4\)"):
        problem.reward(np.zeros((4, 10)))
    with pytest.raises(ValueError, match="finite"):
        problem.reward_and_gradient(np.full((10, 4), np.nan))
    with pytest.raises(TypeError, match="RideConfig"):
        EpisodeGradient({"road_class": "C"}, 0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="seed"):
        EpisodeGradient(cfg, -1)

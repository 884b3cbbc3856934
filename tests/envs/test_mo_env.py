"""MORoadRide-v0: the vector reward, MO-Gymnasium's wrappers on it, and the scalar reward back.

The claim: each component is minus one term of RoadRide-v0's reward before its weight,
and ``LinearReward`` with the env's weights gives RoadRide-v0's scalar reward step for
step. The two differ only in rounding: the kernel applies a weight inside a product
(``w * 0.25 * x / ref^2``) and sums in its own order, ``numpy.dot`` multiplies after
and sums in BLAS's, so the tests allow 4 ulp of the magnitude (in practice most steps
agree bit for bit and the rest by one ulp).
"""

from __future__ import annotations

import gymnasium as gym
import mo_gymnasium as mo_gym
import numpy as np
import pytest
from mo_gymnasium.wrappers import LinearReward
from mo_gymnasium.wrappers.vector import MORecordEpisodeStatistics, MOSyncVectorEnv

import roadenv
from roadenv.envs import core as ec
from roadenv.envs.mo_env import OBJECTIVES, MORoadRideEnv, vector_reward
from roadenv.envs.ride_env import RoadRideEnv

SHORT = {"episode_seconds": 0.5}


def _ulps(x: float) -> float:
    return 4.0 * np.spacing(abs(x))


def _scalar_and_linear(seed: int, actions: np.ndarray, **options: object):
    ref = RoadRideEnv(**options)
    env = mo_gym.make(roadenv.MO_ENV_ID, **options)
    lin = LinearReward(env, weight=env.unwrapped.reward_weights)
    ref.reset(seed=seed)
    lin.reset(seed=seed)
    for a in actions:
        o1, r1, te1, tr1, info1 = ref.step(a)
        o2, r2, te2, tr2, info2 = lin.step(a)
        yield (o1, r1, te1, tr1, info1), (o2, r2, te2, tr2, info2)
        if te1 or tr1:
            return


def test_spaces_and_conventions() -> None:
    env = mo_gym.make(roadenv.MO_ENV_ID)
    u = env.unwrapped
    assert isinstance(u, MORoadRideEnv) and u.reward_dim == 5
    assert u.reward_space == gym.spaces.Box(-np.inf, 0.0, (5,), np.float64)
    assert u.objective_names == OBJECTIVES == ("comfort", "roll", "tyre", "travel", "bump")
    np.testing.assert_array_equal(u.reward_weights, [0.5, 0.1, 0.3, 0.1, 1.0])
    assert u.observation_space == RoadRideEnv().observation_space
    env.reset(seed=0)
    _, r, *_ = env.step(np.zeros(4, dtype=np.float32))
    assert r.shape == (5,) and r.dtype == np.float64 and u.reward_space.contains(r)
    # The config keeps the given weights (controllers bound to the env see them).
    env = gym.make(roadenv.MO_ENV_ID, reward={"tyre": 0.55})
    assert env.unwrapped.config.reward.tyre == 0.55
    np.testing.assert_array_equal(env.unwrapped.reward_weights, [0.5, 0.1, 0.55, 0.1, 1.0])


def test_components_are_the_unweighted_terms() -> None:
    # Non-default weights: each component times its weight is RoadRide-v0's term.
    weights = {"comfort": 0.7, "roll": 0.25, "tyre": 0.05, "travel": 0.4, "bump": 2.0}
    actions = np.random.default_rng(2).uniform(-1, 1, (50, 4)).astype(np.float32)
    ref = RoadRideEnv(reward=weights, **SHORT)
    env = MORoadRideEnv(reward=weights, **SHORT)
    ref.reset(seed=4)
    env.reset(seed=4)
    for a in actions:
        o1, _, te1, tr1, info1 = ref.step(a)
        o2, vec, te2, tr2, info2 = env.step(a)
        np.testing.assert_array_equal(o1, o2)
        assert (te1, tr1) == (te2, tr2)
        for k, name in enumerate(OBJECTIVES):
            # The kernel applies the weight inside its product (w * 0.25 * x / ref^2 for
            # tyre and travel): equal to the rounding of that product.
            term = info1[f"reward_{name}"]
            assert abs(weights[name] * -vec[k] - term) <= _ulps(term), name
            assert -vec[k] == info2[f"reward_{name}"], name


def test_linear_reward_with_default_weights_is_the_scalar_reward() -> None:
    actions = np.random.default_rng(0).uniform(-1.2, 1.2, (200, 4)).astype(np.float32)
    n = 0
    for (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) in _scalar_and_linear(7, actions, **SHORT):
        np.testing.assert_array_equal(o1, o2)
        assert (te1, tr1) == (te2, tr2)
        terms = sum(abs(i1[f"reward_{k}"]) for k in OBJECTIVES)
        assert abs(r2 - r1) <= _ulps(terms), (n, r1, r2)
        np.testing.assert_array_equal(i2["vector_reward"], vector_reward(_terms_row(i2)))
        n += 1
    assert n == 50  # the whole episode, to its truncation


def _terms_row(info: dict) -> np.ndarray:
    row = np.zeros(ec.N_TERMS)
    for name, col in zip(
        (*OBJECTIVES, "terminal"),
        (ec.T_COMFORT, ec.T_ROLL, ec.T_TYRE, ec.T_TRAVEL, ec.T_BUMP, ec.T_TERMINAL),
        strict=True,
    ):
        row[col] = info[f"reward_{name}"]
    return row


def test_terminal_penalty_in_every_continuous_objective() -> None:
    # Rough road, fast, hard dampers, a short lift-off limit: the episode terminates.
    opts = {"road_class": "H", "speed_kmh": 120.0, "liftoff_seconds": 0.05}
    actions = np.ones((1000, 4), dtype=np.float32)
    *_, last = _scalar_and_linear(0, actions, **opts)
    (_, r1, te1, _, i1), (_, r2, te2, _, i2) = last
    assert te1 and te2
    steps = i1["reward_terminal"] / ec.TERMINAL_PENALTY_PER_STEP
    assert steps > 0
    vec = i2["vector_reward"]
    raw = np.array([i2[f"reward_{k}"] for k in OBJECTIVES])
    penalty = i2["reward_terminal"]
    assert penalty == i1["reward_terminal"]
    np.testing.assert_array_equal(vec, -(raw + penalty * np.array([1, 1, 1, 1, 0])))
    # The default continuous weights sum to 1 (to rounding), so the scalarised penalty is
    # RoadRide-v0's, and the terminating step's rewards agree.
    assert abs(r2 - r1) <= _ulps(abs(r1))


def test_mo_gymnasium_vector_env_and_statistics() -> None:
    n = 2
    venv = MOSyncVectorEnv([lambda: MORoadRideEnv(**SHORT) for _ in range(n)])
    venv = MORecordEpisodeStatistics(venv, gamma=1.0)
    venv.reset(seed=1)
    total = np.zeros((n, 5), dtype=np.float32)  # the wrapper sums in float32
    for _ in range(50):
        _, r, te, tr, info = venv.step(np.zeros((n, 4), dtype=np.float32))
        assert r.shape == (n, 5)
        total += r
    assert (te | tr).all()
    # The wrapper's episode return is the sum of the reward vectors, per objective.
    np.testing.assert_array_equal(info["episode"]["r"], total)
    assert np.all(total[:, :4] < 0)


@pytest.mark.parametrize("w", [[1, 0, 0, 0, 0], [0, 0, 1, 0, 0]])
def test_linear_reward_selects_one_objective(w: list[float]) -> None:
    env = LinearReward(MORoadRideEnv(**SHORT), weight=np.array(w, dtype=np.float64))
    env.reset(seed=0)
    _, r, *_, info = env.step(np.zeros(4, dtype=np.float32))
    assert r == info["vector_reward"][int(np.argmax(w))]


def test_mo_gymnasium_reward_wrappers_act_on_one_objective() -> None:
    from mo_gymnasium.wrappers import MOClipReward, MONormalizeReward

    a = np.full(4, 0.5, dtype=np.float32)
    raw = MORoadRideEnv(**SHORT)
    clipped = MOClipReward(MORoadRideEnv(**SHORT), idx=2, min_r=-0.5, max_r=0.0)
    normed = MONormalizeReward(MORoadRideEnv(**SHORT), idx=0)
    for env in (raw, clipped, normed):
        env.reset(seed=9)
    for _ in range(20):
        r = raw.step(a)[1]
        rc = clipped.step(a)[1]
        rn = normed.step(a)[1]
        # Only the wrapped objective changes.
        np.testing.assert_array_equal(np.delete(rc, 2), np.delete(r, 2))
        assert rc[2] == np.clip(r[2], -0.5, 0.0)
        np.testing.assert_array_equal(rn[1:], r[1:])

"""The oracle (non-causal semi-active optimum): its guarantees, its replay, the gap closed."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import roadenv  # noqa: F401  (registers RoadRide-v0)
from agents import default_env_options, make_agent
from roadenv.envs.config import make_config
from roadenv.evaluation import (
    Oracle,
    evaluate,
    gap_closed,
    rollout,
    solve_oracle,
    summarize,
    to_dict,
    to_markdown,
)
from roadenv.evaluation.oracle import ReplayPolicy, record_actions
from roadenv.evaluation.results import ConditionResult, EvaluationResult
from roadenv.evaluation.rollout import METRICS, env_for

TEST_ROAD = 24601  # an evaluation seed (not a tuning seed)
SHORT = make_config(road_class="C", speed_kmh=70.0, episode_seconds=3.0)


@pytest.fixture(scope="module")
def oracle_on_test_road():
    return solve_oracle(SHORT, TEST_ROAD, warm_start="lqr", maxiter=40)


def _lqr_mean_reward(seed: int) -> float:
    """lqr's reward per step on road ``seed`` of SHORT, driven by the harness's rollout."""
    env = env_for(1, {"episode_seconds": 3.0, "obs_mode": "full"})
    lqr = make_agent("lqr", env)
    return float(rollout(lqr, env, seed, record=False).metrics["mean_reward"][0])


def test_oracle_starts_from_lqr_and_beats_it(oracle_on_test_road) -> None:
    res = oracle_on_test_road
    lqr = _lqr_mean_reward(TEST_ROAD)
    assert res.warm_start_mean_reward == pytest.approx(lqr, rel=1e-12)  # lqr's own episode
    assert res.mean_reward > res.warm_start_mean_reward
    # Far better, not by a hair: the oracle knows the road (about -0.4 against lqr's -0.8).
    assert res.mean_reward - lqr > 0.2 * abs(lqr)
    assert res.actions.shape == (SHORT.n_steps, 4) and res.actions.dtype == np.float32
    assert np.all(np.abs(res.actions) <= 1.0)
    assert res.iterations <= 40 and res.evaluations >= res.iterations and res.seconds > 0.0


@pytest.mark.integration
def test_oracle_beats_preview_lqr_from_its_commands() -> None:
    """Started from the best causal law with the same preview, the oracle improves on it."""
    res = solve_oracle(SHORT, TEST_ROAD, warm_start="preview_lqr", maxiter=25)
    env = env_for(1, {"episode_seconds": 3.0, **default_env_options("preview_lqr")})
    law = make_agent("preview_lqr", env)
    ref = float(rollout(law, env, TEST_ROAD, record=False).metrics["mean_reward"][0])
    assert res.warm_start_mean_reward == pytest.approx(ref, rel=1e-12)
    assert res.mean_reward > ref + 0.05 * abs(ref)


def test_oracle_is_never_worse_than_its_warm_start(oracle_on_test_road) -> None:
    # Started from its own (local) optimum it cannot improve much, and must not lose.
    again = solve_oracle(SHORT, TEST_ROAD, warm_start=oracle_on_test_road.actions, maxiter=5)
    assert again.warm_start_reward == oracle_on_test_road.reward
    assert again.reward >= again.warm_start_reward
    # From a poor start (soft dampers) and a single iteration: still never worse.
    soft = np.full((SHORT.n_steps, 4), -1.0, dtype=np.float32)
    one = solve_oracle(SHORT, TEST_ROAD, warm_start=soft, maxiter=1)
    assert one.reward >= one.warm_start_reward


def test_replaying_the_commands_reproduces_the_reward(oracle_on_test_road) -> None:
    res = oracle_on_test_road
    env = gym.make("RoadRide-v0", road_class="C", speed_kmh=70.0, episode_seconds=3.0)
    env.reset(seed=TEST_ROAD)
    total, steps = 0.0, 0
    for a in res.actions:
        _, r, term, trunc, _ = env.step(a)
        total, steps = total + r, steps + 1
        if term or trunc:
            break
    assert steps == res.steps
    assert total == pytest.approx(res.reward, rel=1e-12)


def test_record_actions_is_the_agents_episode() -> None:
    cfg = make_config(SHORT, obs_mode="full")
    lqr = make_agent("lqr", cfg)
    actions = record_actions(lqr, cfg, TEST_ROAD)
    replay = ReplayPolicy(actions[None])
    env = env_for(1, {"episode_seconds": 3.0, "obs_mode": "full"})
    a = rollout(lqr, env, TEST_ROAD, record=False).metrics["mean_reward"]
    b = rollout(replay, env, TEST_ROAD, record=False).metrics["mean_reward"]
    assert a[0] == b[0]


def test_gap_closed_definition() -> None:
    assert gap_closed(-0.8, -1.0, -0.5) == pytest.approx(0.4)
    assert gap_closed(-1.0, -1.0, -0.5) == 0.0 and gap_closed(-0.5, -1.0, -0.5) == 1.0
    assert gap_closed(-1.2, -1.0, -0.5) == pytest.approx(-0.4)  # worse than passive
    assert math.isnan(gap_closed(-0.8, -1.0, -1.0))  # no gap to close
    # Through the result: means over the episodes of each agent.
    rewards = {
        "passive": np.array([-1.1, -0.9]),
        "lqr": np.array([-0.85, -0.75]),
        "oracle": np.array([-0.65, -0.35]),
    }
    cond = ConditionResult(road_class="C", speed_kmh=70.0)
    for name, r in rewards.items():
        cond.per_episode[name] = {m: r if m == "mean_reward" else np.zeros(2) for m in METRICS}
        ref = None if name == "passive" else cond.per_episode["passive"]
        cond.stats[name] = {
            m: summarize(cond.per_episode[name][m], None if ref is None else ref[m])
            for m in METRICS
        }
    cond.active_bound_reward = -0.25
    res = EvaluationResult([cond], list(rewards), 2, 0, {}, {n: {} for n in rewards})
    assert res.gap_closed(0, "lqr") is None  # without an oracle
    res.oracle = "oracle"
    res.agent_info["oracle"] = {"gains": {"warm_start": "lqr", "maxiter": 3}}
    assert res.gap_closed(0, "lqr") == pytest.approx(0.4)
    doc = to_dict(res)["conditions"][0]
    assert doc["agents"]["lqr"]["gap_closed"] == pytest.approx(0.4)
    assert doc["agents"]["passive"]["gap_closed"] == 0.0
    assert doc["agents"]["oracle"]["gap_closed"] == 1.0
    assert doc["active_bound_reward"] == -0.25
    md = to_markdown(res)
    lqr_row = next(line for line in md.splitlines() if line.startswith("| lqr |"))
    assert "gap closed |" in md and lqr_row.endswith("| 0.400 |")
    assert "Active limit (optimal active control, linear model): -0.250 reward/step" in md


@pytest.fixture(scope="module")
def evaluated():
    """lqr and the oracle on 2 roads of two conditions, with a stand-in active limit."""
    calls = []

    def stand_in(road_class: str, speed_kmh: float, config) -> float:
        calls.append((road_class, speed_kmh, config.road_class, config.speed_kmh))
        return -0.01 * speed_kmh  # any function of the condition

    res = evaluate(
        {"lqr": make_agent("lqr", make_config(obs_mode="full")), "oracle": Oracle(maxiter=10)},
        episodes=2,
        seed=TEST_ROAD,
        conditions=[("C", 70.0), ("B", 100.0)],
        env_options={"episode_seconds": 1.0},
        progress=False,
        active_bound=stand_in,
    )
    return res, calls


def test_harness_solves_and_replays_the_oracle(evaluated) -> None:
    res, calls = evaluated
    assert res.oracle == "oracle" and res.agents == ["passive", "lqr", "oracle"]
    assert calls == [("C", 70.0, "C", 70.0), ("B", 100.0, "B", 100.0)]
    for i, cond in enumerate(res.conditions):
        assert cond.active_bound_reward == pytest.approx(-0.01 * cond.speed_kmh)
        assert [o.seed for o in cond.oracle] == [TEST_ROAD, TEST_ROAD + 1]
        solved = np.array([o.mean_reward for o in cond.oracle])
        np.testing.assert_allclose(cond.per_episode["oracle"]["mean_reward"], solved, rtol=1e-12)
        lqr = cond.per_episode["lqr"]["mean_reward"]
        warm = np.array([o.warm_start_mean_reward for o in cond.oracle])
        np.testing.assert_allclose(warm, lqr, rtol=1e-12)  # lqr's own episodes
        assert np.all(solved >= lqr)
        r = {a: cond.per_episode[a]["mean_reward"].mean() for a in res.agents}
        expected = (r["lqr"] - r["passive"]) / (r["oracle"] - r["passive"])
        assert res.gap_closed(i, "lqr") == pytest.approx(expected, rel=1e-12)
        assert cond.roads_match


def test_reward_figure_draws_the_oracle_and_the_active_limit(evaluated) -> None:
    from roadenv.evaluation.figures import plot_reward_per_step

    res, _ = evaluated
    fig = plot_reward_per_step(res)
    for ax, cond in zip(fig.axes, res.conditions, strict=True):
        hlines = {
            round(float(line.get_ydata()[0]), 12)
            for line in ax.lines
            if line.get_linestyle() in ("--", ":")
        }
        r_oracle = cond.stats["oracle"]["mean_reward"].mean
        assert hlines == {round(r_oracle, 12), round(cond.active_bound_reward, 12)}
        points = sorted(
            round(float(y), 12)
            for line in ax.lines
            if line.get_marker() == "o"
            for y in line.get_ydata()
        )
        assert points == sorted(
            round(cond.stats[a]["mean_reward"].mean, 12) for a in ("passive", "lqr")
        )


def test_bad_oracle_arguments_fail_before_work() -> None:
    with pytest.raises(ValueError, match="unknown agent 'lqx'"):
        Oracle(warm_start="lqx")
    with pytest.raises(ValueError, match="maxiter"):
        Oracle(maxiter=0)
    with pytest.raises(ValueError, match="predict"):
        Oracle(warm_start=object())
    with pytest.raises(ValueError, match="at most one oracle"):
        evaluate({"o1": Oracle(), "o2": Oracle()}, episodes=1, seed=TEST_ROAD, progress=False)
    with pytest.raises(ValueError, match="active_bound"):
        evaluate({}, episodes=1, seed=TEST_ROAD, progress=False, active_bound=-0.2)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"shape \(300, 4\)"):
        solve_oracle(SHORT, TEST_ROAD, warm_start=np.zeros((10, 4)))
    with pytest.raises(ValueError, match="control_hz"):
        fast = make_agent("lqr", make_config(obs_mode="full", control_hz=200.0))
        solve_oracle(SHORT, TEST_ROAD, warm_start=fast)
    with pytest.raises(ValueError, match="batch"):
        ReplayPolicy(np.zeros((2, 5, 4))).predict(np.zeros((3, 22)))

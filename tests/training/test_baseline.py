"""The input-driven reward baseline (roadenv.training.baseline).

What must hold: the shadow core sees the training roads exactly (a zero residual, which
is the law, earns a shaped reward of exactly zero, through episode ends and new roads,
and early terminations keep the roads in step); the subtracted amount never depends on
the policy's actions; the monitored episodes keep the true reward; a fresh and a
resumed run train on it; bad specs are refused.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

from agents.residual import ResidualBase
from roadenv import make_sb3_vec_env
from roadenv.training.baseline import LawBaselineVecEnv
from roadenv.training.presets import ResidualPreset, get_preset
from roadenv.training.residual import ResidualVecEnv

# Short episodes, so that the tests cross episode ends (autoreset, new roads) quickly.
SHORT = {"preview_points": 4, "preview_distance": 1.0, "preview_rear": True, "episode_seconds": 0.5}
LAW = "preview_lqr_kf"


def _stack(n: int, seed: int) -> tuple[LawBaselineVecEnv, VecMonitor]:
    inner, base = _law_env(n, seed)
    monitored = VecMonitor(ResidualVecEnv(inner, base))
    return LawBaselineVecEnv(monitored, base), monitored


def _law_env(n: int, seed: int) -> tuple[object, ResidualBase]:
    inner = make_sb3_vec_env(n, seed=seed, monitor=False, **SHORT)
    return inner, ResidualBase(LAW, inner, scale=0.5)


def test_the_law_itself_earns_exactly_zero_through_new_roads() -> None:
    env, _ = _stack(3, seed=4)
    env.reset()
    ends = 0
    for _ in range(130):  # 2.6 episodes of 50 steps: two rounds of new roads
        _, shaped, done, _ = env.step(np.zeros((3, 4), dtype=np.float32))
        np.testing.assert_array_equal(shaped, np.zeros(3, dtype=np.float32))
        ends += int(done.sum())
    assert ends == 6
    np.testing.assert_array_equal(env.shadow.road, env.unwrapped.core.road)


def test_a_law_scheduled_on_the_speed_earns_exactly_zero_too() -> None:
    """The shadow copies a scheduled law's memory (its designs, per env) with the core."""
    drawn = {**SHORT, "speed_kmh": (60.0, 70.0), "observe_speed": True}
    inner = make_sb3_vec_env(4, seed=6, monitor=False, **drawn)
    base = ResidualBase(LAW, inner, scale=0.5, observe="change")
    env = LawBaselineVecEnv(VecMonitor(ResidualVecEnv(inner, base)), base)
    env.reset()
    for _ in range(110):  # crosses two episode ends, new speeds and designs
        _, shaped, _, _ = env.step(np.zeros((4, 4), dtype=np.float32))
        np.testing.assert_array_equal(shaped, np.zeros(4, dtype=np.float32))


def test_the_subtracted_reward_does_not_depend_on_the_actions() -> None:
    """Two policies on the same roads: true minus shaped reward is the same sequence."""
    rng = np.random.default_rng(0)
    subtracted = []
    for actions in (np.zeros((130, 2, 4)), rng.uniform(-1, 1, (130, 2, 4))):
        env, _ = _stack(2, seed=9)
        env.reset()
        rows = []
        for a in actions:
            env.step_async(a.astype(np.float32))
            _, true, done, _ = env.venv.step_wait()  # the monitored (true) reward
            shaped = env._shaped(true, done)
            rows.append(true - shaped)
        subtracted.append(np.array(rows))
    np.testing.assert_allclose(subtracted[1], subtracted[0], rtol=0, atol=1e-6)
    assert np.all(subtracted[0] < 0)  # the law's reward: minus a cost


def test_the_monitor_logs_the_true_reward() -> None:
    env, _ = _stack(2, seed=1)
    plain = VecMonitor(ResidualVecEnv(*_law_env(2, seed=1)))
    env.reset()
    plain.reset()
    rng = np.random.default_rng(3)
    for _ in range(60):
        a = rng.uniform(-1, 1, (2, 4)).astype(np.float32)
        _, _, done, info = env.step(a)
        _, _, done_p, info_p = plain.step(a)
        for i in np.flatnonzero(done):
            assert done_p[i]
            assert info[i]["episode"]["r"] == pytest.approx(info_p[i]["episode"]["r"], abs=1e-9)


def test_bad_specs_are_refused() -> None:
    fast = get_preset("ppo-fast")
    with pytest.raises(ValueError, match="residual must be a ResidualPreset or None"):
        dataclasses.replace(fast, residual=LAW)
    with pytest.raises(ValueError, match="residual.baseline must be true or false"):
        ResidualPreset(LAW, baseline="yes")  # type: ignore[arg-type]
    inner, base = _law_env(1, seed=0)
    foreign = DummyVecEnv([lambda: __import__("gymnasium").make("RoadRide-v0", **SHORT)])
    with pytest.raises(TypeError, match="needs the native RoadRide-v0 SB3 VecEnv"):
        LawBaselineVecEnv(foreign, base)
    with pytest.raises(RuntimeError, match="reset"):
        LawBaselineVecEnv(VecMonitor(inner), base).step_async(np.zeros((1, 4), np.float32))


@pytest.mark.integration
def test_a_baseline_run_trains_logs_true_rewards_and_resumes(tmp_path) -> None:
    """Through train(): the episodes it logs carry the true reward (about the law's,
    not the shaped one near 0), and a resumed run goes on with the baseline."""
    import csv

    from roadenv.training import RunOptions, make_train_config, train

    preset = dataclasses.replace(
        get_preset("ppo-fast"),
        name="ppo-baseline-test",
        residual=ResidualPreset(LAW, 0.5, observe="change", baseline=True),
        env=SHORT,
    )
    cfg = make_train_config("ppo", "ppo-fast", timesteps=1024, n_envs=4)
    cfg = dataclasses.replace(cfg, preset=preset, env_kwargs=dict(SHORT))
    quiet = RunOptions(eval_episodes=0, progress_bar=False, checkpoint_freq=0)
    run = tmp_path / "run"
    train(cfg, quiet, run)
    res = train(dataclasses.replace(cfg, timesteps=2048), quiet, run, resume=True)
    assert res.num_timesteps == 2048 and res.session_timesteps == 1024
    # The env a fresh run and a resumed one (restored RNG streams) train on.
    from roadenv.training.run import _base_env, env_rng_states, make_training_env

    fresh = make_training_env(cfg)
    assert isinstance(fresh.venv, LawBaselineVecEnv)
    assert isinstance(_base_env(cfg, env_rng_states(fresh)), LawBaselineVecEnv)
    rows = list(csv.DictReader((run / "episodes.csv").open()))
    per_step = np.array([float(r["reward_per_step"]) for r in rows])
    assert len(rows) >= 2048 // 50 - 4  # 50-step episodes (those in progress at the stop restart)
    assert np.all(per_step < -0.2), per_step  # the true reward: the shaped one is near 0


def test_the_shadow_keeps_the_roads_through_early_terminations() -> None:
    """Class E at 100 km/h with a residual of +-2 driving the dampers to their ends:
    the training env's episodes end early (wheels lift off), the law's do not, and the
    shadow still resets with them and draws the same roads, step for step."""
    from roadenv.envs import core as ec

    rough = {**SHORT, "episode_seconds": 2.0, "road_class": "E", "speed_kmh": 100.0}
    inner = make_sb3_vec_env(4, seed=3, monitor=False, **rough)
    base = ResidualBase(LAW, inner, scale=2.0)
    env = LawBaselineVecEnv(VecMonitor(ResidualVecEnv(inner, base)), base)
    env.reset()
    rng = np.random.default_rng(0)
    early = 0
    for _ in range(600):
        _, _, done, info = env.step(rng.choice([-1.0, 1.0], size=(4, 4)).astype(np.float32))
        early += sum(not info[i]["TimeLimit.truncated"] for i in np.flatnonzero(done))
        steps = (env.shadow.counters[:, ec.K_STEP], inner.core.counters[:, ec.K_STEP])
        np.testing.assert_array_equal(*steps)
        np.testing.assert_array_equal(env.shadow.road, inner.core.road)
        np.testing.assert_array_equal(env.shadow.start, inner.core.start)
    assert early >= 3

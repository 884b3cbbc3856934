"""Action repeat (roadenv.training.repeat): the network acts every k control steps.

What must hold: one step of the wrapper is k steps of the env below with the action
held and the rewards summed, and it stops where an episode ends; a saved run with an
action repeat drives an env as it was trained, step for step, with a residual's law
acting at every step; bad values are refused before any work.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from agents import load_policy
from agents.policy import PolicyState, SB3Policy
from roadenv import make_sb3_vec_env
from roadenv.rundir import RunDirError, action_repeat_of
from roadenv.training import RunOptions, make_train_config, train
from roadenv.training.presets import (
    ResidualPreset,
    get_preset,
    preset_from_dict,
    preset_to_dict,
)
from roadenv.training.repeat import ActionRepeatVecEnv

PREVIEW = {"preview_points": 4, "preview_distance": 1.0, "preview_rear": True}
SHORT = {**PREVIEW, "episode_seconds": 0.5}  # 50-step episodes


def test_a_step_is_k_env_steps_with_the_action_held() -> None:
    n, k = 3, 4
    plain = make_sb3_vec_env(n, seed=7, monitor=False, **SHORT)
    wrapped = ActionRepeatVecEnv(make_sb3_vec_env(n, seed=7, monitor=False, **SHORT), k)
    np.testing.assert_array_equal(wrapped.reset(), plain.reset())
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(30):  # 120 env steps: episodes end at 50 and 100
        a = rng.uniform(-1, 1, (n, 4)).astype(np.float32)
        total, taken = np.zeros(n), 0
        for _ in range(k):
            obs, rew, done, infos = plain.step(a)
            total, taken = total + rew, taken + 1
            if done.any():
                break
        assert taken == k or done.any()
        obs_w, rew_w, done_w, infos_w = wrapped.step(a)
        np.testing.assert_array_equal(obs_w, obs)
        np.testing.assert_allclose(rew_w, total, rtol=1e-6)
        assert rew_w.dtype == np.float32
        np.testing.assert_array_equal(done_w, done)
        for i in np.flatnonzero(done):
            ends += 1
            np.testing.assert_array_equal(
                infos_w[i]["terminal_observation"], infos[i]["terminal_observation"]
            )
    assert ends == 2 * n


def test_a_decision_ends_where_an_episode_ends() -> None:
    # 50-step episodes and k = 3: the 17th decision is cut to 2 steps.
    wrapped = ActionRepeatVecEnv(make_sb3_vec_env(2, seed=0, monitor=False, **SHORT), 3)
    wrapped.reset()
    a = np.zeros((2, 4), dtype=np.float32)
    steps = [0]
    core = wrapped.unwrapped.core
    for _ in range(17):
        _, _, done, _ = wrapped.step(a)
        steps.append(int(core.counters[0, 0]))
    assert done.all()
    assert steps[-2] == 48  # 16 whole decisions; the 17th stops at the episode's end


@pytest.mark.parametrize("value", [0, 101, 2.0, True, "2"])
def test_a_bad_action_repeat_is_refused(value: object) -> None:
    with pytest.raises(ValueError, match=r"action_repeat must be an integer in \[1, 100\]"):
        dataclasses.replace(get_preset("sac-fast"), action_repeat=value)
    with pytest.raises(ValueError, match="action_repeat"):
        ActionRepeatVecEnv(make_sb3_vec_env(1, monitor=False), value)  # type: ignore[arg-type]
    with pytest.raises(RunDirError, match="hyperparameters.action_repeat"):
        action_repeat_of({"hyperparameters": {"action_repeat": value}})


def test_a_frame_stack_with_an_action_repeat_is_refused() -> None:
    with pytest.raises(ValueError, match="action_repeat 2 and frame_stack 3"):
        dataclasses.replace(get_preset("ppo-fast"), action_repeat=2, frame_stack=3)


def test_the_field_round_trips_and_old_runs_read_as_one() -> None:
    p = dataclasses.replace(get_preset("sac-fast"), action_repeat=4)
    assert preset_from_dict("sac", preset_to_dict(p)) == p
    assert action_repeat_of({"hyperparameters": {}}) == 1


def _config(algo: str, k: int, residual: bool):  # type: ignore[no-untyped-def]
    extra = {"residual": ResidualPreset("preview_lqr_kf", 0.5)} if residual else {}
    preset = dataclasses.replace(
        get_preset(f"{algo}-fast"), name="repeat-test", action_repeat=k, env=dict(SHORT), **extra
    )
    cfg = make_train_config(algo, f"{algo}-fast", timesteps=256, n_envs=4)
    if algo == "sac":
        preset = dataclasses.replace(preset, learning_starts=64)
    return dataclasses.replace(cfg, preset=preset, env_kwargs=dict(SHORT))


@pytest.mark.integration
@pytest.mark.parametrize(
    ("algo", "residual"), [("ppo", True), ("sac", True), ("ppo", False)], ids=str
)
def test_a_saved_run_holds_its_action_as_in_training(
    tmp_path: Path, algo: str, residual: bool
) -> None:
    """load_policy's commands are the training env's, step for step: the network's
    action held for k steps, the law's at every step, through an episode's end."""
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.policy import algo_class
    from roadenv.training.run import _base_env

    k = 4
    cfg = _config(algo, k, residual)
    train(cfg, RunOptions(eval_episodes=0, progress_bar=False, checkpoint_freq=0), tmp_path / "r")
    doc = json.loads((tmp_path / "r" / "config.json").read_text())
    assert doc["hyperparameters"]["action_repeat"] == k
    policy = load_policy(tmp_path / "r")
    assert policy.action_repeat == k

    # The training stack itself (as train() builds it), normalisation frozen; the
    # commands its native env receives are recorded.
    stack = _base_env(cfg)
    assert isinstance(stack, ActionRepeatVecEnv) and stack.k == k
    venv = VecNormalize.load(str(tmp_path / "r" / "vecnormalize.pkl"), stack)
    venv.training = False
    native = stack.unwrapped
    sent: list[np.ndarray] = []
    step_async = native.step_async

    def record(actions: np.ndarray) -> None:
        sent.append(np.array(actions, dtype=np.float32, copy=True))
        step_async(actions)

    native.step_async = record  # type: ignore[method-assign]
    model = algo_class(algo).load(str(tmp_path / "r" / "model.zip"), device="cpu")
    obs_net = venv.reset()
    # A twin on the same roads, driven by the loaded policy from raw observations.
    n = cfg.n_envs
    twin = make_sb3_vec_env(n, seed=cfg.env_seed, monitor=False, **cfg.env_kwargs)
    raw = twin.reset()
    state, start = None, np.ones(n, dtype=bool)
    steps = 0
    for _ in range(20):  # 80 control steps: crosses the episodes' end at 50
        net, _ = model.predict(obs_net, deterministic=True)
        sent.clear()
        obs_net, _, done, _ = venv.step(net)
        for command in sent:
            got, state = policy.predict(raw, state, start, deterministic=True)
            np.testing.assert_array_equal(got, command)
            raw, _, start, _ = twin.step(got)
            steps += 1
        np.testing.assert_array_equal(start, done)
        if not residual:  # alone, the network's action is the command, held k steps
            assert all(np.array_equal(c, sent[0]) for c in sent)
    assert steps == 80 - 2  # a decision cut short at the episodes' end (12 x 4 + 2)


def test_an_early_end_cuts_every_envs_decision() -> None:
    # The documented limit: in lock step, one env's early end (an over-travel on a
    # rough road) ends the decision of all at that step; evaluation holds per env.
    rough = {"road_class": "E", "speed_kmh": 100.0, "overtravel": 0.001}
    k = 7
    wrapped = ActionRepeatVecEnv(make_sb3_vec_env(4, seed=0, monitor=False, **rough), k)
    wrapped.reset()
    core = wrapped.unwrapped.core
    soft = np.full((4, 4), -1.0, dtype=np.float32)
    cut = 0
    for _ in range(100):
        before = core.counters[:, 0].copy()
        _, _, done, _ = wrapped.step(soft)
        alive = np.flatnonzero(~done)
        advance = set((core.counters[alive, 0] - before[alive]).tolist())
        assert len(advance) <= 1  # the envs that go on all took the same steps
        if done.any():
            cut += bool(advance) and advance.pop() < k
        else:
            assert advance == {k}
    assert cut > 0


@pytest.mark.integration
def test_a_held_action_state_of_another_batch_is_refused(tmp_path: Path) -> None:
    cfg = _config("ppo", 2, False)
    train(cfg, RunOptions(eval_episodes=0, progress_bar=False, checkpoint_freq=0), tmp_path / "r")
    policy = load_policy(tmp_path / "r")
    obs = make_sb3_vec_env(3, seed=0, monitor=False, **SHORT).reset()
    _, state = policy.predict(obs[:2])
    assert isinstance(state, PolicyState) and state.held is not None
    with pytest.raises(ValueError, match="held actions of 2 envs, the observation is of 3"):
        policy.predict(obs, state)
    with pytest.raises(ValueError, match="action_repeat 2 and frame_stack 2"):
        SB3Policy(policy.model, policy.train_env_kwargs, frame_stack=2, action_repeat=2)
    # A hand-edited config.json with both is refused before the model is loaded.
    doc = json.loads((tmp_path / "r" / "config.json").read_text())
    doc["hyperparameters"]["frame_stack"] = 2
    (tmp_path / "r" / "config.json").write_text(json.dumps(doc))
    with pytest.raises(RunDirError, match="action_repeat 2 and frame_stack 2"):
        load_policy(tmp_path / "r")


@pytest.mark.integration
def test_the_periodic_validation_holds_the_action(tmp_path: Path) -> None:
    from unittest import mock

    cfg = _config("ppo", 4, True)
    opts = RunOptions(
        eval_episodes=0, progress_bar=False, checkpoint_freq=0, eval_freq=128, eval_val_episodes=1
    )
    held = SB3Policy._held_actions
    with mock.patch.object(SB3Policy, "_held_actions", autospec=True, side_effect=held) as spy:
        train(cfg, opts, tmp_path / "r")
    assert spy.call_count >= 50  # one 50-step validation episode at least
    assert (tmp_path / "r" / "validation.csv").read_text().count("\n") >= 2

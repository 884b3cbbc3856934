"""Residual policies: the network corrects a classical law (agents.residual).

What must hold: with a zero correction the policy *is* the law (same commands, same
rewards, step for step); training (ResidualVecEnv) and evaluation (SB3Policy) compose
the command identically, through episode ends; a saved residual run loads with its law;
bad specs are refused before any work.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from agents import make_agent
from agents.residual import CHANGE_CHANNELS, RESIDUAL_CHANNELS, ResidualBase, check_residual
from agents.schedule import ScheduledLaw
from roadenv import make_sb3_vec_env
from roadenv.envs.config import make_config
from roadenv.training import RunOptions, make_train_config, train
from roadenv.training.presets import ResidualPreset, get_preset, preset_from_dict
from roadenv.training.residual import ResidualVecEnv

PREVIEW = {"preview_points": 4, "preview_distance": 1.0, "preview_rear": True}
# Short episodes, so that the tests cross episode ends (autoreset) quickly.
SHORT = {**PREVIEW, "episode_seconds": 0.5}


def test_combine_is_the_clipped_sum() -> None:
    base = ResidualBase("skyhook", make_config(), scale=0.5)
    law = np.array([[-1.0, 0.0, 0.9, 0.2]], dtype=np.float32)
    r = np.array([[-1.0, 3.0, 0.5, -0.4]], dtype=np.float32)  # 3.0: clipped to 1 first
    expected = np.clip(law + 0.5 * np.clip(r, -1, 1), -1, 1)
    np.testing.assert_array_equal(base.combine(law, r), expected)
    assert base.combine(law, r).dtype == np.float32
    assert base.network_names[-4:] == RESIDUAL_CHANNELS


@pytest.mark.parametrize(
    ("law", "scale", "match"),
    [
        ("skyhok", 1.0, "residual.law: unknown agent"),
        (3, 1.0, "residual.law must be a law name"),
        ("skyhook", 0.0, r"residual.scale must be in \(0, 2\]"),
        ("skyhook", 2.5, r"residual.scale must be in \(0, 2\]"),
        ("skyhook", True, "residual.scale must be a number"),
    ],
)
def test_bad_residual_specs_are_refused(law: object, scale: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        check_residual(law, scale)
    with pytest.raises(ValueError, match=match):
        ResidualPreset(law=law, scale=scale)  # type: ignore[arg-type]


def test_a_zero_correction_is_the_law_step_for_step() -> None:
    """ResidualVecEnv with r = 0 drives the env exactly as the Kalman law alone does."""
    n = 3
    plain = make_sb3_vec_env(n, seed=11, monitor=False, **SHORT)
    wrapped_inner = make_sb3_vec_env(n, seed=11, monitor=False, **SHORT)
    law = make_agent("preview_lqr_kf", plain)
    wrapped = ResidualVecEnv(wrapped_inner, ResidualBase("preview_lqr_kf", wrapped_inner))
    obs = plain.reset()
    aug = wrapped.reset()
    state, start = None, np.ones(n, dtype=bool)
    ends = 0
    for _ in range(120):  # 2.4 episodes of 50 steps
        action, state = law.predict(obs, state, start)
        np.testing.assert_array_equal(aug[:, : obs.shape[1]], obs)
        np.testing.assert_allclose(aug[:, obs.shape[1] :], action, rtol=0, atol=0)
        obs, rew, done, info = plain.step(action)
        aug, rew_w, done_w, info_w = wrapped.step(np.zeros((n, 4), dtype=np.float32))
        np.testing.assert_array_equal(rew_w, rew)
        np.testing.assert_array_equal(done_w, done)
        start = done
        for i in np.flatnonzero(done):
            ends += 1
            term = info_w[i]["terminal_observation"]
            assert term.shape == (obs.shape[1] + 4,)
            np.testing.assert_array_equal(term[:-4], info[i]["terminal_observation"])
    assert ends >= 2 * n


def test_the_change_channels_are_the_command_minus_the_last_one() -> None:
    """observe='change': zero at each episode's first step, then u_t - u_(t-1), per env."""
    n = 2
    inner = make_sb3_vec_env(n, seed=5, monitor=False, **SHORT)
    base = ResidualBase("preview_lqr_kf", inner, scale=0.5, observe="change")
    assert base.extra_names == (*RESIDUAL_CHANNELS, *CHANGE_CHANNELS)
    wrapped = ResidualVecEnv(inner, base)
    aug = wrapped.reset()
    width = inner.observation_space.shape[0]
    np.testing.assert_array_equal(aug[:, width + 4 :], 0.0)
    rng = np.random.default_rng(1)
    last = aug[:, width : width + 4]
    starts = 0
    for _ in range(110):  # crosses two episode ends (50 steps)
        aug, _, done, info = wrapped.step(rng.uniform(-1, 1, (n, 4)).astype(np.float32))
        command, change = aug[:, width : width + 4], aug[:, width + 4 :]
        expected = np.where(done[:, None], 0.0, command - last)
        np.testing.assert_array_equal(change, expected)
        for i in np.flatnonzero(done):  # the terminal observation: its change from the last
            term = info[i]["terminal_observation"]
            np.testing.assert_array_equal(term[width + 4 :], term[width : width + 4] - last[i])
        starts += int(done.sum())
        last = command
    assert starts == 2 * n
    assert np.abs(change).max() > 0  # the channels carry something


def test_a_bad_layout_is_refused() -> None:
    venv = make_sb3_vec_env(2, seed=0, monitor=False)  # no preview
    with pytest.raises(ValueError, match="preview_lqr_kf"):
        ResidualVecEnv(venv, ResidualBase("preview_lqr_kf", make_config(**PREVIEW)))


# The speed drawn and observed: the law is scheduled on it (agents.schedule).
SCHEDULED = {**SHORT, "speed_kmh": (60.0, 70.0), "observe_speed": True}


def _residual_config(steps: int, observe: str = "command", env: dict | None = None, **kw: object):  # type: ignore[no-untyped-def]
    rough = env is SCHEDULED  # the general recipe's channels
    env = dict(SHORT if env is None else env)
    preset = dataclasses.replace(
        get_preset("ppo-fast"),
        name="ppo-residual-test",
        residual=ResidualPreset("preview_lqr_kf", 0.5, observe=observe, roughness=rough),
        env=env,
    )
    cfg = make_train_config("ppo", "ppo-fast", timesteps=steps, n_envs=4, **kw)  # type: ignore[arg-type]
    return dataclasses.replace(cfg, preset=preset, env_kwargs=env)


@pytest.mark.integration
@pytest.mark.parametrize(
    ("observe", "env"),
    [("command", SHORT), ("estimate", SHORT), ("change", SHORT), ("change", SCHEDULED)],
    ids=["command", "estimate", "change", "scheduled"],
)
def test_a_saved_residual_run_drives_the_env_as_in_training(
    tmp_path: Path, observe: str, env: dict
) -> None:
    """load_policy rebuilds the law (scheduled on the speed where the env draws and
    observes it); its commands are the training wrapper's, step for step."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents import load_policy

    cfg = _residual_config(1024, observe, env)
    train(cfg, RunOptions(eval_episodes=0, progress_bar=False, checkpoint_freq=0), tmp_path / "r")
    doc = json.loads((tmp_path / "r" / "config.json").read_text())
    assert doc["hyperparameters"]["residual"]["law"] == "preview_lqr_kf"
    policy = load_policy(tmp_path / "r")
    assert policy.residual is not None and policy.residual.scale == 0.5
    assert isinstance(policy.residual.law, ScheduledLaw) == (env is SCHEDULED)
    assert policy.residual.roughness == (env is SCHEDULED)

    n = 2
    inner = make_sb3_vec_env(n, seed=3, monitor=False, **env)
    base = ResidualBase("preview_lqr_kf", inner, 0.5, observe, roughness=env is SCHEDULED)
    wrapped = ResidualVecEnv(inner, base)
    venv = VecNormalize.load(str(tmp_path / "r" / "vecnormalize.pkl"), wrapped)
    venv.training = False
    model = PPO.load(str(tmp_path / "r" / "model.zip"), device="cpu")
    obs_net = venv.reset()
    # A twin of the same seeds: the loaded policy drives it from raw observations.
    inner_twin = make_sb3_vec_env(n, seed=3, monitor=False, **env)
    raw = inner_twin.reset()
    state, start = None, np.ones(n, dtype=bool)
    for _ in range(80):  # crosses an episode end (50 steps)
        residual, _ = model.predict(obs_net, deterministic=True)
        got, state = policy.predict(raw, state, start, deterministic=True)
        law = wrapped._law_actions
        np.testing.assert_array_equal(got, wrapped.base.combine(law, residual))
        obs_net, _, done, _ = venv.step(residual)
        raw, _, done_twin, _ = inner_twin.step(got)
        np.testing.assert_array_equal(done, done_twin)
        start = done_twin


def test_the_preset_fields_round_trip_through_config_json() -> None:
    p = dataclasses.replace(
        get_preset("sac-fast"), residual=ResidualPreset("lqr_kf", 0.25, env={"speed_kmh": 60})
    )
    from roadenv.training.presets import preset_to_dict

    saved = preset_to_dict(p)
    assert saved["residual"] == {
        "law": "lqr_kf",
        "scale": 0.25,
        "env": {"speed_kmh": 60},
        "observe": "command",
        "baseline": False,
        "roughness": False,
    }
    assert preset_from_dict("sac", saved) == p
    with pytest.raises(ValueError, match="residual.env must be a dict"):
        preset_from_dict("sac", {**saved, "residual": {**saved["residual"], "env": [1]}})
    with pytest.raises(ValueError, match="unknown residual field"):
        preset_from_dict("sac", {**saved, "residual": {**saved["residual"], "lag": 1}})
    with pytest.raises(ValueError, match="residual: .*missing 1 required positional argument"):
        preset_from_dict("sac", {**saved, "residual": {"scale": 0.5}})
    # A config.json written before the section: the law's name and residual_* beside it.
    legacy = {k: v for k, v in saved.items() if k != "residual"}
    legacy.update(residual="lqr_kf", residual_scale=0.25, residual_env={"speed_kmh": 60})
    assert preset_from_dict("sac", legacy) == p
    assert preset_from_dict("sac", {**legacy, "residual": None}).residual is None


def test_a_memory_of_another_batch_is_refused() -> None:
    """A memoryless law's residual memory (its last command) fits one batch only (a
    Kalman law's own state refuses another batch first, in its own words)."""
    inner = make_sb3_vec_env(3, seed=0, monitor=False, **SHORT)
    base = ResidualBase("skyhook", inner, scale=0.5, observe="change")
    obs = inner.reset()
    _, memory = base.law_actions(obs, None, np.ones(3, dtype=bool))
    with pytest.raises(
        ValueError, match=r"state: the law's memory holds commands of shape \(3, 4\)"
    ):
        base.law_actions(obs[:2], memory, None)

"""Inputs the env refuses instead of reshaping or ignoring them, and the vector env's resets."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from roadenv.envs.config import make_config
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.envs.sb3 import RoadRideSB3VecEnv
from roadenv.envs.vector import RoadRideVectorEnv

SHORT = {"episode_seconds": 0.3}  # 30 steps


# --- actions ----------------------------------------------------------------------------
@pytest.mark.parametrize("shape", [(1, 4), (3,), (5,), (2, 2), ()])
def test_single_env_takes_only_shape_4(shape: tuple[int, ...]) -> None:
    env = RoadRideEnv(**SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(4,\)"):
        env.step(np.zeros(shape))


@pytest.mark.parametrize("shape", [(4, 2), (8,), (1, 4), (2, 4, 1), (4,)])
def test_vector_env_takes_only_shape_n_by_4(shape: tuple[int, ...]) -> None:
    # A (4, 2) array holds eight numbers like (2, 4) does: it used to be reshaped and
    # scramble the corners.
    venv = RoadRideVectorEnv(2, **SHORT)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 4\)"):
        venv.step(np.zeros(shape))


def test_sb3_vec_env_takes_only_shape_n_by_4() -> None:
    venv = RoadRideSB3VecEnv(2, **SHORT)
    venv.reset()
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 4\)"):
        venv.step(np.zeros((4, 2)))


def test_step_after_the_end_warns() -> None:
    env = RoadRideEnv(**SHORT)
    env.reset(seed=0)
    for _ in range(30):
        *_, term, trunc, _ = env.step(np.zeros(4))
    assert trunc and not term
    with pytest.warns(UserWarning, match=r"step\(\) called after the episode ended"):
        env.step(np.zeros(4))
    env.reset(seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.step(np.zeros(4))


# --- reset options ----------------------------------------------------------------------
def test_unknown_reset_options_are_refused() -> None:
    env = RoadRideEnv(**SHORT)
    with pytest.raises(ValueError, match="unknown reset option.*'road_class'"):
        env.reset(seed=0, options={"road_class": "D"})
    env.reset(seed=0, options={})  # empty is fine
    venv = RoadRideVectorEnv(2, **SHORT)
    with pytest.raises(ValueError, match="unknown reset option.*'speed'.*reset_mask"):
        venv.reset(seed=0, options={"speed": 3})
    sb3 = RoadRideSB3VecEnv(2, **SHORT)
    sb3.set_options({"payload": 10})
    with pytest.raises(ValueError, match="unknown reset option.*'payload'"):
        sb3.reset()


@pytest.mark.parametrize(
    "mask, match",
    [
        (np.array([True, False]), r"shape \(3,\)"),
        (np.array([1, 0, 1]), "bool array"),
        (np.zeros(3, dtype=bool), "at least one env"),
    ],
)
def test_bad_reset_masks(mask: np.ndarray, match: str) -> None:
    venv = RoadRideVectorEnv(3, **SHORT)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        venv.reset(options={"reset_mask": mask})


def test_reset_mask_resets_only_the_masked_envs() -> None:
    n = 3
    venv = RoadRideVectorEnv(n, **SHORT)
    obs0, _ = venv.reset(seed=10)
    for _ in range(5):
        obs, *_ = venv.step(np.full((n, 4), 0.3))
    mask = np.array([False, True, False])
    obs_after, _ = venv.reset(seed=[None, 99, None], options={"reset_mask": mask})
    np.testing.assert_array_equal(obs_after[~mask], obs[~mask])  # untouched
    single, _ = RoadRideEnv(**SHORT).reset(seed=99)
    np.testing.assert_array_equal(obs_after[1], single)  # a fresh episode, seeded 99
    # The others go on as if nothing happened: compare with single envs seeded 10 + i.
    nxt, *_ = venv.step(np.full((n, 4), 0.3))
    for i in (0, 2):
        env = RoadRideEnv(**SHORT)
        env.reset(seed=10 + i)
        for _ in range(6):
            o, *_ = env.step(np.full(4, 0.3))
        np.testing.assert_array_equal(nxt[i], o)


# --- autoreset modes, bit for bit against Gymnasium's SyncVectorEnv of single envs -----
@pytest.mark.parametrize("mode", list(AutoresetMode))
def test_autoreset_modes_equal_sync_vector_env(mode: AutoresetMode) -> None:
    n, seed, steps = 3, 5, 75  # two and a half 30-step episodes
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(steps, n, 4)).astype(np.float32)
    venv = RoadRideVectorEnv(n, autoreset_mode=mode, **SHORT)
    ref = gym.vector.SyncVectorEnv(
        [lambda: RoadRideEnv(**SHORT) for _ in range(n)], autoreset_mode=mode
    )
    assert venv.metadata["autoreset_mode"] == mode
    obs, _ = venv.reset(seed=seed)
    obs_ref, _ = ref.reset(seed=seed)
    np.testing.assert_array_equal(obs, obs_ref)
    ends = 0
    for t in range(steps):
        obs, rew, term, trunc, info = venv.step(actions[t])
        o, r, te, tr, inf = ref.step(actions[t])
        np.testing.assert_array_equal(obs, o)
        np.testing.assert_array_equal(rew, r)
        np.testing.assert_array_equal(term, te)
        np.testing.assert_array_equal(trunc, tr)
        done = te | tr
        ends += int(done.sum())
        if mode == AutoresetMode.SAME_STEP and done.any():
            np.testing.assert_array_equal(info["_final_obs"], inf["_final_obs"])
            for i in np.flatnonzero(done):
                np.testing.assert_array_equal(info["final_obs"][i], inf["final_obs"][i])
        if mode == AutoresetMode.DISABLED and done.any():
            obs, _ = venv.reset(options={"reset_mask": done.copy()})
            o, _ = ref.reset(options={"reset_mask": done.copy()})
            np.testing.assert_array_equal(obs, o)
    assert ends >= 2 * n  # every env ended at least twice


def test_bad_autoreset_mode() -> None:
    with pytest.raises(ValueError, match="autoreset_mode must be one of NextStep"):
        RoadRideVectorEnv(2, autoreset_mode="sometimes", **SHORT)
    assert RoadRideVectorEnv(2, autoreset_mode="SameStep", **SHORT).autoreset_mode == (
        AutoresetMode.SAME_STEP
    )
    with pytest.raises(ValueError, match="also next-step, same-step, disabled"):
        RoadRideVectorEnv(2, autoreset_mode=1, **SHORT)


@pytest.mark.parametrize(
    ("spelling", "mode"),
    [
        ("next-step", AutoresetMode.NEXT_STEP),
        ("Same-Step", AutoresetMode.SAME_STEP),
        ("DISABLED", AutoresetMode.DISABLED),
        ("same_step", AutoresetMode.SAME_STEP),
        ("NextStep", AutoresetMode.NEXT_STEP),
    ],
)
def test_make_vec_takes_the_spelled_autoreset_modes(spelling: str, mode: AutoresetMode) -> None:
    venv = gym.make_vec("RoadRide-v0", num_envs=2, autoreset_mode=spelling, **SHORT)
    assert venv.unwrapped.autoreset_mode is mode
    assert venv.metadata["autoreset_mode"] is mode


def test_disabled_autoreset_refuses_to_step_an_ended_env() -> None:
    venv = RoadRideVectorEnv(2, autoreset_mode=AutoresetMode.DISABLED, **SHORT)
    venv.reset(seed=0)
    for _ in range(30):
        venv.step(np.zeros((2, 4)))
    with pytest.raises(ValueError, match=r"env\(s\) \[0, 1\] ended and autoreset is disabled"):
        venv.step(np.zeros((2, 4)))


def test_make_vec_passes_the_autoreset_mode() -> None:
    import roadenv  # noqa: F401

    venv = gym.make_vec(
        "RoadRide-v0",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.SAME_STEP,
        **SHORT,
    )
    assert venv.unwrapped.autoreset_mode == AutoresetMode.SAME_STEP


# --- options are type-checked -----------------------------------------------------------
@pytest.mark.parametrize(
    "options, match",
    [
        ({"compensate": "no"}, "compensate must be True or False"),
        ({"bump_stops": 1}, "bump_stops must be True or False"),
        ({"preview_rear": "yes", "preview_points": 2}, "preview_rear must be True or False"),
        ({"speed_kmh": "70"}, "speed_kmh must be a number"),
        ({"episode_seconds": True}, "episode_seconds must be a number"),
        ({"road_dx": "0.05"}, "road_dx must be a number"),
        ({"preview_points": 2.0}, "preview_points must be an integer"),
        ({"substeps": "2"}, "substeps must be an integer"),
        ({"obs_mode": 1}, "obs_mode must be one of sensors, full"),
        ({"road_class": ["C", 3]}, "road_class must be one of"),
        ({"vehicle": {"c_min": "300"}}, "c_min must be a number"),
        ({"reward": {"tyre": "0.3"}}, "tyre must be a number"),
        ({"sensor_noise": 0.1, "obs_mode": "full"}, "sensor_noise applies to obs_mode='sensors'"),
    ],
)
def test_options_are_type_checked(options: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        make_config(**options)


def test_nested_option_typos_list_the_valid_fields() -> None:
    with pytest.raises(TypeError, match=r"unknown reward field\(s\) 'comfrt'.*comfort, roll, tyre"):
        RoadRideEnv(reward={"comfrt": 1.0})
    with pytest.raises(TypeError, match=r"unknown vehicle field\(s\) 'mass'.*sprung_mass"):
        make_config(vehicle={"mass": 2000.0})
    with pytest.raises(
        TypeError, match="unexpected keyword argument 'preview_point'.*valid options"
    ):
        make_config(preview_point=3)

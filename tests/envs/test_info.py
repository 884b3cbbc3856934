"""info: the same keys, types and values in every vectorisation mode, numbers only.

The single env, the native vector env and Gymnasium's ``SyncVectorEnv`` of single envs
all build ``info`` from :func:`roadenv.envs._common._info_values`; these tests check
that what a user receives agrees bit for bit, in each autoreset mode, including the
``_key`` masks and ``final_info`` of the same-step mode.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from roadenv.envs import _common
from roadenv.envs import core as ec
from roadenv.envs.config import ROAD_CLASSES
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.envs.sb3 import RoadRideSB3VecEnv
from roadenv.envs.vector import RoadRideVectorEnv

# 25-step episodes over three road classes (drawn per episode), a payload range.
OPTIONS = {"episode_seconds": 0.25, "road_class": ("B", "D", "E"), "payload_kg": (0, 200)}


def _assert_same_info(a: dict, b: dict, where: object) -> None:
    assert sorted(a) == sorted(b), where
    for key in a:
        if isinstance(a[key], dict):
            _assert_same_info(a[key], b[key], (where, key))
            continue
        x, y = np.asarray(a[key]), np.asarray(b[key])
        assert x.dtype == y.dtype and x.shape == y.shape, (where, key, x.dtype, y.dtype)
        if x.dtype == object:  # final_obs: None or an observation per env
            for u, v in zip(x, y, strict=True):
                assert (u is None and v is None) or np.array_equal(u, v), (where, key)
        else:
            assert x.tobytes() == y.tobytes(), (where, key)


def test_single_env_info_holds_numbers_only() -> None:
    env = RoadRideEnv(**OPTIONS)
    _, info = env.reset(seed=3)
    assert tuple(info) == _common.INFO_KEYS
    for key, value in info.items():
        if key in _common.FLAG_KEYS:  # a 0-d bool array
            assert isinstance(value, np.ndarray) and value.dtype == np.bool_, key
            assert value.shape == (), key
        elif isinstance(value, np.ndarray):
            assert value.dtype == np.float64 and value.shape == (4,), key
        elif key == "road_class_index":
            assert type(value) is np.int64
        else:
            assert type(value) is np.float64, (key, type(value))
    assert ROAD_CLASSES[info["road_class_index"]] in OPTIONS["road_class"]


def test_road_class_index_is_the_iso_class_of_the_episode() -> None:
    # Over many resets every class of the tuple shows up, under its ISO index (A = 0).
    env = RoadRideEnv(**OPTIONS)
    seen = set()
    for s in range(40):
        _, info = env.reset(seed=s)
        c = env.config.road_classes[int(env.core.road_class_index[0])]
        assert info["road_class_index"] == ROAD_CLASSES.index(c)
        seen.add(info["road_class_index"])
    assert seen == {1, 3, 4}


@pytest.mark.parametrize("mode", list(AutoresetMode))
def test_vector_info_equals_sync_vector_env(mode: AutoresetMode) -> None:
    n, seed, steps = 3, 7, 60  # more than two episodes per env
    actions = np.random.default_rng(1).uniform(-1, 1, (steps, n, 4)).astype(np.float32)
    venv = RoadRideVectorEnv(n, autoreset_mode=mode, **OPTIONS)
    ref = gym.vector.SyncVectorEnv(
        [lambda: RoadRideEnv(**OPTIONS) for _ in range(n)], autoreset_mode=mode
    )
    _, info = venv.reset(seed=seed)
    _, info_ref = ref.reset(seed=seed)
    _assert_same_info(info, info_ref, "reset")
    assert all(info["_" + k].all() for k in _common.INFO_KEYS)
    final_infos, staggered = 0, False
    for t in range(steps):
        *_, term, trunc, info = venv.step(actions[t])
        *_, info_ref = ref.step(actions[t])
        _assert_same_info(info, info_ref, t)
        done = term | trunc
        if mode == AutoresetMode.SAME_STEP and done.any():
            final_infos += 1
            staggered |= not done.all()
            np.testing.assert_array_equal(info["_final_info"], done)
            for k in _common.INFO_KEYS:  # only the envs that ended report a final info
                np.testing.assert_array_equal(info["final_info"]["_" + k], done)
        mask = done.copy() if mode == AutoresetMode.DISABLED else np.zeros(n, dtype=bool)
        if t == 10:  # restart env 0 alone: from now on the envs end at different steps
            mask[0] = True
        if mask.any():
            _, info = venv.reset(options={"reset_mask": mask})
            _, info_ref = ref.reset(options={"reset_mask": mask})
            _assert_same_info(info, info_ref, (t, "reset_mask"))
    assert mode != AutoresetMode.SAME_STEP or (final_infos >= 3 and staggered)


def test_sb3_vec_env_infos_are_single_env_infos() -> None:
    n = 2
    venv = RoadRideSB3VecEnv(n, **OPTIONS)
    venv.seed(5)
    venv.reset()
    singles = [RoadRideEnv(**OPTIONS) for _ in range(n)]
    for i, env in enumerate(singles):
        _, info = env.reset(seed=5 + i)
        _assert_same_info(venv.reset_infos[i], info, i)
    a = np.full((n, 4), 0.2, dtype=np.float32)
    venv.step_async(a)
    _, _, _, infos = venv.step_wait()
    for i, env in enumerate(singles):
        *_, info = env.step(a[i])
        _assert_same_info(infos[i], info, i)


def test_info_rows_are_info_row_of_every_env() -> None:
    # The SB3 VecEnv's batched infos: each env's info_row, key order and types too,
    # through episode ends (25-step episodes over 60 steps).
    core = RoadRideSB3VecEnv(3, **OPTIONS).core
    core.reset()
    rng = np.random.default_rng(0)
    for t in range(60):
        core.step(rng.uniform(-1, 1, size=(3, 4)))
        rows = _common.info_rows(core)
        assert len(rows) == 3
        for i, row in enumerate(rows):
            ref = _common.info_row(core, i)
            assert tuple(row) == tuple(ref) == _common.INFO_KEYS
            for key in ref:
                assert type(row[key]) is type(ref[key]), (t, i, key)
                x, y = np.asarray(row[key]), np.asarray(ref[key])
                assert x.dtype == y.dtype and x.shape == y.shape, (t, i, key)
                assert x.tobytes() == y.tobytes(), (t, i, key)
        done = np.flatnonzero(core.flags[:, ec.F_TERMINATED] | core.flags[:, ec.F_TRUNCATED])
        if done.size:
            core.reset(done)
    # A corner field is a copy: writing to it changes neither the core nor another env.
    before = core.c_act[:, :4].copy()
    rows = _common.info_rows(core)
    rows[0]["damping"][:] = -1.0
    assert np.array_equal(core.c_act[:, :4], before)
    assert np.array_equal(rows[1]["damping"], before[1])

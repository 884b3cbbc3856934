"""The single env's info is built when first read (StepInfo): the same items as the
eager info_row of that step, whenever and however it is read, and never built unread."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

from roadenv.envs import _common
from roadenv.envs.ride_env import RoadRideEnv

OPTIONS = {"episode_seconds": 0.3, "road_class": ("B", "D"), "payload_kg": (0, 200)}


def _same(a: dict, b: dict) -> None:
    assert list(a) == list(b) == list(_common.INFO_KEYS)
    for key in b:
        x, y = a[key], b[key]
        assert type(x) is type(y), key
        assert np.asarray(x).dtype == np.asarray(y).dtype, key
        assert np.asarray(x).tobytes() == np.asarray(y).tobytes(), key


def test_an_info_read_later_holds_its_own_steps_values() -> None:
    env = RoadRideEnv(**OPTIONS)
    _, first = env.reset(seed=5)
    eager, lazy = [_common.info_row(env.core, 0)], [first]
    rng = np.random.default_rng(0)
    for _ in range(40):  # over an episode end (30 steps) and a reset
        *_, te, tr, info = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        eager.append(_common.info_row(env.core, 0))
        lazy.append(info)
        if te or tr:
            _, info = env.reset()
            eager.append(_common.info_row(env.core, 0))
            lazy.append(info)
    assert all(isinstance(i, _common.StepInfo) and isinstance(i, dict) for i in lazy)
    for a, b in zip(lazy, eager, strict=True):  # read only now, the core long past them
        _same(a, b)
    assert lazy[-1]["tire_force"].base is not env.core.out  # nothing aliases the core


def test_an_unread_info_is_never_built(monkeypatch: pytest.MonkeyPatch) -> None:
    built = []
    build = _common.InfoRow.build
    monkeypatch.setattr(_common.InfoRow, "build", lambda self, s: built.append(1) or build(self, s))
    env = RoadRideEnv(**OPTIONS)
    env.reset(seed=0)
    for _ in range(25):
        env.step(np.zeros(4, dtype=np.float32))
    assert built == []
    _, _, _, _, info = env.step(np.zeros(4, dtype=np.float32))
    assert info["speed_kmh"] > 0 and len(built) == 1
    info.get("pitch"), len(info), list(info)  # built once, whatever reads it next
    assert len(built) == 1


@pytest.mark.parametrize(
    "read",
    [
        lambda i: dict(i),
        lambda i: {**i},
        lambda i: i.copy(),
        lambda i: dict(i.items()),
        lambda i: {k: i[k] for k in i},
        lambda i: {k: i.get(k) for k in list(i.keys())},
        lambda i: copy.deepcopy(i),
        lambda i: copy.copy(i),
        lambda i: pickle.loads(pickle.dumps(i)),
        lambda i: pickle.loads(pickle.dumps(i, protocol=0)),
    ],
)
def test_every_way_of_reading_sees_the_items(read) -> None:
    env = RoadRideEnv(**OPTIONS)
    env.reset(seed=1)
    _, _, _, _, info = env.step(np.full(4, 0.3, dtype=np.float32))
    ref = _common.info_row(env.core, 0)
    got = read(info)
    _same(got, ref)
    assert len(info) == len(ref) and "liftoff" in info and "nope" not in info
    assert repr(info).startswith("{'reward_comfort': ")


def test_a_key_set_by_a_wrapper_comes_after_the_items() -> None:
    env = gym.wrappers.RecordEpisodeStatistics(gym.make("RoadRide-v0", **OPTIONS))
    env.reset(seed=2)
    for _ in range(30):
        *_, te, tr, info = env.step(np.zeros(4, dtype=np.float32))
    assert te or tr
    assert list(info) == [*_common.INFO_KEYS, "episode"]
    assert info["episode"]["l"] == 30

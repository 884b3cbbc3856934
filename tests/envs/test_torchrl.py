"""TorchRL 0.15 (the ``torchrl`` extra, in ``[dev]``): RoadRide-v0 as a new user would try it.

``GymEnv("roadenv:RoadRide-v0")``, ``GymWrapper`` over a single env and ``GymWrapper``
over the native vector env (same-step or disabled autoreset: TorchRL refuses
next-step) pass TorchRL's ``check_env_specs``, and their rollouts carry the env's own
observations, rewards, flags and info for the same actions: bit for bit after
TorchRL's float32 cast, against single envs stepped directly and against TorchRL over
Gymnasium's ``SyncVectorEnv`` of single envs.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode
from tensordict import TensorDict
from torchrl.envs import GymEnv, GymWrapper
from torchrl.envs.libs.gym import default_info_dict_reader
from torchrl.envs.utils import check_env_specs

import roadenv  # noqa: F401  (registers RoadRide-v0)
from roadenv.envs import _common
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.envs.vector import RoadRideVectorEnv

EPISODE = 20
SHORT = {"episode_seconds": EPISODE / 100}  # 20-step episodes: rollouts cross episode ends
STEPS = 50


class _Replay:
    """A TorchRL policy that plays a fixed sequence of actions, one per call."""

    def __init__(self, actions: np.ndarray) -> None:
        self.actions = torch.as_tensor(actions)
        self.t = 0

    def __call__(self, td: TensorDict) -> TensorDict:
        td.set("action", self.actions[self.t])
        self.t += 1
        return td


def _f32(x: object) -> np.ndarray:
    return np.asarray(x, dtype=np.float32)


def _single_env_record(seed: int, actions: np.ndarray, resets_at_end: int = 1) -> dict:
    """A single env seeded ``seed`` and reset once more (as TorchRL's rollout does after
    ``set_seed``), stepped with ``actions``; ``resets_at_end`` resets after each end."""
    env = RoadRideEnv(**SHORT)
    env.reset(seed=seed)
    obs, _ = env.reset()
    rec: dict[str, list] = {"obs": [], "next_obs": [], "reward": [], "done": [], "tyre": []}
    for a in actions:
        rec["obs"].append(obs)
        nxt, r, te, tr, info = env.step(a)
        rec["next_obs"].append(nxt)
        rec["reward"].append(r)
        rec["done"].append(te or tr)
        rec["tyre"].append(info["tire_force"])
        obs = nxt
        if te or tr:
            for _ in range(resets_at_end):
                obs, _ = env.reset()
    return {k: np.asarray(v) for k, v in rec.items()}


@pytest.mark.parametrize("maker", ["GymEnv", "GymWrapper"])
def test_single_env_specs_and_rollout(maker: str) -> None:
    if maker == "GymEnv":  # TorchRL passes frameskip=1 and drops it on Python's TypeError
        env = GymEnv("roadenv:RoadRide-v0", **SHORT)
    else:
        env = GymWrapper(gym.make("RoadRide-v0", **SHORT))
    env.set_info_dict_reader(default_info_dict_reader())  # numbers only: TensorDict takes them
    check_env_specs(env)
    actions = np.random.default_rng(0).uniform(-1, 1, (STEPS, 4)).astype(np.float32)
    env.set_seed(11)
    td = env.rollout(STEPS, policy=_Replay(actions), break_when_any_done=False)
    assert td.batch_size == torch.Size([STEPS])
    ref = _single_env_record(11, actions)
    np.testing.assert_array_equal(td["observation"].numpy(), _f32(ref["obs"]))
    np.testing.assert_array_equal(td["next", "observation"].numpy(), _f32(ref["next_obs"]))
    np.testing.assert_array_equal(td["next", "reward"].numpy()[:, 0], _f32(ref["reward"]))
    np.testing.assert_array_equal(td["next", "done"].numpy()[:, 0], ref["done"])
    assert int(td["next", "done"].sum()) == STEPS // EPISODE
    # Every info key reaches the TensorDict, with its own dtype.
    for key in _common.INFO_KEYS:
        assert ("next", key) in td.keys(True), key
    assert td["next", "liftoff"].dtype == torch.bool
    assert td["next", "road_class_index"].dtype == torch.int64
    assert (td["next", "road_class_index"] == 2).all()  # class C
    np.testing.assert_array_equal(td["next", "tire_force"].numpy(), ref["tyre"])


def _vector_rollouts(mode: AutoresetMode, n: int, actions: np.ndarray) -> list[TensorDict]:
    """TorchRL rollouts over the native vector env and over a SyncVectorEnv, same seed."""
    makers = (
        lambda: RoadRideVectorEnv(n, autoreset_mode=mode, **SHORT),
        lambda: gym.vector.SyncVectorEnv(
            [lambda: RoadRideEnv(**SHORT) for _ in range(n)], autoreset_mode=mode
        ),
    )
    out = []
    for make in makers:
        env = GymWrapper(make())
        assert env.batch_size == torch.Size([n])
        check_env_specs(env)
        env.set_seed(21)
        out.append(env.rollout(STEPS, policy=_Replay(actions), break_when_any_done=False))
    return out


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_native_vector_env_specs_and_rollout(mode: AutoresetMode) -> None:
    n = 3
    actions = np.random.default_rng(1).uniform(-1, 1, (STEPS, n, 4)).astype(np.float32)
    native, sync = _vector_rollouts(mode, n, actions)
    assert native.batch_size == torch.Size([n, STEPS])
    # The same TensorDict as over Gymnasium's SyncVectorEnv: every key, dtype and value.
    assert set(native.keys(True, True)) == set(sync.keys(True, True))
    for key in native.keys(True, True):
        a, b = native[key], sync[key]
        assert a.dtype == b.dtype and a.shape == b.shape, key
        assert torch.equal(a, b), key
    assert int(native["next", "done"].sum()) == n * (STEPS // EPISODE)
    # Env i is a single env seeded 21 + i. With disabled autoreset TorchRL resets an ended
    # env once; with same-step autoreset the env resets it in the step and TorchRL once more.
    resets = 1 if mode == AutoresetMode.DISABLED else 2
    for i in range(n):
        ref = _single_env_record(21 + i, actions[:, i], resets_at_end=resets)
        np.testing.assert_array_equal(native["observation"][i].numpy(), _f32(ref["obs"]))
        np.testing.assert_array_equal(
            native["next", "reward"][i, :, 0].numpy(), _f32(ref["reward"])
        )
        np.testing.assert_array_equal(native["next", "done"][i, :, 0].numpy(), ref["done"])
        if mode == AutoresetMode.SAME_STEP:  # TorchRL reads this mode's info
            np.testing.assert_array_equal(native["next", "tire_force"][i].numpy(), ref["tyre"])


def test_sync_vector_env_info_batches_into_tensordict() -> None:
    # A SyncVectorEnv batches the single env's info; a text road class broke TensorDict.
    sync = gym.vector.SyncVectorEnv(
        [lambda: RoadRideEnv(**SHORT) for _ in range(2)], autoreset_mode=AutoresetMode.SAME_STEP
    )
    env = GymWrapper(sync)
    check_env_specs(env)
    td = env.rollout(30, break_when_any_done=False)
    assert td.batch_size == torch.Size([2, 30])
    assert td["next", "road_class_index"].dtype == torch.int64
    assert td["next", "liftoff"].dtype == torch.bool

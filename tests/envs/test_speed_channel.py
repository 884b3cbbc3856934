"""The ``observe_speed`` channel: the episode's speed, last in the layout, in every adapter,
and it changes nothing else the episode does."""

from __future__ import annotations

import numpy as np
import pytest

from roadenv.envs.config import RideConfig
from roadenv.envs.observation import channel_source, layout_options, observation_names
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.envs.vector import RoadRideVectorEnv


@pytest.mark.parametrize("mode", ["sensors", "full"])
def test_the_speed_is_the_last_channel_and_the_episodes_drawn_speed(mode: str) -> None:
    env = RoadRideEnv(obs_mode=mode, preview_points=3, speed_kmh=(40.0, 110.0), observe_speed=True)
    names = env.observation_names
    assert names[-1] == "speed" and names[-2] == "preview_right_2"
    assert env.observation_space.shape == (len(names),)
    seen = set()
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        for _ in range(3):
            assert obs[-1] == pytest.approx(info["speed_kmh"] / 3.6, rel=1e-6)
            obs, _, _, _, info = env.step(env.action_space.sample())
        seen.add(round(float(obs[-1]), 3))
    assert len(seen) == 4  # a new speed each episode


@pytest.mark.parametrize("noise", [0.0, 0.2])
def test_the_speed_channel_changes_nothing_else(noise: float) -> None:
    """Not the road, the rewards, the other channels, nor their noise stream."""
    kw = {
        "preview_points": 4,
        "preview_rear": True,
        "speed_kmh": (40.0, 110.0),
        "sensor_noise": noise,
    }
    plain, timed = RoadRideEnv(**kw), RoadRideEnv(**kw, observe_speed=True)
    a, _ = plain.reset(seed=7)
    b, _ = timed.reset(seed=7)
    action = np.array([0.3, -0.2, 0.5, -0.9], dtype=np.float32)
    for _ in range(50):
        np.testing.assert_array_equal(a, b[:-1])
        a, ra, *_ = plain.step(action)
        b, rb, *_ = timed.step(action)
        assert ra == rb


def test_the_vector_env_writes_each_envs_speed() -> None:
    venv = RoadRideVectorEnv(3, speed_kmh=(40.0, 110.0), observe_speed=True)
    obs, info = venv.reset(seed=0)
    np.testing.assert_allclose(obs[:, -1], np.asarray(info["speed_kmh"]) / 3.6, rtol=1e-6)
    venv.close()


def test_observe_speed_is_a_layout_option_refused_unless_a_bool() -> None:
    cfg = RideConfig(observe_speed=True)
    assert layout_options(cfg)["observe_speed"] is True
    assert observation_names(RideConfig()) == observation_names(cfg)[:-1]
    assert channel_source("speed") == "observe_speed=True"
    with pytest.raises(ValueError, match="observe_speed"):
        RideConfig(observe_speed=1)  # type: ignore[arg-type]

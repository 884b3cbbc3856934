"""Pinned episodes of the random road: options added later must not change its draws.

The values were printed by this code (``repr`` of the floats) before measured roads
and obstacles were added to RoadRide-v0, with a vector env of 3 envs seeded 5, 6, 7
and 0.5 s episodes, driven 60 steps (one NEXT_STEP autoreset) under fixed random
actions. The generators' next draws are compared exactly: they pin the number and
order of the random numbers two episodes consume. The road heights get the float32
tolerance of an FFT library's last bits (1e-7 m); the rewards 1e-6 relative (a
different road or draw moves them by tens of per cent).
"""

from __future__ import annotations

import numpy as np
import pytest

from roadenv.envs.vector import RoadRideVectorEnv

CASES = [
    (
        {},
        [0.000729853636585176, 0.006646630819886923, 0.0016552673187106848],
        [0.013995342887938023, 0.011977014131844044],
        [-0.8122050076740345, -1.4627660873898591, -0.5415320654353577],
        1796259433100356088,
    ),
    (
        {
            "speed_kmh": (40, 100),
            "road_class": ("B", "C", "D"),
            "payload_kg": (0, 300),
            "sensor_noise": 0.1,
        },
        [0.021291621029376984, 0.010484508238732815, 0.023153843358159065],
        [0.013964437879621983, 0.019477801397442818],
        [-2.313878011252538, -0.9207081982738404, -0.3155499620696511],
        1661905532667508502,
    ),
]


@pytest.mark.parametrize("options, road_0, road_2, rewards, next_draw", CASES)
def test_random_road_episodes_are_pinned(options, road_0, road_2, rewards, next_draw) -> None:
    venv = RoadRideVectorEnv(3, episode_seconds=0.5, **options)
    venv.reset(seed=5)
    road = venv.core.road
    np.testing.assert_allclose(road[0, 0, [0, 1234, 1999]], road_0, rtol=0, atol=1e-7)
    np.testing.assert_allclose(road[2, 1, [7, 1500]], road_2, rtol=0, atol=1e-7)
    actions = np.random.default_rng(0).uniform(-1, 1, (60, 3, 4)).astype(np.float32)
    for a in actions:
        _, r, _, _, _ = venv.step(a)
    np.testing.assert_allclose(r, rewards, rtol=1e-6)
    assert venv.core.rngs[0].integers(1 << 62) == next_draw
    assert venv.core.start.tolist() == [0.0, 0.0, 0.0]

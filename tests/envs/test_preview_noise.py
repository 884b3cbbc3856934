"""``preview_noise``: a preview sensor's Gaussian height error, drawn from the env's seed."""

from __future__ import annotations

import numpy as np
import pytest

from roadenv.envs.ride_env import RoadRideEnv

PREVIEW = {"preview_points": 10, "preview_distance": 3.0, "preview_rear": True}


def _drive(steps: int = 200, seed: int = 4, **options) -> np.ndarray:
    env = RoadRideEnv(episode_seconds=2.0, **PREVIEW, **options)
    obs = [env.reset(seed=seed)[0]]
    rng = np.random.default_rng(0)
    for _ in range(steps - 1):
        obs.append(env.step(rng.uniform(-1, 1, 4))[0])
    return np.array(obs, dtype=np.float64), env.unwrapped.observation_names


def test_zero_preview_noise_is_the_noiseless_env_bit_for_bit() -> None:
    a, _ = _drive()
    b, _ = _drive(preview_noise=0.0)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("mode, extra", [("sensors", {"sensor_noise": 0.05}), ("full", {})])
def test_preview_noise_is_drawn_from_the_seed_on_the_preview_only(mode: str, extra: dict) -> None:
    clean, names = _drive(obs_mode=mode, **extra)
    noisy, _ = _drive(obs_mode=mode, preview_noise=0.002, **extra)
    again, _ = _drive(obs_mode=mode, preview_noise=0.002, **extra)
    other, _ = _drive(obs_mode=mode, preview_noise=0.002, seed=5, **extra)
    np.testing.assert_array_equal(noisy, again)  # same seed, same errors
    prev = np.array([n.startswith("preview_") for n in names])
    # The sensors' noise has its own stream: unchanged by the preview's.
    np.testing.assert_array_equal(noisy[:, ~prev], clean[:, ~prev])
    err = noisy[:, prev] - clean[:, prev]
    assert abs(err.std() - 0.002) < 0.05 * 0.002  # 8,000 draws: 1.6 % standard error
    assert abs(err.mean()) < 0.05 * 0.002
    assert not np.array_equal(
        other[:, prev] - _drive(obs_mode=mode, seed=5, **extra)[0][:, prev], err
    )


@pytest.mark.parametrize(
    "options, match",
    [
        ({"preview_noise": -0.001, **PREVIEW}, r"preview_noise must be in \[0, 1\]"),
        ({"preview_noise": 0.002}, "preview_noise needs a preview"),
        ({"preview_noise": "2mm", **PREVIEW}, "preview_noise"),
    ],
)
def test_bad_preview_noise_is_refused(options: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        RoadRideEnv(**options)

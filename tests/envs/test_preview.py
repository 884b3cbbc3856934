"""Road preview: the previewed heights are the road ahead of each wheel, and the
preview does not change the road an episode drives."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from roadenv.envs.ride_env import RoadRideEnv


def _track(track: np.ndarray, dx: float, x: float) -> float:
    """Linear interpolation on the periodic track, independently of the kernel."""
    n = track.size
    u = x / dx
    i0 = int(np.floor(u))
    f = u - i0
    return float((1 - f) * track[i0 % n] + f * track[(i0 + 1) % n])


@pytest.mark.parametrize("rear", [False, True])
def test_preview_entries_are_the_road_ahead_of_each_wheel(rear: bool) -> None:
    n, reach = 4, 2.0
    env = RoadRideEnv(obs_mode="full", preview_points=n, preview_distance=reach, preview_rear=rear)
    cfg, core = env.config, env.core
    names = env.observation_names
    first = names.index("preview_left_0")
    assert len(names) == first + (4 if rear else 2) * n
    if rear:
        assert names[first + 2 * n] == "preview_rear_left_0"
        assert names[-1] == f"preview_rear_right_{n - 1}"
    obs, _ = env.reset(seed=3)
    for step in range(60):
        x = core.pos[0, 0]
        road = core.road[0]
        for j in range(n):
            d = reach * (j + 1) / n
            want = [_track(road[0], cfg.road_dx, x + d), _track(road[1], cfg.road_dx, x + d)]
            got = [obs[first + j], obs[first + n + j]]
            if rear:
                xr = x + d - cfg.vehicle.wheelbase
                want += [_track(road[0], cfg.road_dx, xr), _track(road[1], cfg.road_dx, xr)]
                got += [obs[first + 2 * n + j], obs[first + 3 * n + j]]
            np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-9)
        # The road under the wheels (full observation 14-17) agrees with the same grid.
        np.testing.assert_allclose(obs[14], _track(road[0], cfg.road_dx, x), atol=1e-9)
        np.testing.assert_allclose(
            obs[16], _track(road[0], cfg.road_dx, x - cfg.vehicle.wheelbase), atol=1e-9
        )
        obs, *_ = env.step(np.zeros(4, dtype=np.float32))
        assert step < 1 or core.pos[0, 0] > x


def test_the_rear_preview_is_the_road_the_front_wheels_already_passed() -> None:
    """On a 1 cm grid at 1 cm per step, every previewed point lies on the grid, so the
    rear preview now equals the road the front-left wheel stood on some steps ago."""
    dx, n, reach = 0.01, 10, 1.0  # points 0.1 m apart, all between the axles
    env = RoadRideEnv(
        obs_mode="full", road_dx=dx, speed_kmh=dx * 100 * 3.6, preview_points=n,
        preview_distance=reach, preview_rear=True,
    )  # fmt: skip
    first = env.observation_names.index("preview_rear_left_0")
    lag = round(env.config.vehicle.wheelbase / dx)  # 297 steps from front to rear axle
    obs, _ = env.reset(seed=11)
    front_left = [obs[14]]  # the road under the front-left wheel, step by step
    rear_preview = [obs[first : first + n].copy()]
    for _ in range(lag + 20):
        obs, *_ = env.step(np.zeros(4, dtype=np.float32))
        front_left.append(obs[14])
        rear_preview.append(obs[first : first + n].copy())
    for t in range(lag, lag + 20):
        for j in range(n):
            seen = front_left[t - lag + round(reach * (j + 1) / n / dx)]
            np.testing.assert_allclose(rear_preview[t][j], seen, rtol=1e-5, atol=1e-9)


def test_the_preview_does_not_change_the_road() -> None:
    digests = set()
    for opts in ({}, {"preview_points": 10}, {"preview_points": 5, "preview_rear": True}):
        env = RoadRideEnv(obs_mode="full", **opts)  # type: ignore[arg-type]
        env.reset(seed=42)
        digests.add(hashlib.sha1(env.core.road.tobytes()).hexdigest())
    assert len(digests) == 1


def test_preview_rear_must_be_a_bool_and_needs_preview_points() -> None:
    with pytest.raises(ValueError, match="preview_rear must be True or False"):
        RoadRideEnv(preview_points=2, preview_rear=1)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="preview_rear=True needs preview_points >= 1"):
        RoadRideEnv(preview_rear=True)

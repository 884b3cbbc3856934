"""roadenv.road.lookup: linear interpolation of a periodic track and the four-wheel lookup."""

from __future__ import annotations

import numpy as np

from roadenv.road.generate import FourWheelRoad
from roadenv.road.lookup import track_at, track_profile, wheel_heights

N = 64
DX = 0.25  # a power of two: sample positions and midpoints are exact in binary
TRACKS = np.random.default_rng(0).normal(0.0, 0.01, (2, N)).astype(np.float32)


def test_samples_and_midpoints_are_exact() -> None:
    left = TRACKS[0]
    for i in range(N):
        assert track_at(left, DX, i * DX) == left[i]
        mid = 0.5 * float(left[i]) + 0.5 * float(left[(i + 1) % N])  # the last wraps to 0
        assert track_at(left, DX, (i + 0.5) * DX) == mid


def test_distances_wrap_around_the_period() -> None:
    left = TRACKS[0]
    x = np.arange(-3 * N, 3 * N) * DX / 8.0  # eighths of a sample, exact in binary
    period = N * DX
    for xi in x:
        ref = track_at(left, DX, xi % period)
        assert track_at(left, DX, xi) == ref
        assert track_at(left, DX, xi + period) == ref
        assert track_at(left, DX, xi - 2 * period) == ref


def test_track_equals_periodic_linear_interpolation() -> None:
    dx = 0.05  # not exact in binary: equal to rounding
    track = TRACKS[1]
    x = np.random.default_rng(1).uniform(-5.0, 10.0, 500)
    grid = np.arange(N + 1) * dx
    ref = np.interp(np.mod(x, N * dx), grid, np.append(track, track[0]).astype(np.float64))
    got = track_profile(track, dx, x)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(track).max())
    assert got.tobytes() == np.array([track_at(track, dx, xi) for xi in x]).tobytes()


def test_wheel_heights_rear_wheels_one_wheelbase_back() -> None:
    wheelbase = 2.97
    for x in (0.0, 1.3, 2.5, 15.0):
        fl, fr, rl, rr = wheel_heights(TRACKS, 0.05, x, wheelbase)
        assert (fl, fr) == (track_at(TRACKS[0], 0.05, x), track_at(TRACKS[1], 0.05, x))
        back = x - wheelbase
        assert (rl, rr) == (track_at(TRACKS[0], 0.05, back), track_at(TRACKS[1], 0.05, back))


def test_wheel_heights_equal_the_four_wheel_road() -> None:
    dx, wheelbase = 0.05, 2.97
    road = FourWheelRoad(
        left=TRACKS[0].astype(np.float64),
        right=TRACKS[1].astype(np.float64),
        dx=dx,
        wheelbase=wheelbase,
        periodic=True,
        rear_delay="linear",
    )
    x = np.array([0.0, 0.7, 1.0, 2.0, 3.1])
    got = np.array([wheel_heights(TRACKS, dx, xi, wheelbase) for xi in x]).T
    np.testing.assert_allclose(got, road.heights(x), rtol=1e-12, atol=1e-15)

"""A measured road made periodic: the raised-cosine joint, its continuity in height and slope."""

from __future__ import annotations

import math

import numpy as np
import pytest

from roadenv.road import FourWheelRoad, generate_road
from roadenv.road.loop import joint_samples, joint_weights, loop_road, loop_track

DX = 0.05
A, KAPPA, PHI = 0.01, 2 * math.pi / 7.3, 0.3  # m, rad/m, rad: 100 m is no whole wavelength


def _sine(n: int) -> np.ndarray:
    return A * np.sin(KAPPA * DX * np.arange(n) + PHI)


def _wrapped_differences(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and second differences of a periodic sequence over the wrap, / dx and / dx^2."""
    d1 = (np.roll(p, -1) - p) / DX
    d2 = (np.roll(p, -1) - 2 * p + np.roll(p, 1)) / DX**2
    return d1, d2


def test_the_loop_is_the_closed_form() -> None:
    z = _sine(2001)
    m = 100
    p = loop_track(z, m)
    assert p.shape == (2001 - m,)
    k = np.arange(m)
    w = 0.5 * (1 - np.cos(np.pi * k / m))
    np.testing.assert_array_equal(joint_weights(m), w)
    np.testing.assert_allclose(p[:m], w * z[:m] + (1 - w) * z[2001 - m :], rtol=0, atol=1e-18)
    np.testing.assert_array_equal(p[m:], z[m : 2001 - m])
    # Across the wrap the loop reads the road as measured: ..., z[M-1], z[M], z[M+1].
    mm = 2001 - m
    assert p[-1] == z[mm - 1] and p[0] == z[mm]


def test_height_and_slope_are_continuous_across_the_joint() -> None:
    """The loop samples a C1 periodic function whose slope and curvature have closed bounds.

    For a = z(s), b = z(s + P), z = A sin(kappa s + phi), w = (1 - cos(pi s / J)) / 2:
    p' = w a' + (1 - w) b' + w' (a - b) and
    p'' = w a'' + (1 - w) b'' + 2 w' (a' - b') + w'' (a - b), with |w'| <= pi / 2J and
    |w''| <= pi^2 / 2J^2. Sample differences are bounded by the suprema (mean value
    theorem). A jump or a kink at the joint would break them by orders of magnitude,
    as the plain repeat of the road does.
    """
    n, m = 2001, 100
    joint = m * DX
    z = _sine(n)
    d1, d2 = _wrapped_differences(loop_track(z, m))
    w1, w2 = math.pi / (2 * joint), math.pi**2 / (2 * joint**2)
    slope_bound = A * KAPPA + w1 * 2 * A
    curvature_bound = A * KAPPA**2 + 2 * w1 * 2 * A * KAPPA + w2 * 2 * A
    assert np.abs(d1).max() <= slope_bound
    assert np.abs(d2).max() <= curvature_bound
    # The plain repeat (no joint) jumps where the end meets the start.
    r1, r2 = _wrapped_differences(z)
    assert np.abs(r1).max() > 10 * slope_bound
    assert np.abs(r2).max() > 10 * curvature_bound


def test_a_ramp_joins_without_a_step() -> None:
    # A road climbing 1 % ends 1 m above its start; the loop climbs back over the joint.
    n, m = 2001, 200
    z = 0.01 * DX * np.arange(n)
    p = loop_track(z, m)
    d1, _ = _wrapped_differences(p)
    period = (n - m) * DX
    # p' = g + w' (a - b) = g - w' g P: at most g (1 + pi P / (2 J)) in size.
    assert np.abs(d1).max() <= 0.01 * (1 + math.pi * period / (2 * m * DX))
    assert np.abs(np.diff(p)).max() < 0.01  # no step of the 1 m the ends differ by


def test_loop_road_makes_a_measured_road_periodic() -> None:
    z = _sine(2001)
    road = FourWheelRoad(z, -z, DX, periodic=False, x0=12.0)
    looped = loop_road(road, 5.0)
    assert looped.periodic and looped.rear_delay == "linear"
    assert looped.n_samples == 1901 and looped.period == pytest.approx(1901 * DX)
    assert looped.x0 == 12.0
    np.testing.assert_array_equal(looped.left, loop_track(z, 100))
    np.testing.assert_array_equal(looped.right, loop_track(-z, 100))
    # The heights are continuous where the road wraps (front and rear wheels).
    x = looped.x0 + looped.period + np.array([-1e-6, 1e-6])
    h = looped.heights(x)
    assert np.abs(h[:, 1] - h[:, 0]).max() < 1e-6


def test_a_periodic_road_is_kept_as_it_is() -> None:
    road = generate_road(1, road_class="C", length_m=120.0, dx=DX)
    assert loop_road(road, 5.0) is road


def test_bad_joints_and_short_roads() -> None:
    z = _sine(201)  # 10 m
    road = FourWheelRoad(z, z, DX, periodic=False)
    with pytest.raises(ValueError, match="too short for a joint of 6 m"):
        loop_road(road, 6.0)
    assert loop_road(road, 5.0).n_samples == 101
    with pytest.raises(ValueError, match="joint must span at least 2 samples"):
        loop_road(road, 0.06)
    with pytest.raises(ValueError, match="joint must be a finite number > 0"):
        joint_samples(-1.0, DX)
    with pytest.raises(TypeError, match="road must be a FourWheelRoad"):
        loop_road(z, 5.0)  # type: ignore[arg-type]

"""Discrete obstacles: shapes and positions against their definitions, rear wheels L later."""

from __future__ import annotations

import math

import numpy as np
import pytest

from roadenv.road import FourWheelRoad, generate_profile, generate_road
from roadenv.road.obstacles import (
    Obstacle,
    add_obstacles,
    add_obstacles_to_profile,
    obstacle_tracks,
    parse_obstacle,
)

EPS = np.finfo(np.float64).eps


# --------------------------------------------------------------------------------------
# Shapes
# --------------------------------------------------------------------------------------
def test_half_sine_bump() -> None:
    """H sin(pi s / l): H at the middle, H/2 at l/6 and 5l/6, 0 at both edges and outside."""
    ob = Obstacle("bump", 10.0, 0.06, 0.6)
    x = 10.0 + np.array([-0.1, 0.0, 0.1, 0.3, 0.5, 0.6, 0.7])
    tol = 0.06 * math.pi / 0.6 * 2 * EPS * 11.0  # s = x - position is rounded to eps |x|
    np.testing.assert_allclose(ob.profile(x), [0, 0, 0.03, 0.06, 0.03, 0, 0], rtol=0, atol=tol)
    fine = np.linspace(9.0, 11.0, 200_001)  # area 2 H l / pi, trapezoid rule error ~(h/l)^2
    area = np.trapezoid(ob.profile(fine), fine)
    assert area == pytest.approx(2 * 0.06 * 0.6 / math.pi, rel=1e-6)


def test_cosine_hump() -> None:
    """H/2 (1 - cos(2 pi s / l)): H at the middle, H/2 at the quarters, zero slope at the edges."""
    ob = Obstacle("hump", 20.0, 0.08, 4.0)
    x = 20.0 + np.array([-1.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    tol = 0.08 * math.pi / 4.0 * 2 * EPS * 25.0  # |dh/ds| <= H pi / l, s rounded to eps |x|
    np.testing.assert_allclose(ob.profile(x), [0, 0, 0.04, 0.08, 0.04, 0, 0], rtol=0, atol=tol)
    h = 1e-4
    for edge in (20.0, 24.0):  # one-sided slopes vanish: h(edge +- h) ~ H pi^2 h^2 / l^2
        for xe in (edge - h, edge + h):
            assert ob.profile(xe) <= 0.08 * math.pi**2 * h**2 / 16.0 * (1 + 1e-6)
    fine = np.linspace(19.0, 25.0, 600_001)
    assert np.trapezoid(ob.profile(fine), fine) == pytest.approx(0.08 * 4.0 / 2, rel=1e-9)


def test_pothole_is_one_sided_and_rectangular() -> None:
    ob = Obstacle("pothole", 5.0, 0.04, 0.25, side="left")  # edges exact in binary
    x = np.array([4.99, 5.0, 5.125, 5.2499, 5.25, 5.26])
    np.testing.assert_array_equal(ob.profile(x), [0, -0.04, -0.04, -0.04, 0, 0])
    tr = ob.tracks(x)
    np.testing.assert_array_equal(tr[0], ob.profile(x))
    np.testing.assert_array_equal(tr[1], 0.0)
    right = Obstacle("pothole", 5.0, 0.04, 0.25, side="right").tracks(x)
    np.testing.assert_array_equal(right[::-1], tr)


def test_step_with_and_without_ramp() -> None:
    ramp = Obstacle("step", 50.0, 0.02, 0.5)
    x = np.array([49.0, 50.0, 50.125, 50.25, 50.5, 60.0, 1e4])
    np.testing.assert_allclose(ramp.profile(x), [0, 0, 0.005, 0.01, 0.02, 0.02, 0.02], atol=1e-18)
    sharp = Obstacle("step", 50.0, -0.015, 0.0)
    np.testing.assert_array_equal(sharp.profile([49.999, 50.0, 80.0]), [0, -0.015, -0.015])
    np.testing.assert_array_equal(sharp.tracks([49.0, 51.0]), [[0, -0.015], [0, -0.015]])


def test_obstacles_add_up() -> None:
    a = Obstacle("hump", 0.0, 0.05, 4.0)
    b = Obstacle("pothole", 1.0, 0.02, 0.5, side="right")
    x = np.linspace(-1.0, 6.0, 701)
    both = obstacle_tracks(x, [a, b])
    np.testing.assert_array_equal(both, a.tracks(x) + b.tracks(x))
    np.testing.assert_array_equal(obstacle_tracks(x, []), np.zeros((2, 701)))
    np.testing.assert_array_equal(obstacle_tracks(x, a), a.tracks(x))  # one obstacle alone


# --------------------------------------------------------------------------------------
# On a road: the tracks, and the rear wheels one wheelbase later
# --------------------------------------------------------------------------------------
def test_on_a_flat_road_the_tracks_are_the_obstacles() -> None:
    flat = FourWheelRoad(np.zeros(2001), np.zeros(2001), 0.05, periodic=False)
    obs = [Obstacle("bump", 20.0, 0.05, 0.5), Obstacle("pothole", 60.0, 0.03, 0.4, "right")]
    road = add_obstacles(flat, obs)
    np.testing.assert_array_equal(road.left, obs[0].profile(road.x))
    np.testing.assert_array_equal(road.right, obs[0].profile(road.x) + obs[1].profile(road.x))
    assert road.left.argmax() == 405 and road.x[405] == pytest.approx(20.25)  # the bump's top
    # front wheels on the top at x = 20.25 m, rear wheels there one wheelbase later
    top = road.x[405]
    h = road.heights(np.array([top, top + 2.97]))
    np.testing.assert_allclose(h[:, 0], [0.05, 0.05, 0.0, 0.0], atol=1e-17)
    np.testing.assert_allclose(h[:, 1], [0.0, 0.0, 0.05, 0.05], atol=1e-17)
    # in time: the rear input is the front one delayed by L / V (within a sample)
    prof = road.time_series(10.0, fs=1000.0)
    t_front = prof.t[prof.heights[0].argmax()]
    t_rear = prof.t[prof.heights[2].argmax()]
    assert abs((t_rear - t_front) - 2.97 / 10.0) <= 1e-3 + 1e-12
    rr = prof.heights[3]
    i_hole = np.flatnonzero(rr < 0)  # the rear right wheel in the pothole: 60 m + L
    assert prof.x[i_hole[0]] - 2.97 == pytest.approx(60.0, abs=0.05)
    assert prof.x[i_hole[-1]] - 2.97 == pytest.approx(60.4, abs=0.05)
    assert np.all(prof.heights[2][i_hole] == 0.0)  # the pothole is on the right only


def test_on_a_generated_road_the_random_part_stays() -> None:
    road = generate_road(1, road_class="C", length_m=300.0, dx=0.05)
    obs = [Obstacle("hump", 100.0, 0.07, 3.7), Obstacle("step", 200.0, 0.02, 0.0, "left")]
    out = add_obstacles(road, obs)
    extra = obstacle_tracks(road.x, obs)
    np.testing.assert_array_equal(out.left, road.left + extra[0])
    np.testing.assert_array_equal(out.right, road.right + extra[1])
    assert out.periodic and out.rear_delay == "linear"  # no ringing at the step
    assert out.dx == road.dx and out.wheelbase == road.wheelbase and out.track == road.track
    np.testing.assert_array_equal(out.target_psd, road.target_psd)
    # the rear wheels read the same tracks L back
    xf = np.array([150.0, 210.0])
    np.testing.assert_allclose(out.heights(xf)[2:], out.heights(xf - 2.97)[:2], atol=1e-17)


def test_on_a_time_profile_each_wheel_gets_the_closed_form() -> None:
    prof = generate_profile(2, "C", 36.0, 8.0, 500.0)
    obs = [Obstacle("bump", 30.0, 0.04, 0.5, "right"), Obstacle("hump", 50.0, 0.06, 3.0)]
    out = add_obstacles_to_profile(prof, obs, 2.97)
    front = obstacle_tracks(prof.x, obs)
    rear = obstacle_tracks(prof.x - 2.97, obs)
    np.testing.assert_array_equal(out.heights, prof.heights + np.concatenate([front, rear]))
    np.testing.assert_array_equal(out.t, prof.t)
    np.testing.assert_array_equal(out.x, prof.x)
    d = out.heights - prof.heights
    i_fr, i_rr = d[1].argmax(), d[3].argmax()  # the right bump: front then rear
    assert prof.t[i_rr] - prof.t[i_fr] == pytest.approx(2.97 / 10.0, abs=1.5 / 500.0)
    assert np.all(d[0][prof.x < 49.0] == 0.0)  # the bump is on the right only


# --------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("args", "exc", "match"),
    [
        (("dune", 0.0, 0.1, 1.0), ValueError, "kind must be one of bump, hump, pothole, step"),
        (("bump", 0.0, 0.1, 1.0, "middle"), ValueError, "side must be one of both, left, right"),
        (("pothole", 0.0, 0.1, 1.0), ValueError, "one side"),
        (("bump", 0.0, -0.1, 1.0), ValueError, r"height \(height\) of a bump must be > 0"),
        (("pothole", 0.0, -0.1, 1.0, "left"), ValueError, r"height \(depth\) of a pothole"),
        (("hump", 0.0, 0.1, 0.0), ValueError, "length of a hump must be > 0"),
        (("step", 0.0, 0.0, 1.0), ValueError, "height of a step must be non-zero"),
        (("step", 0.0, 0.1, -1.0), ValueError, "length must be a finite number >= 0"),
        (("bump", float("nan"), 0.1, 1.0), ValueError, "position must be a finite number"),
        (("bump", "ten", 0.1, 1.0), ValueError, "position must be a number"),
        (("bump", 0.0, True, 1.0), ValueError, "height must be a number"),
    ],
)
def test_bad_obstacles(args: tuple, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        Obstacle(*args)


def test_obstacles_off_the_road_or_not_obstacles() -> None:
    flat = FourWheelRoad(np.zeros(201), np.zeros(201), 0.05, periodic=False, x0=5.0)
    with pytest.raises(ValueError, match=r"obstacles\[1\] \(bump from 14.8 to 15.3 m\).*\[5, 15\]"):
        add_obstacles(flat, [Obstacle("step", 6.0, 0.01, 0.0), Obstacle("bump", 14.8, 0.01, 0.5)])
    with pytest.raises(ValueError, match=r"obstacles\[0\]"):
        add_obstacles(flat, [Obstacle("hump", 4.0, 0.01, 3.0)])
    with pytest.raises(TypeError, match=r"obstacles\[0\] must be an Obstacle"):
        add_obstacles(flat, ["bump"])  # type: ignore[list-item]
    with pytest.raises(TypeError, match="road must be a FourWheelRoad"):
        add_obstacles("road", [])  # type: ignore[arg-type]
    prof = generate_profile(0, "C", 36.0, 1.0, 200.0)
    with pytest.raises(ValueError, match="must start where a wheel passes"):
        add_obstacles_to_profile(prof, [Obstacle("bump", 40.0, 0.01, 0.5)], 2.97)
    with pytest.raises(ValueError, match="wheelbase"):
        add_obstacles_to_profile(prof, [], -1.0)


@pytest.mark.parametrize(
    ("kind", "text", "expect"),
    [
        ("bump", "30,0.05,0.5", Obstacle("bump", 30.0, 0.05, 0.5)),
        ("hump", " 40 , 0.07 , 3.7 , left", Obstacle("hump", 40.0, 0.07, 3.7, "left")),
        ("pothole", "5,0.03,0.4,right", Obstacle("pothole", 5.0, 0.03, 0.4, "right")),
        ("step", "12,-0.02", Obstacle("step", 12.0, -0.02, 0.0)),
        ("step", "12,0.02,left", Obstacle("step", 12.0, 0.02, 0.0, "left")),
        ("step", "12,0.02,0.3,right", Obstacle("step", 12.0, 0.02, 0.3, "right")),
    ],
)
def test_parse_obstacle(kind: str, text: str, expect: Obstacle) -> None:
    assert parse_obstacle(kind, text) == expect


@pytest.mark.parametrize(
    ("kind", "text", "match"),
    [
        ("bump", "30,0.05", "--bump must be POSITION,HEIGHT,LENGTH"),
        ("pothole", "5,0.03,0.4", "--pothole must be POSITION,DEPTH,LENGTH,SIDE"),
        ("hump", "a,b,c", "numbers in metres"),
        ("bump", "30,0.05,0.5,up", "side must be one of"),
        ("step", "1,2,3,4,5", "--step must be POSITION,HEIGHT"),
    ],
)
def test_parse_obstacle_errors(kind: str, text: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        parse_obstacle(kind, text)

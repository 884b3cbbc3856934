"""Discrete obstacles in RoadRide-v0: shape and position on each track and under each wheel."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils import seeding

from roadenv.envs.config import ObstacleSpec, make_config
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.envs.vector import RoadRideVectorEnv
from roadenv.vehicle import core as vc

DX = 0.05
L = 2.97  # wheelbase [m]

# On the random road at the defaults (positions from the start, which is x = 0).
OBSTACLES = [
    {"kind": "bump", "position": 30.0, "height": 0.05, "length": 0.5},
    {"kind": "pothole", "position": 50.0, "height": 0.04, "length": 0.4, "side": "left"},
    {"kind": "hump", "position": 70.0, "height": 0.07, "length": 3.7, "side": "right"},
    {"kind": "step", "position": 90.0, "height": 0.02, "length": 0.2},
]


def _float32_sum_bound(z: np.ndarray) -> np.ndarray:
    """Largest rounding of a float32 sum stored as ``z``: half its spacing."""
    return 0.5 * np.spacing(np.abs(z).astype(np.float32)).astype(np.float64)


@pytest.fixture(scope="module")
def flat_road(tmp_path_factory) -> Path:
    """A flat measured road, 300 m: the road under the wheels is the obstacles alone."""
    path = tmp_path_factory.mktemp("roads") / "flat.csv"
    x = DX * np.arange(6001)
    rows = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    np.savetxt(path, rows, delimiter=",", header="x,z_left,z_right", comments="")
    return path


def _closed_forms(s: np.ndarray) -> dict[str, np.ndarray]:
    """The module table of roadenv.road.obstacles, written out for OBSTACLES (left, right)."""
    left = np.zeros_like(s)
    right = np.zeros_like(s)
    u = s - 30.0
    bump = np.where((u >= 0) & (u <= 0.5), 0.05 * np.sin(np.pi * u / 0.5), 0.0)
    u = s - 50.0
    pothole = np.where((u >= 0) & (u < 0.4), -0.04, 0.0)
    u = s - 70.0
    hump = np.where((u >= 0) & (u <= 3.7), 0.035 * (1 - np.cos(2 * np.pi * u / 3.7)), 0.0)
    step = 0.02 * np.clip((s - 90.0) / 0.2, 0.0, 1.0)
    left += bump + pothole + step
    right += bump + hump + step
    return {"left": left, "right": right}


def test_obstacles_on_the_random_road_are_their_closed_forms() -> None:
    plain = RoadRideEnv()
    plain.reset(seed=4)
    env = RoadRideEnv(obstacles=OBSTACLES)
    env.reset(seed=4)
    core = env.core
    road = core.road[0].astype(np.float64)
    base = plain.core.road[0].astype(np.float64)
    s = DX * np.arange(core.n_road)
    period, back = core.road_period, core.road_period - L - 1.0
    want = _closed_forms(s)
    # The step returns to the road's level between P - L - 1 and P - L - 0.5.
    ret = 0.02 * np.clip((s - back) / 0.5, 0.0, 1.0)
    for j, side in enumerate(("left", "right")):
        extra = want[side] - ret
        err = np.abs(road[j] - (base[j] + extra))
        assert np.all(err <= _float32_sum_bound(road[j])), side
    # Spot values of the definition: a crest, a pothole floor on one side, a plateau.
    k = np.rint(np.array([30.25, 50.2, 71.85, 92.0, period - L - 0.25]) / DX).astype(int)
    np.testing.assert_allclose(
        road[0, k] - base[0, k], [0.05, -0.04, 0.0, 0.02, 0.0], rtol=0, atol=1e-8
    )
    np.testing.assert_allclose(
        road[1, k] - base[1, k], [0.05, 0.0, 0.07, 0.02, 0.0], rtol=0, atol=1e-8
    )
    assert [ob.kind for ob in core.episode_obstacles[0]] == ["bump", "pothole", "hump", "step"]
    # The draws before the obstacles are those of the env without them.
    assert env.core.pos[0, 1] == plain.core.pos[0, 1]
    np.testing.assert_array_equal(env.core.noise[0], plain.core.noise[0])


def _lookup_of_closed_form(s: np.ndarray, start: float) -> dict[str, np.ndarray]:
    """The closed forms sampled at the buffer's grid points and interpolated linearly
    between them, as a wheel at s past the start reads them (buffer x = start + s)."""
    u = (start + s) / DX
    k = np.floor(u)
    f = u - k
    s0, s1 = k * DX - start, (k + 1) * DX - start
    h0, h1 = _closed_forms(s0), _closed_forms(s1)
    return {side: (1 - f) * h0[side] + f * h1[side] for side in ("left", "right")}


def test_the_front_wheels_meet_each_obstacle_at_x_and_the_rear_ones_at_x_plus_l(
    flat_road: Path,
) -> None:
    env = RoadRideEnv(
        road_file=str(flat_road), obstacles=OBSTACLES, speed_kmh=72.0, episode_seconds=5.5
    )
    core = env.core
    env.reset(seed=9)
    start = core.start[0]
    xs, wheels = [], []
    done = False
    while not done:
        _, _, te, tr, _ = env.step(np.zeros(4))
        xs.append(core.pos[0, 0] - start)
        wheels.append(core.out[0, vc.OUT_ROAD : vc.OUT_ROAD + 4].copy())
        done = te or tr
    s = np.array(xs)
    h = np.array(wheels).T  # FL, FR, RL, RR against the front axle's distance s
    assert s[-1] > 90.0 + 0.2 + L  # the car drove past every obstacle with both axles
    front = _lookup_of_closed_form(s, start)
    rear = _lookup_of_closed_form(s - L, start)
    atol = 1e-8  # m: float32 samples of heights below 0.07 m (spacing 7.5e-9 m)
    np.testing.assert_allclose(h[0], front["left"], rtol=0, atol=atol)
    np.testing.assert_allclose(h[1], front["right"], rtol=0, atol=atol)
    np.testing.assert_allclose(h[2], rear["left"], rtol=0, atol=atol)
    np.testing.assert_allclose(h[3], rear["right"], rtol=0, atol=atol)
    # The hump's crest: the front right wheel at 71.85 m, the rear right one L later.
    crest = 70.0 + 3.7 / 2
    step = 72.0 / 3.6 * env.config.dt
    assert abs(s[np.argmax(h[1])] - crest) <= step / 2 + 1e-9
    assert abs(s[np.argmax(h[3])] - (crest + L)) <= step / 2 + 1e-9


def test_positions_and_sides_are_drawn_after_the_offset(flat_road: Path) -> None:
    spec = {"kind": "pothole", "position": (10.0, 50.0), "height": 0.04, "length": 0.4}
    env = RoadRideEnv(road_file=str(flat_road), obstacles=[{**spec, "side": "random"}])
    core = env.core
    period = core.road_period
    sides = set()
    for seed in range(12):
        env.reset(seed=seed)
        rng, _ = seeding.np_random(seed)
        rng.integers(1, 2**63)  # sensor-noise seed
        start = rng.uniform(0.0, period)
        position = rng.uniform(10.0, 50.0)
        side = ("left", "right")[int(rng.integers(2))]
        (ob,) = core.episode_obstacles[0]
        assert core.start[0] == start
        assert (ob.position, ob.side) == (position, side)
        sides.add(side)
        # The pothole is on that side of the road buffer, 0.4 m long (8 samples), at
        # its distance past the start, and nowhere else.
        s = np.mod(DX * np.arange(core.n_road) - start, period)
        inside = (s >= position) & (s < position + 0.4)
        j = 0 if side == "left" else 1
        np.testing.assert_array_equal(core.road[0, j], np.where(inside, np.float32(-0.04), 0))
        assert not core.road[0, 1 - j].any()
        assert inside.sum() == 8
    assert sides == {"left", "right"}


def test_vector_env_places_the_obstacles_of_each_single_env(flat_road: Path) -> None:
    opts = {
        "road_file": str(flat_road),
        "obstacles": [
            {"kind": "bump", "position": (5, 40), "height": 0.05, "length": 0.5, "side": "random"}
        ],
        "episode_seconds": 0.5,
    }
    venv = RoadRideVectorEnv(3, **opts)
    venv.reset(seed=20)
    for i in range(3):
        env = RoadRideEnv(**opts)
        env.reset(seed=20 + i)
        assert env.core.episode_obstacles[0] == venv.core.episode_obstacles[i]
        np.testing.assert_array_equal(env.core.road[0], venv.core.road[i])
    assert venv.core.road.strides[0] != 0  # obstacles on a measured road: one copy per env


@pytest.mark.parametrize(
    "obstacle, error, match",
    [
        ({"kind": "ramp", "position": 5, "height": 0.1, "length": 1}, ValueError, "kind must be one of bump, hump, pothole, step"),
        ({"kind": "bump", "position": 5, "height": -0.1, "length": 1}, ValueError, r"obstacles\[0\]: height \(height\) of a bump must be > 0 m"),
        ({"kind": "bump", "position": 5, "height": 0.1, "length": 0}, ValueError, "length of a bump must be > 0 m"),
        ({"kind": "pothole", "position": 5, "height": 0.1, "length": 1}, ValueError, 'a pothole lies on one side: side must be "left", "right" or "random"'),
        ({"kind": "step", "position": 5, "height": 0.0, "length": 0}, ValueError, "height of a step must be non-zero"),
        ({"kind": "bump", "position": (50, 5), "height": 0.1, "length": 1}, ValueError, "position range must have low <= high"),
        ({"kind": "bump", "position": -1, "height": 0.1, "length": 1}, ValueError, r"position must be in \[0, 100000\]"),
        ({"kind": "bump", "position": "5", "height": 0.1, "length": 1}, ValueError, "position must be a number"),
        ({"kind": "bump", "position": 5, "height": 0.1, "length": 1, "side": "up"}, ValueError, "side must be one of both, left, right, random"),
        ({"kind": "bump", "position": 194.0, "height": 0.1, "length": 1}, ValueError, r"obstacles\[0\] \(bump\) must lie within 194.444 m of the start"),
        ({"kind": "bump", "position": 5, "height": 0.1, "length": 1, "width": 2}, TypeError, r"unknown field\(s\) 'width' in obstacles\[0\].*valid obstacle fields: kind, position"),
        ({"kind": "bump", "position": 5, "height": 0.1}, TypeError, r"obstacles\[0\] of RoadRide-v0 is missing field\(s\) length"),
    ],
)  # fmt: skip
def test_bad_obstacles(obstacle: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        make_config(obstacles=[obstacle])


def test_obstacles_option_forms() -> None:
    spec = ObstacleSpec("hump", 20.0, 0.07, 3.7)
    assert make_config(obstacles=[spec]).obstacles == (spec,)
    one = make_config(obstacles={"kind": "hump", "position": 20, "height": 0.07, "length": 3.7})
    assert one.obstacles == (spec,)
    listed = make_config(
        obstacles=[{"kind": "hump", "position": [10, 20], "height": 0.07, "length": 3.7}]
    )
    assert listed.obstacles[0].position == (10.0, 20.0)
    assert listed.obstacles[0].reach == pytest.approx(23.7)
    with pytest.raises(ValueError, match="obstacles must be a tuple of roadenv.envs.ObstacleSpec"):
        make_config(obstacles=["bump"])
    with pytest.raises(ValueError, match="obstacles must be a tuple"):
        make_config(obstacles=3)
    # A short episode still has the 100 m minimum road: obstacles may lie on it.
    assert make_config(
        episode_seconds=1.0, obstacles=[{**one.obstacles[0].__dict__, "position": 90}]
    )
    assert math.isclose(make_config().road_length - L - 1.0, 70 / 3.6 * 10)

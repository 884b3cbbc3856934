"""RoadRide-v0 on a measured road (road_file): the shared road, the start offsets, the joint."""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding

from roadenv.envs.config import make_config
from roadenv.envs.core import measured_road
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.envs.vector import RoadRideVectorEnv
from roadenv.road import generate_road
from roadenv.road.crg import save_crg
from roadenv.road.io import load_four_wheel_road
from roadenv.road.loop import loop_road
from roadenv.vehicle import core as vc

DX = 0.05
LENGTH = 60.0  # m: shorter than an episode at 70 km/h, which repeats it
A, KAPPA = 0.01, 2 * math.pi * 8.5 / LENGTH  # m, rad/m: the road ends half a wave out
JOINT = 5.0  # m (the default road_joint)


def write_measured(path: Path, left: np.ndarray, right: np.ndarray) -> Path:
    x = DX * np.arange(left.size)
    rows = np.column_stack([x, left, right])
    np.savetxt(path, rows, delimiter=",", header="x,z_left,z_right", comments="", fmt="%.17g")
    return path


@pytest.fixture(scope="module")
def sine_road(tmp_path_factory) -> Path:
    """A 60 m measured road whose ends do not meet: 8.5 waves, the left one ending 2A lower."""
    s = DX * np.arange(int(round(LENGTH / DX)) + 1)
    path = tmp_path_factory.mktemp("roads") / "sine.csv"
    return write_measured(path, A * np.cos(KAPPA * s), A * np.cos(KAPPA * s + 0.4))


def _draws_by_hand(seed: int, period: float) -> float:
    """The start offset of an episode: the noise seed, then uniform over the period."""
    rng, _ = seeding.np_random(seed)
    rng.integers(1, 2**63)  # sensor-noise seed
    return float(rng.uniform(0.0, period))


def test_the_env_drives_the_looped_road_shared_by_every_env(sine_road: Path) -> None:
    venv = RoadRideVectorEnv(6, road_file=str(sine_road), episode_seconds=0.5)
    core = venv.core
    want = loop_road(load_four_wheel_road(sine_road, dx=DX), JOINT)
    assert core.n_road == want.n_samples == 1201 - 100
    assert core.road_period == pytest.approx(want.period)
    np.testing.assert_array_equal(core.measured[0], want.left.astype(np.float32))
    np.testing.assert_array_equal(core.measured[1], want.right.astype(np.float32))
    # One read-only copy: every env's road is a view of it.
    assert core.road.shape == (6, 2, core.n_road) and core.road.strides[0] == 0
    assert not core.road.flags.writeable and not core.measured.flags.writeable
    assert np.shares_memory(core.road, core.measured)
    obs, info = venv.reset(seed=3)
    assert list(info) and core.road.strides[0] == 0  # a reset copies nothing
    with pytest.raises(ValueError, match="read-only"):
        core.road[0, 0, 0] = 1.0


def test_start_offset_is_drawn_from_the_seed(sine_road: Path) -> None:
    env = RoadRideEnv(road_file=str(sine_road), obs_mode="full")
    core = env.core
    period = core.road_period
    for seed in (0, 1, 2):
        obs, info = env.reset(seed=seed)
        start = _draws_by_hand(seed, period)
        assert core.start[0] == start
        assert core.pos[0, 0] == start
        assert 0.0 <= start < period
        # At rest on the road under the wheels there: front at start, rear at start - L.
        names = env.observation_names
        road_obs = [obs[names.index(f"road_{c}")] for c in ("FL", "FR", "RL", "RR")]
        want = loop_road(load_four_wheel_road(sine_road, dx=DX), JOINT)
        x = np.array([start, start - env.config.vehicle.wheelbase])
        h = want.heights(x[:1])[:, 0]
        np.testing.assert_allclose(road_obs, h, rtol=0, atol=1e-8)  # float32 road
        assert info["road_class_index"] == -1  # a measured road has no ISO class
    # The same seed gives the same offset; a vector env's env i is a single env seeded s + i.
    first = env.reset(seed=7)[0]
    assert env.reset(seed=7)[0].tobytes() == first.tobytes()
    venv = RoadRideVectorEnv(3, road_file=str(sine_road), obs_mode="full")
    venv.reset(seed=7)
    assert venv.core.start.tolist() == [_draws_by_hand(7 + i, period) for i in range(3)]


def test_gym_make_takes_the_road_file(sine_road: Path) -> None:
    env = gym.make("RoadRide-v0", road_file=str(sine_road))
    env.reset(seed=0)
    assert env.unwrapped.core.measured is not None
    venv = gym.make_vec(
        "RoadRide-v0", num_envs=2, vectorization_mode="vector_entry_point", road_file=sine_road
    )
    venv.reset(seed=0)
    assert venv.unwrapped.core.road.strides[0] == 0
    assert venv.unwrapped.config.road_file == str(sine_road)


def test_the_joint_is_continuous_where_the_road_repeats(sine_road: Path) -> None:
    """An episode of 4 s at 70 km/h (78 m) drives over the 55 m loop's joint at least once.

    Per step the road under each wheel moves by at most V dt times the loop's largest
    slope, A kappa + (pi / 2J) 2A (tests/road/test_loop.py), plus the float32 rounding
    of the road; the plain repeat of this road would jump by up to 2A.
    """
    env = RoadRideEnv(road_file=str(sine_road), episode_seconds=4.0)
    core = env.core
    env.reset(seed=11)
    start = core.start[0]
    heights, xs = [core.out[0, vc.OUT_ROAD : vc.OUT_ROAD + 4].copy()], [start]
    done = False
    while not done:
        _, _, te, tr, _ = env.step(np.zeros(4))
        heights.append(core.out[0, vc.OUT_ROAD : vc.OUT_ROAD + 4].copy())
        xs.append(core.pos[0, 0])
        done = te or tr
    period = core.road_period
    assert math.floor(xs[-1] / period) > math.floor(start / period)  # the front wrapped
    step = 70.0 / 3.6 * env.config.dt
    bound = step * (A * KAPPA + math.pi / (2 * JOINT) * 2 * A) + 2 * np.spacing(np.float32(A))
    dz = np.abs(np.diff(np.array(heights), axis=0))
    assert dz.max() <= bound
    # Without the joint the road would jump by more than this bound where it wraps.
    raw = load_four_wheel_road(sine_road, dx=DX)
    assert abs(raw.left[-1] - raw.left[0]) > 3 * bound


def test_a_periodic_crg_is_driven_as_it_is(tmp_path: Path) -> None:
    road = generate_road(4, road_class="C", length_m=120.0, dx=DX)
    path = save_crg(tmp_path / "c.crg", road)
    env = RoadRideEnv(road_file=str(path))
    assert env.core.n_road == road.n_samples  # no joint: the file repeats itself
    np.testing.assert_array_equal(env.core.measured[0], road.left.astype(np.float32))
    np.testing.assert_array_equal(env.core.measured[1], road.right.astype(np.float32))


def test_pickle_keeps_one_shared_road(sine_road: Path) -> None:
    venv = RoadRideVectorEnv(4, road_file=str(sine_road), episode_seconds=0.5)
    venv.reset(seed=2)
    venv.step(np.zeros((4, 4)))
    clone = pickle.loads(pickle.dumps(venv))
    assert clone.core.road.strides[0] == 0 and not clone.core.road.flags.writeable
    a = np.random.default_rng(1).uniform(-1, 1, (20, 4, 4))
    for act in a:
        o1 = venv.step(act)[0]
        o2 = clone.step(act)[0]
        assert o1.tobytes() == o2.tobytes()


def test_memory_of_4096_envs_on_a_measured_road(sine_road: Path) -> None:
    from numpy.lib.array_utils import byte_bounds

    core = RoadRideVectorEnv(4096, road_file=str(sine_road)).core
    lo, hi = byte_bounds(core.road)
    assert hi - lo == core.measured.nbytes == 2 * core.n_road * 4  # the road, held once
    own = sum(v.nbytes for k, v in vars(core).items() if isinstance(v, np.ndarray) and k != "road")
    # bytes per env: about 1 kB of state, where a copy of this road alone would be 8.8 kB
    assert (own + hi - lo) / 4096 < 2_000


@pytest.mark.parametrize(
    "options, match",
    [
        ({"road_file": 3}, "road_file must be None or the path of a road file"),
        ({"road_file": "no/such/road.crg"}, "road_file must be an existing road file"),
        ({"road_file": "road.txt"}, "road_file: path must end in .npz, .csv or .crg"),
        ({"road_joint": 0.5}, r"road_joint must be in \[1, 1000\]"),
        ({"road_joint": "5"}, "road_joint must be a number"),
    ],
)
def test_bad_road_options(options: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        make_config(**options)


def test_random_road_options_do_not_go_with_a_road_file(sine_road: Path) -> None:
    with pytest.raises(ValueError, match="road_class='D' describe.*leave road_class"):
        make_config(road_file=str(sine_road), road_class="D")
    with pytest.raises(ValueError, match="compensate=False describe"):
        RoadRideEnv(road_file=str(sine_road), compensate=False)


def test_bad_road_files_fail_when_the_env_is_made(tmp_path: Path, sine_road: Path) -> None:
    short = write_measured(tmp_path / "short.csv", np.zeros(150), np.zeros(150))  # 7.45 m
    with pytest.raises(ValueError, match=r"road_file: the road is 7.45 m long.*joint of 5 m"):
        RoadRideEnv(road_file=str(short))
    assert RoadRideEnv(road_file=str(short), road_joint=3.0).core.n_road == 150 - 60
    bad = tmp_path / "bad.csv"
    bad.write_text("x,z_left,z_right\n0,0,0\n0.05,nan,0\n0.1,0,0\n")
    with pytest.raises(ValueError, match="road_file: .*bad.csv: column z_left holds NaN"):
        RoadRideEnv(road_file=str(bad))
    cfg = make_config(
        road_file=str(sine_road),
        obstacles=[{"kind": "bump", "position": 51.0, "height": 0.05, "length": 0.5}],
    )
    with pytest.raises(ValueError, match=r"obstacles\[0\] \(bump\) must lie within 51.08 m"):
        measured_road(cfg)

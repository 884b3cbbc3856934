"""RoadRide-v0: registration, API contracts, determinism, equivalences, reward terms, bad input."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import roadenv
from roadenv.comfort import weighted_rms
from roadenv.envs import RewardWeights, RideConfig
from roadenv.envs import core as ec
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.envs.sb3 import RoadRideSB3VecEnv, make_sb3_vec_env
from roadenv.envs.vector import RoadRideVectorEnv

SHORT = {"episode_seconds": 0.5}  # 50 steps: episodes end inside the tests


def _actions(n: int, seed: int = 0, batch: int | None = None) -> np.ndarray:
    shape = (n, 4) if batch is None else (n, batch, 4)
    return np.random.default_rng(seed).uniform(-1.2, 1.2, shape).astype(np.float32)


def _rollout(env: gym.Env, seed: int, actions: np.ndarray) -> list[tuple]:
    obs, _ = env.reset(seed=seed)
    rows = [(obs.copy(), 0.0, False, False)]
    for a in actions:
        obs, r, te, tr, _ = env.step(a)
        rows.append((obs.copy(), r, te, tr))
        if te or tr:
            obs, _ = env.reset()
            rows.append((obs.copy(), 0.0, False, False))
    return rows


# --- registration ------------------------------------------------------------------------
def test_make_registered_env() -> None:
    env = gym.make("RoadRide-v0")
    assert isinstance(env.unwrapped, RoadRideEnv)
    assert env.action_space == gym.spaces.Box(-1, 1, (4,), np.float32)
    obs, info = env.reset(seed=0)
    assert obs.shape == (ec.N_SENSORS,) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    assert set(info) >= {"reward_comfort", "weighted_acc", "tire_force", "deflection"}


@pytest.mark.integration
def test_make_with_module_prefix_in_fresh_interpreter() -> None:
    code = (
        "import gymnasium as gym; e = gym.make('roadenv:RoadRide-v0'); o, _ = e.reset(seed=1); "
        "print(type(e.unwrapped).__name__, o.shape)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["RoadRideEnv", "(22,)"]


def test_make_vec_native() -> None:
    venv = gym.make_vec("RoadRide-v0", num_envs=3, vectorization_mode="vector_entry_point", **SHORT)
    assert isinstance(venv, RoadRideVectorEnv)
    obs, info = venv.reset(seed=0)
    assert obs.shape == (3, ec.N_SENSORS)
    assert info["tire_force"].shape == (3, 4)
    assert venv.single_action_space.shape == (4,)


# --- checkers ------------------------------------------------------------------------------
def test_gymnasium_env_checker_no_warnings() -> None:
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(RoadRideEnv(), skip_render_check=True)
        check_env(RoadRideEnv(obs_mode="full", preview_points=4), skip_render_check=True)


def test_sb3_env_checker_no_warnings() -> None:
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(RoadRideEnv(), warn=True)


# --- determinism and equivalence --------------------------------------------------------------
def test_same_seed_bitwise_identical_episodes() -> None:
    acts = _actions(120)
    a = _rollout(RoadRideEnv(**SHORT, sensor_noise=0.05, payload_kg=(0, 200)), 7, acts)
    b = _rollout(RoadRideEnv(**SHORT, sensor_noise=0.05, payload_kg=(0, 200)), 7, acts)
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert ra[0].tobytes() == rb[0].tobytes()
        assert ra[1:] == rb[1:]
    c = _rollout(RoadRideEnv(**SHORT), 8, acts)
    assert not np.array_equal(a[5][0], c[5][0])


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"obs_mode": "full", "preview_points": 3},
        {
            "sensor_noise": 0.1,
            "speed_kmh": (40, 100),
            "road_class": ("B", "C", "D"),
            "payload_kg": (0.0, 300.0),
        },
    ],
)
def test_vector_env_equals_single_envs(options: dict) -> None:
    n, seed, steps = 3, 11, 120  # two and a half episodes, NEXT_STEP autoreset
    acts = _actions(steps, seed=1, batch=n)
    venv = RoadRideVectorEnv(n, **SHORT, **options)
    singles = [RoadRideEnv(**SHORT, **options) for _ in range(n)]
    obs_v, _ = venv.reset(seed=seed)
    for i, e in enumerate(singles):
        assert e.reset(seed=seed + i)[0].tobytes() == obs_v[i].tobytes()
    need_reset = [False] * n
    for t in range(steps):
        obs_v, r_v, te_v, tr_v, _ = venv.step(acts[t])
        for i, e in enumerate(singles):
            if need_reset[i]:
                o, _ = e.reset()
                r, te, tr = 0.0, False, False
                need_reset[i] = False
            else:
                o, r, te, tr, _ = e.step(acts[t, i])
                need_reset[i] = te or tr
            assert obs_v[i].tobytes() == o.tobytes(), (t, i)
            assert r_v[i] == r and te_v[i] == te and tr_v[i] == tr, (t, i)


def test_sb3_vec_env_equals_dummy_vec_env() -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv

    n, seed, steps = 3, 5, 110
    acts = _actions(steps, seed=2, batch=n)
    ours = make_sb3_vec_env(n, seed=seed, monitor=False, **SHORT)
    dummy = DummyVecEnv([lambda: RoadRideEnv(**SHORT) for _ in range(n)])
    dummy.seed(seed)
    assert ours.reset().tobytes() == dummy.reset().tobytes()
    n_done = 0
    for t in range(steps):
        o1, r1, d1, i1 = ours.step(acts[t])
        o2, r2, d2, i2 = dummy.step(acts[t])
        assert o1.tobytes() == o2.tobytes(), t
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for a, b in zip(i1, i2, strict=True):
            assert ("terminal_observation" in a) == ("terminal_observation" in b)
            if "terminal_observation" in a:
                n_done += 1
                assert a["terminal_observation"].tobytes() == b["terminal_observation"].tobytes()
                assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"] is True
    assert (
        n_done == 2 * n
    )  # every env ended twice (50-step episodes) and was reset in the same step


def test_sb3_vec_env_api() -> None:
    venv = RoadRideSB3VecEnv(2, **SHORT)
    venv.seed(3)
    obs = venv.reset()
    assert obs.shape == (2, ec.N_SENSORS)
    assert venv.get_attr("config")[0].episode_seconds == 0.5
    assert venv.env_is_wrapped(gym.Wrapper) == [False, False]
    wrapped = make_sb3_vec_env(2, seed=0, **SHORT)  # VecMonitor
    wrapped.reset()
    for _ in range(50):
        _, _, dones, infos = wrapped.step(np.zeros((2, 4)))
    assert dones.all() and "episode" in infos[0] and infos[0]["episode"]["l"] == 50


def test_pickle_round_trip_continues_identically() -> None:
    env = gym.make("RoadRide-v0", **SHORT)
    env.reset(seed=4)
    for a in _actions(10):
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    for a in _actions(60, seed=9):
        o1, r1, te1, tr1, _ = env.step(a)
        o2, r2, te2, tr2, _ = clone.step(a)
        assert o1.tobytes() == o2.tobytes() and r1 == r2 and (te1, tr1) == (te2, tr2)
        if te1 or tr1:
            assert env.reset()[0].tobytes() == clone.reset()[0].tobytes()
    venv = RoadRideVectorEnv(2, **SHORT)
    venv.reset(seed=1)
    vclone = pickle.loads(pickle.dumps(venv))
    a = _actions(1, batch=2)[0]
    assert venv.step(a)[0].tobytes() == vclone.step(a)[0].tobytes()


# --- reward --------------------------------------------------------------------------------
def test_passive_scores_about_minus_one_per_step() -> None:
    venv = RoadRideVectorEnv(8)
    venv.reset(seed=123)
    a = np.tile(venv.core.damping_to_action(venv.config.vehicle.passive_damping), (8, 1))
    total = np.zeros(8)
    for _ in range(venv.config.n_steps):
        _, r, te, tr, _ = venv.step(a)
        total += r
        assert not te.any()
    mean = total.mean() / venv.config.n_steps
    assert -1.25 < mean < -0.8, mean


def test_reward_terms_agree_with_ride_metrics() -> None:
    cfg = RideConfig(episode_seconds=5.0)
    w = cfg.reward
    env = RoadRideEnv(config=cfg)
    env.reset(seed=21)
    rec: dict[str, list] = {
        k: []
        for k in (
            "reward_comfort",
            "reward_roll",
            "reward_tyre",
            "reward_travel",
            "body_acc",
            "roll",
            "tire_force",
            "deflection",
            "reward_bump",
            "bump_force",
        )
    }
    rewards = []
    for a in _actions(cfg.n_steps, seed=3):
        _, r, te, tr, info = env.step(a)
        rewards.append(r)
        for k in rec:
            rec[k].append(info[k])
        if te or tr:
            break
    arr = {k: np.asarray(v) for k, v in rec.items()}
    # Comfort: the streaming filter's episode mean equals the offline ISO 2631 weighted RMS.
    aw_rms_reward = np.sqrt(arr["reward_comfort"].mean() / w.comfort) * w.comfort_ref
    aw_rms_offline = weighted_rms(arr["body_acc"], cfg.control_hz, "k")
    assert aw_rms_reward == pytest.approx(aw_rms_offline, rel=1e-9)
    roll_rms = np.sqrt(np.mean(arr["roll"] ** 2))
    assert np.sqrt(arr["reward_roll"].mean() / w.roll) * w.roll_ref == pytest.approx(
        roll_rms, rel=1e-9
    )
    f0 = cfg.vehicle.static_tyre_load
    rel = np.mean((arr["tire_force"] / f0) ** 2)
    assert arr["reward_tyre"].mean() / w.tyre * w.tyre_ref**2 == pytest.approx(rel, rel=1e-9)
    trav = np.mean((arr["deflection"] / cfg.travel_limit) ** 2)
    assert arr["reward_travel"].mean() / w.travel * w.travel_ref**2 == pytest.approx(trav, rel=1e-9)
    contacts = np.count_nonzero(arr["bump_force"])
    assert arr["reward_bump"].sum() == pytest.approx(w.bump * contacts)
    terms = sum(
        arr[k]
        for k in ("reward_comfort", "reward_roll", "reward_tyre", "reward_travel", "reward_bump")
    )
    np.testing.assert_allclose(-terms, rewards, rtol=1e-12)


def test_reward_weights_option() -> None:
    env = RoadRideEnv(reward={"comfort": 0.0, "roll": 0.0, "tyre": 0.0, "travel": 0.0, "bump": 0.0})
    env.reset(seed=0)
    assert all(env.step(a)[1] == 0.0 for a in _actions(20))
    assert isinstance(RoadRideEnv(reward=RewardWeights(comfort=1.0)).config.reward, RewardWeights)


# --- episode end ------------------------------------------------------------------------------
def test_truncation_at_time_limit() -> None:
    env = RoadRideEnv(episode_seconds=0.12, control_hz=125.0)
    env.reset(seed=0)
    flags = [env.step(np.zeros(4))[2:4] for _ in range(15)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])


def test_termination_on_sustained_liftoff_with_penalty() -> None:
    env = RoadRideEnv(road_class="H", speed_kmh=120.0, liftoff_seconds=0.05)
    env.reset(seed=0)
    steps = 0
    for _ in range(1000):
        _, r, te, tr, info = env.step(np.ones(4))
        steps += 1
        if te:
            break
    assert te and not tr and (info["liftoff"] or info["overtravel"])
    remaining = env.config.n_steps - steps
    assert info["reward_terminal"] == pytest.approx(ec.TERMINAL_PENALTY_PER_STEP * remaining)
    assert r <= -info["reward_terminal"]


def test_no_termination_at_default_condition_with_passive() -> None:
    venv = RoadRideVectorEnv(16)
    venv.reset(seed=77)
    a = np.tile(venv.core.damping_to_action(venv.config.vehicle.passive_damping), (16, 1))
    for _ in range(venv.config.n_steps):
        _, _, te, _, _ = venv.step(a)
        assert not te.any()


# --- actions and bad input ----------------------------------------------------------------------
def test_action_mapping_and_clipping() -> None:
    env = RoadRideEnv(damper_lag=0.0)
    env.reset(seed=0)
    info = env.step(np.array([-1.0, 1.0, 0.0, 5.0]))[4]
    v = env.config.vehicle
    np.testing.assert_allclose(
        info["damping"], [v.c_min, v.c_max, 0.5 * (v.c_min + v.c_max), v.c_max]
    )
    env2 = RoadRideEnv(damper_lag=0.0)
    env2.reset(seed=0)
    assert env2.step(np.array([-1.0, 1.0, 0.0, 1.0]))[0].tobytes() == env.core.obs[0].tobytes()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises(bad: float) -> None:
    env = RoadRideEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([0.0, bad, 0.0, 0.0]))


def test_wrong_action_shape_raises() -> None:
    env = RoadRideEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(3))


def test_unknown_option_is_type_error() -> None:
    with pytest.raises(TypeError, match="road_clas.*valid options"):
        gym.make("RoadRide-v0", road_clas="C")


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"road_class": "Z"}, "road_class"),
        ({"speed_kmh": -5.0}, "speed_kmh"),
        ({"speed_kmh": (100.0, 50.0)}, "speed_kmh"),
        ({"coherence": "partial"}, "coherence"),
        ({"obs_mode": "pixels"}, "obs_mode"),
        ({"episode_seconds": 0.0}, "episode_seconds"),
        ({"control_hz": 50.0}, "control_hz"),
        ({"substeps": 0}, "substeps"),
        ({"tyre": "solid"}, "tyre"),
        ({"damper_lag": -0.01}, "damper_lag"),
        ({"road_dx": 0.5}, "road_dx"),
        ({"sensor_noise": -1.0}, "sensor_noise"),
        ({"payload_kg": (0.0, 5000.0)}, "payload_kg"),
        ({"reward": {"comfort": -1.0}}, "comfort"),
        ({"vehicle": {"sprung_mass": 0.0}}, "sprung_mass"),
        ({"vehicle": {"c_min": 6000.0}}, "c_min"),
    ],
)
def test_bad_options_are_value_errors(options: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        RoadRideEnv(**options)


def test_bad_vector_sizes() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        RoadRideVectorEnv(0)
    with pytest.raises(ValueError, match="n_envs"):
        RoadRideSB3VecEnv(0)


# --- render ----------------------------------------------------------------------------------
def test_render_rgb_array_and_record_video(tmp_path: os.PathLike) -> None:
    folder = os.path.join(tmp_path, "videos")
    env = gym.make("RoadRide-v0", render_mode="rgb_array", episode_seconds=0.2)
    env = gym.wrappers.RecordVideo(env, folder, episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (360, 640, 3) and frame.dtype == np.uint8 and frame.std() > 0
    done = False
    while not done:
        _, _, te, tr, _ = env.step(env.action_space.sample())
        done = te or tr
    env.close()
    videos = [p for p in os.listdir(folder) if p.endswith(".mp4")]
    assert videos and os.path.getsize(os.path.join(folder, videos[0])) > 1000


def test_import_does_not_compile_kernels() -> None:
    code = "import sys, roadenv; print('roadenv.envs.core' in sys.modules, 'numba' in sys.modules)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.stdout.split() == ["False", "False"], res.stderr
    assert roadenv.ENV_ID == "RoadRide-v0"


# --- the env drives the same physics and road as the vehicle and road modules ---------------------
def test_env_road_under_wheels_matches_four_wheel_road() -> None:
    from roadenv.road.profile import FourWheelRoad

    env = RoadRideEnv(speed_kmh=63.0)
    env.reset(seed=2)
    core = env.core
    road = FourWheelRoad(
        left=core.road[0, 0].astype(np.float64),
        right=core.road[0, 1].astype(np.float64),
        dx=env.config.road_dx,
        wheelbase=env.config.vehicle.wheelbase,
        periodic=True,
        rear_delay="linear",
    )
    for _ in range(40):
        env.step(np.zeros(4))
    x = core.pos[0, 0]
    from roadenv.vehicle import core as vc

    np.testing.assert_allclose(
        core.out[0, vc.OUT_ROAD : vc.OUT_ROAD + 4], road.heights([x])[:, 0], rtol=1e-12, atol=1e-15
    )
    assert x == pytest.approx(40 * 0.01 * 63.0 / 3.6)


def test_env_step_equals_vehicle_core_advance() -> None:
    from roadenv.road.lookup import track_at
    from roadenv.vehicle import core as vc

    env = RoadRideEnv(damper_lag=0.015)
    env.reset(seed=3)
    core = env.core
    x = core.state[0].copy()
    c_act = core.c_act[0].copy()
    h, n_sub = env.config.h, env.config.substeps
    stages = np.empty((2 * n_sub + 1, 4))
    out = np.empty(vc.N_OUT)
    for a in _actions(30, seed=5):
        pos, v = core.pos[0, 0], core.pos[0, 1]
        for s in range(2 * n_sub + 1):
            core_x = pos + 0.5 * s * h * v
            stages[s] = [
                track_at(core.road[0, 0], env.config.road_dx, core_x),
                track_at(core.road[0, 1], env.config.road_dx, core_x),
                track_at(
                    core.road[0, 0], env.config.road_dx, core_x - env.config.vehicle.wheelbase
                ),
                track_at(
                    core.road[0, 1], env.config.road_dx, core_x - env.config.vehicle.wheelbase
                ),
            ]
        c_cmd = core.action_to_damping(a.astype(np.float64))
        vc.advance_one(x, c_act, core.params[0], core._opts, c_cmd, stages, h, n_sub, out)
        env.step(a)
        np.testing.assert_array_equal(core.state[0], x)
        np.testing.assert_array_equal(core.out[0], out)


def test_vector_env_memory_per_env_is_lean() -> None:
    core = RoadRideVectorEnv(64).core
    per_env = sum(v.nbytes for v in vars(core).values() if isinstance(v, np.ndarray)) / 64
    assert per_env < 40_000, per_env  # bytes: 4,096 envs stay far below 1 GB (road: 2 x float32)

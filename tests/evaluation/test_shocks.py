"""Shock metrics (peak body acceleration, peak tyre-load loss) and evaluation on a road file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents import make_agent
from roadenv.envs.config import make_config
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.evaluation import METRICS, evaluate, rollout, to_json, to_markdown
from roadenv.evaluation.rollout import _road_digest, env_for

POTHOLE = {"kind": "pothole", "position": 20.0, "height": 0.06, "length": 0.5, "side": "left"}
OPTIONS = {"episode_seconds": 2.0, "obstacles": [POTHOLE]}


def test_shock_metrics_equal_a_hand_computation_on_a_single_env_episode() -> None:
    agent = make_agent("skyhook", make_config(**OPTIONS))
    env = RoadRideEnv(**OPTIONS)
    obs, info = env.reset(seed=3)
    f0 = env.config.vehicle.static_tyre_load
    acc, tyre = [], []
    done = False
    while not done:
        action, _ = agent.predict(obs)
        obs, _, te, tr, info = env.step(action)
        acc.append(info["body_acc"])
        tyre.append(info["tire_force"])
        done = te or tr
    acc_max = max(abs(a) for a in acc)
    loss = max(0.0, max(float(np.max(-f / f0)) for f in tyre))
    r = rollout(agent, env_for(1, OPTIONS), seed=3)
    assert r.metrics["body_acc_max"][0] == pytest.approx(acc_max, rel=1e-15)
    assert r.metrics["tire_load_loss_max"][0] == pytest.approx(loss, rel=1e-15)
    # The pothole on the left takes most of a front-left tyre's load for a moment.
    assert 0.3 < loss <= 1.0
    plain = rollout(agent, env_for(1, {"episode_seconds": 2.0}), seed=3)
    assert plain.metrics["tire_load_loss_max"][0] < 0.5 * loss
    assert plain.metrics["body_acc_max"][0] < acc_max


def test_new_metrics_are_named_with_their_units() -> None:
    from roadenv.comfort.metrics import RIDE_METRICS

    for name in ("body_acc_max", "tire_load_loss_max"):
        assert METRICS[name][0] == RIDE_METRICS[name][0]
    assert METRICS["body_acc_max"][0] == "m/s^2" and METRICS["tire_load_loss_max"][0] == "-"


def test_every_agent_drives_the_same_offsets_on_a_road_file(measured_csv: Path) -> None:
    agents = {
        "skyhook": make_agent("skyhook", make_config()),
        "lqr": make_agent("lqr", make_config(obs_mode="full")),
    }
    res = evaluate(
        agents,
        episodes=3,
        seed=5,
        conditions=[(str(measured_csv), 50.0)],
        env_options={"episode_seconds": 1.0},
        progress=False,
        psd=False,
    )
    (cond,) = res.conditions
    assert cond.roads_match and cond.measured
    assert cond.road_name == "scan.csv" and cond.label == "scan.csv 50 km/h"
    assert "### Measured road scan.csv, 50 km/h" in to_markdown(res)
    assert "peak acc [m/s²]" in to_markdown(res) and "peak tyre-load loss [-]" in to_markdown(res)
    doc = json.loads(to_json(res))
    assert doc["conditions"][0]["road_class"] == str(measured_csv)
    assert {"body_acc_max", "tire_load_loss_max"} <= set(doc["conditions"][0]["agents"]["lqr"])
    # The road hash covers the offsets: the shared road alone is the same for every seed.
    a, b = (
        env_for(2, {"road_file": str(measured_csv)}),
        env_for(2, {"road_file": str(measured_csv)}),
    )
    a.reset(seed=5)
    b.reset(seed=6)
    assert np.array_equal(a.core.road, b.core.road) and _road_digest(a) != _road_digest(b)
    b.reset(seed=5)
    assert _road_digest(a) == _road_digest(b)


def test_a_bad_road_file_fails_before_any_episode(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="road_file must be an existing road file"):
        evaluate({}, episodes=2, conditions=[("no/such/road.crg", 50.0)], progress=False)
    short = tmp_path / "short.csv"
    short.write_text("x,z_left,z_right\n" + "".join(f"{0.05 * i},0,0\n" for i in range(50)))
    with pytest.raises(ValueError, match="road_file: .*too short for a joint"):
        evaluate({}, episodes=2, conditions=[(str(short), 50.0)], progress=False)
    with pytest.raises(ValueError, match="env_options must not set road_file"):
        evaluate({}, episodes=2, env_options={"road_file": str(short)}, progress=False)


def test_simulate_reports_the_peak_tyre_load_loss_per_corner() -> None:
    from roadenv.road import generate_profile
    from roadenv.road.obstacles import Obstacle, add_obstacles_to_profile
    from roadenv.vehicle.simulate import ride_metrics, simulate

    profile = generate_profile(2, "C", 50.0, 3.0, 500.0)
    pothole = Obstacle("pothole", 20.0, 0.04, 0.5, "right")
    response = simulate(add_obstacles_to_profile(profile, [pothole], 2.97), 2300.0)
    m = ride_metrics(response)
    by_hand = [
        max(0.0, float(np.max(-response.tire_force[i] / response.static_load[i]))) for i in range(4)
    ]
    assert m["tire_load_loss_max"] == pytest.approx(by_hand, rel=1e-15)
    assert by_hand[1] > by_hand[0]  # the pothole is on the right

"""The classical laws make the textbook decision on hand-made ``sensors`` observations."""

from __future__ import annotations

import numpy as np
import pytest

from agents import AGENTS, make_agent
from agents.base import action_to_damping, damping_to_action
from agents.laws import ADD, Groundhook, Hybrid, Skyhook, SkyhookADD, SkyhookOnOff
from roadenv.envs import core as ec
from roadenv.vehicle.params import VehicleParams

P = VehicleParams()
C_MIN, C_MAX = P.c_min, P.c_max


def sensors(
    a_s: float | np.ndarray = 0.0,
    v_s: float | np.ndarray = 0.0,
    v_r: float | np.ndarray = 0.0,
    x_r: float | np.ndarray = 0.0,
) -> np.ndarray:
    """A batch of ``sensors`` observations (n, 22) with these per-corner signals."""
    arrays = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(v, float)) for v in (a_s, v_s, v_r, x_r))
    )
    n = arrays[0].shape[0]
    obs = np.zeros((n, ec.N_SENSORS), dtype=np.float32)
    a, vs, vr, xr = arrays
    obs[:, ec.OBS_BODY_ACC : ec.OBS_BODY_ACC + 4] = a[:, None]
    obs[:, ec.OBS_BODY_VEL : ec.OBS_BODY_VEL + 4] = vs[:, None]
    obs[:, ec.OBS_DEFLECTION : ec.OBS_DEFLECTION + 4] = xr[:, None]
    obs[:, ec.OBS_DEFLECTION_RATE : ec.OBS_DEFLECTION_RATE + 4] = vr[:, None]
    return obs


def coeff(agent, obs: np.ndarray) -> np.ndarray:
    """The coefficient the agent commands [N s/m] (through predict and the env's mapping)."""
    actions, _ = agent.predict(obs)
    assert actions.dtype == np.float32
    assert np.all(np.abs(actions) <= 1.0)
    return action_to_damping(actions, P)


def test_action_mapping_is_the_envs() -> None:
    from roadenv.envs.config import RideConfig
    from roadenv.envs.core import RideCore

    core = RideCore(RideConfig(), 1)
    c = np.array([300.0, 1234.0, 2300.0, 5000.0])
    a = damping_to_action(c, P)
    np.testing.assert_allclose(core.action_to_damping(a.astype(np.float64)), c, rtol=1e-6)
    np.testing.assert_allclose(a, core.damping_to_action(c), atol=1e-7)


def test_passive_soft_hard() -> None:
    obs = sensors(v_s=[0.3, -0.2], v_r=[0.1, 0.4])
    np.testing.assert_allclose(
        coeff(make_agent("passive"), obs), [[2300, 2300, 2400, 2400]] * 2, rtol=1e-5
    )
    np.testing.assert_allclose(coeff(make_agent("soft"), obs), C_MIN, rtol=1e-5)
    np.testing.assert_allclose(coeff(make_agent("hard"), obs), C_MAX, rtol=1e-5)


def test_skyhook_onoff() -> None:
    # v_s v_r > 0 -> c_max; < 0 -> c_min.
    obs = sensors(v_s=[0.2, -0.2, 0.2, -0.2], v_r=[0.1, -0.1, -0.1, 0.1])
    c = coeff(SkyhookOnOff(), obs)
    np.testing.assert_allclose(c[:, 0], [C_MAX, C_MAX, C_MIN, C_MIN], rtol=1e-5)


def test_skyhook_continuous_clipping() -> None:
    sky = Skyhook(c_sky=2000.0)
    # ratio v_s / v_r = 1 -> c_sky; = 10 -> clipped at c_max; = 0.05 -> clipped at c_min;
    # opposite signs -> c_min.
    obs = sensors(v_s=[0.1, 0.5, 0.005, 0.1], v_r=[0.1, 0.05, 0.1, -0.1])
    c = coeff(sky, obs)[:, 0]
    np.testing.assert_allclose(c, [2000.0, C_MAX, C_MIN, C_MIN], rtol=1e-4)


def test_groundhook_onoff_and_continuous() -> None:
    # v_u = v_s - v_r. Case 1: v_s = 0, v_r = 0.1 -> v_u = -0.1, -v_u v_r > 0 -> c_max.
    # Case 2: v_s = 0.2, v_r = 0.1 -> v_u = 0.1, -v_u v_r < 0 -> c_min.
    obs = sensors(v_s=[0.0, 0.2], v_r=[0.1, 0.1])
    np.testing.assert_allclose(coeff(Groundhook(), obs)[:, 0], [C_MAX, C_MIN], rtol=1e-5)
    # Continuous: c = c_gnd (-v_u) / v_r = 1500 * 0.1 / 0.1 in case 1.
    np.testing.assert_allclose(
        coeff(Groundhook(c_gnd=1500.0), obs)[:, 0], [1500.0, C_MIN], rtol=1e-4
    )


def test_add() -> None:
    obs = sensors(a_s=[2.0, -2.0, 2.0], v_r=[0.1, -0.1, -0.1])
    np.testing.assert_allclose(coeff(ADD(), obs)[:, 0], [C_MAX, C_MAX, C_MIN], rtol=1e-5)


def test_sh_add_both_branches() -> None:
    law = SkyhookADD(alpha=10.0)  # crossover 10 rad/s
    # Low-frequency branch (|a_s| <= alpha |v_s|): skyhook decides, whatever a_s v_r says.
    low = sensors(a_s=[-0.5, 0.5], v_s=[0.2, -0.2], v_r=[0.1, 0.1])
    np.testing.assert_allclose(coeff(law, low)[:, 0], [C_MAX, C_MIN], rtol=1e-5)
    # High-frequency branch (|a_s| > alpha |v_s|): ADD decides, whatever v_s v_r says.
    high = sensors(a_s=[5.0, -5.0], v_s=[-0.2, 0.2], v_r=[0.1, 0.1])
    np.testing.assert_allclose(coeff(law, high)[:, 0], [C_MAX, C_MIN], rtol=1e-5)


@pytest.mark.parametrize("gain", [800.0, 2500.0, 1e5])
def test_hybrid_endpoints(gain: float) -> None:
    rng = np.random.default_rng(3)
    obs = sensors(
        a_s=rng.normal(size=200), v_s=rng.normal(0, 0.1, 200), v_r=rng.normal(0, 0.1, 200)
    )
    sky = Skyhook(c_sky=gain).damping(obs.astype(np.float64))
    gnd = Groundhook(c_gnd=gain).damping(obs.astype(np.float64))
    np.testing.assert_allclose(Hybrid(alpha=1.0, gain=gain).damping(obs.astype(np.float64)), sky)
    np.testing.assert_allclose(Hybrid(alpha=0.0, gain=gain).damping(obs.astype(np.float64)), gnd)
    mid = Hybrid(alpha=0.5, gain=gain).damping(obs.astype(np.float64))
    assert np.all((mid >= C_MIN) & (mid <= C_MAX))


@pytest.mark.parametrize("name", list(AGENTS))
def test_single_and_batch_agree(name: str) -> None:
    agent = make_agent(name)
    dim = 28 if agent.env_options.get("obs_mode") == "full" else ec.N_SENSORS
    rng = np.random.default_rng(7)
    obs = (rng.normal(size=(16, dim)) * 0.1).astype(np.float32)
    batch, state = agent.predict(obs)
    assert state is None
    assert batch.shape == (16, 4) and batch.dtype == np.float32
    assert np.all((batch >= -1.0) & (batch <= 1.0))
    for i in range(16):
        single, _ = agent.predict(obs[i])
        assert single.shape == (4,) and single.dtype == np.float32
        np.testing.assert_array_equal(single, batch[i])


@pytest.mark.parametrize("name", list(AGENTS))
def test_registry_names_and_options(name: str) -> None:
    agent = make_agent(name)
    assert agent.name == name
    assert isinstance(agent.env_options, dict)
    expected = {"lqr": "full"}.get(name, "sensors")
    if name not in ("passive", "soft", "hard"):
        assert agent.env_options["obs_mode"] == expected


def test_registry_errors() -> None:
    with pytest.raises(ValueError, match="unknown agent 'skyhok'"):
        make_agent("skyhok")
    with pytest.raises(TypeError, match="c_skyy"):
        make_agent("skyhook", c_skyy=100.0)
    with pytest.raises(ValueError, match="alpha"):
        make_agent("hybrid", alpha=1.5)
    assert make_agent("skyhook", c_sky=1234.0).c_sky == 1234.0
    assert make_agent("skyhook", tuned=False).c_sky == Skyhook().c_sky


def test_short_observation_is_an_error() -> None:
    with pytest.raises(ValueError, match="obs_dim >= 18"):
        make_agent("skyhook").predict(np.zeros(10, dtype=np.float32))


def test_vehicle_range_from_params() -> None:
    p = VehicleParams(c_min=500.0, c_max=4000.0)
    agent = make_agent("hard", params=p)
    a, _ = agent.predict(sensors())
    np.testing.assert_allclose(a, 1.0)
    sky = make_agent("skyhook", params=p, c_sky=2000.0)
    a, _ = sky.predict(sensors(v_s=0.1, v_r=0.1))
    np.testing.assert_allclose(action_to_damping(a, p), 2000.0, rtol=1e-4)


def test_committed_tuned_gains_are_consistent() -> None:
    import json

    from agents.registry import GAIN_NAMES, TUNED_GAINS_PATH
    from roadenv.evaluation.seeds import TUNING_SEEDS

    doc = json.loads(TUNED_GAINS_PATH.read_text())
    assert set(doc["gains"]) == set(GAIN_NAMES)
    for name, gains in doc["gains"].items():
        assert set(gains) == set(GAIN_NAMES[name])
        assert make_agent(name).gains() == {**make_agent(name, tuned=False).gains(), **gains}
    lo, hi = doc["seeds"]
    assert TUNING_SEEDS.start <= lo <= hi < TUNING_SEEDS.stop
    # Every tuned law scored at least as well as with its default gains.
    for score in doc["scores"].values():
        assert score["mean_reward"] >= score["default_gains_mean_reward"]

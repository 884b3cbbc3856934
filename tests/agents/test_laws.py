"""The classical laws make the textbook decision on hand-made ``sensors`` observations."""

from __future__ import annotations

import numpy as np
import pytest

from agents import AGENTS, default_env_options, make_agent
from agents.kalman import KalmanLaw
from agents.laws import ADD, Groundhook, Hybrid, Skyhook, SkyhookADD, SkyhookOnOff
from agents.mpc import PreviewMPC
from roadenv.envs.config import RideConfig, make_config
from roadenv.envs.observation import observation_names
from roadenv.vehicle.damper import action_to_damping
from roadenv.vehicle.params import CORNERS, VehicleParams

P = VehicleParams()
C_MIN, C_MAX = P.c_min, P.c_max
#: The default ``sensors`` layout the laws are bound to here.
S = RideConfig()
NAMES = observation_names(S)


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
    obs = np.zeros((n, len(NAMES)), dtype=np.float32)
    for group, values in zip(
        ("body_acc", "body_vel", "deflection_rate", "deflection"), arrays, strict=True
    ):
        for c in CORNERS:
            obs[:, NAMES.index(f"{group}_{c}")] = values
    return obs


def coeff(agent, obs: np.ndarray) -> np.ndarray:
    """The coefficient the agent commands [N s/m] (through predict and the env's mapping)."""
    actions, _ = agent.predict(obs)
    assert actions.dtype == np.float32
    assert np.all(np.abs(actions) <= 1.0)
    return action_to_damping(actions.astype(np.float64), P.c_min, P.c_max)


def test_passive_soft_hard() -> None:
    obs = sensors(v_s=[0.3, -0.2], v_r=[0.1, 0.4])
    np.testing.assert_allclose(
        coeff(make_agent("passive", S), obs), [[2300, 2300, 2400, 2400]] * 2, rtol=1e-5
    )
    np.testing.assert_allclose(coeff(make_agent("soft", S), obs), C_MIN, rtol=1e-5)
    np.testing.assert_allclose(coeff(make_agent("hard", S), obs), C_MAX, rtol=1e-5)


def test_skyhook_onoff() -> None:
    # v_s v_r > 0 -> c_max; < 0 -> c_min.
    obs = sensors(v_s=[0.2, -0.2, 0.2, -0.2], v_r=[0.1, -0.1, -0.1, 0.1])
    c = coeff(SkyhookOnOff(S), obs)
    np.testing.assert_allclose(c[:, 0], [C_MAX, C_MAX, C_MIN, C_MIN], rtol=1e-5)


def test_skyhook_continuous_clipping() -> None:
    sky = Skyhook(S, c_sky=2000.0)
    # ratio v_s / v_r = 1 -> c_sky; = 10 -> clipped at c_max; = 0.05 -> clipped at c_min;
    # opposite signs -> c_min.
    obs = sensors(v_s=[0.1, 0.5, 0.005, 0.1], v_r=[0.1, 0.05, 0.1, -0.1])
    c = coeff(sky, obs)[:, 0]
    np.testing.assert_allclose(c, [2000.0, C_MAX, C_MIN, C_MIN], rtol=1e-4)


def test_groundhook_onoff_and_continuous() -> None:
    # v_u = v_s - v_r. Case 1: v_s = 0, v_r = 0.1 -> v_u = -0.1, -v_u v_r > 0 -> c_max.
    # Case 2: v_s = 0.2, v_r = 0.1 -> v_u = 0.1, -v_u v_r < 0 -> c_min.
    obs = sensors(v_s=[0.0, 0.2], v_r=[0.1, 0.1])
    np.testing.assert_allclose(coeff(Groundhook(S), obs)[:, 0], [C_MAX, C_MIN], rtol=1e-5)
    # Continuous: c = c_gnd (-v_u) / v_r = 1500 * 0.1 / 0.1 in case 1.
    np.testing.assert_allclose(
        coeff(Groundhook(S, c_gnd=1500.0), obs)[:, 0], [1500.0, C_MIN], rtol=1e-4
    )


def test_add() -> None:
    obs = sensors(a_s=[2.0, -2.0, 2.0], v_r=[0.1, -0.1, -0.1])
    np.testing.assert_allclose(coeff(ADD(S), obs)[:, 0], [C_MAX, C_MAX, C_MIN], rtol=1e-5)


def test_sh_add_both_branches() -> None:
    law = SkyhookADD(S, alpha=10.0)  # crossover 10 rad/s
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
    sky = Skyhook(S, c_sky=gain).damper_coefficients(obs)
    gnd = Groundhook(S, c_gnd=gain).damper_coefficients(obs)
    np.testing.assert_allclose(Hybrid(S, alpha=1.0, gain=gain).damper_coefficients(obs), sky)
    np.testing.assert_allclose(Hybrid(S, alpha=0.0, gain=gain).damper_coefficients(obs), gnd)
    mid = Hybrid(S, alpha=0.5, gain=gain).damper_coefficients(obs)
    assert np.all((mid >= C_MIN) & (mid <= C_MAX))


@pytest.mark.parametrize("name", list(AGENTS))
def test_single_and_batch_agree(name: str) -> None:
    agent = make_agent(name, make_config(**default_env_options(name)))
    dim = agent.obs_dim
    rng = np.random.default_rng(7)
    obs = (rng.normal(size=(16, dim)) * 0.1).astype(np.float32)
    batch, state = agent.predict(obs)
    # The Kalman-filtered laws and the MPC have memory: predict returns it (the others
    # hand back None).
    if isinstance(agent, (KalmanLaw, PreviewMPC)):
        assert state is not None
    else:
        assert state is None
    assert batch.shape == (16, 4) and batch.dtype == np.float32
    assert np.all((batch >= -1.0) & (batch <= 1.0))
    for i in range(16):
        single, _ = agent.predict(obs[i])
        assert single.shape == (4,) and single.dtype == np.float32
        np.testing.assert_array_equal(single, batch[i])


@pytest.mark.parametrize("name", list(AGENTS))
def test_registry_names_and_options(name: str) -> None:
    agent = make_agent(name, make_config(**default_env_options(name)))
    assert agent.name == name
    assert isinstance(agent.env_options, dict)
    expected = {"lqr": "full", "preview_lqr": "full", "mpc": "full", "preview_mpc": "full"}.get(
        name, "sensors"
    )
    if name in ("passive", "soft", "hard"):
        assert agent.env_options == {} and agent.reads == ()
    else:
        assert agent.env_options["obs_mode"] == expected


def test_registry_errors() -> None:
    with pytest.raises(ValueError, match="unknown agent 'skyhok'"):
        make_agent("skyhok", S)
    with pytest.raises(TypeError, match="c_skyy"):
        make_agent("skyhook", S, c_skyy=100.0)
    with pytest.raises(ValueError, match="alpha"):
        make_agent("hybrid", S, alpha=1.5)
    assert make_agent("skyhook", S, c_sky=1234.0).c_sky == 1234.0
    assert make_agent("skyhook", S, tuned=False).c_sky == Skyhook(S).c_sky


def test_observation_of_another_width_is_an_error() -> None:
    with pytest.raises(ValueError, match="bound to an observation of 22 channels"):
        make_agent("skyhook", S).predict(np.zeros(10, dtype=np.float32))


def test_vehicle_range_from_the_bound_env() -> None:
    cfg = make_config(vehicle={"c_min": 500.0, "c_max": 4000.0})
    agent = make_agent("hard", cfg)
    a, _ = agent.predict(sensors())
    np.testing.assert_allclose(a, 1.0)
    sky = make_agent("skyhook", cfg, c_sky=2000.0)
    a, _ = sky.predict(sensors(v_s=0.1, v_r=0.1))
    np.testing.assert_allclose(action_to_damping(a.astype(float), 500.0, 4000.0), 2000.0, rtol=1e-4)
    # Re-bound to the default car, the same gains command the default range.
    a, _ = sky.bind(S).predict(sensors(v_s=0.1, v_r=0.1))
    np.testing.assert_allclose(action_to_damping(a.astype(float), C_MIN, C_MAX), 2000.0, rtol=1e-4)
    assert make_agent("passive", cfg).bind(S).gains() == {"damping": None}


def test_committed_tuned_gains_are_consistent() -> None:
    import json

    from agents.registry import GAIN_NAMES, TUNED_GAINS_PATH
    from roadenv.evaluation.seeds import TUNING_SEEDS

    doc = json.loads(TUNED_GAINS_PATH.read_text())
    assert set(doc["gains"]) == set(GAIN_NAMES)
    for name, gains in doc["gains"].items():
        assert set(gains) == set(GAIN_NAMES[name])
        cfg = make_config(**default_env_options(name))
        assert make_agent(name, cfg).gains() == {
            **make_agent(name, cfg, tuned=False).gains(),
            **gains,
        }
    lo, hi = doc["seeds"]
    assert TUNING_SEEDS.start <= lo <= hi < TUNING_SEEDS.stop
    # Every tuned law scored at least as well as with its default gains.
    for score in doc["scores"].values():
        assert score["mean_reward"] >= score["default_gains_mean_reward"]

"""The Kalman filters: the algebra on their own model, the estimate against the env's true
state on a road, the per-env memory of a batch."""

from __future__ import annotations

import numpy as np
import pytest

from agents import make_agent
from agents.kalman import FilterState, design_kalman
from roadenv.envs.config import make_config
from roadenv.envs.observation import observation_names
from roadenv.envs.vector import RoadRideVectorEnv
from roadenv.vehicle.model import static_road_gain

PREVIEW = {"preview_points": 10, "preview_distance": 3.0, "preview_rear": True}


@pytest.mark.parametrize("options", [{}, pytest.param(PREVIEW, marks=pytest.mark.slow)])
def test_the_filter_error_has_the_predicted_covariance_on_its_model(options: dict) -> None:
    """Simulated on its own model (random damper forces, the road's innovations, the
    force and measurement noises), the filter's error has its steady-state covariance:
    per state, the error variance over 96 independent runs is within 4 standard errors
    (their spread) of the filter's a posteriori variance."""
    cfg = make_config(**options)
    kf = design_kalman(cfg, observation_names(cfg))
    m = kf.model
    rng = np.random.default_rng(7)
    runs, steps, burn = 96, 1500, 300
    x = np.zeros((runs, m.n))
    xh = np.zeros((runs, m.n))
    f_prev = np.zeros((runs, 4))
    le = np.linalg.cholesky(m.Se)
    lr = np.linalg.cholesky(kf.R)
    # The process noise beyond the road's (force error, intra-step road): Qw's rest.
    q_rest = kf.Qw - m.next.e @ m.Se @ m.next.e.T
    w, v = np.linalg.eigh(0.5 * (q_rest + q_rest.T))
    lq = v * np.sqrt(np.clip(w, 0.0, None))
    s2 = np.zeros((runs, m.n))
    for k in range(burn + steps):
        f = rng.normal(0.0, 500.0, (runs, 4))
        e = rng.standard_normal((runs, m.ne)) @ le.T
        x = x @ m.F.T + f_prev @ m.next.f0.T + f @ m.next.f1.T + e @ m.next.e.T
        x += rng.standard_normal((runs, m.n)) @ lq.T
        y = x @ kf.C.T + f @ kf.D.T + rng.standard_normal((runs, kf.R.shape[0])) @ lr.T
        prior = xh @ m.F.T + f_prev @ m.next.f0.T + f @ m.next.f1.T
        xh = prior + (y - prior @ kf.C.T - f @ kf.D.T) @ kf.L.T
        f_prev = f
        if k >= burn:
            s2 += (xh - x) ** 2
    var = s2 / steps  # per run
    want = np.diag(kf.updated_covariance)
    se = var.std(axis=0, ddof=1) / np.sqrt(runs)
    assert np.all(np.abs(var.mean(axis=0) - want) < 4.0 * se + 1e-12 * want.max())
    assert np.all(se < 0.05 * want)


def _twin_run(options: dict, seconds: float = 10.0, seed: int = 5, wrong: float = 0.0):
    """Drive a ``sensors`` env and a ``full`` twin with the same actions (lqr on the full
    state); return the filter's estimate of the car's relative state and the truth."""
    n = 6
    opts = {"road_class": "C", "speed_kmh": 70.0, "episode_seconds": seconds, **options}
    sensors = RoadRideVectorEnv(n, **opts)
    full = RoadRideVectorEnv(n, obs_mode="full", **opts)
    law = make_agent("lqr_kf", sensors)
    driver = make_agent("lqr", full)
    g = static_road_gain(full.config.vehicle)
    obs_s, _ = sensors.reset(seed=seed)
    obs_f, _ = full.reset(seed=seed)
    state = None
    start = np.ones(n, dtype=bool)
    est, true = [], []
    for _ in range(full.config.n_steps):
        _, state = law.predict(obs_s, state, start)
        if wrong and start.all():  # a wrong estimate after the first update
            state.x[:, :14] += wrong * WRONG
        start[:] = False
        x = obs_f[:, :14].astype(np.float64)
        x[:, :7] -= obs_f[:, 14:18].astype(np.float64) @ g.T  # xi = q - G z_r
        est.append(state.x[:, :14].copy())
        true.append(x)
        actions, _ = driver.predict(obs_f)
        obs_s, *_ = sensors.step(actions)
        obs_f, *_ = full.step(actions)
    return np.array(est), np.array(true), law


#: Largest RMS estimation error over the RMS of each state, on the env (claims of
#: docs/baselines.md): [xi heave, pitch, roll, 4 wheels, 7 velocities].
NO_PREVIEW_LIMIT = np.r_[0.1, 0.12, 0.35, 0.4, 0.4, 0.2, 0.2, np.full(7, 0.02)]
PREVIEW_LIMIT = np.r_[0.05, 0.06, 0.15, 0.15, 0.15, 0.15, 0.15, np.full(7, 0.02)]


@pytest.mark.parametrize("options, limit", [({}, NO_PREVIEW_LIMIT), (PREVIEW, PREVIEW_LIMIT)])
def test_the_estimate_tracks_the_true_state_on_a_road(options: dict, limit: np.ndarray) -> None:
    est, true, _ = _twin_run(options)
    late = slice(200, None)  # after 2 s
    err = np.sqrt(((est[late] - true[late]) ** 2).mean(axis=(0, 1)))
    rms = np.sqrt((true[late] ** 2).mean(axis=(0, 1)))
    assert np.all(err < limit * rms), np.round(err / rms, 3)


#: A wrong start: 1 cm of heave, 10 mrad of pitch, 0.1 m/s or rad/s on every velocity.
WRONG = np.r_[0.01, 0.01, np.zeros(5), np.full(7, 0.1)]


def test_the_estimate_converges_from_a_wrong_start() -> None:
    """Started 1 cm, 10 mrad and 0.1 m/s off, the estimate is within 10 % (or 10 um,
    10 um/s) of that of a filter started right after 1.5 s. (The static roll of the road
    under the car is nearly unobservable from the sensors: an error there decays with a
    46 s time constant, docs/baselines.md; the test does not start it wrong.)"""
    est, true, _ = _twin_run({}, seconds=3.0, wrong=1.0)
    ref, true_ref, _ = _twin_run({}, seconds=3.0)
    np.testing.assert_array_equal(true, true_ref)  # the same drive: lqr on the full state
    err = np.abs(est - true).max(axis=1)  # (steps, 14), worst env
    ref_err = np.abs(ref - true).max(axis=1)
    assert np.all(err[0][WRONG > 0] > 0.5 * WRONG[WRONG > 0])  # the start is far off
    np.testing.assert_allclose(err[150:], ref_err[150:], rtol=0.1, atol=1e-5)


@pytest.mark.integration
def test_each_env_of_a_batch_has_its_own_filter() -> None:
    """A batch of three equals three single envs, each with its own memory; restarting
    env 1's filter (``episode_start``) changes env 1's commands only."""
    opts = {"episode_seconds": 0.5, **PREVIEW}

    def run(restart: bool) -> np.ndarray:
        env3 = RoadRideVectorEnv(3, **opts)
        singles = [RoadRideVectorEnv(1, **opts) for _ in range(3)]
        law = make_agent("preview_lqr_kf", env3)
        obs3, _ = env3.reset(seed=20)
        obs1 = [e.reset(seed=20 + i)[0] for i, e in enumerate(singles)]
        s3, s1 = None, [None, None, None]
        out = []
        for k in range(40):
            start = np.full(3, k == 0)
            start[1] |= restart and k == 20
            a3, s3 = law.predict(obs3, s3, start)
            for i in range(3):
                a1, s1[i] = law.predict(obs1[i], s1[i], start[i : i + 1])
                np.testing.assert_allclose(a3[i], a1[0], atol=1e-6)
                obs1[i], *_ = singles[i].step(a3[i : i + 1])
            obs3, *_ = env3.step(a3)
            out.append(a3)
        return np.array(out)

    plain, restarted = run(False), run(True)
    np.testing.assert_array_equal(plain[:20], restarted[:20])
    np.testing.assert_array_equal(plain[:, [0, 2]], restarted[:, [0, 2]])
    assert np.abs(plain[20:, 1] - restarted[20:, 1]).max() > 1e-3


def test_filter_state_misuse_is_refused() -> None:
    law = make_agent("lqr_kf", make_config())
    obs = np.zeros((2, len(law.observation_names)), dtype=np.float32)
    _, state = law.predict(obs)
    assert isinstance(state, FilterState) and state.x.shape == (2, law.kalman.model.n)
    with pytest.raises(ValueError, match="FilterState this law returned for a batch of 3"):
        law.predict(np.zeros((3, obs.shape[1]), dtype=np.float32), state)
    with pytest.raises(ValueError, match="episode_start must have one flag per observation"):
        law.predict(obs, state, np.ones(3, dtype=bool))
    with pytest.raises(TypeError, match="has memory"):
        law.damper_coefficients(obs)
    with pytest.raises(ValueError, match=r"speed_kmh from \(60, 80\)"):
        make_agent("lqr_kf", make_config(speed_kmh=(60.0, 80.0)))
    with pytest.raises(ValueError, match=r"no channel\(s\) body_acc_FL"):
        make_agent("lqr_kf", make_config(obs_mode="full"))

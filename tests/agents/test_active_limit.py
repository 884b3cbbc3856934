"""The active limit: the closed form against a simulation of the same controller, the model
against the env (passive dampers), and the limit against the best damper law."""

from __future__ import annotations

import numpy as np
import pytest

from agents import make_agent
from agents.active_limit import (
    ACTIVE_CONTROL_WEIGHT,
    TERMS,
    active_bound,
    active_bound_reward,
    passive_terms,
    simulate_active,
)
from agents.preview import build_model, design_preview_lqr, road_register
from agents.road_model import road_model
from roadenv.envs.config import make_config
from roadenv.evaluation.rollout import env_for, rollout


@pytest.mark.integration
@pytest.mark.parametrize("condition", [("C", 70.0), ("D", 50.0)])
def test_closed_form_matches_a_simulation_of_the_controller(condition: tuple[str, float]) -> None:
    """The simulation's mean over independent runs is within 4 standard errors of the
    closed form, for the reward and each term (the runs are independent, so the spread
    of their means gives the standard error; 4 SE: a 6e-5 chance of a false failure)."""
    bound = active_bound(*condition)
    sim = simulate_active(bound, steps=2000, runs=64, seed=11)
    for name in (*TERMS, "reward"):
        runs = sim[name]
        se = runs.std(ddof=1) / np.sqrt(runs.size)
        want = bound.reward if name == "reward" else bound.terms[name]
        assert abs(runs.mean() - want) < 4.0 * se, (name, runs.mean(), want, se)
        assert se < 0.02 * abs(want)  # the check has teeth: 2 % resolution or better


def test_riccati_and_lyapunov_forms_agree() -> None:
    bound = active_bound("B", 100.0)
    d = bound.design
    total = sum(d.expected_terms().values())
    assert total == pytest.approx(d.average_cost(), rel=1e-7)
    assert bound.reward == pytest.approx(-sum(bound.terms[t] for t in TERMS))
    assert active_bound_reward("B", 100.0) == bound.reward
    assert np.abs(np.linalg.eigvals(d.closed_loop())).max() < 1.0


@pytest.mark.integration
def test_the_force_regularisation_is_negligible() -> None:
    # The limit at the regularising control weight is within 2e-4 per step of the one
    # at 100 times less (docs/baselines.md), and the force's own cost is below 1e-3 of it.
    cfg = make_config(road_class="C", speed_kmh=70.0)
    reg = road_register(70 / 3.6, cfg.dt, cfg.vehicle.wheelbase, 3.0, True)
    model = build_model(cfg.vehicle, cfg.dt, reg, road_model("C"), wk=True)
    rewards = []
    for cw in (ACTIVE_CONTROL_WEIGHT, ACTIVE_CONTROL_WEIGHT / 100.0):
        t = design_preview_lqr(model, cfg.reward, control_weight=cw, absolute=True).expected_terms()
        rewards.append(-sum(t[k] for k in TERMS))
        assert t["control"] < 1e-3 * sum(t[k] for k in TERMS)
    assert abs(rewards[0] - rewards[1]) < 2e-4
    assert active_bound("C", 70.0).reward == pytest.approx(rewards[0], rel=1e-9)


@pytest.mark.integration
def test_more_preview_never_hurts() -> None:
    rewards = [active_bound("C", 70.0, preview_distance=d).reward for d in (0.0, 1.0, 3.0, 6.0)]
    assert all(b > a for a, b in zip(rewards, rewards[1:], strict=False))


@pytest.mark.parametrize("condition", [("C", 70.0), ("B", 100.0), ("D", 50.0)])
def test_the_model_prices_the_passive_car_as_the_env_does(condition: tuple[str, float]) -> None:
    """The linear model with the ISO road model, closed form, against the env's passive
    dampers on 50 roads: within 2 % (the damper lag, the road's band limits and the
    nonlinear tyre and bump stops are what the model leaves out) plus 3 standard errors
    of the env's mean."""
    cls, v = condition
    terms = passive_terms(cls, v)
    env = env_for(50, {"road_class": cls, "speed_kmh": v})
    r = rollout(make_agent("passive", env), env, seed=0, record=False).metrics["mean_reward"]
    se = r.std(ddof=1) / np.sqrt(r.size)
    model = -sum(terms.values())
    assert abs(model - r.mean()) < 0.02 * abs(r.mean()) + 3.0 * se, (model, r.mean(), se)


@pytest.mark.integration
def test_no_damper_law_reaches_the_active_limit() -> None:
    env = env_for(8, {"road_class": "C", "speed_kmh": 70.0, **make_agent_options()})
    law = make_agent("preview_lqr", env)
    r = rollout(law, env, seed=0, record=False).metrics["mean_reward"]
    assert r.max() < active_bound_reward("C", 70.0)


def make_agent_options() -> dict:
    from agents import default_env_options

    return default_env_options("preview_lqr")


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="preview_distance"):
        active_bound("C", 70.0, preview_distance=-1.0)
    with pytest.raises(ValueError, match="road_class"):
        active_bound("Q", 70.0)
    with pytest.raises(ValueError, match="speed_kmh"):
        active_bound("C", 0.0)
    with pytest.raises(ValueError, match="compensate=True"):
        active_bound("C", 70.0, make_config(compensate=False))

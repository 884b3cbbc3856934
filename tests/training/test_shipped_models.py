"""The policies shipped in models/ load and drive the env after a plain install."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents import load_policy
from roadenv.envs.config import make_config
from roadenv.evaluation import evaluate

MODELS = Path(__file__).resolve().parents[2] / "models"
#: The full-observation policies (directory, algorithm).
FULL = (("ppo-full", "ppo"), ("sac", "sac"))


@pytest.mark.integration
@pytest.mark.parametrize(("name", "algo"), FULL)
def test_shipped_policy_is_complete_and_acts(name: str, algo: str) -> None:
    run = MODELS / name
    for f in ("model.zip", "vecnormalize.pkl", "config.json", "command.txt", "training.json"):
        assert (run / f).is_file(), f"models/{name}/{f} is missing"
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["algo"] == algo
    # Small enough to live in git.
    assert (run / "model.zip").stat().st_size < 5_000_000
    policy = load_policy(run)
    res = evaluate({name: policy}, episodes=2, seed=0, progress=False, psd=False)
    c = res.conditions[0]
    assert c.roads_match
    rew = c.per_episode[name]["mean_reward"]
    assert rew.shape == (2,) and np.all(np.isfinite(rew))


@pytest.mark.integration
@pytest.mark.parametrize(("name", "algo"), FULL)
def test_shipped_policy_meets_the_issue_targets(name: str, algo: str) -> None:
    """On the 50 test roads at C, 70 km/h: Wk -15 % or better, tyre load at most +5 %,
    no more bump contacts than passive, and a better reward than the tuned LQR (the
    best classical law there). A change to the env that breaks a shipped policy fails
    here."""
    from agents import make_agent
    from roadenv.training.final_evaluation import target_check

    res = evaluate(
        {name: load_policy(MODELS / name), "lqr": make_agent("lqr", make_config(obs_mode="full"))},
        episodes=50, seed=0, progress=False, psd=False,
    )  # fmt: skip
    assert res.conditions[0].roads_match
    check = target_check(res, name, "lqr")
    assert check is not None
    assert check.comfort_pct <= -15.0, check
    assert check.tyre_pct <= 5.0, check
    assert check.bump_contacts <= check.bump_contacts_passive, check
    assert check.reward > check.reward_best_classical, check


#: The realistic-observation residuals over preview_lqr_kf: (directory, action repeat).
REALISTIC = (("ppo", 2), ("sac-n30", 1))


@pytest.mark.integration
@pytest.mark.parametrize(("name", "repeat"), REALISTIC)
def test_the_realistic_policies_meet_their_four_targets(name: str, repeat: int) -> None:
    """models/ppo (the median of the five ppo-default seeds in models/ppo-seeds, acting
    every 2 control steps) and models/sac-n30 (the median of the five sac-n30 seeds'
    validation-best checkpoints, models/sac-n30-seeds) on the 50 test roads at C 70 km/h:
    Wk -15 % or better, tyre load at most +5 %, no more bump contacts than passive, and
    a better reward than preview_lqr_kf, the law with their information (the README:
    -0.7139 and -0.7121 against -0.7238, 1.4 % and 1.6 % better; asserted at 1 % or
    more)."""
    from agents import make_agent
    from roadenv.training.final_evaluation import target_check
    from roadenv.training.presets import REALISTIC_ENV

    policy = load_policy(MODELS / name)
    assert policy.residual is not None and policy.residual.law_name == "preview_lqr_kf"
    assert policy.action_repeat == repeat
    law = make_agent("preview_lqr_kf", make_config(**REALISTIC_ENV))
    res = evaluate(
        {name: policy, "preview_lqr_kf": law}, episodes=50, seed=0, progress=False, psd=False
    )
    assert res.conditions[0].roads_match
    check = target_check(res, name, "preview_lqr_kf")
    assert check is not None
    assert check.comfort_pct <= -15.0, check
    assert check.tyre_pct <= 5.0, check
    assert check.bump_contacts <= check.bump_contacts_passive, check
    # Rewards are negative: 1 % better than the law's is 0.99 times it, or above.
    assert check.reward >= 0.99 * check.reward_best_classical, check


@pytest.mark.integration
def test_the_general_policy_scores_as_the_readme_says() -> None:
    """models/ppo-general on the 50 test roads: its residual's law is scheduled on the
    observed speed and it sees the road's roughness; a better reward than preview_lqr_kf
    designed for the condition at C 70, B 100 and D 50 km/h (issue 12's bar), and at
    E 30 km/h, which it never saw, within 2 % of the law and far better than passive."""
    from agents import make_agent
    from agents.schedule import ScheduledLaw
    from roadenv.training.presets import REALISTIC_ENV

    policy = load_policy(MODELS / "ppo-general")
    assert policy.residual is not None and policy.residual.roughness
    assert isinstance(policy.residual.law, ScheduledLaw)
    agents = {
        "ppo-general": policy,
        "preview_lqr_kf": make_agent("preview_lqr_kf", make_config(**REALISTIC_ENV)),
        "passive": make_agent("passive", make_config(**REALISTIC_ENV)),
    }
    res = evaluate(
        agents,
        conditions=[("C", 70.0), ("B", 100.0), ("D", 50.0), ("E", 30.0)],
        episodes=50,
        seed=0,
        progress=False,
        psd=False,
    )
    reward = {
        (c.road_class, c.speed_kmh): {
            a: float(np.mean(c.per_episode[a]["mean_reward"])) for a in agents
        }
        for c in res.conditions
    }
    for cond in (("C", 70.0), ("B", 100.0), ("D", 50.0)):
        r = reward[cond]
        assert r["ppo-general"] > r["preview_lqr_kf"], (cond, r)
    e30 = reward[("E", 30.0)]
    assert e30["preview_lqr_kf"] * 1.02 < e30["ppo-general"] < e30["preview_lqr_kf"], e30
    assert e30["passive"] < e30["ppo-general"], e30

"""The policies shipped in models/ load, drive the env, and meet their targets.

The targets are claims about 50 test roads, and a 50-road evaluation of every shipped
model would take most of CI's budget. So each claim is asserted on the committed
evaluation that the docs quote (``results/*/results.json``), and that evaluation is
tied to the code and the model here: a few of its roads are driven again and must pay
what its ``episodes.csv`` says, to 1e-6. A change to the env, the laws or the loading
that moves a shipped policy's numbers fails the replay; a committed file that does not
meet the claim fails the claim.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents import load_policy, make_agent
from roadenv.envs.config import make_config
from roadenv.evaluation import evaluate
from roadenv.training.presets import REALISTIC_ENV
from tests.training.committed import METRICS, committed_episodes

#: These load SB3 models and drive a few roads each: the integration tier.
pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
RESULTS = ROOT / "results"
#: Roads driven again per condition (the first of the committed evaluation's 50).
ROADS = 2


def committed_stats(results: Path, cls: str, speed: float) -> dict:
    """agent -> its statistics at (cls, speed) in the committed results.json."""
    doc = json.loads((results / "results.json").read_text(encoding="utf-8"))
    (cond,) = [c for c in doc["conditions"] if (c["road_class"], c["speed_kmh"]) == (cls, speed)]
    assert doc["episodes"] == 50 and doc["seed"] == 0, "the claims are about the 50 test roads"
    return cond["agents"]


def replay_matches_the_committed_roads(results: Path, agents: dict, conditions: list) -> None:
    """The first ROADS roads of each condition, driven here, pay what ``results`` says."""
    res = evaluate(agents, episodes=ROADS, seed=0, conditions=conditions, progress=False, psd=False)
    for c in res.conditions:
        assert c.roads_match
        for name in agents:
            saved = committed_episodes(results, name, c.road_class, c.speed_kmh)
            for m in METRICS:
                np.testing.assert_allclose(
                    c.per_episode[name][m],
                    saved[m][:ROADS],
                    rtol=1e-6,
                    atol=1e-12,
                    err_msg=f"{name} {c.label} {m}: {results.name}/episodes.csv is not this "
                    "model on this code",
                )


def four_targets(stats: dict, name: str, law: str, margin: float) -> None:
    """Wk -15 % or better, tyre load at most +5 %, no more bump contacts than passive, and
    a reward at least ``margin`` (a fraction) better than ``law``'s."""
    s, law_reward = stats[name], stats[law]["mean_reward"]["mean"]
    assert s["body_acc_weighted_rms"]["vs_passive_pct"] <= -15.0, s["body_acc_weighted_rms"]
    assert s["tire_force_rms"]["vs_passive_pct"] <= 5.0, s["tire_force_rms"]
    assert s["bump_contacts"]["mean"] <= stats["passive"]["bump_contacts"]["mean"]
    # Rewards are negative: a fraction ``margin`` better is (1 - margin) times the law's.
    assert s["mean_reward"]["mean"] >= (1.0 - margin) * law_reward, (s["mean_reward"], law_reward)


@pytest.mark.parametrize(
    ("name", "algo", "agent"), [("ppo-full", "ppo", "ppo"), ("sac", "sac", "sac")]
)
def test_full_observation_policies(name: str, algo: str, agent: str) -> None:
    """models/ppo-full and models/sac (full state and preview) as results/rl has them: the
    four targets against the tuned LQR, the best classical law there."""
    run = MODELS / name
    for f in ("model.zip", "vecnormalize.pkl", "config.json", "command.txt", "training.json"):
        assert (run / f).is_file(), f"models/{name}/{f} is missing"
    assert json.loads((run / "config.json").read_text())["algo"] == algo
    assert (run / "model.zip").stat().st_size < 5_000_000  # small enough to live in git
    agents = {
        agent: load_policy(run, name=agent),
        "lqr": make_agent("lqr", make_config(obs_mode="full")),
    }
    replay_matches_the_committed_roads(RESULTS / "rl", agents, [("C", 70.0)])
    four_targets(committed_stats(RESULTS / "rl", "C", 70.0), agent, "lqr", margin=0.0)


@pytest.mark.parametrize("name", ["ppo", "sac-n30"])
def test_the_realistic_policies(name: str) -> None:
    """models/ppo (the median ppo-default seed, acting every 2 control steps) and
    models/sac-n30 (the median sac-n30 seed's validation-best checkpoint), residuals over
    preview_lqr_kf on the sensors and the preview, as results/mpc-student has them: the
    four targets against preview_lqr_kf, with a reward at least 1 % better (the docs:
    -0.7139 and -0.7121 against -0.7238)."""
    policy = load_policy(MODELS / name, name=name)
    assert policy.residual is not None and policy.residual.law_name == "preview_lqr_kf"
    assert policy.action_repeat == (2 if name == "ppo" else 1)
    law = make_agent("preview_lqr_kf", make_config(**REALISTIC_ENV))
    results = RESULTS / "mpc-student"
    replay_matches_the_committed_roads(
        results, {name: policy, "preview_lqr_kf": law}, [("C", 70.0)]
    )
    four_targets(committed_stats(results, "C", 70.0), name, "preview_lqr_kf", margin=0.01)


def test_the_general_policy() -> None:
    """models/ppo-general as results/general has it: its residual's law scheduled on the
    observed speed, a better reward than preview_lqr_kf designed for the condition at
    C 70, B 100 and D 50 km/h, and at E 30 km/h (never seen) within 2 % of the law and
    far better than passive."""
    from agents.schedule import ScheduledLaw

    policy = load_policy(MODELS / "ppo-general", name="ppo-general")
    assert policy.residual is not None and policy.residual.roughness
    assert isinstance(policy.residual.law, ScheduledLaw)
    agents = {
        "ppo-general": policy,
        "preview_lqr_kf": make_agent("preview_lqr_kf", make_config(**REALISTIC_ENV)),
    }
    conditions = [("C", 70.0), ("B", 100.0), ("D", 50.0), ("E", 30.0)]
    results = RESULTS / "general"
    replay_matches_the_committed_roads(results, agents, conditions)
    reward = {
        cond: {a: s["mean_reward"]["mean"] for a, s in committed_stats(results, *cond).items()}
        for cond in conditions
    }
    for cond in conditions[:3]:
        assert reward[cond]["ppo-general"] > reward[cond]["preview_lqr_kf"], (cond, reward[cond])
    e30 = reward[("E", 30.0)]
    assert e30["preview_lqr_kf"] * 1.02 < e30["ppo-general"] < e30["preview_lqr_kf"], e30
    assert e30["passive"] < e30["ppo-general"], e30

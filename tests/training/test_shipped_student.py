"""models/mpc-student (the preview MPC learnt by DAgger) loads, drives the env like every
shipped model, and pays on a few test roads what its committed evaluation says."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from agents import load_policy
from roadenv.evaluation import evaluate
from tests.training.committed import committed_episodes

#: These runs label, train or drive many roads: the integration tier.
pytestmark = pytest.mark.integration

STUDENT = Path(__file__).resolve().parents[2] / "models" / "mpc-student"
ROADS = 4


def test_the_student_drives_the_test_roads_as_committed() -> None:
    for f in ("model.zip", "config.json", "imitation.json", "training.json", "command.txt"):
        assert (STUDENT / f).is_file(), f"models/mpc-student/{f} is missing"
    assert (STUDENT / "model.zip").stat().st_size < 5_000_000
    policy = load_policy(STUDENT, name="student")
    assert policy.frame_stack == 3 and policy.residual is None
    res = evaluate({"student": policy}, episodes=ROADS, seed=0, progress=False, psd=False)
    per = res.conditions[0].per_episode["student"]
    metrics = ("mean_reward", "body_acc_weighted_rms", "tire_load_rel_rms")
    saved = committed_episodes(STUDENT / "eval", "student", metrics=metrics)
    for metric in metrics:
        np.testing.assert_allclose(per[metric], saved[metric][:ROADS], rtol=1e-6)


SEEDS = STUDENT.parent / "mpc-student-seeds"
SEED_RESULTS = STUDENT.parents[1] / "results" / "mpc-student-seeds"


def test_every_seed_drives_the_test_roads_as_its_seed_group_evaluation_says() -> None:
    """Each run of models/mpc-student-seeds pays, on its first roads, what
    results/mpc-student-seeds/episodes.csv says (so the claims below are this code's)."""
    runs = sorted(p.name for p in SEEDS.glob("seed*"))
    assert runs == ["seed0", "seed1", "seed2"]
    saved = {
        run: committed_episodes(SEED_RESULTS, "mpc-student", run=run)["mean_reward"] for run in runs
    }
    pool = {run: load_policy(SEEDS / run, name=run) for run in runs}
    res = evaluate(pool, episodes=2, seed=0, progress=False, psd=False)
    for run in runs:
        np.testing.assert_allclose(
            res.conditions[0].per_episode[run]["mean_reward"], saved[run][:2], rtol=1e-6
        )
    # models/mpc-student is the median seed.
    median = sorted(runs, key=lambda run: float(np.mean(saved[run])))[1]
    assert (SEEDS / median / "model.zip").read_bytes() == (STUDENT / "model.zip").read_bytes()


def test_the_seed_group_meets_the_issue_targets() -> None:
    """On the 50 test roads at C 70 (the committed seed-group evaluation): at least 0.85
    of the passive-to-oracle gap, Wk at least 15 % below passive, tyre load no more than
    5 % above, no more bump contacts, and a reward better than preview_lqr_kf's and
    sac-n30's with a 95 % interval over the seeds that excludes them."""
    import json

    doc = json.loads((SEED_RESULTS / "results.json").read_text())
    assert doc["episodes"] == 50 and doc["seed"] == 0
    (cond,) = doc["conditions"]
    s = cond["agents"]["mpc-student"]
    assert s["seeds"] == 3
    assert s["gap_closed"] >= 0.85
    assert s["body_acc_weighted_rms"]["vs_passive_pct"] <= -15.0
    assert s["tire_force_rms"]["vs_passive_pct"] <= 5.0
    assert s["bump_contacts"]["mean"] <= cond["agents"]["passive"]["bump_contacts"]["mean"]
    for other in ("preview_lqr_kf", "sac-n30"):
        assert s["reward_versus"][other]["ci95_pct"][0] > 0.0, other

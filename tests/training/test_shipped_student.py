"""models/mpc-student (the preview MPC learnt by DAgger) loads, drives the env like every
shipped model, and pays on a few test roads what its committed evaluation says."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from agents import load_policy
from roadenv.evaluation import evaluate

#: These runs label, train or drive many roads: the integration tier.
pytestmark = pytest.mark.integration

STUDENT = Path(__file__).resolve().parents[2] / "models" / "mpc-student"
ROADS = 4


def _committed(metric: str) -> np.ndarray:
    with open(STUDENT / "eval" / "episodes.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["agent"] == "student"]
    rows.sort(key=lambda r: int(r["episode"]))
    return np.array([float(r[metric]) for r in rows[:ROADS]])


def test_the_student_drives_the_test_roads_as_committed() -> None:
    for f in ("model.zip", "config.json", "imitation.json", "training.json", "command.txt"):
        assert (STUDENT / f).is_file(), f"models/mpc-student/{f} is missing"
    assert (STUDENT / "model.zip").stat().st_size < 5_000_000
    policy = load_policy(STUDENT, name="student")
    assert policy.frame_stack == 3 and policy.residual is None
    res = evaluate({"student": policy}, episodes=ROADS, seed=0, progress=False, psd=False)
    per = res.conditions[0].per_episode["student"]
    for metric in ("mean_reward", "body_acc_weighted_rms", "tire_load_rel_rms"):
        np.testing.assert_allclose(per[metric], _committed(metric), rtol=1e-6)

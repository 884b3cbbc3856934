"""Gain tuning: the search finds a known optimum; the committed gains are reproducible."""

from __future__ import annotations

import json
import math

import pytest

from roadenv.evaluation.gain_search import tune, tune_agent


def test_search_finds_the_optimum_of_a_known_objective() -> None:
    # A smooth objective with its maximum at c_sky = 3300 (between grid points): the grid
    # lands on 3000, the coordinate refinement moves towards 3300.
    def objective(name: str, gains: dict) -> float:
        assert name == "skyhook"
        return -((math.log(gains["c_sky"]) - math.log(3300.0)) ** 2)

    res = tune_agent("skyhook", objective, refine_rounds=6)
    assert res["gains"]["c_sky"] == pytest.approx(3300.0, rel=0.03)
    assert res["candidates"] > 10
    # Additive refinement of alpha in [0, 1] stays in bounds.
    res = tune_agent(
        "hybrid", lambda _, g: -abs(g["alpha"] - 1.3) - abs(math.log(g["gain"] / 2000.0))
    )
    assert res["gains"]["alpha"] == 1.0


@pytest.mark.slow
def test_committed_gains_are_reproduced() -> None:
    from agents.registry import TUNED_GAINS_PATH

    committed = json.loads(TUNED_GAINS_PATH.read_text())
    doc = tune(progress=False)
    for name, gains in committed["gains"].items():
        for k, v in gains.items():
            got = doc["gains"][name][k]
            assert got is None if v is None else got == pytest.approx(v, rel=1e-9), (name, k)
    assert doc["passive_mean_reward"] == pytest.approx(committed["passive_mean_reward"], rel=1e-12)

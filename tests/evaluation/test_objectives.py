"""Per-objective results: MORoadRide-v0's objectives per agent, their table, CSV and figure."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest

from agents import make_agent
from roadenv.envs.config import make_config
from roadenv.envs.mo_env import OBJECTIVES, MORoadRideEnv
from roadenv.evaluation import evaluate, rollout, save
from roadenv.evaluation.figures import pareto_front, plot_comfort_vs_tyre
from roadenv.evaluation.report import OBJECTIVE_FILES, objectives_csv, objectives_markdown
from roadenv.evaluation.rollout import OBJECTIVE_METRICS, env_for


def _mo_episode_means(agent, seed: int, **options) -> np.ndarray:
    """Minus the mean vector reward of one MORoadRide-v0 episode under ``agent``."""
    env = MORoadRideEnv(**options)
    obs, _ = env.reset(seed=seed)
    total, steps = np.zeros(len(OBJECTIVES)), 0
    while True:
        action, _ = agent.predict(obs)
        obs, vec, te, tr, _ = env.step(action)
        total += vec
        steps += 1
        if te or tr:
            return -total / steps


@pytest.mark.parametrize(
    ("law", "options"),
    [
        ("skyhook", {"episode_seconds": 1.0}),
        # Rough, fast, a short lift-off limit: soft dampers terminate early, so the
        # terminal penalty's share is in the objectives.
        ("soft", {"road_class": "H", "speed_kmh": 120.0, "liftoff_seconds": 0.05}),
    ],
)
def test_objectives_are_the_mo_env_vector_reward(law: str, options: dict) -> None:
    agent = make_agent(law, make_config(**options))
    n, seed = 3, 20
    r = rollout(agent, env_for(n, options), seed)
    if law == "soft":
        assert r.metrics["terminated"].sum() >= 1
    for i in range(n):
        want = _mo_episode_means(agent, seed + i, **options)
        got = np.array([r.metrics[m][i] for m in OBJECTIVE_METRICS])
        # Equal to the rounding of dividing the weights back out (and of the sums).
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)


def test_pareto_front() -> None:
    pts = [(1.0, 5.0), (2.0, 2.0), (3.0, 3.0), (5.0, 1.0), (2.0, 4.0), (1.0, 6.0)]
    # (3, 3) is dominated by (2, 2); (2, 4) by (2, 2); (1, 6) by (1, 5).
    assert pareto_front(pts) == [0, 1, 3]
    assert pareto_front([(1.0, 1.0), (1.0, 1.0)]) == [0, 1]  # ties dominate neither


class _Constant:
    """Any agent at all: SB3's predict and nothing else (as an oracle or user policy might)."""

    name = "constant"
    env_options = {"obs_mode": "sensors"}

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.full((len(observation), 4), 0.1, dtype=np.float32), state


@pytest.fixture(scope="module")
def result():
    agents = {
        "hybrid": make_agent("hybrid", make_config()),
        "lqr": make_agent("lqr", make_config(obs_mode="full")),
        "any_agent": _Constant(),
    }
    return evaluate(agents, episodes=4, conditions=[("C", 70.0), ("B", 100.0)],
                    env_options={"episode_seconds": 1.0}, progress=False)  # fmt: skip


def test_objective_table_csv_and_front(result) -> None:
    md = objectives_markdown(result)
    assert md.count("### Objectives") == 2
    rows = list(csv.DictReader(io.StringIO(objectives_csv(result))))
    assert len(rows) == 2 * 4  # conditions x agents (passive added)
    for row in rows:
        c = result.condition(row["road_class"], float(row["speed_kmh"]))
        for m in OBJECTIVE_METRICS:
            assert float(row[m]) == c.stats[row["agent"]][m].mean
    c = result.conditions[0]
    pts = [
        (c.stats[a]["objective_tyre"].mean, c.stats[a]["objective_comfort"].mean)
        for a in result.agents
    ]
    front = set(pareto_front(pts))
    for k, name in enumerate(result.agents):
        line = next(ln for ln in md.splitlines() if ln.startswith(f"| {name} |"))
        assert line.endswith("| yes |") == (k in front), name


def test_objective_figure_places_every_agent(result) -> None:
    fig = plot_comfort_vs_tyre(result, space="objectives")
    for ax, c in zip(fig.axes, result.conditions, strict=True):
        labels = [t.get_text() for t in ax.texts]
        assert labels == result.agents  # every agent, whatever it is
        assert ax.get_xscale() == ax.get_yscale() == "log"
        (front,) = [ln for ln in ax.get_lines() if ln.get_label() == "Pareto front"]
        pts = [
            (c.stats[a]["objective_tyre"].mean, c.stats[a]["objective_comfort"].mean)
            for a in result.agents
        ]
        idx = pareto_front(pts)
        np.testing.assert_array_equal(front.get_xdata(), [pts[i][0] for i in idx])
    with pytest.raises(ValueError, match="space must be one of relative, objectives"):
        plot_comfort_vs_tyre(result, space="absolute")


@pytest.mark.integration
def test_save_with_objectives(result, tmp_path: Path) -> None:
    written = save(result, tmp_path, objectives=True)
    for name in OBJECTIVE_FILES:
        assert tmp_path / name in written and (tmp_path / name).stat().st_size > 0
    plain = tmp_path / "plain"
    assert not any(p.name in OBJECTIVE_FILES for p in save(result, plain, plots=False))

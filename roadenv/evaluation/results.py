"""The result of an evaluation: per condition, per agent, per episode, with statistics.

Plain data: :mod:`roadenv.evaluation.harness` fills it, :mod:`roadenv.evaluation.report`
writes it out (tables, CSV, JSON, figures).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from roadenv.evaluation.stats import MetricStats, gap_closed, paired_change_ci95
from roadenv.road.io import ROAD_EXTENSIONS

if TYPE_CHECKING:
    from roadenv.evaluation.aggregate import SeedAggregate
    from roadenv.evaluation.oracle import OracleResult

#: Name of the reference agent (nominal passive dampers).
REFERENCE = "passive"


def is_road_file(road: str) -> bool:
    """Whether a condition's road names a road file (.crg, .csv, .npz), not an ISO class."""
    return Path(str(road)).suffix.lower() in ROAD_EXTENSIONS


@dataclass
class ConditionResult:
    """All agents on one (road class, speed) condition.

    Attributes:
        road_class, speed_kmh: the condition: an ISO 8608 class (the random road), or
            the path of a road file (a measured road, ``road_file``), and the speed.
        per_episode: agent -> metric -> (episodes,) values, episode i on road seed + i;
            for a seed group (several training runs as one agent), the mean over its
            runs on each road.
        stats: agent -> metric -> :class:`MetricStats` against passive (a seed group's
            on its seed mean per road).
        seed_runs: seed group -> run -> metric -> (episodes,) values of each run.
        seed_stats: seed group -> metric -> the aggregation over its runs
            (:class:`~roadenv.evaluation.aggregate.SeedAggregate`: mean and IQM over
            runs of the per-run mean over roads, bootstrap intervals), None for a metric
            with a non-finite value.
        seed_versus: seed group -> other agent -> the aggregation of the % change of
            the mean reward per step against that agent on the same roads (paired:
            each resample draws the runs and one set of roads for both; positive is a
            better reward), None for a non-finite value.
        psd: agent -> (f [Hz], PSD of the heave acceleration [(m/s^2)^2/Hz]).
        roads_match: every agent drove the same roads.
        oracle: the oracle's solution on each road (episode i at index i), empty when
            the oracle was not evaluated.
        active_bound_reward: the active limit, the expected reward per step of the
            optimal active controller for this condition (from the function passed to
            ``evaluate(active_bound=...)``), None when not computed.
    """

    road_class: str
    speed_kmh: float
    per_episode: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    stats: dict[str, dict[str, MetricStats]] = field(default_factory=dict)
    psd: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    roads_match: bool = True
    oracle: list[OracleResult] = field(default_factory=list)
    active_bound_reward: float | None = None
    seed_runs: dict[str, dict[str, dict[str, np.ndarray]]] = field(default_factory=dict)
    seed_stats: dict[str, dict[str, SeedAggregate | None]] = field(default_factory=dict)
    seed_versus: dict[str, dict[str, SeedAggregate | None]] = field(default_factory=dict)

    @property
    def measured(self) -> bool:
        """Whether the condition drives a road file (a measured road)."""
        return is_road_file(self.road_class)

    @property
    def road_name(self) -> str:
        """The ISO class, or the road file's name."""
        return Path(self.road_class).name if self.measured else self.road_class

    @property
    def road_title(self) -> str:
        """``road class C`` or ``measured road NAME``, for titles."""
        return (
            f"measured road {self.road_name}" if self.measured else f"road class {self.road_class}"
        )

    @property
    def road_heading(self) -> str:
        """``Road class C`` or ``Measured road NAME``, for headings."""
        return self.road_title[:1].upper() + self.road_title[1:]

    @property
    def label(self) -> str:
        return f"{self.road_name} {self.speed_kmh:g} km/h"

    def mean_ci95(self, agent: str, metric: str) -> tuple[float, float]:
        """The 95 % interval of ``agent``'s mean of ``metric``: the t interval over roads,
        or for a seed group the bootstrap interval over its runs and the roads (NaN when
        it could not be computed)."""
        if agent in self.seed_stats:
            agg = self.seed_stats[agent].get(metric)
            return (math.nan, math.nan) if agg is None else agg.ci95_mean
        return self.stats[agent][metric].ci95

    def change_ci95(self, agent: str, metric: str, reference: str) -> tuple[float, float] | None:
        """The 95 % interval of ``agent``'s % change of ``metric`` against ``reference``
        on the same roads (paired, as the tables' p-values), None for the reference itself.

        A single agent: the t interval of the per-road differences
        (:func:`~roadenv.evaluation.stats.paired_change_ci95`); a seed group: the
        bootstrap over its runs and the roads with the reference resampled on the same
        roads (:func:`~roadenv.evaluation.aggregate.aggregate_seeds`, with the settings
        of its ``seed_stats``). NaN when it cannot be computed.
        """
        if agent == reference:
            return None
        ref = self.per_episode[reference][metric]
        if agent not in self.seed_runs:
            return paired_change_ci95(self.per_episode[agent][metric], ref)
        agg = self.seed_stats.get(agent, {}).get(metric)
        values = np.stack([per[metric] for per in self.seed_runs[agent].values()])
        if agg is None or not np.all(np.isfinite(ref)) or np.mean(ref) == 0.0:
            return (math.nan, math.nan)
        from roadenv.evaluation.aggregate import aggregate_seeds

        change = aggregate_seeds(
            values,
            ref,
            n_resamples=agg.n_resamples,
            confidence=agg.confidence,
            road_resampling=agg.road_resampling,
            fractional=agg.fractional,
            seed=agg.seed,
        )
        return change.ci95_mean

    def gap_closed(self, agent: str, oracle: str | None, reference: str) -> float | None:
        """The share of the gap from ``reference`` to ``oracle`` that ``agent`` closes.

        ``(R_agent - R_ref) / (R_oracle - R_ref)`` with R the mean reward per step over
        the episodes (the oracle runs on every road of the condition); None without an
        oracle (see :func:`roadenv.evaluation.stats.gap_closed`).
        """
        if oracle is None:
            return None
        r = {
            n: float(np.mean(self.per_episode[n]["mean_reward"]))
            for n in (agent, oracle, reference)
        }
        return gap_closed(r[agent], r[reference], r[oracle])


@dataclass
class EvaluationResult:
    """The result of :func:`~roadenv.evaluation.evaluate`; :mod:`roadenv.evaluation.report` writes it.

    Attributes:
        conditions: one :class:`ConditionResult` per condition, in the order given.
        agents: agent names, the reference (passive) first.
        episodes: episodes per agent and condition.
        seed: road seed of episode 0 (episode i: seed + i).
        env_options: env options shared by every agent.
        agent_info: agent -> {"class", "gains", "env_options"} for the record (a seed
            group: {"class": "SeedGroup", "runs": {run: {..., "path"}}}).
        reference: the reference agent's name.
        oracle: the name of the oracle among ``agents`` (None if it was not evaluated).
        seed_groups: seed group -> the names of its runs, in order (empty without one).
    """

    conditions: list[ConditionResult]
    agents: list[str]
    episodes: int
    seed: int
    env_options: dict[str, Any]
    agent_info: dict[str, dict[str, Any]]
    reference: str = REFERENCE
    oracle: str | None = None
    seed_groups: dict[str, tuple[str, ...]] = field(default_factory=dict)

    def display_name(self, agent: str) -> str:
        """The agent's name in tables and figures: ``ppo (5 seeds)`` for a seed group."""
        runs = self.seed_groups.get(agent)
        return agent if runs is None else f"{agent} ({len(runs)} seeds)"

    def gap_closed(self, index: int, agent: str) -> float | None:
        """``gap_closed`` of ``agent`` in condition ``index`` (None without an oracle)."""
        return self.conditions[index].gap_closed(agent, self.oracle, self.reference)

    def condition(self, road_class: str, speed_kmh: float) -> ConditionResult:
        """The result of one condition (KeyError if it was not evaluated)."""
        for c in self.conditions:
            if c.road_class == road_class and c.speed_kmh == float(speed_kmh):
                return c
        raise KeyError(f"condition {road_class} {speed_kmh:g} km/h was not evaluated")

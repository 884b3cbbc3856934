"""The evaluation harness: every agent on the same roads, tables with confidence intervals.

    import gymnasium as gym
    from agents import make_agent
    from roadenv.evaluation import evaluate, save, to_markdown
    sky = make_agent("skyhook", gym.make("RoadRide-v0"))
    res = evaluate({"skyhook": sky}, episodes=50, seed=0,
                   conditions=[("C", 70.0), ("B", 100.0)])
    print(to_markdown(res)); save(res, "results/run")

Several training runs of one recipe (one per seed) are one agent as a
:class:`SeedGroup`: ``evaluate({"ppo": SeedGroup({"seed0": p0, "seed1": p1})}, ...)``.

Its modules: :mod:`~roadenv.evaluation.harness` (:func:`evaluate`, seed groups),
:mod:`~roadenv.evaluation.rollout` (one drive of a vector env),
:mod:`~roadenv.evaluation.stats` and :mod:`~roadenv.evaluation.aggregate` (paired
statistics, the aggregation over seeds), :mod:`~roadenv.evaluation.oracle` (the
non-causal semi-active optimum), :mod:`~roadenv.evaluation.results`,
:mod:`~roadenv.evaluation.report` and :mod:`~roadenv.evaluation.figures` (the result,
its tables and figures), :mod:`~roadenv.evaluation.seeds` (the reserved seed blocks),
:mod:`~roadenv.evaluation.gain_search` (the classical laws' gains: ``roadenv tune``)
and :mod:`~roadenv.evaluation.obstacle_response` (the car over single obstacles).
See :func:`evaluate` and ``docs/baselines.md``.
"""

from roadenv.evaluation.harness import (
    CONDITION_KEYS,
    DEFAULT_CONDITIONS,
    POLICY_ENV_KEYS,
    SeedGroup,
    bind_agent,
    check_conditions,
    evaluate,
    parse_conditions,
)
from roadenv.evaluation.oracle import (
    ORACLE,
    Oracle,
    OracleResult,
    episode_key,
    record_actions,
    solve_oracle,
)
from roadenv.evaluation.report import save, to_csv, to_dict, to_json, to_markdown
from roadenv.evaluation.results import REFERENCE, ConditionResult, EvaluationResult
from roadenv.evaluation.rollout import METRICS, Rollout, body_acc_psd, rollout
from roadenv.evaluation.seeds import (
    DEFAULT_TUNING_SEEDS,
    TUNING_SEEDS,
    check_evaluation_seeds,
    check_tuning_seeds,
)
from roadenv.evaluation.stats import (
    MetricStats,
    gap_closed,
    mean_ci95,
    paired_p_value,
    summarize,
)

__all__ = [
    "CONDITION_KEYS",
    "DEFAULT_CONDITIONS",
    "DEFAULT_TUNING_SEEDS",
    "METRICS",
    "ORACLE",
    "POLICY_ENV_KEYS",
    "REFERENCE",
    "TUNING_SEEDS",
    "ConditionResult",
    "EvaluationResult",
    "MetricStats",
    "Oracle",
    "OracleResult",
    "Rollout",
    "SeedGroup",
    "bind_agent",
    "body_acc_psd",
    "check_conditions",
    "check_evaluation_seeds",
    "check_tuning_seeds",
    "episode_key",
    "evaluate",
    "gap_closed",
    "mean_ci95",
    "paired_p_value",
    "parse_conditions",
    "record_actions",
    "rollout",
    "save",
    "solve_oracle",
    "summarize",
    "to_csv",
    "to_dict",
    "to_json",
    "to_markdown",
]

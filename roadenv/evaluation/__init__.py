"""The evaluation harness: every agent on the same roads, tables with confidence intervals.

    from agents import make_agent
    from roadenv.evaluation import evaluate
    res = evaluate({"skyhook": make_agent("skyhook")}, episodes=50, seed=0,
                   conditions=[("C", 70.0), ("B", 100.0)])
    print(res.to_markdown()); res.save("results/run")

See :func:`evaluate` and ``docs/baselines.md``.
"""

from roadenv.evaluation.harness import (
    CONDITION_KEYS,
    DEFAULT_CONDITIONS,
    POLICY_ENV_KEYS,
    REFERENCE,
    ConditionResult,
    EvaluationResult,
    check_conditions,
    evaluate,
    parse_conditions,
)
from roadenv.evaluation.rollout import METRICS, Rollout, body_acc_psd, rollout
from roadenv.evaluation.seeds import (
    DEFAULT_TUNING_SEEDS,
    TUNING_SEEDS,
    check_evaluation_seeds,
    check_tuning_seeds,
)
from roadenv.evaluation.stats import MetricStats, mean_ci95, paired_p_value, summarize

__all__ = [
    "CONDITION_KEYS",
    "DEFAULT_CONDITIONS",
    "DEFAULT_TUNING_SEEDS",
    "METRICS",
    "POLICY_ENV_KEYS",
    "REFERENCE",
    "TUNING_SEEDS",
    "ConditionResult",
    "EvaluationResult",
    "MetricStats",
    "Rollout",
    "body_acc_psd",
    "check_conditions",
    "check_evaluation_seeds",
    "check_tuning_seeds",
    "evaluate",
    "mean_ci95",
    "paired_p_value",
    "parse_conditions",
    "rollout",
    "summarize",
]

"""Train a run, then evaluate it: what ``train.py`` and a sweep trial both run.

:func:`train_and_evaluate` trains (or resumes) the run with
:func:`roadenv.training.run.train`, draws its learning curve, evaluates its policy on
the held-out test roads against passive and the baselines
(:func:`roadenv.training.final_evaluation.evaluate_run`), prints the table and the
targets, and draws the curve again with the references marked.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from roadenv.training.config import RunOptions, TrainConfig
from roadenv.training.final_evaluation import TargetCheck, evaluate_run
from roadenv.training.run import MODEL, TrainResult, policy_dir, train

if TYPE_CHECKING:
    from roadenv.evaluation import EvaluationResult


@dataclass(frozen=True)
class RunReport:
    """What :func:`train_and_evaluate` did.

    Attributes:
        training: the training's result (``completed``, steps, seconds, checkpoint).
        evaluation: the final evaluation on the test roads, or None where there was
            none (training interrupted, ``eval_episodes`` 0, or a complete run resumed
            without ``reevaluate``).
        targets: the project's targets at C, 70 km/h (None where not evaluated there).
    """

    training: TrainResult
    evaluation: EvaluationResult | None = None
    targets: TargetCheck | None = None


def reward_label(reward: Any) -> str:
    """Y label of the learning curve: names the training reward's weights (the env
    option ``reward``: a mapping or a ``RewardWeights``) if not the default."""
    if not reward:
        return "reward per step"
    items = reward.items() if isinstance(reward, Mapping) else vars(reward).items()
    return "training reward per step (" + ", ".join(f"{k} {v}" for k, v in items) + ")"


def train_and_evaluate(
    config: TrainConfig,
    options: RunOptions,
    run_dir: str | Path,
    *,
    resume: bool = False,
    overwrite: bool = False,
    command: str | Sequence[str] | None = None,
    log: IO[str] | None = None,
    on_validation: Callable[[int, dict[str, float]], None] | None = None,
    title: str | None = None,
    reevaluate: bool = False,
) -> RunReport:
    """Train the run in ``run_dir`` (:func:`~roadenv.training.run.train`, whose
    arguments these are), then evaluate its policy and write ``eval/`` and
    ``learning_curve.png``.

    A run whose training was interrupted is not evaluated; nor is one that was already
    complete (this call trained nothing, so nothing is rewritten) unless
    ``reevaluate`` (a sweep trial whose evaluation did not finish). ``title`` heads the
    learning curve (default: the algorithm, preset and seed). Progress, the table and
    the targets go to ``log`` (stdout by default).

    Raises:
        RunDirError, CheckpointError: as :func:`~roadenv.training.run.train`.
    """
    out = log if log is not None else sys.stdout
    run = Path(run_dir)
    result = train(
        config,
        options,
        run,
        resume=resume,
        overwrite=overwrite,
        command=command,
        log=out,
        on_validation=on_validation,
    )
    if not result.completed or (result.session_timesteps == 0 and not reevaluate):
        return RunReport(result)
    if result.session_timesteps > 0:
        print(
            f"trained {result.num_timesteps:,} steps in {result.total_seconds:.0f} s "
            f"({result.steps_per_second:,.0f} steps/s this session); "
            f"model: {policy_dir(run, config) / MODEL}",
            file=out,
        )
    from roadenv.training.plots import plot_learning_curve

    if title is None:
        title = f"{config.algo.upper()} ({config.preset.name}, seed {config.seed})"
    reward = config.env_kwargs.get("reward")
    ylabel = reward_label(reward)
    plot_learning_curve(run, title=title, ylabel=ylabel)
    if options.eval_episodes == 0:
        return RunReport(result)
    from roadenv.evaluation import to_markdown

    evaluation, targets = evaluate_run(run, config, options, log=out)
    print(to_markdown(evaluation), file=out)
    refs: dict[str, float] = {}
    if targets is not None:
        print("targets (C, 70 km/h):", file=out)
        for line in targets.lines():
            print(f"  {line}", file=out)
        if not reward:  # trained on other weights: the default-reward references do not apply
            refs = {
                "passive": targets.reward_passive,
                targets.best_classical: targets.reward_best_classical,
            }
    plot_learning_curve(run, title=title, references=refs, ylabel=ylabel)
    print(
        f"evaluation: {run / 'eval'}; learning curve: {run / 'learning_curve.png'}",
        file=out,
    )
    return RunReport(result, evaluation, targets)

"""The final evaluation of a run: the trained policy against passive and the best classical law.

Uses the project's harness (:func:`roadenv.evaluation.evaluate`) on held-out test
roads (``eval_seed`` .. ``eval_seed + episodes - 1``, by default 0..49; training
roads are 1,000,000 and up) and the policy as :func:`agents.load_policy` loads it
from the run directory, i.e. exactly what ``roadenv evaluate --model RUN_DIR`` sees.
Writes ``RUN_DIR/eval/results.{md,csv,json}`` (and the harness's other files) and
``RUN_DIR/eval/targets.json``, the check of the project's targets for a shipped policy.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from roadenv._io import atomic_write_text
from roadenv.training.config import RunOptions, TrainConfig

EVAL_DIR = "eval"
TARGETS_JSON = "targets.json"
#: Targets of a shipped policy at C, 70 km/h (README, issue #6).
COMFORT_TARGET_PCT = -15.0  # Wk-weighted RMS body acceleration vs passive, at most
TYRE_TARGET_PCT = 5.0  # RMS dynamic tyre force vs passive, at most
#: The condition the targets are defined at.
TARGET_CONDITION = ("C", 70.0)


@dataclass(frozen=True)
class TargetCheck:
    """The project's targets for a shipped policy, measured on the test roads.

    Attributes:
        comfort_pct: Wk-weighted RMS body acceleration vs passive [%] (target <= -15).
        tyre_pct: RMS dynamic tyre force vs passive [%] (target <= +5).
        bump_contacts: mean bump-stop contacts per episode, policy and passive.
        reward: mean reward per step of the policy and of the best classical law.
        best_classical: the name of the best classical law (by mean reward).
    """

    comfort_pct: float
    tyre_pct: float
    bump_contacts: float
    bump_contacts_passive: float
    reward: float
    reward_best_classical: float
    reward_passive: float
    best_classical: str

    @property
    def comfort_ok(self) -> bool:
        return self.comfort_pct <= COMFORT_TARGET_PCT

    @property
    def tyre_ok(self) -> bool:
        return self.tyre_pct <= TYRE_TARGET_PCT and self.bump_contacts <= self.bump_contacts_passive

    @property
    def reward_ok(self) -> bool:
        return self.reward > self.reward_best_classical

    @property
    def all_ok(self) -> bool:
        return self.comfort_ok and self.tyre_ok and self.reward_ok

    def to_dict(self) -> dict[str, Any]:
        return {
            "condition": list(TARGET_CONDITION),
            "comfort_vs_passive_pct": self.comfort_pct,
            "comfort_target_pct": COMFORT_TARGET_PCT,
            "comfort_ok": self.comfort_ok,
            "tyre_force_vs_passive_pct": self.tyre_pct,
            "tyre_target_pct": TYRE_TARGET_PCT,
            "bump_contacts_per_episode": self.bump_contacts,
            "bump_contacts_per_episode_passive": self.bump_contacts_passive,
            "tyre_and_bump_ok": self.tyre_ok,
            "mean_reward": self.reward,
            "mean_reward_passive": self.reward_passive,
            "best_classical": self.best_classical,
            "mean_reward_best_classical": self.reward_best_classical,
            "reward_ok": self.reward_ok,
            "all_ok": self.all_ok,
        }

    def lines(self) -> list[str]:
        def mark(ok: bool) -> str:
            return "met" if ok else "NOT met"

        return [
            f"comfort: Wk RMS {self.comfort_pct:+.1f} % vs passive (target <= {COMFORT_TARGET_PCT:+.0f} %): {mark(self.comfort_ok)}",
            f"tyre: RMS dynamic tyre force {self.tyre_pct:+.1f} % vs passive (target <= {TYRE_TARGET_PCT:+.0f} %), "
            f"bump contacts {self.bump_contacts:g} vs {self.bump_contacts_passive:g} per episode: {mark(self.tyre_ok)}",
            f"reward: {self.reward:.4f} per step vs {self.reward_best_classical:.4f} for {self.best_classical} "
            f"(passive {self.reward_passive:.4f}): {mark(self.reward_ok)}",
        ]


def _conditions(env_kwargs: Mapping[str, Any]) -> list[tuple[str, float]]:
    """The training condition if it is a single (class, speed), else the default C, 70 km/h."""
    cls = env_kwargs.get("road_class", "C")
    speed = env_kwargs.get("speed_kmh", 70.0)
    if isinstance(cls, str) and isinstance(speed, (int, float)):
        return [(cls, float(speed))]
    return [TARGET_CONDITION]


def _shared_env_options(env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Training env options every agent of the evaluation shares.

    Not the condition or the observation (each agent's own), and not the reward
    weights: the table always scores on the env's default reward, the one the
    targets and the classical laws' tuning use, whatever reward a policy trained on.
    """
    from roadenv.evaluation import CONDITION_KEYS, POLICY_ENV_KEYS

    skip = (*CONDITION_KEYS, *POLICY_ENV_KEYS, "reward")
    return {k: v for k, v in env_kwargs.items() if k not in skip}


def _law(name: str, env_options: Mapping[str, Any]) -> Any:
    """Classical law ``name`` bound to the evaluated car with the layout its channels need."""
    from agents import default_env_options, make_agent
    from roadenv.envs.config import make_config

    return make_agent(name, make_config(**env_options, **default_env_options(name)))


#: Laws that are not controllers to compare against (fixed dampers).
FIXED_DAMPERS = ("passive", "soft", "hard")


def same_information_laws(layout: Any) -> list[str]:
    """The classical laws that read only what a policy with this layout reads.

    A law is admissible if it binds to the layout (a RideConfig or an env): binding
    resolves its channels by name, so it succeeds exactly when every channel the law
    reads is in the policy's observation (``lqr`` on the full state, ``preview_lqr``
    with the preview too, the sensor laws and the ``_kf`` laws on the sensors).
    """
    from agents import AGENTS, make_agent

    names = []
    for name in AGENTS:
        if name in FIXED_DAMPERS:
            continue
        try:
            make_agent(name, layout)
        except ValueError:
            continue
        names.append(name)
    return names


def best_classical(
    layout_options: Mapping[str, Any],
    conditions: Sequence[tuple[str, float]],
    env_options: Mapping[str, Any],
    episodes: int | None = None,
    seed: int | None = None,
) -> str:
    """The best classical law with the policy's information, picked on the TUNING roads.

    Every law of :func:`same_information_laws` drives the tuning roads (seeds
    1000.., never the test roads) at the first condition with the policy's
    observation layout and the default reward; the one with the best mean reward per
    step is the policy's reference.
    """
    from agents import make_agent
    from roadenv.envs.config import make_config
    from roadenv.evaluation.rollout import env_for, rollout
    from roadenv.evaluation.seeds import DEFAULT_TUNING_SEEDS, check_tuning_seeds

    n = episodes if episodes is not None else len(DEFAULT_TUNING_SEEDS)
    s0 = seed if seed is not None else DEFAULT_TUNING_SEEDS.start
    check_tuning_seeds(s0, n)
    cls, speed = conditions[0]
    kwargs = {**env_options, **layout_options, "road_class": cls, "speed_kmh": speed}
    names = same_information_laws(make_config(**kwargs))
    if not names:
        raise ValueError(f"no classical law reads only the channels of {dict(layout_options)}")
    env = env_for(n, kwargs)
    scores = {
        name: float(
            rollout(make_agent(name, env), env, s0, record=False).metrics["mean_reward"].mean()
        )
        for name in names
    }
    env.close()
    return max(names, key=lambda name: scores[name])


def target_check(result: Any, name: str, best: str) -> TargetCheck | None:
    """The targets for agent ``name`` in ``result`` (None if C, 70 km/h was not evaluated)."""
    try:
        c = result.condition(*TARGET_CONDITION)
    except KeyError:
        return None
    s, p, b = c.stats[name], c.stats["passive"], c.stats[best]
    return TargetCheck(
        comfort_pct=float(s["body_acc_weighted_rms"].vs_passive_pct),
        tyre_pct=float(s["tire_force_rms"].vs_passive_pct),
        bump_contacts=float(s["bump_contacts"].mean),
        bump_contacts_passive=float(p["bump_contacts"].mean),
        reward=float(s["mean_reward"].mean),
        reward_best_classical=float(b["mean_reward"].mean),
        reward_passive=float(p["mean_reward"].mean),
        best_classical=best,
    )


def evaluate_run(
    run_dir: str | Path, config: TrainConfig, options: RunOptions, log: Any = None
) -> tuple[Any, TargetCheck | None]:
    """Evaluate the run's policy against passive and the baselines; write ``eval/``.

    The policy is the run's ``model.zip``, or its validation-best checkpoint ``best/``
    where the preset's ``model_checkpoint`` is ``"best"``
    (:func:`roadenv.training.run.policy_dir`).

    Returns the harness's EvaluationResult and the target check (at C, 70 km/h).
    """
    import sys

    from agents import load_policy
    from roadenv.evaluation import evaluate, save
    from roadenv.training.run import policy_dir

    out = log if log is not None else sys.stdout
    run = Path(run_dir)
    conditions = _conditions(config.env_kwargs)
    env_options = _shared_env_options(config.env_kwargs)
    names = [b for b in options.baselines if b != "auto"]
    from roadenv.evaluation import POLICY_ENV_KEYS

    layout = {k: v for k, v in config.env_kwargs.items() if k in POLICY_ENV_KEYS}
    best = None
    if "auto" in options.baselines:
        best = best_classical(layout, conditions, env_options)
        print(f"best classical law with the policy's information (tuning roads): {best}", file=out)
        if best not in names:
            names.insert(0, best)
    if best is None:
        best = names[0] if names else "passive"
    agent_name = config.algo
    pool: dict[str, Any] = {"passive": _law("passive", env_options)}
    for n in names:
        pool[n] = _law(n, env_options)
    # The preset's model: the run's final model, or its validation-best checkpoint.
    pool[agent_name] = load_policy(policy_dir(run, config), name=agent_name)
    result = evaluate(
        pool,
        episodes=options.eval_episodes,
        seed=options.eval_seed,
        conditions=conditions,
        env_options=env_options,
        progress=options.progress_bar,
    )
    save(result, run / EVAL_DIR)
    check = target_check(result, agent_name, best)
    if check is not None:
        atomic_write_text(
            run / EVAL_DIR / TARGETS_JSON, json.dumps(check.to_dict(), indent=2) + "\n"
        )
    return result, check

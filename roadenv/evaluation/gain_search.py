"""Gain tuning of the classical laws on training roads: grid, then coordinate refinement.

Objective: the env's default reward, as the mean reward per step over the same
``episodes`` training roads (seeds ``seed .. seed + episodes - 1``, default
1000..1031, all inside the reserved tuning block 1000..1999 of
:mod:`roadenv.evaluation.seeds`, which evaluations refuse), at the paper's condition
(class C, 70 km/h, 10 s episodes). Every candidate drives the same roads (common
random numbers), all episodes at once in one vector env.

Search, per law:

1. the grid of :data:`SEARCH_SPACE` (every combination of the listed values);
2. coordinate refinement from the best grid point: each numeric parameter in turn is
   multiplied and divided by a step factor (``alpha`` of ``hybrid``, bounded in
   [0, 1], is moved by an additive step instead); a move is kept if it raises the
   objective; the step shrinks (sqrt) when no move helps, for ``refine_rounds``
   rounds.

Run ``roadenv tune`` (or ``python -m roadenv.evaluation.gain_search``); it writes
``agents/tuned_gains.json``, which :func:`agents.make_agent` loads by default.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from agents.registry import (
    GAIN_NAMES,
    TUNED_GAINS_PATH,
    check_agent_name,
    default_env_options,
    make_agent,
)
from roadenv._io import atomic_write_text
from roadenv.envs.config import make_config
from roadenv.evaluation.rollout import env_for, rollout
from roadenv.evaluation.seeds import DEFAULT_TUNING_SEEDS, check_tuning_seeds

TWO_PI = 2.0 * math.pi

#: The grid of each tunable law: parameter -> candidate values.
SEARCH_SPACE: dict[str, dict[str, list[Any]]] = {
    "skyhook": {
        "c_sky": [500.0, 1000.0, 1500.0, 2000.0, 3000.0, 4000.0, 6000.0, 10000.0, 15000.0, 25000.0]
    },
    # None = the on-off law.
    "groundhook": {"c_gnd": [None, 500.0, 1000.0, 2000.0, 3000.0, 5000.0, 10000.0, 20000.0]},
    "hybrid": {
        "alpha": [0.0, 0.2, 0.4, 0.6, 0.8, 0.9, 1.0],
        "gain": [1000.0, 2000.0, 3000.0, 4000.0, 6000.0, 10000.0, 20000.0],
    },
    # Crossover angular frequency 2 pi f, f from 0.5 to 8 Hz.
    "sh_add": {"alpha": [TWO_PI * f for f in (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)]},
    "lqr": {
        "comfort_gain": [0.25, 0.5, 1.0, 2.0, 4.0],
        "control_weight": [1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0, 3.0],
    },
    # The laws below design on the reward's own terms (comfort_gain 1 is the reward's
    # weight) or, lqr_kf, on lqr's: smaller grids around their optimum, then refinement.
    "preview_lqr": {"comfort_gain": [0.5, 1.0, 2.0], "control_weight": [0.03, 0.1, 0.3, 1.0, 3.0]},
    "lqr_kf": {"comfort_gain": [0.5, 1.0, 2.0], "control_weight": [0.03, 0.1, 0.3, 1.0, 3.0]},
    "preview_lqr_kf": {
        "comfort_gain": [0.5, 1.0, 2.0],
        "control_weight": [0.03, 0.1, 0.3, 1.0, 3.0],
    },
}
#: Parameters bounded in [0, 1] (refined additively).
UNIT_INTERVAL = {("hybrid", "alpha")}
#: The default tuning condition: the paper's.
DEFAULT_CONDITION = ("C", 70.0)


def _grid(space: dict[str, list[Any]]) -> list[dict[str, Any]]:
    points: list[dict[str, Any]] = [{}]
    for name, values in space.items():
        points = [{**p, name: v} for p in points for v in values]
    return points


def _key(gains: dict[str, Any]) -> tuple[Any, ...]:
    return tuple((k, None if v is None else round(float(v), 9)) for k, v in sorted(gains.items()))


def tune_agent(
    name: str,
    objective: Callable[[str, dict[str, Any]], float],
    space: dict[str, list[Any]] | None = None,
    refine_rounds: int = 4,
    step: float = 1.5,
) -> dict[str, Any]:
    """Tune one law: grid, then coordinate refinement; returns gains, score and trace.

    Args:
        name: a law of :data:`SEARCH_SPACE`.
        objective: (law name, gains) -> score to maximise (mean reward per step).
        space: the grid (default ``SEARCH_SPACE[name]``).
        refine_rounds: step reductions in the coordinate refinement (0: grid only).
        step: initial multiplicative step of the refinement (additive 0.1 for alpha in [0, 1]).
    """
    space = space if space is not None else SEARCH_SPACE[name]
    cache: dict[tuple[Any, ...], float] = {}
    trace: list[dict[str, Any]] = []

    def score(gains: dict[str, Any]) -> float:
        k = _key(gains)
        if k not in cache:
            cache[k] = float(objective(name, gains))
            trace.append({"gains": dict(gains), "mean_reward": cache[k]})
        return cache[k]

    best = max(_grid(space), key=score)
    best_score = score(best)
    factor = step
    add = 0.1
    for _ in range(refine_rounds):
        improved = True
        while improved:
            improved = False
            for p in space:
                if best.get(p) is None:  # the on-off groundhook has no gain to refine
                    continue
                for direction in (1, -1):
                    cand = dict(best)
                    if (name, p) in UNIT_INTERVAL:
                        cand[p] = min(1.0, max(0.0, best[p] + direction * add))
                    else:
                        cand[p] = best[p] * factor**direction
                    if _key(cand) == _key(best):
                        continue
                    s = score(cand)
                    if s > best_score + 1e-12:
                        best, best_score, improved = cand, s, True
        factor = math.sqrt(factor)
        add /= 2.0
    return {"gains": best, "mean_reward": best_score, "candidates": len(cache), "trace": trace}


def make_objective(
    episodes: int, seed: int, road_class: str, speed_kmh: float, episode_seconds: float
) -> Callable[[str, dict[str, Any]], float]:
    """Mean reward per step of law ``name`` with ``gains`` over the tuning roads.

    Each law drives a vector env with the options its observation needs (one env per
    set of options, reused, so every candidate drives the same roads), and is bound to
    that env's layout.
    """
    check_tuning_seeds(seed, episodes)
    condition = {
        "road_class": road_class,
        "speed_kmh": speed_kmh,
        "episode_seconds": episode_seconds,
    }
    envs: dict[str, Any] = {}

    def objective(name: str, gains: dict[str, Any]) -> float:
        opts = {**condition, **default_env_options(name)}
        key = repr(sorted(opts.items()))
        if key not in envs:
            envs[key] = env_for(episodes, opts)
        agent = make_agent(name, envs[key], tuned=False, **gains)
        return float(rollout(agent, envs[key], seed, record=False).metrics["mean_reward"].mean())

    return objective


def tune(
    agents: Sequence[str] = tuple(SEARCH_SPACE),
    episodes: int = len(DEFAULT_TUNING_SEEDS),
    seed: int = DEFAULT_TUNING_SEEDS.start,
    road_class: str = DEFAULT_CONDITION[0],
    speed_kmh: float = DEFAULT_CONDITION[1],
    episode_seconds: float = 10.0,
    refine_rounds: int = 4,
    progress: bool = True,
) -> dict[str, Any]:
    """Tune every law of ``agents``; returns the document written to tuned_gains.json."""
    names = [check_agent_name(a) for a in agents]
    for a in names:
        if a not in SEARCH_SPACE:
            raise ValueError(
                f"agent {a!r} has no gains to tune; tunable: {', '.join(SEARCH_SPACE)}"
            )
    objective = make_objective(episodes, seed, road_class, speed_kmh, episode_seconds)
    t0 = time.perf_counter()
    passive = objective("passive", {})
    doc: dict[str, Any] = {
        "description": "Gains of the classical laws tuned by roadenv/evaluation/gain_search.py (roadenv tune)",
        "objective": "mean RoadRide-v0 reward per step (default RewardWeights), to maximise",
        "condition": {
            "road_class": road_class,
            "speed_kmh": speed_kmh,
            "episode_seconds": episode_seconds,
        },
        "seeds": [seed, seed + episodes - 1],
        "episodes": episodes,
        "method": "full grid of roadenv.evaluation.gain_search.SEARCH_SPACE, then coordinate refinement "
        f"({refine_rounds} step reductions) from the best grid point",
        "search_space": SEARCH_SPACE,
        "passive_mean_reward": passive,
        "gains": {},
        "scores": {},
    }
    for a in names:
        default = objective(a, {})
        res = tune_agent(a, objective, refine_rounds=refine_rounds)
        doc["gains"][a] = res["gains"]
        doc["scores"][a] = {
            "mean_reward": res["mean_reward"],
            "default_gains_mean_reward": default,
            "candidates": res["candidates"],
        }
        if progress:
            gains = ", ".join(f"{k}={_fmt(v)}" for k, v in res["gains"].items())
            print(
                f"{a:10s} {gains:40s} reward/step {res['mean_reward']:.4f} "
                f"(default {default:.4f}, passive {passive:.4f}; {res['candidates']} candidates, "
                f"{time.perf_counter() - t0:.0f} s)",
                file=sys.stderr,
            )
    return doc


def _fmt(v: Any) -> str:
    return "on-off" if v is None else f"{v:.4g}"


def write_gains(doc: dict[str, Any], path: str | Path = TUNED_GAINS_PATH) -> Path:
    """Write the tuning document atomically (merging the gains of laws not re-tuned)."""
    p = Path(path)
    if p.is_file():
        try:
            old = json.loads(p.read_text())
        except json.JSONDecodeError:
            old = {}
        for key in ("gains", "scores"):
            merged = dict(old.get(key, {}))
            merged.update(doc[key])
            doc[key] = {k: merged[k] for k in GAIN_NAMES if k in merged}
    atomic_write_text(p, json.dumps(doc, indent=2) + "\n")
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``roadenv tune`` / ``python -m roadenv.evaluation.gain_search``."""
    p.add_argument(
        "--agents",
        default=",".join(SEARCH_SPACE),
        help=f"comma-separated laws to tune ({','.join(SEARCH_SPACE)})",
    )
    p.add_argument(
        "--episodes",
        type=int,
        default=len(DEFAULT_TUNING_SEEDS),
        help="training roads (32)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=DEFAULT_TUNING_SEEDS.start,
        help="road seed of episode 0 (1000); all seeds must lie in 1000..1999",
    )
    p.add_argument("--road-class", default=DEFAULT_CONDITION[0], help="ISO 8608 class (C)")
    p.add_argument("--speed-kmh", type=float, default=DEFAULT_CONDITION[1], help="speed (70)")
    p.add_argument("--episode-seconds", type=float, default=10.0, help="episode length (10)")
    p.add_argument("--refine-rounds", type=int, default=4, help="coordinate refinement rounds (4)")
    p.add_argument(
        "--out", default=str(TUNED_GAINS_PATH), help="output JSON (agents/tuned_gains.json)"
    )


def run(args: argparse.Namespace) -> int:
    """Check the options, tune, write the JSON, print the gains."""
    names = [a.strip() for a in str(args.agents).split(",") if a.strip()]
    if not names:
        raise ValueError("--agents must name at least one law to tune")
    for a in names:
        check_agent_name(a)
        if a not in SEARCH_SPACE:
            raise ValueError(
                f"agent {a!r} has no gains to tune; tunable: {', '.join(SEARCH_SPACE)}"
            )
    check_tuning_seeds(args.seed, args.episodes)
    if args.refine_rounds < 0:
        raise ValueError(f"--refine-rounds must be >= 0, got {args.refine_rounds}")
    make_config(
        road_class=args.road_class, speed_kmh=args.speed_kmh, episode_seconds=args.episode_seconds
    )
    out = Path(args.out)
    if out.is_dir() or out.suffix.lower() != ".json":
        raise ValueError(f"--out must be a .json file path, got {str(out)!r}")
    doc = tune(
        names,
        episodes=args.episodes,
        seed=args.seed,
        road_class=args.road_class,
        speed_kmh=args.speed_kmh,
        episode_seconds=args.episode_seconds,
        refine_rounds=args.refine_rounds,
    )
    path = write_gains(doc, out)
    print(json.dumps(doc["gains"], indent=2))
    print(f"wrote {path}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m roadenv.evaluation.gain_search", description=__doc__.splitlines()[0]
    )
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        return run(args)
    except (ValueError, FileNotFoundError) as exc:
        print(f"roadenv.evaluation.gain_search: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

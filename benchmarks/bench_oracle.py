"""Cost of the oracle (the non-causal semi-active optimum) against the episode's length.

For episodes of 2, 5, 10 and 20 s at C 70 km/h (roads of evaluation seeds 24601..),
prints per length:

(a) the time of one reward-and-gradient evaluation (the env's kernel forward, the
    discrete adjoint backward; median of repeats) and of one forward alone;
(b) the oracle solved from the tuned lqr's commands with L-BFGS-B to convergence (or
    ``--maxiter``): wall time, iterations, evaluations, the reward per step of lqr and
    of the oracle, the reward per step after 50, 100 and 200 iterations, the
    iteration after which the oracle holds 99.9 % of its final improvement over lqr,
    and the wall time of a solution with the harness's default budget (200).

The gradient costs a fixed time per control step (both sweeps are linear in the
length); the iterations L-BFGS-B needs grow with the number of unknowns (4 per step),
so the wall time of a solution grows faster than linearly. Target: one gradient of a
10 s episode in tens of ms on a busy 2-core machine.

    python benchmarks/bench_oracle.py [--lengths 2,5,10,20] [--roads 2] [--maxiter 1000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import roadenv  # noqa: F401  (registers RoadRide-v0)
from roadenv.envs.adjoint import EpisodeGradient
from roadenv.envs.config import make_config
from roadenv.evaluation.oracle import DEFAULT_MAXITER, solve_oracle

SEED = 24601


def gradient_ms(seconds: float, repeats: int = 20) -> tuple[float, float]:
    """Wall time [ms] of one reward-and-gradient and of one reward alone (best of repeats).

    The best of the repeats, not their median: on a shared machine the spread is the
    other jobs' load, not the code's.
    """
    cfg = make_config(episode_seconds=seconds)
    problem = EpisodeGradient(cfg, SEED)
    a = np.random.default_rng(0).uniform(-1, 1, (cfg.n_steps, 4))
    problem.reward_and_gradient(a)  # compile / warm caches
    both, fwd = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        problem.reward_and_gradient(a)
        both.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        problem.reward(a)
        fwd.append(time.perf_counter() - t0)
    return 1e3 * min(both), 1e3 * min(fwd)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lengths", default="2,5,10,20", help="episode lengths [s]")
    ap.add_argument("--roads", type=int, default=2, help="roads per length")
    ap.add_argument("--maxiter", type=int, default=1000, help="L-BFGS-B iterations at most")
    args = ap.parse_args()
    lengths = [float(x) for x in args.lengths.split(",")]
    print("(a) one gradient (forward + adjoint) and one forward, C 70 km/h")
    print(
        f"{'length [s]':>10} {'steps':>6} {'gradient [ms]':>14} {'forward [ms]':>13} {'us/step':>8}"
    )
    for s in lengths:
        g, f = gradient_ms(s)
        n = int(round(s * 100))
        print(f"{s:>10g} {n:>6d} {g:>14.1f} {f:>13.1f} {1e3 * g / n:>8.1f}")
    print()
    print(
        f"(b) the oracle from lqr's commands, L-BFGS-B to convergence or {args.maxiter} iterations"
    )
    header = (
        f"{'length [s]':>10} {'road':>6} {'wall [s]':>9} {'iter':>5} {'evals':>6} "
        f"{'lqr':>7} {'oracle':>7} {'at 50':>7} {'at 100':>7} {'at 200':>7} "
        f"{'iter to 99.9 %':>15} {'wall at 200 [s]':>16}"
    )
    print(header)
    for s in lengths:
        cfg = make_config(episode_seconds=s)
        for road in range(args.roads):
            seed = SEED + road
            res = solve_oracle(cfg, seed, maxiter=args.maxiter)
            target = res.warm_start_mean_reward + 0.999 * (
                res.mean_reward - res.warm_start_mean_reward
            )
            k = 1 + int(np.argmax(res.history >= target)) if res.history.size else 0
            at = [res.history[min(i, res.history.size) - 1] for i in (50, 100, 200)]
            default = solve_oracle(cfg, seed, maxiter=DEFAULT_MAXITER)
            print(
                f"{s:>10g} {seed:>6d} {res.seconds:>9.2f} {res.iterations:>5d} "
                f"{res.evaluations:>6d} {res.warm_start_mean_reward:>7.3f} "
                f"{res.mean_reward:>7.3f} {at[0]:>7.3f} {at[1]:>7.3f} {at[2]:>7.3f} {k:>15d} {default.seconds:>16.2f}"
            )


if __name__ == "__main__":
    main()

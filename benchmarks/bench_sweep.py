"""Speed-up of a sweep with 2 concurrent trials over 1, on one local Ray instance.

Runs the same 4 trials (a grid of 2 reward weights x 2 seeds, each an ordinary
``train.py`` run with its final evaluation) twice: with ``max_concurrent = 1``, then
``2``, and prints both wall times, the ratio, and the core count. The ratio is what to
compare across machines: on 2 idle cores it is at most 2, less the part of a trial
that does not parallelise (Ray's scheduling, the worker start) and whatever else
runs on the machine. For that last part the run also measures the ceiling the
machine allows at the time: the same busy loop in 2 processes at once against 1
(2 on idle cores).

    python benchmarks/bench_sweep.py [--timesteps 16384] [--out DIR]
"""

from __future__ import annotations

import argparse
import logging
import multiprocessing as mp
import os
import tempfile
import time
from pathlib import Path

SPEC = """
seeds = [0, 1]
search = "grid"

[train]
preset = "ppo-fast"
timesteps = {timesteps}
n_envs = 8
checkpoint_freq = {timesteps}
eval_episodes = 4
baselines = ["lqr"]

[grid]
"env.reward.tyre" = [0.3, 0.6]
"""


def _spin(n: int) -> int:
    acc = 0
    for i in range(n):
        acc = (acc + i * i) % 1_000_003
    return acc


def parallel_ceiling(n: int = 20_000_000) -> float:
    """Work rate of 2 busy processes over 1, now (2 on two idle cores)."""
    ctx = mp.get_context("spawn")
    walls = []
    for procs in (1, 2):
        with ctx.Pool(procs) as pool:
            pool.map(_spin, [1000] * procs)  # start the workers before timing
            t0 = time.perf_counter()
            pool.map(_spin, [n] * procs)
            walls.append(time.perf_counter() - t0)
    return 2.0 * walls[0] / walls[1]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--timesteps", type=int, default=16_384, help="budget of each trial")
    p.add_argument("--out", default=None, help="where the two sweeps go (default: a temp dir)")
    args = p.parse_args()

    import ray

    from roadenv.sweep import run_sweep

    root = Path(args.out or tempfile.mkdtemp(prefix="bench_sweep_"))
    root.mkdir(parents=True, exist_ok=True)
    spec = root / "spec.toml"
    spec.write_text(SPEC.format(timesteps=args.timesteps))
    cores = os.cpu_count() or 1
    ray.init(
        num_cpus=cores, include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING
    )
    try:
        walls: dict[int, float] = {}
        ceiling = float("nan")
        for n in (1, 2):
            t0 = time.perf_counter()
            res = run_sweep(spec, root / f"concurrent{n}", max_concurrent=n, progress=False)
            walls[n] = time.perf_counter() - t0
            assert res.complete and res.count("ok") == 4, res.rows
            train = sum(r["train_seconds"] for r in res.rows)
            print(
                f"max_concurrent {n}: 4 trials of {args.timesteps:,} steps in {walls[n]:.1f} s "
                f"(training {train:.1f} s summed over trials)",
                flush=True,
            )
            if n == 1:
                ceiling = parallel_ceiling()
                print(f"ceiling now: 2 busy processes do {ceiling:.2f}x the work of 1", flush=True)
    finally:
        ray.shutdown()
    print(
        f"os.cpu_count() = {cores}; speed-up of 2 concurrent trials over 1: "
        f"{walls[1] / walls[2]:.2f}x (ceiling now {ceiling:.2f}x)"
    )
    print(f"sweeps in {root}")


if __name__ == "__main__":
    main()

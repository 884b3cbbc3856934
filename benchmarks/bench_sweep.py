"""Speed-up of a sweep with 2 concurrent trials over 1, on one local Ray instance.

Runs the same 4 trials (a grid of 2 reward weights x 2 seeds, each an ordinary
``train.py`` run with its final evaluation) twice: with ``max_concurrent = 1``, then
``2``, and prints both wall times, the ratio, and the core count. The ratio is what to
compare across machines: on 2 idle cores it is at most 2, less the part of a trial
that does not parallelise (Ray's scheduling, the worker start) and whatever else
runs on the machine.

    python benchmarks/bench_sweep.py [--timesteps 16384] [--out DIR]
"""

from __future__ import annotations

import argparse
import logging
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
        walls = {}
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
    finally:
        ray.shutdown()
    print(
        f"os.cpu_count() = {cores}; speed-up of 2 concurrent trials over 1: {walls[1] / walls[2]:.2f}x"
    )
    print(f"sweeps in {root}")


if __name__ == "__main__":
    main()

"""Choose preview_mpc's horizon and iterations on the tuning roads (seeds 1000..).

    python experiments/mpc_tuning/run.py            # resumes from results.jsonl

Every (horizon, iterations) pair drives the same tuning roads at C 70 with the shipped
layout (full state, 10 points over 3 m, rear preview); one line per pair is appended to
``results.jsonl`` as it finishes (a rerun skips the pairs already there), and the
table is printed from the file.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from agents import make_agent
from roadenv.evaluation.rollout import env_for, rollout

HERE = Path(__file__).parent
OUT = HERE / "results.jsonl"
ROADS = 6
SEED = 1000  # the tuning block (roadenv.evaluation.seeds.TUNING_SEEDS)
OPTIONS = dict(
    road_class="C",
    speed_kmh=70.0,
    obs_mode="full",
    preview_points=10,
    preview_distance=3.0,
    preview_rear=True,
)
GRID = [(h, it) for h in (20, 30, 40, 50) for it in (3, 5, 8, 12)]


def main() -> None:
    done = {}
    if OUT.exists():
        for line in OUT.read_text().splitlines():
            row = json.loads(line)
            done[(row["horizon"], row["iterations"])] = row
    env = env_for(ROADS, OPTIONS)
    todo = [g for g in GRID if g not in done]
    for n, (h, it) in enumerate(todo, 1):
        agent = make_agent("preview_mpc", env, horizon=h, iterations=it)
        t = time.perf_counter()
        r = rollout(agent, env, SEED, record=False)
        row = {
            "horizon": h,
            "iterations": it,
            "mean_reward": float(np.mean(r.metrics["mean_reward"])),
            "per_road": [float(x) for x in r.metrics["mean_reward"]],
            "seconds": time.perf_counter() - t,
        }
        with OUT.open("a") as f:
            f.write(json.dumps(row) + "\n")
        done[(h, it)] = row
        print(
            f"[{n}/{len(todo)}] horizon {h} iterations {it}: {row['mean_reward']:.4f} "
            f"({row['seconds']:.0f} s)",
            flush=True,
        )
    print("horizon  iterations  reward/step  s per 10 s episode (both cores)")
    for (h, it), row in sorted(done.items()):
        print(f"{h:7d}  {it:10d}  {row['mean_reward']:11.4f}  {row['seconds'] / ROADS:8.1f}")


if __name__ == "__main__":
    sys.exit(main())

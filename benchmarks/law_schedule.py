"""What a speed-scheduled law (agents.schedule) leaves out, and what it costs per step.

``preview_lqr_kf`` on an env that draws its speed and observes it is designed every
5 km/h and runs, each episode, the slowest design at or above its speed; the road
class and the payload are not scheduled. This prints, on the same roads for every law
of a row (the realistic observation of ``ppo-default``):

1. the law designed for each road class, driven at several conditions, against the
   law designed for the driven class (what not scheduling the class costs);
2. the scheduled law (grid over 40 to 110 km/h) against the law designed for the
   driven speed, at grid speeds (identical) and between them (the grid's error);
3. the time per step of a batch of envs at drawn speeds, scheduled against one design.

    python benchmarks/law_schedule.py [--episodes 16] [--seed 100] [--batch 32]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from agents import make_agent
from roadenv.envs.config import make_config
from roadenv.envs.vector import RoadRideVectorEnv
from roadenv.evaluation.rollout import env_for, rollout
from roadenv.training.presets import REALISTIC_ENV

LAW = "preview_lqr_kf"
RANGE = {"speed_kmh": (40.0, 110.0), "observe_speed": True}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=16, help="roads per condition (default 16)")
    ap.add_argument("--seed", type=int, default=100, help="road seed of the first episode")
    ap.add_argument("--batch", type=int, default=32, help="envs of the timing batch (default 32)")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.batch < 1:
        ap.error(f"--batch must be >= 1, got {args.batch}")

    def score(agent: object, env: object) -> float:
        return float(np.mean(rollout(agent, env, args.seed, record=False).metrics["mean_reward"]))

    print(f"{LAW}, {args.episodes} roads per condition (seeds {args.seed}..)")
    print()
    print("1. Designed for another road class (reward per step; change against the own class)")
    print()
    print("| driven | own class | designed for B | designed for C | designed for D |")
    print("|---|---:|---:|---:|---:|")
    for cls, v in (("B", 100.0), ("C", 70.0), ("D", 50.0)):
        driven = {**REALISTIC_ENV, "road_class": cls, "speed_kmh": v}
        env = env_for(args.episodes, driven)
        own = score(make_agent(LAW, make_config(**driven)), env)
        cells = []
        for d in ("B", "C", "D"):
            r = score(make_agent(LAW, make_config(**{**driven, "road_class": d})), env)
            cells.append(f"{r:.4f} ({100 * (r / own - 1):+.2f} %)")
        print(f"| {cls} {v:g} km/h | {own:.4f} | " + " | ".join(cells) + " |")
    print()
    print("2. Scheduled over 40..110 km/h against the law designed for the driven speed (class C)")
    print()
    scheduled = make_agent(LAW, make_config(**REALISTIC_ENV, **RANGE))
    print(f"   {scheduled!r}")
    print()
    print("| driven speed [km/h] | design run | scheduled | own design | scheduled's cost |")
    print("|---:|---:|---:|---:|---:|")
    for v in (50.0, 62.5, 70.0, 72.0, 100.0, 107.5):
        driven = {**REALISTIC_ENV, "speed_kmh": v, "observe_speed": True}
        env = env_for(args.episodes, driven)
        run = scheduled.design_speeds[int(scheduled.design_index(np.array([v / 3.6]))[0])]
        a = score(scheduled, env)
        b = score(make_agent(LAW, make_config(**driven)), env)
        print(f"| {v:g} | {run:g} | {a:.4f} | {b:.4f} | {100 * (a / b - 1):+.2f} % |")
    print()
    print(f"3. Time per step, a batch of {args.batch} envs at speeds drawn from 40..110 km/h")
    print()
    one = make_agent(LAW, make_config(**{**REALISTIC_ENV, **RANGE, "speed_kmh": 70.0}))
    venv = RoadRideVectorEnv(args.batch, **REALISTIC_ENV, **RANGE)
    obs, _ = venv.reset(seed=args.seed)
    times = {}
    for label, law in (("scheduled", scheduled), ("one design", one)):
        state = None
        law.predict(obs)
        t0 = time.perf_counter()
        steps = 300
        for _ in range(steps):
            _, state = law.predict(
                obs, state, None if state is None else np.zeros(args.batch, bool)
            )
        times[label] = (time.perf_counter() - t0) / steps
    used = len(np.unique(scheduled.design_index(obs[:, -1])))
    print(f"   {os.cpu_count()} cores; {used} of {len(scheduled.speeds)} designs in use")
    print(
        f"   scheduled {1e3 * times['scheduled']:.2f} ms, one design {1e3 * times['one design']:.2f} ms "
        f"per batch step: {times['scheduled'] / times['one design']:.1f} x"
    )
    venv.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())

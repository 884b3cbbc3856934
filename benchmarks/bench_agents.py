"""Time of one ``predict`` call of every registered law on a batch of envs.

    python benchmarks/bench_agents.py [--batch 50] [--calls 200]

Each law is bound to a vector env with its default options at C 70 km/h; the batch of
observations is the env's after 1 s under the law, then ``predict`` is timed over
``calls`` calls (the stateful laws carry their filter through the calls).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from agents import AGENTS, default_env_options, make_agent
from roadenv.envs.vector import RoadRideVectorEnv


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", type=int, default=50)
    p.add_argument("--calls", type=int, default=200)
    args = p.parse_args()
    print(f"{'law':16s} {'ms per predict':>15s}  (batch of {args.batch})")
    for name in AGENTS:
        env = RoadRideVectorEnv(args.batch, **default_env_options(name))
        law = make_agent(name, env)
        obs, _ = env.reset(seed=0)
        state, start = None, np.ones(args.batch, dtype=bool)
        for _ in range(100):
            actions, state = law.predict(obs, state, start)
            start[:] = False
            obs, *_ = env.step(actions)
        t0 = time.perf_counter()
        for _ in range(args.calls):
            _, state = law.predict(obs, state, start)
        ms = 1e3 * (time.perf_counter() - t0) / args.calls
        print(f"{name:16s} {ms:15.3f}")


if __name__ == "__main__":
    main()

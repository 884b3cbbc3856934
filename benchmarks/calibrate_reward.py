"""Measure the reward references: RMS signals of nominal passive dampers at the default condition.

The reward terms of RoadRide-v0 divide each signal by a reference (RewardWeights.*_ref)
so that nominal passive dampers score about -1 per step at class C, 70 km/h. This
script drives passive dampers over ``--episodes`` roads and prints the RMS values to
put there, and the mean reward the current references give.

    python benchmarks/calibrate_reward.py --episodes 64
"""

from __future__ import annotations

import argparse

import numpy as np

from roadenv.envs.config import RideConfig
from roadenv.envs.vector import RoadRideVectorEnv


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--seed", type=int, default=10_000)
    args = ap.parse_args()
    cfg = RideConfig()
    env = RoadRideVectorEnv(args.episodes, config=cfg)
    env.reset(seed=args.seed)
    action = np.tile(env.core.damping_to_action(cfg.vehicle.passive_damping), (args.episodes, 1))
    f0 = cfg.vehicle.static_tyre_load
    sums = {"aw": 0.0, "roll": 0.0, "tyre": 0.0, "travel": 0.0}
    rewards = []
    for _ in range(cfg.n_steps):
        _, r, term, trunc, info = env.step(action)
        sums["aw"] += np.mean(info["weighted_acc"] ** 2)
        sums["roll"] += np.mean(info["roll"] ** 2)
        sums["tyre"] += np.mean((info["tire_force"] / f0) ** 2)
        sums["travel"] += np.mean((info["deflection"] / cfg.travel_limit) ** 2)
        rewards.append(r.mean())
        assert not term.any()
    n = cfg.n_steps
    print(f"episodes {args.episodes}, steps {n}")
    print(f"comfort_ref = {np.sqrt(sums['aw'] / n):.4g}  (Wk-weighted heave acc RMS, m/s^2)")
    print(f"roll_ref    = {np.sqrt(sums['roll'] / n):.4g}  (rad)")
    print(f"tyre_ref    = {np.sqrt(sums['tyre'] / n):.4g}  (dynamic / static tyre load)")
    print(f"travel_ref  = {np.sqrt(sums['travel'] / n):.4g}  (deflection / travel limit)")
    print(f"mean reward per step with the current references: {np.mean(rewards):.4f}")


if __name__ == "__main__":
    main()

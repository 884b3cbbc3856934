"""How much the preview law's score depends on the speed it was designed for.

``preview_lqr_kf`` is designed for one speed: its road register runs in time, so the
design speed sets how early the law acts on what the preview sensor sees. This
drives the env at one speed (C, 70 km/h by default, the realistic observation of
``ppo-default``) with the law designed for each of several speeds, on the same
roads, and prints the mean reward per step, the Wk-weighted RMS body acceleration and
the RMS dynamic tyre force against the law designed for the driven speed. A better
score at another design speed shows a timing error of the law's design model (the
env's damper responds with a lag, ``damper_lag``, that the design omits). A second
table drives the law of the driven speed with its command extrapolated k steps ahead
from its last change, which is what a residual policy that sees that change
(``residual.observe="change"``) can learn.

    python benchmarks/law_design_speed.py [--episodes 16] [--seed 100] \\
        [--speed-kmh 70] [--design 60,65,70,72.5,75,77.5,80,90]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from agents import make_agent
from agents.residual import LawMemory, ResidualBase
from roadenv.envs.config import make_config
from roadenv.evaluation.rollout import env_for, rollout
from roadenv.training.presets import REALISTIC_ENV


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=16, help="roads (default 16)")
    ap.add_argument("--seed", type=int, default=100, help="road seed of the first episode")
    ap.add_argument("--speed-kmh", type=float, default=70.0, help="driven speed [km/h]")
    ap.add_argument("--road-class", default="C", help="ISO 8608 class (default C)")
    ap.add_argument("--design", default="60,65,70,72.5,75,77.5,80,90", help="design speeds [km/h]")
    ap.add_argument("--law", default="preview_lqr_kf", help="a law designed for one speed")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error(f"--episodes must be >= 1, got {args.episodes}")
    try:
        designs = [float(x) for x in args.design.split(",")]
    except ValueError:
        ap.error(f"--design must be comma-separated speeds in km/h, got {args.design!r}")
    driven = {**REALISTIC_ENV, "road_class": args.road_class, "speed_kmh": args.speed_kmh}
    try:
        env = env_for(args.episodes, driven)
        laws = {v: make_agent(args.law, make_config(**{**driven, "speed_kmh": v})) for v in designs}
        own = make_agent(args.law, make_config(**driven))
        base = ResidualBase(args.law, make_config(**driven), observe="change")
    except ValueError as exc:
        print(f"law_design_speed: {exc}", file=sys.stderr)
        return 2

    def score(agent: object) -> tuple[float, float, float]:
        m = rollout(agent, env, args.seed, record=False).metrics
        return (
            float(np.mean(m["mean_reward"])),
            float(np.mean(m["body_acc_weighted_rms"])),
            float(np.mean(m["tire_force_rms"])),
        )

    ref = score(own)
    print(
        f"{args.law} driven at {args.road_class} {args.speed_kmh:g} km/h, {args.episodes} roads "
        f"(seeds {args.seed}..{args.seed + args.episodes - 1})"
    )
    print("| design speed [km/h] | reward/step | Wk RMS vs own design | tyre force vs own design |")
    print("|---:|---:|---:|---:|")
    for v, law in laws.items():
        r, wk, tyre = score(law)
        print(
            f"| {v:g} | {r:.4f} | {100 * (wk / ref[1] - 1):+.1f} % | {100 * (tyre / ref[2] - 1):+.1f} % |"
        )
    print()
    print(
        f"{args.law} designed for the driven speed, its command extrapolated k steps ahead, "
        "a = clip(u_t + k (u_t - u_(t-1)), -1, 1) (the change the residual policy sees):"
    )
    print("| k | reward/step | Wk RMS vs own design | tyre force vs own design |")
    print("|---:|---:|---:|---:|")
    for k in (0.0, 0.5, 1.0, 1.5, 2.0):
        r, wk, tyre = score(Extrapolated(base, k))
        print(
            f"| {k:g} | {r:.4f} | {100 * (wk / ref[1] - 1):+.1f} % | {100 * (tyre / ref[2] - 1):+.1f} % |"
        )
    return 0


class Extrapolated:
    """A law's command extrapolated ``k`` control steps ahead from its last change
    (the change is 0 at an episode's first step), clipped to the action range."""

    def __init__(self, base: ResidualBase, k: float) -> None:
        self.base, self.k = base, float(k)
        self.observation_names = base.observation_names

    def predict(
        self,
        observation: np.ndarray,
        state: LawMemory | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, LawMemory]:
        u, memory = self.base.law_actions(observation, state, episode_start)
        return np.clip(u + self.k * (u - memory.previous), -1.0, 1.0), memory


if __name__ == "__main__":
    sys.exit(main())

"""Speed of RoadRide-v0 in its three forms, and the memory of a 4,096-env vector env.

Prints, in one run (ratios are what to compare across machines):

(a) steps/s of one env made by ``gym.make`` (random actions, 10,000 steps, resets
    included), beside CartPole-v1 made the same way, for scale;
(b) env-steps/s of the native Gymnasium vector env with N = 1024 (random actions,
    two full episodes, autoresets included);
(c) SB3's training-loop view: our SB3 VecEnv with 16 envs against SB3's DummyVecEnv
    over 16 single envs;
(d) resident memory of the native vector env with 4,096 envs after a reset and a
    step (in a fresh subprocess), on the random road and on a 1 km measured road
    (one shared copy of the road, an offset per env).

Random actions are drawn in bulk before timing (``action_space.sample()`` alone costs
more than a step of the env). Targets on a 2-core machine: (a) >= 50,000 steps/s,
(b) >= 2,000,000 env-steps/s, (d) < 1 GB on either road.

    python benchmarks/bench_env.py [--quick]
    python benchmarks/bench_env.py --single 5   # (a) only: 5 runs, the median ratio
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import roadenv  # noqa: F401  (registers RoadRide-v0)


def single_env_rate(env_id: str, n_steps: int, **kwargs: object) -> float:
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(0)
    space = env.action_space
    if isinstance(space, gym.spaces.Discrete):
        actions = rng.integers(space.n, size=n_steps)
    else:
        actions = rng.uniform(-1, 1, (n_steps, *space.shape)).astype(np.float32)
    env.reset(seed=0)
    for a in actions[:100]:  # warm-up (JIT, caches)
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    env.reset(seed=1)
    t0 = time.perf_counter()
    for a in actions:
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    return n_steps / (time.perf_counter() - t0)


def vector_env_rate(n_envs: int, n_steps: int) -> float:
    venv = gym.make_vec("RoadRide-v0", num_envs=n_envs, vectorization_mode="vector_entry_point")
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (8, n_envs, 4)).astype(np.float32)
    venv.reset(seed=0)
    for k in range(5):
        venv.step(actions[k % 8])
    venv.reset(seed=1)
    t0 = time.perf_counter()
    for k in range(n_steps):
        venv.step(actions[k % 8])
    return n_steps * n_envs / (time.perf_counter() - t0)


def sb3_rates(n_envs: int, n_steps: int) -> tuple[float, float]:
    from stable_baselines3.common.vec_env import DummyVecEnv

    from roadenv.envs.ride_env import RoadRideEnv
    from roadenv.envs.sb3 import make_sb3_vec_env

    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (16, n_envs, 4)).astype(np.float32)
    rates = []
    for venv in (
        make_sb3_vec_env(n_envs, seed=0, monitor=False),
        DummyVecEnv([RoadRideEnv for _ in range(n_envs)]),
    ):
        venv.seed(0)
        venv.reset()
        for k in range(10):
            venv.step(actions[k % 16])
        t0 = time.perf_counter()
        for k in range(n_steps):
            venv.step(actions[k % 16])
        rates.append(n_steps * n_envs / (time.perf_counter() - t0))
    return rates[0], rates[1]


_RSS_CODE = """
import sys, gymnasium as gym, numpy as np, roadenv
kwargs = {"road_file": sys.argv[1]} if len(sys.argv) > 1 else {}
venv = gym.make_vec("RoadRide-v0", num_envs=4096, vectorization_mode="vector_entry_point", **kwargs)
venv.reset(seed=0)
venv.step(np.zeros((4096, 4), dtype=np.float32))
for line in open("/proc/self/status"):
    if line.startswith(("VmRSS", "VmHWM")):
        print(line.split()[0], int(line.split()[1]) / 1024.0)
core = venv.unwrapped.core
from numpy.lib.array_utils import byte_bounds
held = [hi - lo for lo, hi in (byte_bounds(v) for v in vars(core).values() if isinstance(v, np.ndarray))]
print("arrays", sum(held) / 2**20)
"""


def vector_env_memory(road_file: str | None = None) -> dict[str, float]:
    argv = [sys.executable, "-c", _RSS_CODE] + ([road_file] if road_file else [])
    res = subprocess.run(argv, capture_output=True, text=True, check=True)
    return {k.rstrip(":"): float(v) for k, v in (line.split() for line in res.stdout.splitlines())}


def main() -> None:
    ap = argparse.ArgumentParser(description="RoadRide-v0 speed and memory benchmark")
    ap.add_argument("--quick", action="store_true", help="shorter runs (noisier)")
    ap.add_argument(
        "--single",
        type=int,
        default=0,
        metavar="N",
        help="only (a): N runs of RoadRide-v0 and CartPole-v1 in turn, and the median ratio",
    )
    args = ap.parse_args()
    q = 5 if args.quick else 1
    print(f"cores: {os.cpu_count()}")
    if args.single > 0:
        ratios = []
        for _ in range(args.single):
            a, cp = (
                single_env_rate("RoadRide-v0", 10_000 // q),
                single_env_rate("CartPole-v1", 10_000 // q),
            )
            ratios.append(a / cp)
            print(f"(a) RoadRide-v0 {a:,.0f} steps/s, CartPole-v1 {cp:,.0f}: ratio {a / cp:.2f}")
        print(
            f"    median ratio RoadRide / CartPole over {args.single} runs: {np.median(ratios):.2f}"
        )
        return
    a = single_env_rate("RoadRide-v0", 10_000 // q)
    cp = single_env_rate("CartPole-v1", 10_000 // q)
    print(f"(a) gym.make('RoadRide-v0'), random actions, resets included: {a:>12,.0f} steps/s")
    print(f"    gym.make('CartPole-v1'), same loop, for scale:             {cp:>12,.0f} steps/s")
    print(f"    ratio RoadRide / CartPole: {a / cp:.2f}")
    b = vector_env_rate(1024, 2000 // q)
    print(f"(b) native vector env, N = 1024, autoresets included:        {b:>12,.0f} env-steps/s")
    print(f"    ratio (b) / (a): {b / a:.1f}")
    ours, dummy = sb3_rates(16, 3000 // q)
    print(
        f"(c) SB3 view, 16 envs: RoadRideSB3VecEnv {ours:,.0f} env-steps/s, DummyVecEnv {dummy:,.0f}"
    )
    print(f"    ratio native / DummyVecEnv: {ours / dummy:.1f}")
    mem = vector_env_memory()
    print(
        f"(d) native vector env, N = 4096: resident {mem['VmRSS']:.0f} MB "
        f"(peak {mem['VmHWM']:.0f} MB), of which env arrays {mem['arrays']:.0f} MB"
    )
    with tempfile.TemporaryDirectory() as tmp:
        mem = vector_env_memory(str(write_measured_road(Path(tmp) / "road_1km.csv")))
    print(
        f"    the same on a 1 km measured road: resident {mem['VmRSS']:.0f} MB "
        f"(peak {mem['VmHWM']:.0f} MB), of which env arrays {mem['arrays']:.0f} MB"
    )


def write_measured_road(path: Path) -> Path:
    """A 1 km class C road written as a measured two-track CSV (x, z_left, z_right)."""
    from roadenv.road import generate_road

    road = generate_road(0, road_class="C", length_m=1000.0, dx=0.05)
    rows = np.column_stack([road.x, road.left, road.right])
    np.savetxt(path, rows, delimiter=",", header="x,z_left,z_right", comments="")
    return path


if __name__ == "__main__":
    main()

"""Cost of the MPC controllers against ``preview_lqr``, in one run.

(a) Latency on one core (numba limited to one thread), a batch of one: the wall time of
    ``predict`` per control step (mean and 99th percentile over a 10 s episode at C 70,
    the env's step excluded) and per 10 s episode, for ``preview_lqr``,
    ``preview_lqr_kf``, ``mpc``, ``preview_mpc`` and ``preview_mpc_kf`` at their default
    settings, and for any ``--model`` given (e.g. a student network: through
    ``agents.load_policy``, and exported to ONNX and run by ``agents.OnnxPolicy`` on one
    onnxruntime thread and on its compiled runtime, as an ECU's generated code runs a
    network); the ratio of each to ``preview_mpc``
    and the real-time margin (the control period is 10 ms). torch runs on one thread.
(b) Throughput on every core: ``preview_mpc`` driving ``--roads`` roads at once (one
    vector env, the solves of a step in one parallel call), and the wall time this gives
    for the benchmark's 20 roads x 3 conditions.

    python benchmarks/bench_mpc.py [--roads 20] [--model NAME=models/mpc-student]

Targets: a ``preview_mpc`` step under 5 ms on one core (half the control period), and
20 roads x 3 conditions under 10 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

import roadenv  # noqa: F401  (registers RoadRide-v0)
from agents import default_env_options, make_agent
from roadenv.envs.vector import RoadRideVectorEnv

CONDITION = {"road_class": "C", "speed_kmh": 70.0}
SEED = 0
LAWS = ("preview_lqr", "preview_lqr_kf", "mpc", "preview_mpc", "preview_mpc_kf")


def latency(policy, env: RoadRideVectorEnv) -> tuple[np.ndarray, float]:
    """Per-step wall times [s] of ``policy.predict`` over one episode of a batch of one."""
    obs, _ = env.reset(seed=SEED)
    state = None
    times = []
    total = 0.0
    starts = np.zeros((env.config.n_steps, 1), dtype=bool)  # the caller's flags, made
    starts[0] = True  # before the clock starts
    for k in range(env.config.n_steps):
        t0 = time.perf_counter()
        action, state = policy.predict(obs, state, starts[k], deterministic=True)
        times.append(time.perf_counter() - t0)
        obs, reward, *_ = env.step(action)
        total += float(reward[0])
    return np.array(times), total / env.config.n_steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--roads", type=int, default=20, help="roads of the throughput run")
    ap.add_argument(
        "--model", action="append", default=[], metavar="NAME=PATH",
        help="a trained policy to time beside the laws (repeatable)",
    )  # fmt: skip
    args = ap.parse_args()
    cores = os.cpu_count()
    threads = numba.get_num_threads()
    print(f"os.cpu_count() = {cores}; numba threads: {threads}")
    rows = []
    numba.set_num_threads(1)
    import torch

    torch.set_num_threads(1)
    from agents import load_policy

    entries = [(name, default_env_options(name), name) for name in LAWS]
    for spec in args.model:
        name, _, path = spec.partition("=")
        entries.append((name, dict(load_policy(path).env_options or {}), path))
    for name, opts, source in entries:
        env = RoadRideVectorEnv(1, **CONDITION, **opts)
        policy = make_agent(source, env) if source in LAWS else load_policy(source)
        latency(policy, RoadRideVectorEnv(1, **CONDITION, **opts, episode_seconds=0.2))  # warm
        t, reward = latency(policy, env)
        rows.append((name, t.mean(), np.percentile(t, 99), t.sum(), reward))
        if source not in LAWS:
            for runtime, (t, reward) in onnx_latency(source, env).items():
                rows.append(
                    (f"{name} ({runtime})", t.mean(), np.percentile(t, 99), t.sum(), reward)
                )
    ref = next(r[1] for r in rows if r[0] == "preview_mpc")
    print("\n(a) one core, a batch of one, C 70, one 10 s episode (the env's step excluded)")
    print(f"{'controller':<32}{'ms/step':>9}{'p99 ms':>9}{'s/episode':>11}{'x mpc':>8}"
          f"{'reward/step':>13}")  # fmt: skip
    for name, mean, p99, total, reward in rows:
        print(f"{name:<32}{1e3 * mean:9.3f}{1e3 * p99:9.3f}{total:11.2f}{mean / ref:8.3f}"
              f"{reward:13.4f}")  # fmt: skip
    print(f"preview_mpc: {1e3 * ref:.2f} ms per step = {100 * ref / 0.01:.0f} % of the 10 ms "
          "control period (target < 5 ms)")  # fmt: skip
    for name, mean, *_ in rows[len(LAWS) :]:
        print(f"{name}: {1e3 * mean:.3f} ms per decision, {ref / mean:.0f} x faster than "
              "preview_mpc, its teacher (targets: under 0.1 ms, at least 50 x)")  # fmt: skip

    numba.set_num_threads(threads)
    env = RoadRideVectorEnv(args.roads, **CONDITION, **default_env_options("preview_mpc"))
    mpc = make_agent("preview_mpc", env)
    t0 = time.perf_counter()
    drive(mpc, env)
    wall = time.perf_counter() - t0
    per = wall / (args.roads * env.config.n_steps)
    print(f"\n(b) {threads} threads, preview_mpc over {args.roads} roads at once: {wall:.1f} s "
          f"for one 10 s episode each ({1e3 * per:.2f} ms per env-step); 20 roads x 3 "
          f"conditions: about {3 * wall * 20 / args.roads / 60:.1f} min (target < 10 min)")  # fmt: skip


def onnx_latency(path: str, env: RoadRideVectorEnv) -> dict:
    """:func:`latency` of the run exported to ONNX, on each of ``OnnxPolicy``'s runtimes
    (none if the run does not export)."""
    import tempfile

    from agents.onnx_policy import RUNTIMES, OnnxPolicy
    from roadenv.training.export import export_onnx

    with tempfile.TemporaryDirectory() as tmp:
        try:
            out = export_onnx(path, f"{tmp}/policy.onnx")
        except (ValueError, ImportError):
            return {}
        out_times = {}
        for runtime in RUNTIMES:
            policy = OnnxPolicy(out, runtime=runtime).bind(env)
            latency(policy, env)  # warm (and compiled)
            out_times[runtime] = latency(policy, env)
        return out_times


def drive(policy, env: RoadRideVectorEnv) -> None:
    """One episode of every env of ``env`` under ``policy``."""
    obs, _ = env.reset(seed=SEED)
    state = None
    for k in range(env.config.n_steps):
        action, state = policy.predict(obs, state, np.full(env.num_envs, k == 0))
        obs, *_ = env.step(action)


if __name__ == "__main__":
    main()

"""Vehicle-steps per second of the batched 7-DOF core at the environment's integration.

One "vehicle step" is one 10 ms control interval of one car: ``core.advance`` with
n_sub = 2 RK4 sub-steps of h = 5 ms (the environment's default), road heights at the
five stage times, random semi-active commands, all options of the environment on
(unilateral tyre, bump stops, 15 ms damper lag). Measured for B = 1 (a Python loop of
single-car calls, what one Gymnasium env pays per step) and B = 4096 (one call, numba
``prange`` over the batch), in one run.

    python benchmarks/bench_vehicle.py [--seconds 2]

Targets (2 cores): >= 50,000 steps/s at B = 1, >= 2,000,000 at B = 4096.
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

from roadenv.vehicle import core
from roadenv.vehicle.params import ModelOptions, VehicleParams

H = 0.005  # RK4 step [s]
N_SUB = 2  # sub-steps per 10 ms control interval
TARGETS = {1: 50_000.0, 4096: 2_000_000.0}  # vehicle-steps/s on 2 cores


def steps_per_second(batch: int, seconds: float, seed: int = 0) -> float:
    """Vehicle-steps per wall-clock second of ``core.advance`` for ``batch`` cars."""
    return measure(batch, seconds, seed)[0]


def measure(batch: int, seconds: float, seed: int = 0) -> tuple[float, float]:
    """(vehicle-steps per wall-clock second, per CPU second of this process).

    On a loaded machine the second figure shows what the code does with the CPU time
    it gets; the first is what a user sees.
    """
    rng = np.random.default_rng(seed)
    p = VehicleParams()
    params = core.pack_params(p, batch)
    options = core.pack_options(ModelOptions(tyre="unilateral", bump_stops=True, damper_lag=0.015))
    state = np.zeros((batch, core.N_STATE))
    c_act = np.tile(p.passive_damping, (batch, 1))
    n_blocks = 64  # pre-drawn commands and roads, cycled
    cmds = rng.uniform(p.c_min, p.c_max, (n_blocks, batch, 4))
    roads = rng.normal(0.0, 0.01, (n_blocks, batch, 2 * N_SUB + 1, 4))
    out = np.empty((batch, core.N_OUT))
    core.advance(state, c_act, params, options, cmds[0], roads[0], H, N_SUB, out)  # JIT
    n_calls = 0
    c0 = time.process_time()
    t0 = time.perf_counter()
    deadline = t0 + seconds
    while True:
        for k in range(n_blocks):
            core.advance(state, c_act, params, options, cmds[k], roads[k], H, N_SUB, out)
        n_calls += n_blocks
        now = time.perf_counter()
        if now >= deadline:
            break
    cpu = time.process_time() - c0
    assert np.all(np.isfinite(state))
    return batch * n_calls / (now - t0), batch * n_calls / max(cpu, 1e-9)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="time per batch size (2)")
    args = parser.parse_args()
    print(f"os.cpu_count() = {os.cpu_count()}, numba threads = {numba.get_num_threads()}")
    print(f"core.advance, n_sub = {N_SUB}, h = {H * 1e3:g} ms (one 10 ms control interval)")
    print(f"load average before: {_load()}")
    rates = {}
    for batch in (1, 4096):
        rates[batch], per_cpu = measure(batch, args.seconds)
        ok = "ok" if rates[batch] >= TARGETS[batch] else "BELOW TARGET"
        print(
            f"B = {batch:5d}: {rates[batch]:14,.0f} vehicle-steps/s "
            f"(target {TARGETS[batch]:,.0f}: {ok}); {per_cpu:,.0f} per CPU-second"
        )
    print(f"ratio B=4096 / B=1: {rates[4096] / rates[1]:.1f}")
    print(f"numba threading layer: {numba.threading_layer()}; load average after: {_load()}")


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


if __name__ == "__main__":
    main()

"""``roadenv compile``: fill numba's on-disk cache with the project's kernels, in parallel.

The kernels compile on first use, one after another, in the process that needs them:
about a minute for a single env, two more for a large vector env and the MPC. Several
processes starting at once on a cold cache (pytest-xdist workers, a ``SubprocVecEnv``,
Ray workers) each compile the same kernels. This command compiles them once, spread
over ``--jobs`` processes, so that every later process loads them from the cache: run
it in a container build, or before a parallel test run (``tests/conftest.py`` does).

Each :class:`KernelGroup` drives the entry points (``RoadRideEnv``,
``RoadRideVectorEnv``, ``preview_mpc``, ``EpisodeGradient``, ``simulate``, the
policies' frame stack and the compiled ONNX runtime) on a tiny problem, so that numba
compiles the very signatures later runs use. A group whose kernels are all in the
cache already is skipped (:func:`roadenv._numba.cache_is_warm`).
"""

from __future__ import annotations

import argparse
import importlib
import multiprocessing
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

import numpy as np


def _single_env() -> None:
    """One env (the serial step kernel, reset and observation), Wk filter, simulate."""
    from roadenv.comfort import StreamingWeighting
    from roadenv.envs.ride_env import RoadRideEnv
    from roadenv.vehicle.simulate import simulate, sine_profile

    env = RoadRideEnv(episode_seconds=0.1)
    env.reset(seed=0)
    env.step(np.zeros(4, dtype=np.float32))
    StreamingWeighting("k", 100.0, 2).step(np.zeros(2))
    simulate(sine_profile(1.0, (1.0, 1.0, 1.0, 1.0), duration=0.1), 1500.0)


def _vector_env() -> None:
    """A vector env large enough for the threaded step kernel."""
    from roadenv.envs.vector import RoadRideVectorEnv
    from roadenv.vehicle import core as vc

    n = vc.PARALLEL_MIN_BATCH
    venv = RoadRideVectorEnv(n, episode_seconds=0.1)
    venv.reset(seed=0)
    venv.step(np.zeros((n, 4), dtype=np.float32))


def _vehicle() -> None:
    """The vehicle's own batched advance, serial and threaded (``roadenv.vehicle.core``)."""
    from roadenv.vehicle import core as vc
    from roadenv.vehicle.params import ModelOptions, VehicleParams

    options = vc.pack_options(ModelOptions())
    for n in (1, vc.PARALLEL_MIN_BATCH):
        state = np.zeros((n, vc.N_STATE))
        c_act = np.full((n, 4), 1500.0)
        params = vc.pack_params(VehicleParams(), n)
        road = np.zeros((n, 5, 4))
        vc.advance(
            state, c_act, params, options, c_act.copy(), road, 0.005, 2, np.empty((n, vc.N_OUT))
        )


def _mpc() -> None:
    """The preview MPC on one env and on a batch (serial and threaded), and the adjoint."""
    from agents import make_agent
    from roadenv.envs.adjoint import EpisodeGradient
    from roadenv.envs.config import make_config
    from roadenv.envs.ride_env import RoadRideEnv
    from roadenv.envs.vector import RoadRideVectorEnv

    options: dict[str, Any] = dict(
        episode_seconds=0.1, obs_mode="full", preview_points=10, preview_distance=3.0
    )
    env = RoadRideEnv(**options)
    obs, _ = env.reset(seed=0)
    make_agent("preview_mpc", env).predict(obs)
    venv = RoadRideVectorEnv(2, **options)
    obs, _ = venv.reset(seed=0)
    make_agent("preview_mpc", venv).predict(obs)
    grad = EpisodeGradient(make_config(episode_seconds=0.1), 0)
    grad.reward_and_gradient(np.zeros((grad.n_steps, 4)))


def _policy() -> None:
    """The trained policies' frame stack, and the compiled runtime of an exported actor
    (``agents.OnnxPolicy(..., runtime="compiled")``) on a one-layer network, with the
    argument types its ``predict`` passes."""
    from agents.onnx_policy import _forward, pack_layers
    from agents.policy import stack_frames

    f32 = np.float32
    _, stack = stack_frames(np.zeros((1, 3), f32), None, None, 2)
    stack_frames(np.zeros((1, 3), f32), stack, np.array([False]), 2, out=stack)
    layers = pack_layers([(np.zeros((4, 6), f32), np.zeros(4, f32))], [0], low=-1.0, high=1.0)
    _forward(stack, *layers, np.zeros((2, 6), f32), np.zeros((1, 4), f32))


@dataclass(frozen=True)
class KernelGroup:
    """Kernels compiled together in one process: ``run`` calls them, ``kernels`` names
    (``module:attribute``) the dispatchers whose cache entries show whether the group
    is compiled already, imported only when asked (:meth:`dispatchers`)."""

    name: str
    run: Callable[[], None]
    kernels: tuple[str, ...]

    def dispatchers(self) -> list[Any]:
        return [
            getattr(importlib.import_module(module), attr)
            for module, attr in (path.split(":") for path in self.kernels)
        ]

    def is_cached(self) -> bool:
        from roadenv._numba import cache_is_warm

        return all(cache_is_warm(d) for d in self.dispatchers())


#: Longest first (of one core here, about 110 s, 60 s, 50 s, 40 s and 5 s): the pool
#: starts them in this order.
GROUPS: tuple[KernelGroup, ...] = (
    KernelGroup(
        "mpc",
        _mpc,
        (
            "agents.mpc:_solve_serial",
            "agents.mpc:_solve_parallel",
            "roadenv.envs.adjoint:record_forward",
            "roadenv.envs.adjoint:reverse_sweep",
        ),
    ),
    KernelGroup(
        "vector-env",
        _vector_env,
        ("roadenv.envs.core:_step_parallel", "roadenv.envs.core:_reset_observe"),
    ),
    KernelGroup(
        "single-env",
        _single_env,
        (
            "roadenv.envs.core:_step_serial",
            "roadenv.envs.core:_reset_observe",
            "roadenv.comfort.streaming:sos_filter_batch",
            "roadenv.vehicle.core:simulate_series",
        ),
    ),
    KernelGroup(
        "vehicle",
        _vehicle,
        ("roadenv.vehicle.core:_advance_serial", "roadenv.vehicle.core:_advance_parallel"),
    ),
    KernelGroup(
        "policy",
        _policy,
        ("agents.policy:_push_frame", "agents.onnx_policy:_forward", "agents.onnx_policy:_layer"),
    ),
)


def _run_group(index: int) -> float:
    from roadenv import _numba

    _numba._announced = True  # the parent says what compiles
    start = time.perf_counter()
    GROUPS[index].run()
    return time.perf_counter() - start


def compile_kernels(jobs: int | None = None, *, quiet: bool = False) -> list[str]:
    """Compile every :data:`GROUPS` kernel not yet in numba's on-disk cache.

    Args:
        jobs: processes to spread the groups over (default: the cores, at most the
            groups to compile), >= 1.
        quiet: say nothing (otherwise a line on stderr per group compiled).

    Returns:
        The names of the groups compiled (empty when the cache was warm).
    """
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    todo = [i for i, group in enumerate(GROUPS) if not group.is_cached()]
    if not todo:
        return []
    n_jobs = min(jobs or os.cpu_count() or 1, len(todo))

    def say(text: str) -> None:
        if not quiet:
            print(f"roadenv compile: {text}", file=sys.stderr, flush=True)

    names = ", ".join(GROUPS[i].name for i in todo)
    say(f"compiling {names} in {n_jobs} process{'es' if n_jobs > 1 else ''}")
    start = time.perf_counter()
    # Spawned, not forked: a fresh interpreter per worker, no inherited thread pools.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(n_jobs, mp_context=context) as pool:
        futures = {pool.submit(_run_group, i): i for i in todo}
        try:
            for done, future in enumerate(as_completed(futures), 1):
                seconds = future.result()
                say(f"{GROUPS[futures[future]].name} in {seconds:.0f} s ({done}/{len(todo)})")
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)  # not the groups still queued
            raise
    say(f"done in {time.perf_counter() - start:.0f} s")
    return [GROUPS[i].name for i in todo]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``compile`` subcommand."""
    p = subparsers.add_parser(
        "compile",
        help="compile the project's numba kernels into the on-disk cache, in parallel",
        description=(
            "Compile the project's numba kernels (single and vector env, preview MPC, "
            "adjoint, simulation, the policies' frame stack and the compiled ONNX "
            "runtime) into numba's on-disk cache, spread over several processes. "
            "Kernels otherwise compile on first use in each process that needs them; run "
            "this once in a container build or before starting many processes at once."
        ),
    )
    p.add_argument("--jobs", type=int, default=None, help="processes to use (default: the cores)")
    p.set_defaults(func=run_compile)


def run_compile(args: argparse.Namespace) -> int:
    compiled = compile_kernels(args.jobs)
    if not compiled:
        print("roadenv compile: every kernel is in the cache already", file=sys.stderr)
    return 0

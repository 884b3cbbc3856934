"""The threaded step kernel: a vector env large enough to use it equals single envs bit for bit.

RideCore steps batches of at least ``vc.PARALLEL_MIN_BATCH`` envs with the numba
``parallel=True`` build of the step loop, smaller ones (a single env) with the serial
build. Both are compiled from one source (``roadenv._numba.serial_and_parallel``); this
test drives the parallel one over several episodes with staggered autoresets.
"""

from __future__ import annotations

import numpy as np
import pytest

from roadenv.envs.ride_env import RoadRideEnv
from roadenv.envs.vector import RoadRideVectorEnv
from roadenv.vehicle import core as vc

N_ENVS = 256
# Short episodes (40 steps) on rough roads with a short lift-off limit: within 160 steps
# every env truncates or terminates several times, at different steps, so autoresets
# hit a few envs of the batch at a time. Noise, payload, speed and class are drawn per
# episode from each env's own generator, the preview reads the road ahead.
OPTIONS = {
    "episode_seconds": 0.4,
    "road_class": ("B", "D", "F"),
    "speed_kmh": (30.0, 130.0),
    "payload_kg": (0.0, 300.0),
    "sensor_noise": 0.05,
    "liftoff_seconds": 0.02,
    "preview_points": 2,
}
STEPS = 160


def _same(a: object, b: object) -> bool:
    x, y = np.asarray(a), np.asarray(b)
    return x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()


@pytest.mark.integration
def test_parallel_kernel_vector_env_equals_single_envs() -> None:
    assert N_ENVS >= vc.PARALLEL_MIN_BATCH  # the vector env's core takes the parallel kernel
    seed = 40
    actions = np.random.default_rng(3).uniform(-1.2, 1.2, (STEPS, N_ENVS, 4)).astype(np.float32)
    venv = RoadRideVectorEnv(N_ENVS, **OPTIONS)
    singles = [RoadRideEnv(**OPTIONS) for _ in range(N_ENVS)]
    assert venv.core.batch_size >= vc.PARALLEL_MIN_BATCH > singles[0].core.batch_size

    obs_v, info_v = venv.reset(seed=seed)
    for i, env in enumerate(singles):
        obs, info = env.reset(seed=seed + i)
        assert _same(obs_v[i], obs), i
        for key, values in info_v.items():
            if key.startswith("_"):  # Gymnasium's mask: every env reports every key
                assert values[i], (key, i)
                continue
            assert _same(values[i], np.asarray(info[key], dtype=values.dtype)), (key, i)

    need_reset = np.zeros(N_ENVS, dtype=bool)
    n_terminated = n_truncated = 0
    end_steps: set[int] = set()
    for t in range(STEPS):
        obs_v, rew_v, term_v, trunc_v, info_v = venv.step(actions[t])
        for i, env in enumerate(singles):
            if need_reset[i]:  # NEXT_STEP autoreset: the vector env reset env i on this step
                obs, info = env.reset()
                rew, term, trunc = 0.0, False, False
            else:
                obs, rew, term, trunc, info = env.step(actions[t, i])
            need_reset[i] = term or trunc
            assert _same(obs_v[i], obs), (t, i)
            assert _same(rew_v[i], np.float64(rew)), (t, i)
            assert bool(term_v[i]) is term and bool(trunc_v[i]) is trunc, (t, i)
            for key, values in info_v.items():
                if key.startswith("_"):
                    assert values[i], (key, t, i)
                    continue
                assert _same(values[i], np.asarray(info[key], dtype=values.dtype)), (key, t, i)
        n_terminated += int(term_v.sum())
        n_truncated += int(trunc_v.sum())
        if (term_v | trunc_v).any():
            end_steps.add(t)
    # The run did what the test claims: many episodes of both endings, at many steps.
    assert n_terminated > N_ENVS and n_truncated > N_ENVS, (n_terminated, n_truncated)
    assert len(end_steps) > STEPS // 2, len(end_steps)

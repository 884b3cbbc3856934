"""``roadenv compile``: the kernels compiled once serve every later process from the cache."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from roadenv.cli.compile import GROUPS, compile_kernels
from roadenv.cli.main import main

# Runs every group's entry points and counts, over every numba dispatcher of the
# project's modules, the signatures compiled (cache misses) and loaded (hits).
PROBE = """
import json, sys
import numba
from roadenv.cli import compile as c
for group in c.GROUPS:
    group.run()
hits = misses = 0
for name, module in list(sys.modules.items()):
    if not name.startswith(("roadenv", "agents")):
        continue
    for obj in list(vars(module).values()):
        if isinstance(obj, numba.core.registry.CPUDispatcher):
            hits += sum(obj.stats.cache_hits.values())
            misses += sum(obj.stats.cache_misses.values())
print(json.dumps({"hits": hits, "misses": misses}))
"""


def _env(cache: Path) -> dict[str, str]:
    return {**os.environ, "NUMBA_CACHE_DIR": str(cache)}


@pytest.mark.parametrize("jobs", [0, -1, 1.5, True])
def test_jobs_must_be_a_positive_integer(jobs: object) -> None:
    with pytest.raises(ValueError, match="jobs must be an integer >= 1"):
        compile_kernels(jobs)  # type: ignore[arg-type]


def test_the_cli_refuses_zero_jobs_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile", "--jobs", "0"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "roadenv compile: error: jobs must be an integer >= 1, got 0"


def test_every_group_names_its_kernels() -> None:
    names = [g.name for g in GROUPS]
    assert names == ["mpc", "vector-env", "single-env", "vehicle", "policy"]
    for group in GROUPS:
        kernels = group.dispatchers()
        assert kernels and all(hasattr(k, "stats") for k in kernels), group.name


@pytest.mark.slow
def test_a_cold_cache_compiled_once_serves_every_entry_point(tmp_path: Path) -> None:
    cache = tmp_path / "numba"
    cmd = [sys.executable, "-m", "roadenv.cli.main", "compile", "--jobs", "2"]
    first = subprocess.run(cmd, env=_env(cache), capture_output=True, text=True, timeout=1200)
    assert first.returncode == 0, first.stderr
    assert "compiling mpc, vector-env, single-env, vehicle, policy in 2 processes" in first.stderr
    assert first.stderr.count("(5/5)") == 1
    again = subprocess.run(cmd, env=_env(cache), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert "every kernel is in the cache already" in again.stderr
    probe = subprocess.run(
        [sys.executable, "-c", PROBE], env=_env(cache), capture_output=True, text=True, timeout=600
    )
    assert probe.returncode == 0, probe.stderr
    counts = json.loads(probe.stdout.strip().splitlines()[-1])
    assert counts["misses"] == 0 and counts["hits"] > 0, counts


# Steps the random road and a measured (shared) road, one env and a vector env, and
# counts the signatures each kernel holds in this process.
SIGNATURES = """
import json, sys
import numpy as np
from roadenv.envs import core as ec
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.envs.vector import RoadRideVectorEnv
for options in ({}, {"road_file": sys.argv[1]}):
    env = RoadRideEnv(episode_seconds=0.1, preview_points=2, **options)
    env.reset(seed=0)
    env.step(np.zeros(4, dtype=np.float32))
    venv = RoadRideVectorEnv(3, episode_seconds=0.1, preview_points=2, **options)
    venv.reset(seed=0)
    venv.step(np.zeros((3, 4), dtype=np.float32))
print(json.dumps({name: len(getattr(ec, name).signatures)
                  for name in ("_step_serial", "_reset_observe")}))
"""


@pytest.mark.integration
def test_the_random_and_the_measured_road_share_one_signature(measured_csv: Path) -> None:
    res = subprocess.run(
        [sys.executable, "-c", SIGNATURES, str(measured_csv)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stderr
    counts = json.loads(res.stdout.strip().splitlines()[-1])
    assert counts == {"_step_serial": 1, "_reset_observe": 1}, counts

"""The first run says once on stderr that it compiles the kernels; a warm cache says nothing.

Checked in fresh processes on a throwaway module with its own on-disk cache:
``cache_is_warm`` must agree with what numba then does (a cache miss and a compile,
or a cache hit), and a change to the kernel's code makes the cache cold again.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import roadenv
from roadenv._numba import COMPILE_MESSAGE

MODULE = """
import numba as nb


@nb.njit(cache=True)
def kernel(x):
    return x * {factor} + 1.0
"""

RUN = """
import json
from roadenv._numba import announce_compilation, cache_is_warm
import kernel_module as m

warm = cache_is_warm(m.kernel)
said = announce_compilation(m.kernel)
again = announce_compilation(m.kernel)  # once per process
value = m.kernel(2.0)
print(json.dumps({"warm": warm, "said": said, "again": again, "value": value,
                  "hits": sum(m.kernel.stats.cache_hits.values()),
                  "misses": sum(m.kernel.stats.cache_misses.values())}))
"""


def _run(folder: Path) -> tuple[dict, str]:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(folder), str(Path(roadenv.__file__).parents[1])]),
    }
    env.pop("NUMBA_CACHE_DIR", None)
    res = subprocess.run(
        [sys.executable, "-c", RUN],
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1]), res.stderr


@pytest.mark.integration
def test_compile_message_only_when_the_cache_is_cold(tmp_path: Path) -> None:
    module = tmp_path / "kernel_module.py"
    module.write_text(MODULE.format(factor=3.0))
    first, err = _run(tmp_path)
    assert first == {
        "warm": False,
        "said": True,
        "again": False,
        "value": 7.0,
        "hits": 0,
        "misses": 1,
    }
    assert err.count(COMPILE_MESSAGE) == 1
    second, err = _run(tmp_path)
    assert second == {
        "warm": True,
        "said": False,
        "again": False,
        "value": 7.0,
        "hits": 1,
        "misses": 0,
    }
    assert COMPILE_MESSAGE not in err
    # New code in the kernel: numba recompiles, and the message says so again.
    module.write_text(MODULE.format(factor=5.0))
    third, err = _run(tmp_path)
    assert third == {
        "warm": False,
        "said": True,
        "again": False,
        "value": 11.0,
        "hits": 0,
        "misses": 1,
    }
    assert err.count(COMPILE_MESSAGE) == 1


@pytest.mark.integration
def test_env_entry_point_is_silent_once_compiled() -> None:
    code = (
        "import numpy as np, roadenv.envs.ride_env as m; e = m.RoadRideEnv(); e.reset(seed=0); "
        "e.step(np.zeros(4)); print('ok')"
    )
    outs = [
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
        for _ in range(2)
    ]
    assert all(r.returncode == 0 and r.stdout.strip() == "ok" for r in outs), outs[0].stderr
    assert outs[0].stderr.count(COMPILE_MESSAGE) <= 1  # said at most once, when it compiled
    assert COMPILE_MESSAGE not in outs[1].stderr  # the kernels are cached now

"""roadenv._numba.serial_and_parallel: one loop, two builds, two on-disk cache entries.

Compiled in one fresh process and loaded from numba's cache in a second: each build
must have its own index file, the second process must load both from the cache, only the
parallel build may start numba's thread pool, and both must give the same bytes. With one shared cache entry (two dispatchers made from one
function object) the parallel build loads the serial code, which this test catches.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import roadenv

MODULE = """
import numba as nb
from roadenv._numba import serial_and_parallel


def fill(x):
    for i in nb.prange(x.shape[0]):
        x[i] = 0.5 * i + 1.0


serial, parallel = serial_and_parallel(fill)
"""

# Serial first: numba starts its thread pool (threading_layer() stops raising) only when
# code with a parallel region runs, so this shows which build holds one.
RUN = """
import hashlib
import json
import numba
import numpy as np
import loop_module as m

res = {}
for name in ("serial", "parallel"):
    f = getattr(m, name)
    x = np.zeros(4096)
    f(x)
    try:
        threads = numba.threading_layer()
    except ValueError:  # no parallel region has run in this process
        threads = None
    res[name] = {
        "hits": sum(f.stats.cache_hits.values()),
        "misses": sum(f.stats.cache_misses.values()),
        "threading_layer": threads,
        "x": hashlib.sha256(x.tobytes()).hexdigest(),
    }
print(json.dumps(res))
"""


def _run(folder: Path) -> dict:
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)  # cache next to the module, in folder/__pycache__
    root = str(Path(roadenv.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([str(folder), root])
    res = subprocess.run(
        [sys.executable, "-c", RUN],
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.integration
def test_serial_and_parallel_builds_have_their_own_cache_entries(tmp_path: Path) -> None:
    (tmp_path / "loop_module.py").write_text(MODULE)
    first = _run(tmp_path)
    index = sorted(p.name.split("-")[0] for p in (tmp_path / "__pycache__").glob("*.nbi"))
    assert index == ["loop_module.fill_parallel", "loop_module.fill_serial"]
    second = _run(tmp_path)
    for name in ("serial", "parallel"):
        assert first[name]["hits"] == 0, first  # compiled, not loaded from the other build
        assert second[name]["hits"] == 1 and second[name]["misses"] == 0, second
    for run in (first, second):
        assert run["serial"]["threading_layer"] is None, run  # ran without threads
        assert run["parallel"]["threading_layer"] is not None, run  # started the pool
        assert run["serial"]["x"] == run["parallel"]["x"] == first["serial"]["x"]
    expected = hashlib.sha256((0.5 * np.arange(4096) + 1.0).tobytes()).hexdigest()
    assert first["serial"]["x"] == expected

"""Shared pytest configuration and fixtures."""

from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def measured_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 300 m class C road written as a measured two-track CSV (no longer periodic)."""
    from roadenv.road import generate_road

    road = generate_road(77, road_class="C", length_m=300.0, dx=0.05)
    path = tmp_path_factory.mktemp("roads") / "scan.csv"
    rows = np.column_stack([road.x, road.left, road.right])
    np.savetxt(path, rows, delimiter=",", header="x,z_left,z_right", comments="", fmt="%.12g")
    return path


def pytest_configure(config: pytest.Config) -> None:
    """Before pytest-xdist starts its workers, compile the numba kernels once, in parallel.

    On a cold cache (a fresh clone, as in CI) every worker would otherwise compile the
    same kernels, each on one core while the others do the same. ``roadenv compile``
    spreads them over the workers' cores once; the workers then load them from numba's
    on-disk cache. A warm cache costs a check of a few dispatchers.
    """
    workers = getattr(config.option, "numprocesses", None)
    if hasattr(config, "workerinput") or not workers or not isinstance(workers, int):
        return  # an xdist worker (the controller compiled), or no xdist at all
    if config.option.collectonly:
        return
    import contextlib
    import sys

    from roadenv.cli.compile import compile_kernels

    capture = config.pluginmanager.getplugin("capturemanager")
    quiet = capture.global_and_fixture_disabled() if capture else contextlib.nullcontext()
    with quiet:
        try:
            compile_kernels(workers)
        except Exception as exc:  # the workers compile lazily; their tests report it
            print(f"roadenv compile failed ({exc!r}); the workers compile", file=sys.stderr)

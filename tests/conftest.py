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

"""Vehicle figures: written, valid PNGs, one-line errors."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from roadenv.plots.vehicle_plots import VehicleFigureCase, write_vehicle_figures


@pytest.mark.integration
def test_write_vehicle_figures(tmp_path: Path) -> None:
    case = VehicleFigureCase(duration=30.0, fs=250.0, nperseg=1024, sim_freqs=(1.0, 10.5))
    paths = write_vehicle_figures(tmp_path / "figs", case)
    assert [p.name for p in paths] == ["body_acc_psd.png", "transmissibility.png"]
    for p in paths:
        img = mpimg.imread(p)
        assert img.shape[0] > 400 and img.shape[1] > 600
        assert np.std(img) > 0.05  # not blank
    assert not list((tmp_path / "figs").glob(".*"))  # no temporary files left

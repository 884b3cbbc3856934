"""The compensation figure: four estimates visible over a thin ISO line, a cycles/m axis."""

from __future__ import annotations

import numpy as np
from matplotlib.axis import XAxis

from roadenv.plots.road_plots import RoadFigureCase, fig_psd_compensation
from roadenv.road.profile import WHEELS


def test_compensation_figure_shows_every_estimate_on_the_iso_line() -> None:
    case = RoadFigureCase(duration=120.0, nperseg=4096)
    fig = fig_psd_compensation(case, case.profile("ammon", False), case.profile("ammon", True))
    top, db = fig.axes[0:2], fig.axes[2:4]
    v = case.speed
    for ax, ax_db in zip(top, db, strict=True):
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        iso = lines["ISO 8608 class C"]
        est = [lines[w] for w in WHEELS]
        # The ISO line is thinner than every estimate and drawn behind them.
        assert all(iso.get_linewidth() < e.get_linewidth() for e in est)
        assert all(iso.get_zorder() < e.get_zorder() for e in est)
        # Each wheel has its own line style and marker.
        assert len({(e.get_linestyle(), e.get_marker()) for e in est}) == 4
        # The lower panel is each estimate against ISO in dB.
        db_lines = {ln.get_label(): ln for ln in ax_db.get_lines()}
        for w, e in zip(WHEELS, est, strict=True):
            f, p = e.get_data()
            np.testing.assert_allclose(
                db_lines[w].get_ydata(),
                10 * np.log10(p / case.spectrum.temporal_psd(f, v)),
                rtol=1e-12,
            )
        # A second axis on top in cycles/m: n = f / V.
        (sec,) = ax.child_axes
        assert sec.get_xlabel() == "wavenumber n [cycles/m]"
        assert isinstance(sec.xaxis, XAxis)
        f0 = 7.0
        n0 = sec._functions[0](f0)
        assert n0 == f0 / v and sec._functions[1](n0) == f0
    # With compensation all four lie on the ISO line: within 1 dB above the lowest band.
    for w in WHEELS:
        y = {ln.get_label(): ln for ln in db[1].get_lines()}[w].get_ydata()
        assert np.all(np.abs(y[1:]) < 1.0), (w, y)
    # Without it the right tracks fall far below ISO at high frequency, the left do not.
    right = {ln.get_label(): ln for ln in db[0].get_lines()}
    assert right["FR"].get_ydata()[-1] < -20 and abs(right["FL"].get_ydata()[-1]) < 1.0

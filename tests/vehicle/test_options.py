"""Non-linear options of the core: unilateral tyre and bump stops."""

from __future__ import annotations

import numpy as np

from roadenv.vehicle import core
from roadenv.vehicle.params import ModelOptions, VehicleParams

from .helpers import drive

P = VehicleParams()


def _bump(height: float, length: float = 0.08, start: float = 0.05):
    """A half-sine bump [m] of ``length`` seconds under the front-left wheel only."""

    def road(t: np.ndarray) -> np.ndarray:
        t = np.atleast_1d(t)
        z = np.zeros((t.size, 4))
        inside = (t >= start) & (t <= start + length)
        z[inside, 0] = height * np.sin(np.pi * (t[inside] - start) / length)
        return z

    return road


def test_unilateral_tyre_leaves_the_ground_and_force_is_clipped_at_static_load() -> None:
    road = _bump(0.08)
    f0 = P.static_tyre_load[0]
    _, xs, outs, _ = drive(np.zeros(14), 100, road=road, options=ModelOptions(tyre="unilateral"))
    ft = outs[:, core.OUT_TYRE_FORCE]
    z_road = outs[:, core.OUT_ROAD]
    gap = xs[:, core.STATE_WHEEL] - z_road  # wheel above the road (static deflection: F0/k_t)
    airborne = gap > f0 / P.tyre_stiffness[0]
    assert airborne.sum() >= 3  # the wheel is in the air for several samples
    assert np.all(ft[airborne] == -f0)  # total load exactly zero in the air
    assert ft.min() == -f0
    np.testing.assert_allclose(ft[~airborne], P.tyre_stiffness[0] * -gap[~airborne], rtol=1e-12)
    # The linear tyre pulls the wheel down instead: more negative than -F0.
    _, _, outs_lin, _ = drive(np.zeros(14), 100, road=road)
    assert outs_lin[:, core.OUT_TYRE_FORCE].min() < -1.2 * f0


def test_bump_stop_force_is_k_bump_times_excess_deflection() -> None:
    options = ModelOptions(bump_stops=True, travel_limit=0.02, bump_stiffness=250000.0)
    _, _, outs, _ = drive(np.zeros(14), 100, road=_bump(0.08), options=options)
    d = outs[:, core.OUT_DEFLECTION : core.OUT_DEFLECTION + 4]
    fb = outs[:, core.OUT_BUMP_FORCE : core.OUT_BUMP_FORCE + 4]
    beyond = np.abs(d) > options.travel_limit
    assert beyond[:, 0].any() and (d[:, 0] < -options.travel_limit).any()  # compression hits
    expected = np.sign(d) * options.bump_stiffness * (np.abs(d) - options.travel_limit)
    np.testing.assert_allclose(fb[beyond], expected[beyond], rtol=1e-12)
    assert np.all(fb[~beyond] == 0.0)


def test_bump_stop_force_enters_the_equations() -> None:
    """core.derivative with stops = without stops + the stop force on body and wheel."""
    options = ModelOptions(bump_stops=True, travel_limit=0.02)
    x = np.zeros(14)
    x[core.STATE_WHEEL] = 0.05  # FL wheel 5 cm up: compression 5 cm, 3 cm past the stop
    prow = core.param_row(P)
    dx_on, dx_off = np.empty(14), np.empty(14)
    c = P.passive_damping
    core.derivative(x, prow, c, np.zeros(4), core.pack_options(options), dx_on)
    core.derivative(x, prow, c, np.zeros(4), core.pack_options(ModelOptions()), dx_off)
    fb = -options.bump_stiffness * 0.03  # [N], on the strut, negative in compression
    assert np.isclose(
        dx_on[core.STATE_WHEEL_RATE] - dx_off[core.STATE_WHEEL_RATE],
        fb / P.unsprung_mass[0],
        rtol=1e-12,
    )
    assert np.isclose(
        dx_on[core.STATE_HEAVE_RATE] - dx_off[core.STATE_HEAVE_RATE],
        -fb / P.sprung_mass,
        rtol=1e-12,
    )

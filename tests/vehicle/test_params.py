"""VehicleParams: validation, and derived quantities against hand calculations."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from roadenv.vehicle.params import GRAVITY, ModelOptions, VehicleParams

POSITIVE = [
    f.name
    for f in dataclasses.fields(VehicleParams)
    if not (f.name.startswith("damping") or f.name.startswith("c_"))
]
NONNEGATIVE = ["damping_front", "damping_rear", "c_min", "c_max"]


@pytest.mark.parametrize("field", POSITIVE)
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_non_positive_masses_stiffnesses_inertias_and_lengths_are_rejected(
    field: str, value: float
) -> None:
    with pytest.raises(ValueError, match=field):
        VehicleParams(**{field: value})


@pytest.mark.parametrize("field", NONNEGATIVE)
def test_negative_damping_is_rejected(field: str) -> None:
    with pytest.raises(ValueError, match=field):
        VehicleParams(**{field: -1.0})
    if field != "c_max":  # zero is allowed (c_max > c_min >= 0 cannot be)
        VehicleParams(**{field: 0.0, "c_min": 0.0})


@pytest.mark.parametrize(("c_min", "c_max"), [(3000.0, 2000.0), (2000.0, 2000.0), (0.0, 0.0)])
def test_c_max_not_above_c_min_is_rejected(c_min: float, c_max: float) -> None:
    # The action map divides by c_max - c_min: an empty semi-active range is refused.
    with pytest.raises(ValueError, match="c_min must be < c_max"):
        VehicleParams(c_min=c_min, c_max=c_max)


def test_a_typo_is_a_type_error() -> None:
    with pytest.raises(TypeError):
        VehicleParams(sprung_mas=2000.0)  # type: ignore[call-arg]


def test_options_are_validated() -> None:
    with pytest.raises(ValueError, match="tyre"):
        ModelOptions(tyre="rigid")
    for name in ("travel_limit", "bump_stiffness"):
        with pytest.raises(ValueError, match=name):
            ModelOptions(**{name: 0.0})
    with pytest.raises(ValueError, match="damper_lag"):
        ModelOptions(damper_lag=-0.01)


def test_static_loads_and_damping_ratio() -> None:
    p = VehicleParams()
    # Hand calculation: sprung share by moment balance, plus the wheel's weight.
    front = (2110.0 * 1.515 / 2.970 / 2 + 58.3) * 9.81  # 5851 N
    rear = (2110.0 * 1.455 / 2.970 / 2 + 63.3) * 9.81  # 5691 N
    np.testing.assert_allclose(p.static_tyre_load, [front, front, rear, rear], rtol=1e-12)
    assert abs(p.static_tyre_load[0] - 5850.0) < 10.0 and abs(p.static_tyre_load[2] - 5690.0) < 10.0
    # The four loads carry the car's weight.
    total = GRAVITY * (p.sprung_mass + p.unsprung_mass.sum())
    assert math.isclose(p.static_tyre_load.sum(), total, rel_tol=1e-12)
    np.testing.assert_allclose(p.damping_ratio, 0.30, atol=0.01)
    assert p.half_track == 0.805 and p.wheelbase == pytest.approx(2.97)


def test_defaults_are_table_1() -> None:
    """Seed paper Table 1 (C-class sedan), the damping the paper omits, and the half track."""
    p = VehicleParams()
    table_1 = {
        "sprung_mass": 2110.0,
        "unsprung_mass_front": 58.3,
        "unsprung_mass_rear": 63.3,
        "tyre_stiffness_front": 235000.0,
        "tyre_stiffness_rear": 235000.0,
        "spring_stiffness_front": 27500.0,
        "spring_stiffness_rear": 31300.0,
        "cg_to_front_axle": 1.455,
        "cg_to_rear_axle": 1.515,
        "track": 1.610,
        "roll_inertia": 710.1,
        "pitch_inertia": 3668.5,
    }
    for name, value in table_1.items():
        assert getattr(p, name) == value, name
    assert p.half_track == pytest.approx(1.610 / 2)
    # not in the paper (docs/vehicle.md): passive ~2300 / 2400 N s/m, range ~300 to 5000 N s/m
    np.testing.assert_array_equal(p.passive_damping, [2300.0, 2300.0, 2400.0, 2400.0])
    assert (p.c_min, p.c_max) == (300.0, 5000.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.sprung_mass = 1000.0  # type: ignore[misc]

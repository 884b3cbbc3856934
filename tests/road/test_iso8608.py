"""ISO 8608 class table, spectrum forms and closed forms (eqs. 1-2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from roadenv.road.iso8608 import (
    ISO_CLASS_BOUNDS,
    ISO_CLASS_GD_N0,
    ISO_CLASS_GD_OMEGA0,
    ISO_CLASSES,
    RoadSpectrum,
    gd_omega_from_gd_n,
    iso_class_of,
)

#: ISO 8608 geometric means, n-form [1e-6 m^3] (domain facts, section 1).
TABLE_N = {"A": 16, "B": 64, "C": 256, "D": 1024, "E": 4096, "F": 16384, "G": 65536, "H": 262144}
#: Omega-form means [1e-6 m^3].
TABLE_OMEGA = {"A": 1, "B": 4, "C": 16, "D": 64, "E": 256, "F": 1024, "G": 4096, "H": 16384}


def test_class_table_geometric_means() -> None:
    assert ISO_CLASSES == tuple("ABCDEFGH")
    for c in ISO_CLASSES:
        assert ISO_CLASS_GD_N0[c] == pytest.approx(TABLE_N[c] * 1e-6, rel=1e-12)
        assert ISO_CLASS_GD_OMEGA0[c] == pytest.approx(TABLE_OMEGA[c] * 1e-6, rel=1e-12)
        assert RoadSpectrum.from_class(c).gd_n0 == ISO_CLASS_GD_N0[c]


def test_class_bounds_are_factor_two() -> None:
    assert ISO_CLASS_BOUNDS["A"] == (None, 32e-6)
    assert ISO_CLASS_BOUNDS["C"] == pytest.approx((128e-6, 512e-6))
    assert ISO_CLASS_BOUNDS["H"][1] is None
    assert iso_class_of(256e-6) == "C"
    assert iso_class_of(130e-6) == "C"
    assert iso_class_of(500e-6) == "C"
    assert iso_class_of(520e-6) == "D"
    assert iso_class_of(1e-9) == "A" and iso_class_of(1.0) == "H"


def test_omega_form_is_n_form_over_2pi() -> None:
    """Gd(Omega) = Gd(n) / 2 pi at Omega = 2 pi n; at Omega0 = 1 rad/m it is ~Gd(n0)/16."""
    spec = RoadSpectrum.from_class("C")
    omega = np.array([0.5, 1.0, 3.0])
    np.testing.assert_allclose(
        spec.spatial_psd_omega(omega), spec.spatial_psd(omega / (2 * math.pi)) / (2 * math.pi)
    )
    exact = spec.gd_n0 * (2 * math.pi * 0.1) ** 2 / (2 * math.pi)
    assert spec.gd_omega0 == pytest.approx(exact, rel=1e-12)
    assert spec.spatial_psd_omega(1.0) == pytest.approx(exact, rel=1e-12)
    for c in ISO_CLASSES:  # ISO's table rounds 1/15.92 to 1/16: within 0.6 %
        assert gd_omega_from_gd_n(ISO_CLASS_GD_N0[c]) == pytest.approx(
            ISO_CLASS_GD_OMEGA0[c], rel=0.006
        )


def test_spatial_psd_line_and_band() -> None:
    spec = RoadSpectrum.from_class("C")
    assert spec.spatial_psd(0.1) == pytest.approx(256e-6)
    assert spec.spatial_psd(1.0) == pytest.approx(256e-6 / 100)  # slope -2
    np.testing.assert_array_equal(spec.spatial_psd([0.0, 0.005, 3.0]), 0.0)
    assert spec.spatial_psd(0.011) > 0 and spec.spatial_psd(2.83) > 0
    w3 = RoadSpectrum(256e-6, waviness=3.0)
    assert w3.spatial_psd(0.2) == pytest.approx(256e-6 / 8)


def test_temporal_psd_eq2() -> None:
    """Gq(f) = Gd(n0) n0^w V^(w-1) / f^w (eq. 2)."""
    spec = RoadSpectrum.from_class("D", waviness=2.5)
    v = 70 / 3.6
    f = np.array([0.5, 2.0, 10.0, 40.0])
    expected = spec.gd_n0 * 0.1**2.5 * v**1.5 / f**2.5
    np.testing.assert_allclose(spec.temporal_psd(f, v), expected, rtol=1e-12)
    assert spec.temporal_psd(0.1, v) == 0.0  # below n_min V = 0.21 Hz


def test_rms_height_closed_form() -> None:
    """Domain facts: A 3.8, B 7.6, C 15.2, D 30.5, E 60.9 mm over 0.011-2.83 cycles/m."""
    expected_mm = {"A": 3.8, "B": 7.6, "C": 15.2, "D": 30.5, "E": 60.9}
    for c, mm in expected_mm.items():
        assert 1000 * RoadSpectrum.from_class(c).rms_height() == pytest.approx(mm, abs=0.06)
    # numeric integral
    spec = RoadSpectrum(300e-6, waviness=2.7, n_min=0.02, n_max=2.0)
    n = np.geomspace(0.02, 2.0, 200001)
    g = spec.spatial_psd(n)
    assert spec.variance() == pytest.approx(np.sum((g[1:] + g[:-1]) / 2 * np.diff(n)), rel=1e-6)
    w1 = RoadSpectrum(1e-4, waviness=1.0)
    assert w1.variance() == pytest.approx(1e-4 * 0.1 * math.log(2.83 / 0.011))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"gd_n0": 0.0}, "gd_n0"),
        ({"gd_n0": float("nan")}, "gd_n0"),
        ({"gd_n0": 1e-4, "waviness": 0.0}, r"waviness must be in \(0, 5\]"),
        ({"gd_n0": 1e-4, "waviness": 9.0}, "waviness"),
        ({"gd_n0": 1e-4, "n_min": -1.0}, "n_min"),
        ({"gd_n0": 1e-4, "n_max": 0.0}, "n_max"),
        ({"gd_n0": 1e-4, "n_min": 1.0, "n_max": 0.5}, "n_min must be < n_max"),
    ],
)
def test_spectrum_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        RoadSpectrum(**kwargs)


def test_from_class_validation() -> None:
    with pytest.raises(ValueError, match="road_class must be one of A, B"):
        RoadSpectrum.from_class("I")
    with pytest.raises(ValueError, match="speed"):
        RoadSpectrum.from_class("C").temporal_psd(1.0, 0.0)

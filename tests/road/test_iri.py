"""IRI by Sayers' golden car: closed forms and the ISO class relation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from roadenv.road.iri import (
    golden_car_discrete,
    golden_car_matrices,
    golden_car_response,
    iri,
    iri_from_class_estimate,
)
from roadenv.road.iso8608 import ISO_CLASS_GD_N0, RoadSpectrum
from roadenv.road.synthesis import generate_track


def _iri_reference_loop(y: np.ndarray, dx: float, v: float = 80 / 3.6) -> float:
    """Sayers' algorithm as a plain per-sample loop (the reference implementation)."""
    k = max(1, round(0.25 / dx))
    i11 = max(1, round(11 / dx))
    ad, bd = golden_car_discrete(dx / v)
    x = np.array([1.0, 0.0, 1.0, 0.0]) * (y[i11] - y[0]) / (i11 * dx)
    total = 0.0
    for i in range(y.size - k):
        x = ad @ x + bd * (y[i + k] - y[i]) / (k * dx)
        total += abs(x[0] - x[2])
    return 1000 * total / (y.size - k)


def test_matrices() -> None:
    a, b = golden_car_matrices()
    assert a[1].tolist() == [-63.3, -6.0, 63.3, 6.0]
    np.testing.assert_allclose(a[3], [63.3 / 0.15, 6.0 / 0.15, -(653 + 63.3) / 0.15, -6.0 / 0.15])
    assert b.tolist() == [0, 0, 0, 653 / 0.15]
    ad, bd = golden_car_discrete(1e-3)
    # exact discretisation: the limit of many small Euler steps
    euler = np.linalg.matrix_power(np.eye(4) + a * 1e-3 / 65536, 65536)
    np.testing.assert_allclose(ad, euler, rtol=5e-5, atol=1e-9)
    # static gain: a constant slope input is passed through unchanged to x1 and x3
    x = np.linalg.solve(np.eye(4) - ad, bd)
    np.testing.assert_allclose(x[[0, 2]], 1.0, rtol=1e-9)


def test_flat_and_ramp_give_zero() -> None:
    assert iri(np.zeros(2000), 0.05) == 0.0
    assert iri(np.linspace(0.0, 3.0, 2000), 0.05) == pytest.approx(0.0, abs=1e-9)


def test_fast_equals_reference_loop() -> None:
    y = generate_track(0, "C", 4000, 0.05)
    assert iri(y, 0.05) == pytest.approx(_iri_reference_loop(y, 0.05), rel=1e-10)


@pytest.mark.parametrize("wavelength", [2.0, 5.0, 15.0])
def test_sinusoid_against_frequency_response(wavelength: float) -> None:
    """IRI of a sine = (2/pi) |H(f)| slope amplitude x moving-average gain, f = V / lambda."""
    dx, amp = 0.01, 0.004
    x = np.arange(300_000) * dx  # 3 km: start-up transient negligible
    y = amp * np.sin(2 * math.pi * x / wavelength)
    v = 80 / 3.6
    base = round(0.25 / dx) * dx
    gain = abs(math.sin(math.pi * base / wavelength) / (math.pi * base / wavelength))
    h = abs(golden_car_response(v / wavelength)[0])
    expected = 1000 * (2 / math.pi) * h * amp * 2 * math.pi / wavelength * gain
    assert iri(y, dx) == pytest.approx(expected, rel=0.005)


def test_class_relation() -> None:
    """IRI ~ 0.554 sqrt(Gd(n0) / 1e-6) (Kropac & Mucka): class C ~ 8.9 m/km.

    Mean over 4 seeds of 6.5 km roads; measured 8.67 m/km for C (-2.1 %) and the same
    ratio for every class (IRI is linear in sqrt(Gd)); tolerance 5 %.
    """
    for c in "ABCDE":
        spec = RoadSpectrum.from_class(c)
        values = [iri(generate_track(s, spec, 2**17, 0.05), 0.05) for s in range(4)]
        expected = iri_from_class_estimate(ISO_CLASS_GD_N0[c])
        assert np.mean(values) == pytest.approx(expected, rel=0.05)
    assert iri_from_class_estimate(256e-6) == pytest.approx(8.86, abs=0.01)


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="z must span more than 11 m"):
        iri(np.zeros(100), 0.05)
    with pytest.raises(ValueError, match="dx"):
        iri(np.zeros(1000), 0.0)
    with pytest.raises(ValueError, match="z must be finite"):
        iri(np.full(1000, np.nan), 0.05)
    with pytest.raises(ValueError, match="speed_kmh"):
        iri(np.zeros(1000), 0.05, speed_kmh=-1)

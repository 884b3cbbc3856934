"""Four-wheel road generation: amplitudes, left/right construction, delay, batching."""

from __future__ import annotations

import numpy as np
import pytest

from roadenv.road.generate import generate_profile, generate_road
from roadenv.road.iso8608 import RoadSpectrum
from roadenv.road.profile import FourWheelProfile, FourWheelRoad
from roadenv.road.synthesis import (
    band_amplitudes,
    generate_lr_tracks,
    generate_lr_tracks_batch,
    generate_track,
    prepare_lr_synthesis,
    rfft_frequencies,
)

C = RoadSpectrum.from_class("C")


def test_exact_per_bin_amplitude_single_track() -> None:
    """|rfft(z)_k| = N sqrt(dn/2 Gd(n_k)) for every band bin, 0 outside (eq. 4)."""
    n, dx = 8192, 0.05
    z = generate_track(3, C, n, dx)
    spec = np.fft.rfft(z)
    nk = rfft_frequencies(n, dx)
    dn = 1.0 / (n * dx)
    expected = n * np.sqrt(dn / 2.0 * C.spatial_psd(nk))
    band = C.in_band(nk)
    assert band.sum() > 1000
    np.testing.assert_allclose(np.abs(spec[band]), expected[band], rtol=1e-10)
    assert np.max(np.abs(spec[~band])) < 1e-12 * np.max(np.abs(spec))
    np.testing.assert_allclose(band_amplitudes(C, n, dx), expected, rtol=1e-14)
    # the one-sided convention: variance = sum over band bins of Gd(n_k) dn
    np.testing.assert_allclose(np.var(z), np.sum(C.spatial_psd(nk)) * dn, rtol=1e-10)


def test_variance_matches_closed_form_rms() -> None:
    """The discrete sum of Gd dn equals the closed-form band variance within 1 %."""
    road = generate_road(0, road_class="C", length_m=20000.0, dx=0.05)
    dn = 1.0 / (road.n_samples * road.dx)
    discrete = float(np.sum(road.target_psd) * dn)
    assert discrete == pytest.approx(C.variance(), rel=0.01)
    assert np.std(road.left) == pytest.approx(C.rms_height(), rel=0.01)


def test_left_track_identical_with_and_without_compensation() -> None:
    a = generate_lr_tracks(5, C, "ammon", 4096, 0.025, compensate=True)
    b = generate_lr_tracks(5, C, "ammon", 4096, 0.025, compensate=False)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[0], generate_track(5, C, 4096, 0.025))


def test_uncompensated_right_is_coh_times_left_per_bin() -> None:
    """Eq. (16): Q3 = coh Q1 exactly, bin by bin."""
    n, dx = 4096, 0.025
    lr = generate_lr_tracks(1, C, "ammon", n, dx, compensate=False)
    synth = prepare_lr_synthesis(C, "ammon", n, dx, compensate=False)
    q1, q3 = np.fft.rfft(lr[0])[synth.band], np.fft.rfft(lr[1])[synth.band]
    np.testing.assert_allclose(q3, synth.coherence * q1, rtol=1e-9, atol=1e-12 * np.abs(q1).max())


def test_compensated_right_per_bin_expected_power() -> None:
    """Eq. (20): E|Q3'|^2 = |Q|^2, and Q3' - coh Q1 has magnitude sqrt(1-coh^2) |Q|."""
    n, dx = 2**16, 0.05
    lr = generate_lr_tracks(2, C, "ammon", n, dx, compensate=True)
    synth = prepare_lr_synthesis(C, "ammon", n, dx, compensate=True)
    q1, q3 = np.fft.rfft(lr[0])[synth.band], np.fft.rfft(lr[1])[synth.band]
    dq = q3 - synth.coherence * q1
    np.testing.assert_allclose(
        np.abs(dq), np.sqrt(1 - synth.coherence**2) * synth.amplitude, rtol=1e-8, atol=1e-10
    )
    ratio = np.abs(q3) ** 2 / synth.amplitude**2
    assert np.mean(ratio) == pytest.approx(1.0, abs=0.03)


def test_coherence_limits() -> None:
    full = generate_road(4, coherence="full", length_m=500.0)
    np.testing.assert_allclose(full.right, full.left, rtol=0, atol=1e-15)
    none = generate_road(4, coherence="none", length_m=500.0)
    assert abs(np.corrcoef(none.left, none.right)[0, 1]) < 0.3
    np.testing.assert_array_equal(none.left, full.left)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("compensate", [True, False])
def test_batched_equals_single_bitwise(dtype: type, compensate: bool) -> None:
    n, dx = 4096, 0.025
    batch = generate_lr_tracks_batch(
        [np.random.default_rng(100 + b) for b in range(33)], C, "ammon", n, dx, compensate, dtype
    )
    assert batch.shape == (33, 2, n)
    assert batch.dtype == np.dtype(dtype)
    for b in range(33):
        single = generate_lr_tracks(
            np.random.default_rng(100 + b), C, "ammon", n, dx, compensate, dtype
        )
        assert np.array_equal(batch[b], single), b


def test_batched_advances_generators_like_single() -> None:
    rngs = [np.random.default_rng(7), np.random.default_rng(8)]
    synth = prepare_lr_synthesis(C, "ammon", 4096, 0.025)
    first = synth.generate(rngs)
    second = synth.generate(rngs)
    assert not np.array_equal(first, second)
    r = np.random.default_rng(7)
    a = synth.generate([r])
    b = synth.generate([r])
    assert np.array_equal(a[0], first[0]) and np.array_equal(b[0], second[0])


def test_front_rear_geometry_exact_on_grid() -> None:
    road = generate_road(0, length_m=200.0, dx=0.01, wheelbase=3.0)
    x = np.arange(400, 600) * 0.01
    h = road.heights(x)
    np.testing.assert_allclose(h[0], road.left[400:600], atol=1e-15)
    np.testing.assert_allclose(h[1], road.right[400:600], atol=1e-15)
    np.testing.assert_allclose(h[2], road.left[100:300], atol=1e-12)
    np.testing.assert_allclose(h[3], road.right[100:300], atol=1e-12)


def test_periodic_wrap() -> None:
    road = generate_road(0, length_m=100.0, dx=0.05)
    h0 = road.heights([1.0, 1.0 + road.period])
    np.testing.assert_allclose(h0[:, 0], h0[:, 1], atol=1e-12)


def test_generate_profile_shapes_and_grid() -> None:
    p = generate_profile(0, "C", 70.0, 2.0, 1000.0)
    assert isinstance(p, FourWheelProfile)
    assert p.heights.shape == (4, 2000)
    assert p.fs == pytest.approx(1000.0)
    assert p.speed == pytest.approx(70 / 3.6)
    assert p.x[0] >= 2.97
    assert p.target_n is not None and p.target_psd is not None
    np.testing.assert_allclose(p.target_psd, C.spatial_psd(p.target_n))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dx": 0.2}, r"dx.*n_max"),
        ({"dx": -1.0}, r"dx"),
        ({"length_m": 50.0}, r"n_min"),
        ({"road_class": "Z"}, r"road_class"),
        ({"coherence": "bogus"}, r"coherence"),
        ({"coherence": 1.5}, r"coherence.*\[0, 1\]"),
        ({"coherence": lambda n: np.full_like(n, np.nan)}, r"coherence.*\[0, 1\]"),
        ({"coherence": lambda n: 2.0 - 0 * n}, r"coherence.*\[0, 1\]"),
        ({"wheelbase": -1.0}, r"wheelbase"),
        ({"track": 0.0}, r"track"),
    ],
)
def test_generate_road_bad_input(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        generate_road(0, **kwargs)


def test_bad_grid_inputs() -> None:
    with pytest.raises(ValueError, match="n_samples"):
        generate_lr_tracks(0, C, "ammon", 1, 0.01)
    with pytest.raises(ValueError, match="n_min"):
        RoadSpectrum(256e-6, n_min=2.0, n_max=1.0)
    with pytest.raises(ValueError, match="rngs"):
        generate_lr_tracks_batch([], C, "ammon", 4096, 0.025)
    with pytest.raises(ValueError, match="coherence"):
        generate_lr_tracks_batch([np.random.default_rng(0)], C, np.ones(10), 4096, 0.025)
    with pytest.raises(ValueError, match="fs"):
        generate_profile(0, "C", 70.0, 1.0, 50.0)


def test_road_containers_validate() -> None:
    z = np.zeros(10)
    with pytest.raises(ValueError, match="left"):
        FourWheelRoad(np.array([0.0, np.nan, 0.0]), np.zeros(3), 0.1)
    with pytest.raises(ValueError, match="right"):
        FourWheelRoad(z, np.zeros(9), 0.1)
    with pytest.raises(ValueError, match="dx"):
        FourWheelRoad(z, z, 0.0)
    with pytest.raises(ValueError, match="t must be strictly increasing"):
        FourWheelProfile(np.array([0.0, 0.0, 1.0]), np.arange(3.0), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="heights"):
        FourWheelProfile(np.arange(3.0), np.arange(3.0), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="heights"):
        FourWheelProfile(np.arange(3.0), np.arange(3.0), np.full((4, 3), np.inf))


def test_measured_road_out_of_range() -> None:
    x = np.arange(1000) * 0.1
    road = FourWheelRoad(np.sin(x), np.cos(x), 0.1, wheelbase=3.0, periodic=False)
    road.heights([3.0, 99.9])
    with pytest.raises(ValueError, match="x_front"):
        road.heights([2.0])
    with pytest.raises(ValueError, match="x_front"):
        road.heights([100.5])
    prof = road.time_series(10.0)
    assert prof.x[0] == pytest.approx(3.0) and prof.x[-1] <= 99.9 + 1e-9
    with pytest.raises(ValueError, match="duration"):
        road.time_series(10.0, 100.0, 20.0)

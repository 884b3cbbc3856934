"""Statistical properties of generated roads, estimated from the signals (paper sections 5-6).

Fixed seeds; every tolerance is written here and was set after measuring (measured
values in the comments).

PSD check: Welch estimate (Hann, 50 % overlap, segment 16384 samples = 819 m, 127
averages) of a 52 km road at dx = 0.05 m, averaged in 12 log-spaced bands over the
whole band [n_min, n_max] = [0.011, 2.83] cycles/m, each compared with the ISO line
averaged over the same bins.
"""

from __future__ import annotations

import numpy as np
import pytest

from roadenv.road.coherence import ammon_coherence
from roadenv.road.estimate import (
    band_psd_error_db,
    coherence_estimate,
    delay_estimate,
    rms_height,
    spatial_psd_welch,
    temporal_psd_welch,
)
from roadenv.road.generate import generate_profile, generate_road
from roadenv.road.harmonic import harmonic_lr_tracks
from roadenv.road.iso8608 import RoadSpectrum
from roadenv.road.synthesis import generate_lr_tracks

C = RoadSpectrum.from_class("C")
DX = 0.05
N_LONG = 2**20  # 52.4 km
SEG = 16384
N_BANDS = 12


def _band_errors(z: np.ndarray, target=C.spatial_psd) -> np.ndarray:
    f, p = spatial_psd_welch(z, DX, nperseg=SEG)
    _, err = band_psd_error_db(f, p, target, f_lo=C.n_min, f_hi=C.n_max, n_bands=N_BANDS)
    assert np.all(np.isfinite(err))
    return err


@pytest.fixture(scope="module")
def compensated() -> np.ndarray:
    road = generate_road(0, road_class="C", length_m=N_LONG * DX, dx=DX)
    return road.heights(road.x)


@pytest.fixture(scope="module")
def uncompensated() -> np.ndarray:
    road = generate_road(0, road_class="C", length_m=N_LONG * DX, dx=DX, compensate=False)
    return road.heights(road.x)


def test_compensated_four_tracks_follow_iso(compensated: np.ndarray) -> None:
    """Eq. (20): all four tracks within 1 dB of ISO 8608 in every band (measured <= 0.1 dB)."""
    for i in range(4):
        err = _band_errors(compensated[i])
        assert np.max(np.abs(err)) < 1.0, (i, err)
        assert abs(np.mean(err)) < 0.2, (i, err)


def test_uncompensated_right_track_is_coh2_g(uncompensated: np.ndarray) -> None:
    """Eq. (16): the right tracks have PSD coh^2 G (within 1 dB), far below ISO at high n."""

    def coh2_g(n: np.ndarray) -> np.ndarray:
        return ammon_coherence(n, "C", 1.61) ** 2 * C.spatial_psd(n)

    for i in (0, 2):  # left tracks stay on ISO
        assert np.max(np.abs(_band_errors(uncompensated[i]))) < 1.0
    for i in (1, 3):
        err_iso = _band_errors(uncompensated[i])
        assert err_iso[-1] < -20.0  # the paper's Fig. 8 deficit (measured -44.6 dB at 2.2 c/m)
        assert err_iso[0] > -1.0  # coh ~ 1 at the lowest frequencies
        # against coh^2 G over the whole band (measured <= 0.1 dB)
        err = _band_errors(uncompensated[i], coh2_g)
        assert np.max(np.abs(err)) < 1.0, err


def test_uncompensated_right_is_filtered_copy(uncompensated: np.ndarray) -> None:
    """Eq. (16) is a linear filter of the left track: estimated coherence ~1 everywhere."""
    f, c = coherence_estimate(uncompensated[0], uncompensated[1], DX, nperseg=4096)
    sel = (f >= C.n_min) & (f <= C.n_max)
    assert np.min(c[sel]) > 0.999


def test_coherence_follows_target() -> None:
    """Left/right coherence estimate within 0.05 of coh(n) where well resolved.

    210 km road (2^22 samples), segment 4096 (Delta n = 0.0049 cycles/m, 2047
    averages: estimator spread ~0.016); compared where 0.1 < coh < 0.95.
    Measured: max |error| 0.038, mean error 0.002.
    """
    lr = generate_lr_tracks(0, C, "ammon", 2**22, DX, compensate=True)
    f, c = coherence_estimate(lr[0], lr[1], DX, nperseg=4096)
    target = ammon_coherence(f, "C", 1.61)
    sel = (f >= C.n_min) & (target > 0.1) & (target < 0.95)
    assert sel.sum() > 100
    err = c[sel] - target[sel]
    assert np.max(np.abs(err)) < 0.05
    assert abs(np.mean(err)) < 0.015


def test_coherence_zero_gives_independent_tracks_on_iso() -> None:
    road = generate_road(1, road_class="C", length_m=N_LONG * DX, dx=DX, coherence="none")
    for z in (road.left, road.right):
        assert np.max(np.abs(_band_errors(z))) < 1.0
    f, c = coherence_estimate(road.left, road.right, DX, nperseg=4096)
    sel = (f >= C.n_min) & (f <= C.n_max)
    # estimator floor for independent signals: ~ sqrt(pi / (4 K)), K = 511 -> 0.039
    # (measured mean 0.040, max 0.125)
    assert np.mean(c[sel]) < 0.06
    assert np.max(c[sel]) < 0.2
    assert abs(np.corrcoef(road.left, road.right)[0, 1]) < 0.1


def test_coherence_one_gives_identical_tracks() -> None:
    road = generate_road(2, road_class="C", length_m=N_LONG * DX, dx=DX, coherence="full")
    assert np.max(np.abs(road.right - road.left)) < 1e-15
    assert np.max(np.abs(_band_errors(road.right))) < 1.0


def test_front_rear_delay_is_wheelbase() -> None:
    """Eq. (10): RL lags FL by L in distance and by L / V in time, within one sample."""
    road = generate_road(3, length_m=2000.0, dx=0.02, wheelbase=2.97)
    h = road.heights(road.x)
    for lead, lag in ((0, 2), (1, 3)):
        d = delay_estimate(h[lead], h[lag], road.dx, max_lag=10.0)
        assert abs(d - 2.97) < road.dx
    prof = generate_profile(3, "C", 70.0, 20.0, 1000.0)
    tau = 2.97 / (70 / 3.6)
    for lead, lag in ((0, 2), (1, 3)):
        d = delay_estimate(prof.heights[lead], prof.heights[lag], 1.0 / prof.fs, max_lag=1.0)
        assert abs(d - tau) < 1.0 / prof.fs


def test_profile_rear_is_front_delayed_on_grid() -> None:
    """With dx = V/fs, RL(t) = FL at the grid point one wheelbase behind, exactly (band-limited)."""
    prof = generate_profile(4, "C", 72.0, 5.0, 1000.0, wheelbase=3.0)  # L/dx = 150 samples
    np.testing.assert_allclose(prof.heights[2, 150:], prof.heights[0, :-150], atol=1e-12)
    np.testing.assert_allclose(prof.heights[3, 150:], prof.heights[1, :-150], atol=1e-12)


def test_temporal_psd_at_speed() -> None:
    """Eq. (2): the time signal's PSD is Gd(f/V)/V (12 bands over the band, within 1 dB)."""
    prof = generate_profile(5, "C", 70.0, 600.0, 500.0)
    v = prof.speed
    f, p = temporal_psd_welch(prof.wheel("FR"), prof.fs, nperseg=8192)
    _, err = band_psd_error_db(
        f, p, lambda ff: C.temporal_psd(ff, v), f_lo=C.n_min * v, f_hi=C.n_max * v, n_bands=12
    )
    assert np.max(np.abs(err)) < 1.0, err


@pytest.mark.integration
def test_harmonic_superposition_same_psd() -> None:
    """Harmonic superposition (1000 cosines) gives the same PSD as the FFT method (1 dB)."""
    n = 2**16
    x = np.arange(n) * DX
    lr = harmonic_lr_tracks(6, C, x, n_components=1000, coherence="ammon", compensate=True)
    fft_lr = generate_lr_tracks(6, C, "ammon", n, DX)
    for z_h, z_f in zip(lr, fft_lr, strict=True):
        f, ph = spatial_psd_welch(z_h, DX, nperseg=4096)
        _, pf = spatial_psd_welch(z_f, DX, nperseg=4096)
        for p in (ph, pf):
            _, err = band_psd_error_db(f, p, C.spatial_psd, f_lo=0.02, f_hi=C.n_max, n_bands=8)
            assert np.max(np.abs(err)) < 1.0, err
    assert np.std(lr[0]) == pytest.approx(C.rms_height(), rel=0.15)


def test_rms_height_estimator() -> None:
    """RMS about the mean: a sine of amplitude a on an offset gives a / sqrt(2); a road its class value."""
    x = np.arange(10_000) * 0.01
    assert rms_height(0.3 + 0.004 * np.sin(2 * np.pi * x)) == pytest.approx(
        0.004 / np.sqrt(2), rel=1e-9
    )
    assert rms_height(np.full(5, 2.0)) == 0.0
    road = generate_road(0, road_class="C", length_m=N_LONG * DX, dx=DX)
    # class C over the band: 15.2 mm (domain facts); a 52 km road within 1 %
    assert rms_height(road.left) == pytest.approx(C.rms_height(), rel=0.01)
    assert rms_height(road.right) == pytest.approx(C.rms_height(), rel=0.01)
    with pytest.raises(ValueError, match="z"):
        rms_height([0.0, np.nan, 1.0])
    with pytest.raises(ValueError, match="z"):
        rms_height([])

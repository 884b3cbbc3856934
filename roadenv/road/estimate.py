"""Estimators for road profiles: PSD, coherence, front/rear delay, RMS, band errors.

Shared by the tests, the figures and users. All spectra are one-sided densities.

Welch choices (documented once, used everywhere): Hann window, 50 % overlap,
mean removed per segment (``detrend="constant"``), ``scaling="density"``. The
default segment is the largest power of two <= N / 8 (at least 16 averages with the
overlap), capped at N; pass ``nperseg`` to trade resolution (Delta n = 1 / (nperseg
spacing)) against averaging. With spacing = dx [m] the frequency axis is spatial
[cycles/m] and the PSD is in m^3; with spacing = 1 / fs [s] it is temporal [Hz] and
the PSD in m^2/Hz.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from roadenv._validation import check_finite_array, check_positive, check_positive_int


def default_nperseg(n: int) -> int:
    """Largest power of two <= n / 8 (>= 16 and <= n)."""
    if n < 16:
        return n
    return int(min(n, max(16, 2 ** math.floor(math.log2(n / 8)))))


def _signal(name: str, z: ArrayLike) -> NDArray[np.float64]:
    arr = check_finite_array(name, z)
    if arr.ndim != 1 or arr.size < 4:
        raise ValueError(f"{name} must be a 1-D array of >= 4 samples, got shape {arr.shape}")
    return arr


def _signal_pair(
    name_a: str, a: ArrayLike, name_b: str, b: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two checked signals of the same shape (``name_b`` must match ``name_a``)."""
    x, y = _signal(name_a, a), _signal(name_b, b)
    if x.shape != y.shape:
        raise ValueError(f"{name_b} must have the shape of {name_a} {x.shape}, got {y.shape}")
    return x, y


def _welch_options(seg: int) -> dict[str, object]:
    """The module's Welch choices for segments of ``seg`` samples (see the docstring)."""
    return {"window": "hann", "nperseg": seg, "noverlap": seg // 2, "detrend": "constant"}


def _nperseg(nperseg: int | None, n: int) -> int:
    if nperseg is None:
        return default_nperseg(n)
    seg = check_positive_int("nperseg", nperseg)
    if seg > n:
        raise ValueError(f"nperseg must be <= the signal length {n}, got {seg}")
    return seg


def psd_welch(
    z: ArrayLike, spacing: float, *, nperseg: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One-sided Welch PSD of a profile.

    Args:
        z: heights [m].
        spacing: sample spacing, dx [m] (spatial PSD, m^3 vs cycles/m) or 1/fs [s]
            (temporal PSD, m^2/Hz vs Hz).
        nperseg: segment length in samples (default :func:`default_nperseg`).

    Returns:
        (frequency, psd).
    """
    z = _signal("z", z)
    d = check_positive("spacing", spacing)
    seg = _nperseg(nperseg, z.size)
    f, p = scipy.signal.welch(z, fs=1.0 / d, **_welch_options(seg))
    return f, p


def spatial_psd_welch(
    z: ArrayLike, dx: float, *, nperseg: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Welch estimate of Gd(n): (n [cycles/m], PSD [m^3]) from heights sampled every dx [m]."""
    return psd_welch(z, check_positive("dx", dx), nperseg=nperseg)


def temporal_psd_welch(
    z: ArrayLike, fs: float, *, nperseg: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Welch estimate of Gq(f): (f [Hz], PSD [m^2/Hz]) from heights sampled at fs [Hz]."""
    return psd_welch(z, 1.0 / check_positive("fs", fs), nperseg=nperseg)


def coherence_estimate(
    a: ArrayLike, b: ArrayLike, spacing: float, *, nperseg: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Estimated coherence |Gab| / sqrt(Gaa Gbb) (eq. 7, NOT squared) of two profiles.

    The square root of ``scipy.signal.coherence`` (magnitude-squared), with the Welch
    choices of this module. The estimate is biased upward where the true coherence
    is small (about 1 / sqrt(number of averages)), and downward where it changes
    quickly over one resolution cell.
    """
    a, b = _signal_pair("a", a, "b", b)
    d = check_positive("spacing", spacing)
    seg = _nperseg(nperseg, a.size)
    f, msc = scipy.signal.coherence(a, b, fs=1.0 / d, **_welch_options(seg))
    return f, np.sqrt(np.clip(msc, 0.0, 1.0))


def delay_estimate(
    lead: ArrayLike, lag: ArrayLike, spacing: float, *, max_lag: float | None = None
) -> float:
    """Delay d of ``lag`` behind ``lead`` (lag(x) ~ lead(x - d)) by cross-correlation.

    Returns the delay in the unit of ``spacing`` (distance for dx [m], time for
    1/fs [s]), refined by a parabola through the peak and its two neighbours
    (sub-sample). ``max_lag`` bounds the search to |d| <= max_lag.
    """
    a, b = _signal_pair("lead", lead, "lag", lag)
    d = check_positive("spacing", spacing)
    a = a - a.mean()
    b = b - b.mean()
    cc = scipy.signal.correlate(b, a, mode="full", method="fft")
    lags = scipy.signal.correlation_lags(b.size, a.size, mode="full")
    if max_lag is not None:
        m = check_positive("max_lag", max_lag) / d
        keep = np.abs(lags) <= m
        cc, lags = cc[keep], lags[keep]
    i = int(np.argmax(cc))
    frac = 0.0
    if 0 < i < cc.size - 1:
        y0, y1, y2 = cc[i - 1], cc[i], cc[i + 1]
        den = y0 - 2.0 * y1 + y2
        if den != 0.0:
            frac = 0.5 * (y0 - y2) / den
    return float((lags[i] + frac) * d)


def rms_height(z: ArrayLike) -> float:
    """RMS height about the mean [m]: sqrt(mean((z - mean z)^2))."""
    arr = check_finite_array("z", z)
    if arr.size < 1:
        raise ValueError("z must hold at least one sample")
    return float(np.sqrt(np.mean((arr - arr.mean()) ** 2)))


def band_psd_error_db(
    freq: ArrayLike,
    psd: ArrayLike,
    target: Callable[[NDArray[np.float64]], ArrayLike],
    *,
    f_lo: float,
    f_hi: float,
    n_bands: int = 1,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Band-averaged PSD against a target, in dB: 10 log10(mean(psd) / mean(target)).

    The range [f_lo, f_hi] is cut into ``n_bands`` log-spaced bands; in each, the
    estimate and the target are averaged over the estimate's frequency bins (a
    straight mean, so the comparison is of band power) and compared.

    Returns:
        (geometric band centres, error in dB). A band with no bin gives NaN.
    """
    f = check_finite_array("freq", freq)
    p = check_finite_array("psd", psd)
    if f.shape != p.shape:
        raise ValueError(f"psd must have the shape of freq {f.shape}, got {p.shape}")
    lo = check_positive("f_lo", f_lo)
    hi = check_positive("f_hi", f_hi)
    if not lo < hi:
        raise ValueError(f"f_lo must be < f_hi, got {lo:g} and {hi:g}")
    nb = check_positive_int("n_bands", n_bands)
    edges = np.geomspace(lo, hi, nb + 1)
    g = np.asarray(target(f), dtype=np.float64)
    centres = np.sqrt(edges[:-1] * edges[1:])
    err = np.full(nb, np.nan)
    for i in range(nb):
        sel = (f >= edges[i]) & (f < edges[i + 1]) if i < nb - 1 else (f >= edges[i]) & (f <= hi)
        if np.any(sel) and np.sum(g[sel]) > 0:
            err[i] = 10.0 * np.log10(np.mean(p[sel]) / np.mean(g[sel]))
    return centres, err

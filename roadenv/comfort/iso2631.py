"""ISO 2631-1:1997 frequency weightings Wk and Wd and the whole-body ride metrics.

The analog weighting is the product of four factors (ISO 2631-1:1997, Annex A),
with ``s = j 2 pi f`` and ``w_i = 2 pi f_i`` (rad/s):

* band-limiting high-pass  ``s^2 / (s^2 + w1 s / Q1 + w1^2)``
* band-limiting low-pass   ``w2^2 / (s^2 + w2 s / Q2 + w2^2)``
* acceleration-velocity transition ``(1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)^2)``
* upward step (Wk only) ``(w5/w6)^2 (1 + s/(Q5 w5) + (s/w5)^2) / (1 + s/(Q6 w6) + (s/w6)^2)``

The digital realisation (:func:`weighting_sos`) maps each factor separately to one
second-order section by the bilinear transform, prewarped at the factor's own
characteristic frequency, so that the digital and analog gains agree exactly there.
Two rules make it well defined at low sampling rates (see ``docs/comfort.md``):

* **Low-pass omission.** The band-limiting low-pass (f2 = 100 Hz) is realised only
  if ``f2 <= LOWPASS_MAX_FRACTION * fs`` (0.4 fs, i.e. fs >= 250 Hz); otherwise it is
  omitted. An omitted factor's gain is ``1/sqrt(1 + (f/f2)^4)``: >= 0.9992 below
  20 Hz and >= 0.970 below 50 Hz (the Nyquist frequency at fs = 100 Hz).
* **Minimum rate.** ``fs >= MIN_FS_OVER_F4 * f4`` (8 f4: 100 Hz for Wk, 16 Hz for Wd),
  so the transition corner lies at or below fs/8. At that rate the digital weighting
  is within 0.6 % of the analog from 0.5 Hz up to f4.

Bilinear warping compresses the response above each prewarp frequency: at any
allowed fs the digital gain is within 2 % of the analog from 0.5 Hz to 0.075 fs
(within 2 % up to 0.15 fs for Wk at fs = 100 Hz) and falls to zero at fs/2.

Metrics (all on the weighted acceleration ``a_w`` in m/s^2, sampled at fs in Hz):
weighted RMS (m/s^2), VDV (m/s^1.75), MTVV (m/s^2) and crest factor (-).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import numpy as np
from scipy import signal

from roadenv._validation import (
    check_choice,
    check_finite_array,
    check_nonnegative,
    check_positive,
)

__all__ = [
    "COMFORT_BANDS",
    "KINDS",
    "LOWPASS_MAX_FRACTION",
    "MIN_FS_OVER_F4",
    "WD",
    "WK",
    "RideComfort",
    "WeightingParameters",
    "comfort_band",
    "comfort_bands",
    "comfort_metrics",
    "crest_factor",
    "min_sampling_rate",
    "mtvv",
    "running_rms",
    "vdv",
    "vdv_of_weighted",
    "weighted_acceleration",
    "weighted_rms",
    "weighting_parameters",
    "weighting_response",
    "weighting_sos",
]


# --------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class WeightingParameters:
    """Corner frequencies (Hz) and quality factors (-) of one ISO 2631-1 weighting.

    ISO 2631-1:1997, Annex A, parameter table. ``f5, q5, f6, q6`` are ``None`` for
    weightings without an upward step (Wd).
    """

    name: str  # "Wk" or "Wd"
    f1: float  # Hz, band-limiting high-pass corner
    f2: float  # Hz, band-limiting low-pass corner
    f3: float  # Hz, acceleration-velocity transition zero
    f4: float  # Hz, acceleration-velocity transition pole pair
    q4: float  # -, quality factor of the transition pole pair
    f5: float | None = None  # Hz, upward-step zero pair
    q5: float | None = None  # -
    f6: float | None = None  # Hz, upward-step pole pair
    q6: float | None = None  # -
    q1: float = 1.0 / math.sqrt(2.0)  # -, high-pass (Butterworth)
    q2: float = 1.0 / math.sqrt(2.0)  # -, low-pass (Butterworth)

    @property
    def has_upward_step(self) -> bool:
        """True if the weighting contains the upward-step factor (Wk)."""
        return self.f5 is not None


#: Wk, vertical (z-axis) whole-body vibration, seated. ISO 2631-1:1997, Annex A.
WK = WeightingParameters(
    name="Wk", f1=0.4, f2=100.0, f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91
)
#: Wd, horizontal (x- and y-axis) whole-body vibration. ISO 2631-1:1997, Annex A.
WD = WeightingParameters(name="Wd", f1=0.4, f2=100.0, f3=2.0, f4=2.0, q4=0.63)

KINDS: dict[str, WeightingParameters] = {"k": WK, "d": WD}

#: The band-limiting low-pass is realised only if f2 <= LOWPASS_MAX_FRACTION * fs.
LOWPASS_MAX_FRACTION = 0.4
#: Digital designs require fs >= MIN_FS_OVER_F4 * f4 (transition corner at or below fs/8).
MIN_FS_OVER_F4 = 8.0


def weighting_parameters(kind: str) -> WeightingParameters:
    """Return the parameters of weighting ``kind`` ("k" for Wk, "d" for Wd)."""
    return KINDS[check_choice("kind", kind, KINDS)]


def min_sampling_rate(kind: str) -> float:
    """Lowest sampling rate (Hz) accepted by the digital design of ``kind``: 8 f4."""
    return MIN_FS_OVER_F4 * weighting_parameters(kind).f4


# --------------------------------------------------------------------------------------
# Analog weighting
# --------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _AnalogSection:
    """One factor ``(b[0] s^2 + b[1] s + b[2]) / (a[0] s^2 + a[1] s + a[2])``."""

    name: str
    b: tuple[float, float, float]
    a: tuple[float, float, float]
    f_char: float  # Hz, characteristic (prewarp) frequency


def _analog_sections(p: WeightingParameters) -> tuple[_AnalogSection, ...]:
    """The factors of the ISO 2631-1 Annex A weighting as s-polynomials (rad/s)."""
    w1, w2, w3, w4 = (2.0 * math.pi * f for f in (p.f1, p.f2, p.f3, p.f4))
    sections = [
        # high-pass s^2 / (s^2 + w1 s / Q1 + w1^2)
        _AnalogSection("highpass", (1.0, 0.0, 0.0), (1.0, w1 / p.q1, w1 * w1), p.f1),
        # low-pass w2^2 / (s^2 + w2 s / Q2 + w2^2)
        _AnalogSection("lowpass", (0.0, 0.0, w2 * w2), (1.0, w2 / p.q2, w2 * w2), p.f2),
        # transition (1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)^2)
        _AnalogSection(
            "transition", (0.0, 1.0 / w3, 1.0), (1.0 / w4**2, 1.0 / (p.q4 * w4), 1.0), p.f4
        ),
    ]
    if p.has_upward_step:
        assert p.f5 is not None and p.q5 is not None and p.f6 is not None and p.q6 is not None
        w5, w6 = 2.0 * math.pi * p.f5, 2.0 * math.pi * p.f6
        g = (w5 / w6) ** 2
        # upward step (w5/w6)^2 (1 + s/(Q5 w5) + (s/w5)^2) / (1 + s/(Q6 w6) + (s/w6)^2)
        sections.append(
            _AnalogSection(
                "upward_step",
                (g / w5**2, g / (p.q5 * w5), g),
                (1.0 / w6**2, 1.0 / (p.q6 * w6), 1.0),
                p.f5,
            )
        )
    return tuple(sections)


def weighting_response(f: Any, kind: str = "k") -> np.ndarray:
    """Complex analog frequency response ``W(j 2 pi f)`` of weighting ``kind``.

    Args:
        f: frequency in Hz, scalar or array, finite and >= 0.
        kind: "k" (Wk, vertical) or "d" (Wd, horizontal).

    Returns:
        Complex ndarray of the shape of ``f``; ``abs()`` gives the gain (-).
    """
    p = weighting_parameters(kind)
    freq = check_finite_array("f", f)
    if np.any(freq < 0.0):
        raise ValueError("f must be >= 0 Hz everywhere")
    s = 2j * np.pi * freq
    h = np.ones_like(s)
    for sec in _analog_sections(p):
        h = h * (np.polyval(sec.b, s) / np.polyval(sec.a, s))
    return h


# --------------------------------------------------------------------------------------
# Digital realisation
# --------------------------------------------------------------------------------------


def _bilinear_section(sec: _AnalogSection, fs: float) -> np.ndarray:
    """Bilinear transform of one analog biquad, prewarped at ``sec.f_char``.

    ``s = K (1 - z^-1) / (1 + z^-1)`` with ``K = w_c / tan(w_c / (2 fs))`` so that the
    digital gain equals the analog gain at ``f_char``. Returns one sos row, a0 = 1.
    """
    wc = 2.0 * math.pi * sec.f_char
    k = wc / math.tan(wc / (2.0 * fs))
    k2 = k * k

    def _map(c: tuple[float, float, float]) -> tuple[float, float, float]:
        c2, c1, c0 = c
        return (c2 * k2 + c1 * k + c0, 2.0 * (c0 - c2 * k2), c2 * k2 - c1 * k + c0)

    b0, b1, b2 = _map(sec.b)
    a0, a1, a2 = _map(sec.a)
    return np.array([b0 / a0, b1 / a0, b2 / a0, 1.0, a1 / a0, a2 / a0])


def _check_fs(kind: str, fs: Any) -> float:
    fs_v = check_positive("fs", fs)
    fs_min = min_sampling_rate(kind)
    if fs_v < fs_min:
        raise ValueError(
            f"fs must be >= {fs_min:g} Hz for weighting kind={kind!r} "
            f"({MIN_FS_OVER_F4:g} x f4), got {fs!r}"
        )
    return fs_v


@functools.lru_cache(maxsize=64)
def _design(kind: str, fs: float) -> np.ndarray:
    """Cached, read-only sos design; see :func:`weighting_sos`."""
    p = KINDS[kind]
    rows = [
        _bilinear_section(sec, fs)
        for sec in _analog_sections(p)
        if not (sec.name == "lowpass" and sec.f_char > LOWPASS_MAX_FRACTION * fs)
    ]
    sos = np.ascontiguousarray(np.array(rows, dtype=np.float64))
    sos.flags.writeable = False
    return sos


def weighting_sos(kind: str, fs: float) -> np.ndarray:
    """Digital weighting ``kind`` at sampling rate ``fs`` (Hz) in scipy's sos format.

    One section per analog factor (high-pass, [low-pass], transition, [upward step]),
    each by the bilinear transform prewarped at its own characteristic frequency.
    The low-pass is omitted when f2 > 0.4 fs. Requires fs >= 8 f4.

    Returns:
        float64 array (n_sections, 6), rows ``[b0, b1, b2, 1, a1, a2]``; a fresh copy
        of a cached design.
    """
    check_choice("kind", kind, KINDS)
    return _design(kind, _check_fs(kind, fs)).copy()


# --------------------------------------------------------------------------------------
# Offline metrics
# --------------------------------------------------------------------------------------


def _check_signal(name: str, x: Any, axis: Any) -> tuple[np.ndarray, int]:
    arr = check_finite_array(name, x)
    if arr.ndim == 0:
        raise ValueError(f"{name} must have at least one dimension, got a scalar")
    if isinstance(axis, bool) or not isinstance(axis, (int, np.integer)):
        raise ValueError(f"axis must be an integer in [{-arr.ndim}, {arr.ndim - 1}], got {axis!r}")
    if not -arr.ndim <= axis < arr.ndim:
        raise ValueError(f"axis must be an integer in [{-arr.ndim}, {arr.ndim - 1}], got {axis!r}")
    ax = int(axis) % arr.ndim
    if arr.shape[ax] < 1:
        raise ValueError(f"{name} must have at least 1 sample along axis {axis}")
    return arr, ax


def _scalar_or_array(x: np.ndarray) -> float | np.ndarray:
    return float(x) if np.ndim(x) == 0 else x


def weighted_acceleration(acc: Any, fs: float, kind: str = "k", axis: int = -1) -> np.ndarray:
    """Frequency-weighted acceleration a_w (m/s^2) of ``acc`` (m/s^2) sampled at fs (Hz).

    Causal filtering (scipy.signal.sosfilt) with the :func:`weighting_sos` design and
    zero initial state, along ``axis``; same shape as ``acc``.
    """
    check_choice("kind", kind, KINDS)
    fs_v = _check_fs(kind, fs)
    arr, ax = _check_signal("acc", acc, axis)
    return signal.sosfilt(_design(kind, fs_v).copy(), arr, axis=ax)


def _rms(x: np.ndarray, axis: int) -> np.ndarray:
    return np.sqrt(np.mean(np.square(x), axis=axis))


def weighted_rms(acc: Any, fs: float, kind: str = "k", axis: int = -1) -> float | np.ndarray:
    """Weighted RMS acceleration a_w,rms (m/s^2), ISO 2631-1 eq. (1), over the record."""
    a_w = weighted_acceleration(acc, fs, kind, axis)
    return _scalar_or_array(_rms(a_w, axis))


def vdv_of_weighted(a_w: Any, fs: float, axis: int = -1) -> float | np.ndarray:
    """Vibration dose value (m/s^1.75) of an already weighted acceleration a_w (m/s^2).

    ``VDV = (integral of a_w^4 dt)^(1/4)`` (ISO 2631-1 eq. 5), rectangle rule with
    dt = 1/fs; not divided by the duration.
    """
    fs_v = check_positive("fs", fs)
    arr, ax = _check_signal("a_w", a_w, axis)
    return _scalar_or_array((np.sum(arr**4, axis=ax) / fs_v) ** 0.25)


def vdv(acc: Any, fs: float, kind: str = "k", axis: int = -1) -> float | np.ndarray:
    """Vibration dose value (m/s^1.75) of acceleration ``acc`` (m/s^2) at fs (Hz)."""
    return vdv_of_weighted(weighted_acceleration(acc, fs, kind, axis), fs, axis)


def running_rms(a_w: Any, fs: float, tau: float = 1.0, axis: int = -1) -> np.ndarray:
    """Running RMS (m/s^2) of a weighted acceleration, ISO 2631-1 eq. (3), linear window.

    ``a_w(t0) = (1/tau integral_{t0 - tau}^{t0} a_w^2 dt)^(1/2)`` over the
    ``n = round(tau fs)`` samples ending at each t0 with a full window: the result has
    ``N - n + 1`` values along ``axis``.
    """
    fs_v = check_positive("fs", fs)
    tau_v = check_positive("tau", tau)
    arr, ax = _check_signal("a_w", a_w, axis)
    n = int(round(tau_v * fs_v))
    if n < 1:
        raise ValueError(f"tau must span at least one sample (tau * fs >= 0.5), got {tau!r}")
    if arr.shape[ax] < n:
        raise ValueError(
            f"a_w must have at least round(tau * fs) = {n} samples along axis {axis}, "
            f"got {arr.shape[ax]}"
        )
    sq = np.moveaxis(arr, ax, -1) ** 2
    csum = np.cumsum(sq, axis=-1)
    zero = np.zeros((*csum.shape[:-1], 1))
    csum = np.concatenate([zero, csum], axis=-1)
    mean_sq = np.maximum((csum[..., n:] - csum[..., :-n]) / n, 0.0)
    return np.moveaxis(np.sqrt(mean_sq), -1, ax)


def mtvv(
    acc: Any, fs: float, kind: str = "k", axis: int = -1, tau: float = 1.0
) -> float | np.ndarray:
    """Maximum transient vibration value (m/s^2): max of the tau = 1 s running RMS.

    ISO 2631-1 eq. (3)-(4) on the weighted acceleration; the record must last at least
    ``tau`` seconds.
    """
    a_w = weighted_acceleration(acc, fs, kind, axis)
    return _scalar_or_array(np.max(running_rms(a_w, fs, tau, axis), axis=axis))


def crest_factor(acc: Any, fs: float, kind: str = "k", axis: int = -1) -> float | np.ndarray:
    """Crest factor (-): peak |a_w| divided by a_w,rms; NaN for an all-zero signal."""
    a_w = weighted_acceleration(acc, fs, kind, axis)
    peak = np.max(np.abs(a_w), axis=axis)
    rms = _rms(a_w, axis)
    out = np.divide(peak, rms, out=np.full(np.shape(rms), np.nan), where=rms > 0.0)
    return _scalar_or_array(out)


# --------------------------------------------------------------------------------------
# Comfort bands and the summary record
# --------------------------------------------------------------------------------------

#: ISO 2631-1:1997 Annex C.2.3 comfort reactions, half-open ranges [lo, hi) of the
#: weighted RMS in m/s^2. The standard's ranges overlap on purpose.
COMFORT_BANDS: tuple[tuple[float, float, str], ...] = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, math.inf, "extremely uncomfortable"),
)


def comfort_bands(a_w_rms: float) -> tuple[str, ...]:
    """All ISO 2631-1 comfort reactions whose range contains ``a_w_rms`` (m/s^2).

    One label, or two where the standard's ranges overlap (e.g. 0.55 m/s^2 is both
    "a little uncomfortable" and "fairly uncomfortable").
    """
    v = check_nonnegative("a_w_rms", a_w_rms)
    return tuple(label for lo, hi, label in COMFORT_BANDS if lo <= v < hi)


def comfort_band(a_w_rms: float) -> str:
    """ISO 2631-1 comfort reaction for ``a_w_rms`` (m/s^2); overlaps joined by " / "."""
    return " / ".join(comfort_bands(a_w_rms))


@dataclasses.dataclass(frozen=True)
class RideComfort:
    """Whole-body vibration summary of one acceleration record (ISO 2631-1)."""

    kind: str  # "k" (Wk) or "d" (Wd)
    fs: float  # Hz, sampling rate
    duration: float  # s, record length N / fs
    rms: float  # m/s^2, unweighted RMS
    weighted_rms: float  # m/s^2, a_w,rms, eq. (1)
    vdv: float  # m/s^1.75, eq. (5)
    mtvv: float  # m/s^2, max 1 s running RMS, eq. (3)-(4); NaN if shorter than 1 s
    crest_factor: float  # -, peak |a_w| / a_w,rms; NaN for a zero record
    comfort: str  # ISO 2631-1 Annex C comfort reaction of weighted_rms

    @classmethod
    def from_acceleration(cls, acc: Any, fs: float, kind: str = "k") -> RideComfort:
        """Compute the summary of a 1-D acceleration record ``acc`` (m/s^2) at fs (Hz)."""
        check_choice("kind", kind, KINDS)
        fs_v = _check_fs(kind, fs)
        arr, _ = _check_signal("acc", acc, -1)
        if arr.ndim != 1:
            raise ValueError(f"acc must be 1-D (one record), got shape {arr.shape}")
        a_w = signal.sosfilt(_design(kind, fs_v).copy(), arr)
        a_rms = float(_rms(a_w, -1))
        n_tau = int(round(fs_v))
        m = float(np.max(running_rms(a_w, fs_v))) if arr.size >= n_tau else math.nan
        peak = float(np.max(np.abs(a_w)))
        return cls(
            kind=kind,
            fs=fs_v,
            duration=arr.size / fs_v,
            rms=float(_rms(arr, -1)),
            weighted_rms=a_rms,
            vdv=float(vdv_of_weighted(a_w, fs_v)),
            mtvv=m,
            crest_factor=peak / a_rms if a_rms > 0.0 else math.nan,
            comfort=comfort_band(a_rms),
        )

    def as_dict(self) -> dict[str, float | str]:
        """The fields as a plain dict."""
        return dataclasses.asdict(self)


def comfort_metrics(acc: Any, fs: float, kind: str = "k") -> dict[str, float | str]:
    """Ride metrics of a 1-D acceleration record as a dict; see :class:`RideComfort`.

    Keys: kind, fs, duration (s), rms (m/s^2), weighted_rms (m/s^2), vdv (m/s^1.75),
    mtvv (m/s^2), crest_factor (-), comfort (label).
    """
    return RideComfort.from_acceleration(acc, fs, kind).as_dict()

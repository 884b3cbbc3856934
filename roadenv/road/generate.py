"""Four-wheel coherent random roads by inverse FFT (seed paper, sections 3-6, eqs. 3-20).

Everything is built in the *spatial* domain: a wheel track is a height profile z(x)
[m] sampled every ``dx`` [m] at ``n_samples`` points; the inverse FFT makes it periodic
with period ``n_samples * dx``. The time signals the car feels follow from x = V t
(:meth:`FourWheelRoad.time_series`), which is the paper's temporal view (eq. 2).

Spectral amplitudes (eqs. 3-5, spatial form). On the rfft grid n_k = k / (N dx),
Delta n = 1 / (N dx), a one-sided PSD Gd(n_k) is a cosine of variance Gd(n_k) Delta n,
i.e. of amplitude A_k = sqrt(2 Gd Delta n); in numpy's ``irfft`` convention
(x[m] = 1/N sum_k X[k] e^{+j 2 pi k m / N}, Hermitian half implied) that cosine is
X[k] = (N A_k / 2) e^{j phi_k}, so

    |Q_k| = N sqrt(Delta n / 2 * Gd(n_k))  inside [n_min, n_max], 0 outside,  # eq. (4)

which is the paper's eq. (4) with Delta f -> Delta n. The Nyquist bin is never in the
band (we require 1 / (2 dx) > n_max), so the one-sided factor holds for every band bin.

Left / right (eqs. 13, 16, 19, 20). The left track is Q1 (eq. 5). The paper's
uncompensated right track Q3 = coh Q1 (eq. 16) is a linear filter of the left: its
PSD is coh^2 G (below ISO at high n, the paper's Fig. 8) and its estimated coherence
with the left is 1 at every n. The compensated right track (eq. 20) adds
Delta Q built by eqs. (4)-(5) from the deficit Delta G = G - G_simu on a NEW
independent phase sequence. The paper estimates G_simu from the simulated signal;
we use the exact deficit of the uncompensated construction, Delta G = G (1 - coh^2)
(eq. 19 with G_simu = coh^2 G), so that Q3' = coh Q1 + sqrt(1 - coh^2) |Q| e^{j psi}:
the right track has the ISO PSD in expectation and cross-spectrum coh G with the
left, i.e. exactly the target coherence (eq. 7). coh = 0 gives independent tracks,
coh = 1 identical ones. Per-bin amplitudes are exact on the left track; on the
compensated right track they are the magnitude of a sum of two phasors (exact only in
expectation), as in the paper.

Front / rear (eqs. 10, 14-17). The rear wheels run in the front wheels' tracks one
wheelbase L later: RL(x) = FL(x - L), RR(x) = FR(x - L), i.e. a delay tau = L / V in
time (eq. 10). We apply the delay in distance, so the road is not tied to one speed.
For a periodic (generated) road the delayed tracks are built once on the grid by the
exact band-limited shift of eqs. (15) and (17), Q2 = Q1 e^{-j 2 pi n_k L}; the heights
at any x are then linear interpolation of the front and the delayed tracks, exact at
grid points whatever L / dx is (``rear_delay="fourier"``). For a measured road the
rear heights are linear interpolation of the track at x - L (``rear_delay="linear"``;
linear interpolation between samples attenuates the top of the band slightly: at
n dx = 0.14 and a half-sample offset, about -0.9 dB).

Batched generation. :func:`generate_lr_tracks_batch` gives every environment its own
``numpy.random.Generator``; it draws each generator's phases in the same order as the
single-road function (left phases, then deficit phases), builds all spectra at once and
runs one batched ``scipy.fft.irfft``. The single-road functions call the same code with
one generator, so row b equals the single-road result bitwise.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.fft
from numpy.typing import ArrayLike, DTypeLike, NDArray

from roadenv._validation import (
    check_choice,
    check_finite_array,
    check_nonnegative,
    check_positive,
    check_positive_int,
)
from roadenv.road.coherence import TRACK_DEFAULT, check_coherence_values, resolve_coherence
from roadenv.road.iso8608 import ISO_CLASSES, RoadSpectrum

#: Default wheelbase L [m] (paper Table 1: l_f + l_r = 1.455 + 1.515 m).
WHEELBASE_DEFAULT: float = 2.97
#: Fewest rfft bins the band must hold.
MIN_BAND_BINS: int = 4
#: Wheel order of every (4, N) height array.
WHEELS: tuple[str, ...] = ("FL", "FR", "RL", "RR")

CoherenceSpec = str | float | Callable[[NDArray[np.float64]], ArrayLike]


def as_generator(rng_or_seed: int | np.random.Generator | None) -> np.random.Generator:
    """A ``numpy.random.Generator`` from a seed (int or None) or the generator itself."""
    if isinstance(rng_or_seed, np.random.Generator):
        return rng_or_seed
    if rng_or_seed is None or (
        isinstance(rng_or_seed, (int, np.integer)) and not isinstance(rng_or_seed, bool)
    ):
        if rng_or_seed is not None and rng_or_seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {rng_or_seed!r}")
        return np.random.default_rng(rng_or_seed)
    raise ValueError(
        f"seed must be an integer >= 0 or a numpy.random.Generator, got {rng_or_seed!r}"
    )


def _as_spectrum(spectrum: RoadSpectrum | str) -> RoadSpectrum:
    if isinstance(spectrum, RoadSpectrum):
        return spectrum
    if isinstance(spectrum, str):
        return RoadSpectrum.from_class(check_choice("road_class", spectrum, ISO_CLASSES))
    raise ValueError(f"spectrum must be a RoadSpectrum or an ISO class A..H, got {spectrum!r}")


def _check_dtype(dtype: DTypeLike) -> np.dtype:
    dt = np.dtype(dtype)
    if dt not in (np.dtype(np.float32), np.dtype(np.float64)):
        raise ValueError(f"dtype must be float32 or float64, got {dt}")
    return dt


def rfft_frequencies(n_samples: int, dx: float) -> NDArray[np.float64]:
    """Spatial frequencies n_k = k / (N dx) [cycles/m] of the rfft grid, k = 0..N//2."""
    return np.arange(n_samples // 2 + 1, dtype=np.float64) / (n_samples * dx)


def band_slice(spectrum: RoadSpectrum, n_samples: int, dx: float) -> slice:
    """Validate the sampling grid and return the slice of rfft bins inside the band.

    Raises ValueError (naming ``dx`` / ``n_samples`` and the bound) if the Nyquist
    frequency 1 / (2 dx) does not exceed n_max, if the periodic length N dx is shorter
    than 1 / n_min (the band's lower end would not be resolved), or if fewer than
    :data:`MIN_BAND_BINS` bins fall in the band.
    """
    dx = check_positive("dx", dx)
    n = check_positive_int("n_samples", n_samples)
    if n < 2:
        raise ValueError(f"n_samples must be an integer >= 2, got {n_samples!r}")
    nyquist = 1.0 / (2.0 * dx)
    if not nyquist > spectrum.n_max:
        raise ValueError(
            f"dx = {dx:g} m: sampling too coarse to resolve n_max; the Nyquist frequency "
            f"1/(2 dx) = {nyquist:g} cycles/m must exceed n_max = {spectrum.n_max:g} cycles/m, "
            f"so dx must be < {1.0 / (2.0 * spectrum.n_max):g} m"
        )
    length = n * dx
    if length * spectrum.n_min < 1.0 - 1e-9:
        raise ValueError(
            f"n_samples * dx = {length:g} m is too short to resolve n_min = "
            f"{spectrum.n_min:g} cycles/m; the road length must be >= 1/n_min = "
            f"{1.0 / spectrum.n_min:g} m (n_samples >= {math.ceil(1.0 / (spectrum.n_min * dx))} "
            f"at dx = {dx:g} m)"
        )
    idx = np.flatnonzero(spectrum.in_band(rfft_frequencies(n, dx)))
    if idx.size < MIN_BAND_BINS:
        raise ValueError(
            f"n_samples * dx = {length:g} m puts only {idx.size} rfft bins in the band "
            f"[{spectrum.n_min:g}, {spectrum.n_max:g}] cycles/m; at least {MIN_BAND_BINS} "
            "are needed (use a longer road)"
        )
    return slice(int(idx[0]), int(idx[-1]) + 1)


def band_amplitudes(spectrum: RoadSpectrum, n_samples: int, dx: float) -> NDArray[np.float64]:
    """|Q_k| = N sqrt(Delta n / 2 * Gd(n_k)) on the whole rfft grid (0 outside the band).

    Eq. (4) in the spatial domain; Delta n = 1 / (N dx) [cycles/m]. Units: m (times N).
    """
    band_slice(spectrum, n_samples, dx)
    n_k = rfft_frequencies(n_samples, dx)
    dn = 1.0 / (n_samples * dx)
    return n_samples * np.sqrt(dn / 2.0 * spectrum.spatial_psd(n_k))  # eq. (4)


@dataclass(frozen=True, eq=False)
class LRSynthesis:
    """Everything about a left/right pair that does not depend on the random phases.

    Build it once with :func:`prepare_lr_synthesis` and call :meth:`generate` at every
    reset; the spectra, band and coherence are validated and precomputed here.

    Attributes:
        spectrum: the target ISO spectrum.
        n_samples: samples per track N.
        dx: sample spacing [m].
        band: slice of the rfft bins inside [n_min, n_max].
        n: spatial frequencies of the band bins [cycles/m].
        amplitude: |Q_k| of eq. (4) on the band bins.
        coherence: target coh(n_k) on the band bins, in [0, 1].
        compensate: add the deficit spectrum Delta Q of eq. (20) to the right track.
    """

    spectrum: RoadSpectrum
    n_samples: int
    dx: float
    band: slice
    n: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    coherence: NDArray[np.float64]
    compensate: bool = True
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_band(self) -> int:
        """Number of rfft bins inside the band."""
        return int(self.n.size)

    def _coefficients(self, dt: np.dtype) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        key = dt.str
        if key not in self._cache:
            amp = self.amplitude
            coh = self.coherence
            self._cache[key] = (
                amp.astype(dt),  # |Q1|, eq. (4)
                (coh * amp).astype(dt),  # coh |Q1|, eq. (16)
                (np.sqrt(1.0 - coh**2) * amp).astype(dt),  # |Delta Q| from G (1 - coh^2)
            )
        return self._cache[key]

    def spectra(
        self,
        rngs: Sequence[np.random.Generator],
        dtype: DTypeLike = np.float32,
        *,
        delay: float | None = None,
    ) -> NDArray[np.complexfloating]:
        """rfft-grid spectra Q1 (left) and Q3 / Q3' (right) per generator, (B, 2, N//2+1).

        With ``delay`` = L [m], two more rows hold the spectra of the tracks delayed
        by L, Q e^{-j 2 pi n_k L} (eqs. 15, 17): shape (B, 4, N//2+1).
        Each generator draws, in this order, ``n_band`` uniform numbers for the left
        phases and (if ``compensate``) ``n_band`` more for the deficit phases.
        """
        rngs = list(rngs)
        if not rngs:
            raise ValueError("rngs must hold at least one numpy.random.Generator")
        for r in rngs:
            if not isinstance(r, np.random.Generator):
                raise ValueError(f"rngs must hold numpy.random.Generator objects, got {r!r}")
        dt = _check_dtype(dtype)
        if delay is not None:
            delay = check_nonnegative("delay", delay)
        ctype = np.complex64 if dt == np.float32 else np.complex128
        n_b, k = len(rngs), self.n_band
        m = 2 if self.compensate else 1
        u = np.empty((n_b, m, k), dtype=np.float64)
        for b, r in enumerate(rngs):
            r.random(out=u[b])  # uniform phases / 2 pi, eq. (5); row 1: new sequence, eq. (20)
        np.multiply(u, 2.0 * math.pi, out=u)
        phi = u.astype(dt, copy=False)
        cos, sin = np.cos(phi), np.sin(phi)
        del u, phi
        amp, camp, damp = self._coefficients(dt)
        rows = 2 if delay is None else 4
        spec = np.zeros((n_b, rows, self.n_samples // 2 + 1), dtype=ctype)
        left = spec[:, 0, self.band]
        right = spec[:, 1, self.band]
        left.real = amp * cos[:, 0]  # Q1 = |Q| e^{j phi}, eq. (5)
        left.imag = amp * sin[:, 0]
        if self.compensate:  # Q3' = coh Q1 + Delta Q, eq. (20)
            right.real = camp * cos[:, 0] + damp * cos[:, 1]
            right.imag = camp * sin[:, 0] + damp * sin[:, 1]
        else:  # Q3 = coh Q1, eq. (16)
            right.real = camp * cos[:, 0]
            right.imag = camp * sin[:, 0]
        del cos, sin
        if delay is not None:
            shift = np.exp(-2j * math.pi * self.n * delay).astype(ctype)  # eqs. (15), (17)
            spec[:, 2:, self.band] = spec[:, :2, self.band] * shift
        return spec

    def generate(
        self, rngs: Sequence[np.random.Generator], dtype: DTypeLike = np.float32
    ) -> NDArray[np.floating]:
        """Left and right tracks for each generator: array (B, 2, n_samples) [m].

        Each generator draws, in this order, ``n_band`` uniform numbers for the left
        phases and (if ``compensate``) ``n_band`` more for the deficit phases.
        """
        spec = self.spectra(rngs, dtype)
        return scipy.fft.irfft(spec, n=self.n_samples, axis=-1, workers=-1)  # eq. (6)


def _coherence_on_band(
    coherence: CoherenceSpec | ArrayLike,
    spectrum: RoadSpectrum,
    n_samples: int,
    band: slice,
    n_band: NDArray[np.float64],
    road_class: str | None,
    track: float,
) -> NDArray[np.float64]:
    if isinstance(coherence, np.ndarray) or isinstance(coherence, (list, tuple)):
        arr = np.asarray(coherence, dtype=np.float64)
        nf = n_samples // 2 + 1
        if arr.shape != (nf,):
            raise ValueError(
                f"coherence given as values must be on the rfft grid, shape ({nf},); "
                f"got shape {arr.shape}"
            )
        return np.array(check_coherence_values(arr[band]), dtype=np.float64)
    cls = spectrum.road_class if road_class is None else road_class
    fn = resolve_coherence(
        coherence, cls, track, waviness=spectrum.waviness, n_check=n_band
    )  # validated once on the band grid
    return np.array(check_coherence_values(fn(n_band), n_band.shape), dtype=np.float64)


def prepare_lr_synthesis(
    spectrum: RoadSpectrum | str,
    coherence: CoherenceSpec | ArrayLike,
    n_samples: int,
    dx: float,
    compensate: bool = True,
    *,
    road_class: str | None = None,
    track: float = TRACK_DEFAULT,
) -> LRSynthesis:
    """Validate everything and precompute the phase-independent part of a road pair.

    Args:
        spectrum: target spectrum (or an ISO class letter).
        coherence: model name (``"ammon"``, ``"isotropic"``, ``"none"``, ``"full"``), a
            constant, a callable coh(n) (n in cycles/m), or values on the whole rfft
            grid, shape (n_samples // 2 + 1,).
        n_samples: samples per track N (>= 2).
        dx: sample spacing [m].
        compensate: add the paper's frequency compensation, eq. (20).
        road_class: ISO class for the ``"ammon"`` parameters (default: the spectrum's).
        track: track width B [m] for the coherence models.
    """
    spec = _as_spectrum(spectrum)
    if not isinstance(compensate, (bool, np.bool_)):
        raise ValueError(f"compensate must be True or False, got {compensate!r}")
    track = check_positive("track", track)
    if road_class is not None:
        check_choice("road_class", road_class, ISO_CLASSES)
    band = band_slice(spec, n_samples, dx)
    n_band = rfft_frequencies(n_samples, dx)[band]
    coh = _coherence_on_band(coherence, spec, n_samples, band, n_band, road_class, track)
    amp = band_amplitudes(spec, n_samples, dx)[band]
    return LRSynthesis(spec, int(n_samples), float(dx), band, n_band, amp, coh, bool(compensate))


def generate_lr_tracks_batch(
    rngs: Sequence[np.random.Generator],
    spectrum: RoadSpectrum | str,
    coherence: CoherenceSpec | ArrayLike,
    n_samples: int,
    dx: float,
    compensate: bool = True,
    dtype: DTypeLike = np.float32,
    *,
    road_class: str | None = None,
    track: float = TRACK_DEFAULT,
) -> NDArray[np.floating]:
    """Left/right track pairs for many environments at once: (B, 2, n_samples) [m].

    Row b is bitwise identical to :func:`generate_lr_tracks` with ``rngs[b]`` in the
    same state (and the same dtype). For repeated resets, build the
    :class:`LRSynthesis` once with :func:`prepare_lr_synthesis` and call its
    ``generate``. Arguments as in :func:`prepare_lr_synthesis`.
    """
    synth = prepare_lr_synthesis(
        spectrum, coherence, n_samples, dx, compensate, road_class=road_class, track=track
    )
    return synth.generate(rngs, dtype)


def generate_lr_tracks(
    rng: np.random.Generator | int | None,
    spectrum: RoadSpectrum | str,
    coherence: CoherenceSpec | ArrayLike,
    n_samples: int,
    dx: float,
    compensate: bool = True,
    dtype: DTypeLike = np.float64,
    *,
    road_class: str | None = None,
    track: float = TRACK_DEFAULT,
) -> NDArray[np.floating]:
    """One left/right pair (2, n_samples) [m]; the batched function with B = 1."""
    synth = prepare_lr_synthesis(
        spectrum, coherence, n_samples, dx, compensate, road_class=road_class, track=track
    )
    return synth.generate([as_generator(rng)], dtype)[0]


def generate_track(
    rng: np.random.Generator | int | None,
    spectrum: RoadSpectrum | str,
    n_samples: int,
    dx: float,
    dtype: DTypeLike = np.float64,
) -> NDArray[np.floating]:
    """One wheel track (n_samples,) [m] by inverse FFT with random phases, eqs. (3)-(6).

    Draws ``n_band`` uniform numbers from ``rng``; the result equals the left track of
    :func:`generate_lr_tracks` for the same generator state.
    """
    spec = _as_spectrum(spectrum)
    synth = prepare_lr_synthesis(spec, "none", n_samples, dx, compensate=False)
    return synth.generate([as_generator(rng)], dtype)[0, 0]


# --------------------------------------------------------------------------------------
# Harmonic superposition (reference method; Grigoriu 1993, paper section 1)
# --------------------------------------------------------------------------------------


def _harmonic_sum(
    x: NDArray[np.float64],
    n: NDArray[np.float64],
    amp: NDArray[np.complex128],
    chunk: int,
) -> NDArray[np.float64]:
    """Re sum_i amp_i e^{j 2 pi n_i x} = sum_i |amp_i| cos(2 pi n_i x + arg amp_i).

    One cosine per term and sample, in chunks of x to bound memory.
    """
    out = np.empty(x.shape, dtype=np.float64)
    mag, phase = np.abs(amp), np.angle(amp)
    two_pi_n = 2.0 * math.pi * n
    for i in range(0, x.size, chunk):
        theta = np.multiply.outer(x[i : i + chunk], two_pi_n)
        theta += phase
        np.cos(theta, out=theta)
        out[i : i + chunk] = theta @ mag
    return out


def harmonic_frequencies(
    spectrum: RoadSpectrum, n_components: int
) -> tuple[NDArray[np.float64], float]:
    """Midpoints n_i [cycles/m] of ``n_components`` equal cells over the band, and the width."""
    n_components = check_positive_int("n_components", n_components)
    width = (spectrum.n_max - spectrum.n_min) / n_components
    return spectrum.n_min + (np.arange(n_components) + 0.5) * width, width


def harmonic_lr_tracks(
    rng: np.random.Generator | int | None,
    spectrum: RoadSpectrum | str,
    x: ArrayLike,
    *,
    n_components: int = 1000,
    coherence: CoherenceSpec = "ammon",
    compensate: bool = True,
    road_class: str | None = None,
    track: float = TRACK_DEFAULT,
    chunk: int = 256,
) -> NDArray[np.float64]:
    """Left/right tracks (2, len(x)) [m] as sums of cosines with random phases.

    z_L(x) = sum_i A_i cos(2 pi n_i x + phi_i), A_i = sqrt(2 Gd(n_i) Delta n) on
    ``n_components`` equal cells of the band; the right track uses the same
    construction as the FFT method: coh_i A_i cos(.. + phi_i) plus (if ``compensate``)
    sqrt(1 - coh_i^2) A_i cos(.. + psi_i) on new phases. A slow, exact reference for
    the FFT method (not periodic in N dx; cost ~ len(x) * n_components).

    Args:
        x: distances [m] at which to evaluate the tracks.
    """
    spec = _as_spectrum(spectrum)
    xs = check_finite_array("x", x).ravel()
    chunk = check_positive_int("chunk", chunk)
    n, width = harmonic_frequencies(spec, n_components)
    cls = spec.road_class if road_class is None else road_class
    coh_fn = resolve_coherence(coherence, cls, track, waviness=spec.waviness, n_check=n)
    coh = coh_fn(n)
    gen = as_generator(rng)
    amp = np.sqrt(2.0 * spec.spatial_psd(n) * width)
    phi = 2.0 * math.pi * gen.random(n.size)
    left = amp * np.exp(1j * phi)
    right = coh * left
    if compensate:
        right = right + np.sqrt(1.0 - coh**2) * amp * np.exp(
            1j * 2.0 * math.pi * gen.random(n.size)
        )
    return np.stack([_harmonic_sum(xs, n, left, chunk), _harmonic_sum(xs, n, right, chunk)])


def harmonic_track(
    rng: np.random.Generator | int | None,
    spectrum: RoadSpectrum | str,
    x: ArrayLike,
    *,
    n_components: int = 1000,
    chunk: int = 256,
) -> NDArray[np.float64]:
    """One track (len(x),) [m] by harmonic superposition; see :func:`harmonic_lr_tracks`."""
    return harmonic_lr_tracks(
        rng,
        spectrum,
        x,
        n_components=n_components,
        coherence="none",
        compensate=False,
        chunk=chunk,
    )[0]


# --------------------------------------------------------------------------------------
# Road containers
# --------------------------------------------------------------------------------------


def _readonly(a: NDArray) -> NDArray:
    """A read-only float64 array: ``a`` itself if it already is one, else a frozen copy."""
    if isinstance(a, np.ndarray) and a.dtype == np.float64 and not a.flags.writeable:
        return a
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


def _check_optional_target(name: str, value: ArrayLike | None, size: int | None) -> NDArray | None:
    if value is None:
        return None
    arr = check_finite_array(name, value)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {arr.shape}")
    if size is not None and arr.size != size:
        raise ValueError(f"{name} must have the length of target_n ({size}), got {arr.size}")
    return _readonly(arr)


def _check_targets(
    target_n: ArrayLike | None, target_psd: ArrayLike | None, target_coherence: ArrayLike | None
) -> tuple[NDArray | None, NDArray | None, NDArray | None]:
    tn = _check_optional_target("target_n", target_n, None)
    if tn is None and (target_psd is not None or target_coherence is not None):
        raise ValueError("target_n is required when target_psd or target_coherence is given")
    size = None if tn is None else tn.size
    tp = _check_optional_target("target_psd", target_psd, size)
    tc = _check_optional_target("target_coherence", target_coherence, size)
    if tc is not None:
        check_coherence_values(tc)
    return tn, tp, tc


@dataclass(frozen=True, eq=False)
class FourWheelProfile:
    """The road in the time domain, as the car drives it at constant speed (x = V t).

    Attributes:
        t: time [s], strictly increasing, shape (N,).
        x: front-axle distance along the road [m], shape (N,).
        heights: road height under each wheel [m], shape (4, N), order FL, FR, RL, RR.
        target_n: spatial frequencies of the target spectrum [cycles/m] (optional).
        target_psd: target ISO Gd at ``target_n`` [m^3] (optional).
        target_coherence: target left/right coherence at ``target_n`` [-] (optional).
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    heights: NDArray[np.float64]
    target_n: NDArray[np.float64] | None = None
    target_psd: NDArray[np.float64] | None = None
    target_coherence: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        t = check_finite_array("t", self.t)
        x = check_finite_array("x", self.x)
        h = check_finite_array("heights", self.heights)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"t must be a 1-D array of >= 2 samples, got shape {t.shape}")
        if not np.all(np.diff(t) > 0):
            raise ValueError("t must be strictly increasing")
        if x.shape != t.shape:
            raise ValueError(f"x must have the shape of t {t.shape}, got {x.shape}")
        if not np.all(np.diff(x) > 0):
            raise ValueError("x must be strictly increasing (the car drives forward)")
        if h.shape != (4, t.size):
            raise ValueError(
                f"heights must have shape (4, {t.size}) (FL, FR, RL, RR), got {h.shape}"
            )
        tn, tp, tc = _check_targets(self.target_n, self.target_psd, self.target_coherence)
        for name, value in (("t", t), ("x", x), ("heights", h)):
            object.__setattr__(self, name, _readonly(value))
        object.__setattr__(self, "target_n", tn)
        object.__setattr__(self, "target_psd", tp)
        object.__setattr__(self, "target_coherence", tc)

    @property
    def n_samples(self) -> int:
        """Number of time samples."""
        return int(self.t.size)

    @property
    def fs(self) -> float:
        """Sampling frequency [Hz] (from the mean step)."""
        return float((self.t.size - 1) / (self.t[-1] - self.t[0]))

    @property
    def speed(self) -> float:
        """Mean speed [m/s] = distance / time."""
        return float((self.x[-1] - self.x[0]) / (self.t[-1] - self.t[0]))

    @property
    def duration(self) -> float:
        """t[-1] - t[0] [s]."""
        return float(self.t[-1] - self.t[0])

    def wheel(self, name: str) -> NDArray[np.float64]:
        """Height under wheel ``name`` (FL, FR, RL, RR) [m]."""
        return self.heights[WHEELS.index(check_choice("wheel", name, WHEELS))]


@dataclass(frozen=True, eq=False)
class FourWheelRoad:
    """Left and right wheel tracks in space; the four wheel inputs follow from the geometry.

    Attributes:
        left: left track height z_L(x0 + i dx) [m], shape (N,).
        right: right track height z_R(x0 + i dx) [m], shape (N,).
        dx: sample spacing [m].
        wheelbase: L [m]; the rear wheels see z(x - L) (eq. 10: tau = L / V).
        track: track width B [m] the coherence was built for (metadata).
        periodic: True for generated (IFFT) roads, whose tracks repeat every N dx;
            False for measured roads (x outside the profile is an error).
        x0: distance of the first sample [m].
        target_n: spatial frequencies of the target [cycles/m] (None for measured roads).
        target_psd: target ISO Gd at ``target_n`` [m^3].
        target_coherence: target left/right coherence at ``target_n``.
        rear_delay: ``"fourier"`` (exact band-limited shift by L on the grid, eqs.
            15/17; periodic roads only), ``"linear"`` (interpolate the track at x - L)
            or ``"auto"`` (fourier if periodic, else linear).
    """

    left: NDArray[np.float64]
    right: NDArray[np.float64]
    dx: float
    wheelbase: float = WHEELBASE_DEFAULT
    track: float = TRACK_DEFAULT
    periodic: bool = True
    x0: float = 0.0
    target_n: NDArray[np.float64] | None = None
    target_psd: NDArray[np.float64] | None = None
    target_coherence: NDArray[np.float64] | None = None
    rear_delay: str = "auto"

    def __post_init__(self) -> None:
        left = check_finite_array("left", self.left)
        right = check_finite_array("right", self.right)
        if left.ndim != 1 or left.size < 2:
            raise ValueError(f"left must be a 1-D array of >= 2 samples, got shape {left.shape}")
        if right.shape != left.shape:
            raise ValueError(f"right must have the shape of left {left.shape}, got {right.shape}")
        object.__setattr__(self, "dx", check_positive("dx", self.dx))
        object.__setattr__(self, "wheelbase", check_nonnegative("wheelbase", self.wheelbase))
        object.__setattr__(self, "track", check_positive("track", self.track))
        if not isinstance(self.periodic, (bool, np.bool_)):
            raise ValueError(f"periodic must be True or False, got {self.periodic!r}")
        x0 = float(check_finite_array("x0", self.x0))
        mode = check_choice("rear_delay", self.rear_delay, ("auto", "fourier", "linear"))
        if mode == "auto":
            mode = "fourier" if self.periodic else "linear"
        if mode == "fourier" and not self.periodic:
            raise ValueError('rear_delay must be "linear" for a non-periodic (measured) road')
        object.__setattr__(self, "rear_delay", mode)
        tn, tp, tc = _check_targets(self.target_n, self.target_psd, self.target_coherence)
        object.__setattr__(self, "left", _readonly(left))
        object.__setattr__(self, "right", _readonly(right))
        object.__setattr__(self, "periodic", bool(self.periodic))
        object.__setattr__(self, "x0", x0)
        object.__setattr__(self, "target_n", tn)
        object.__setattr__(self, "target_psd", tp)
        object.__setattr__(self, "target_coherence", tc)

    @property
    def n_samples(self) -> int:
        """Samples per track N."""
        return int(self.left.size)

    @property
    def x(self) -> NDArray[np.float64]:
        """Distances of the samples x0 + i dx [m]."""
        return self.x0 + self.dx * np.arange(self.n_samples, dtype=np.float64)

    @property
    def x_end(self) -> float:
        """Distance of the last sample [m]."""
        return self.x0 + self.dx * (self.n_samples - 1)

    @property
    def period(self) -> float:
        """Period N dx [m] of a periodic road (also given for measured ones)."""
        return self.dx * self.n_samples

    @functools.cached_property
    def delayed_tracks(self) -> NDArray[np.float64]:
        """Left and right tracks delayed by one wheelbase on the grid, (2, N) [m].

        Row 0 is z_L(x_i - L), row 1 z_R(x_i - L): the exact band-limited shift
        Q e^{-j 2 pi n_k L} (eqs. 15, 17) for ``rear_delay="fourier"``, linear
        interpolation otherwise (clamped at the first sample for a measured road).
        """
        if self.rear_delay == "fourier":
            n_k = rfft_frequencies(self.n_samples, self.dx)
            spec = scipy.fft.rfft(np.stack([self.left, self.right]), axis=-1, workers=-1)
            spec *= np.exp(-2j * math.pi * n_k * self.wheelbase)  # eqs. (15), (17)
            out = scipy.fft.irfft(spec, n=self.n_samples, axis=-1, workers=-1)
        else:
            xr = self.x - self.wheelbase
            if not self.periodic:
                xr = np.maximum(xr, self.x0)
            out = np.stack([self._interp(xr, self.left), self._interp(xr, self.right)])
        out.setflags(write=False)
        return out

    def _weights(
        self, xq: NDArray[np.float64]
    ) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]]:
        """Indices and weights of linear interpolation on the uniform grid.

        Periodic roads wrap modulo N dx; queries within 1e-9 samples of a grid point
        return that sample exactly.
        """
        u = (xq - self.x0) / self.dx
        n = self.n_samples
        near = np.rint(u)
        if u.size and np.max(np.abs(u - near)) < 1e-9:  # all on grid points: no weights
            i0 = near.astype(np.intp)
            if self.periodic:
                i0 %= n
            else:
                np.clip(i0, 0, n - 1, out=i0)
            return i0, i0, np.zeros(0)
        i0f = np.floor(u)
        frac = u - i0f
        up = frac > 1.0 - 1e-9
        i0f[up] += 1.0
        frac[up | (frac < 1e-9)] = 0.0
        i0 = i0f.astype(np.intp)
        if self.periodic:
            i0 %= n
            i1 = i0 + 1
            i1[i1 == n] = 0
        else:
            np.clip(i0, 0, n - 1, out=i0)
            frac[i0 == n - 1] = 0.0
            i1 = np.minimum(i0 + 1, n - 1)
        return i0, i1, frac

    @staticmethod
    def _lerp(
        z: NDArray[np.float64],
        w: tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]],
    ) -> NDArray[np.float64]:
        a = z[w[0]]
        if w[2].size == 0 and a.size:  # on-grid queries
            return a
        return a + w[2] * (z[w[1]] - a)

    def _interp(self, xq: NDArray[np.float64], z: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._lerp(z, self._weights(xq))

    def heights(self, x_front: ArrayLike) -> NDArray[np.float64]:
        """Heights under the four wheels (4, len) [m], order FL, FR, RL, RR.

        FL = z_L(x), FR = z_R(x), RL = z_L(x - L), RR = z_R(x - L) (eqs. 15-17 in
        distance), by linear interpolation on the grid (of the delayed tracks for the
        rear wheels, see :attr:`delayed_tracks`); periodic roads wrap.

        Args:
            x_front: front-axle distance(s) [m].
        """
        xf = check_finite_array("x_front", x_front)
        shape = xf.shape
        xf = xf.ravel()
        if not self.periodic and xf.size:
            lo, hi = self.x0 + self.wheelbase, self.x_end
            tol = 1e-9 * max(1.0, abs(lo), abs(hi))
            if xf.min() < lo - tol or xf.max() > hi + tol:
                raise ValueError(
                    f"x_front must lie in [{lo:g}, {hi:g}] m for this measured road (first "
                    f"sample + wheelbase .. last sample); got [{xf.min():g}, {xf.max():g}] m"
                )
        wf = self._weights(xf)
        out = np.empty((4, xf.size), dtype=np.float64)
        out[0] = self._lerp(self.left, wf)  # FL
        out[1] = self._lerp(self.right, wf)  # FR
        if self.rear_delay == "fourier":
            rear = self.delayed_tracks
            out[2] = self._lerp(rear[0], wf)  # RL, eq. (15)
            out[3] = self._lerp(rear[1], wf)  # RR, eq. (17)
        else:
            wr = self._weights(
                np.maximum(xf - self.wheelbase, self.x0)
                if not self.periodic
                else xf - self.wheelbase
            )
            out[2] = self._lerp(self.left, wr)  # RL, eq. (15)
            out[3] = self._lerp(self.right, wr)  # RR, eq. (17)
        return out.reshape((4, *shape))

    def time_series(
        self,
        speed: float,
        fs: float | None = None,
        duration: float | None = None,
        *,
        x_start: float | None = None,
    ) -> FourWheelProfile:
        """The four wheel inputs at constant speed, sampled in time (x = V t, eq. 2).

        Args:
            speed: V [m/s].
            fs: sampling frequency [Hz]; default V / dx (front samples on grid points).
            duration: length of the signal [s]; default: as long as the road allows
                without wrapping (periodic) or running off the end (measured).
            x_start: front-axle distance at t = 0 [m]; default the first grid point
                at least one wheelbase in, so the rear wheels start on the road.

        Returns:
            A :class:`FourWheelProfile` with ``round(duration * fs)`` samples, t = k / fs.
        """
        v = check_positive("speed", speed)
        fs_ = v / self.dx if fs is None else check_positive("fs", fs)
        if x_start is None:
            xs = self.x0 + self.dx * math.ceil(self.wheelbase / self.dx - 1e-9)
        else:
            xs = float(check_finite_array("x_start", x_start))
        if not self.periodic and not (self.x0 + self.wheelbase - 1e-9 <= xs <= self.x_end):
            raise ValueError(
                f"x_start must lie in [{self.x0 + self.wheelbase:g}, {self.x_end:g}] m, got {xs:g}"
            )
        max_duration = (self.x_end - xs) / v
        if duration is None:
            if max_duration <= 0:
                raise ValueError("the road is shorter than one wheelbase; no profile to drive")
            n_t = int(math.floor(max_duration * fs_ + 1e-9)) + 1
        else:
            d = check_positive("duration", duration)
            n_t = int(round(d * fs_))
            if not self.periodic and (n_t - 1) / fs_ > max_duration + 1e-9:
                raise ValueError(
                    f"duration = {d:g} s runs off this measured road at {v:g} m/s; "
                    f"duration must be <= {max_duration:g} s"
                )
        if n_t < 2:
            raise ValueError(
                f"duration * fs must give at least 2 samples, got {n_t} (fs = {fs_:g} Hz)"
            )
        t = np.arange(n_t, dtype=np.float64) / fs_
        x = xs + v * t
        return FourWheelProfile(
            t, x, self.heights(x), self.target_n, self.target_psd, self.target_coherence
        )


# --------------------------------------------------------------------------------------
# Top-level generators
# --------------------------------------------------------------------------------------


def _resolve_spectrum(road_class: str | None, spectrum: RoadSpectrum | None) -> RoadSpectrum:
    if spectrum is not None:
        if not isinstance(spectrum, RoadSpectrum):
            raise ValueError(f"spectrum must be a RoadSpectrum, got {spectrum!r}")
        return spectrum
    return RoadSpectrum.from_class(check_choice("road_class", road_class or "C", ISO_CLASSES))


def generate_road(
    rng_or_seed: np.random.Generator | int | None,
    *,
    road_class: str | None = None,
    spectrum: RoadSpectrum | None = None,
    length_m: float = 1000.0,
    dx: float = 0.05,
    coherence: CoherenceSpec | ArrayLike = "ammon",
    compensate: bool = True,
    wheelbase: float = WHEELBASE_DEFAULT,
    track: float = TRACK_DEFAULT,
    fast_length: bool = False,
) -> FourWheelRoad:
    """Generate a periodic four-wheel coherent random road (eqs. 3-20).

    Args:
        rng_or_seed: a ``numpy.random.Generator`` or an integer seed.
        road_class: ISO 8608 class A..H (default C); with ``spectrum`` given, it only
            picks the Ammon coherence parameters (default: the spectrum's class).
        spectrum: a custom :class:`RoadSpectrum` (overrides the class's spectrum).
        length_m: road length [m]; N = ceil(length_m / dx) samples (>= 1 / n_min).
        dx: sample spacing [m] (< 1 / (2 n_max)).
        coherence: see :func:`prepare_lr_synthesis`.
        compensate: the paper's frequency compensation, eq. (20).
        wheelbase: L [m].
        track: track width B [m].
        fast_length: round N up to a fast FFT length (scipy.fft.next_fast_len).
    """
    if road_class is not None:
        check_choice("road_class", road_class, ISO_CLASSES)
    spec = _resolve_spectrum(road_class, spectrum)
    length = check_positive("length_m", length_m)
    dx = check_positive("dx", dx)
    wheelbase = check_nonnegative("wheelbase", wheelbase)
    n = max(2, int(math.ceil(length / dx - 1e-9)))
    if fast_length:
        n = scipy.fft.next_fast_len(n, real=True)
    synth = prepare_lr_synthesis(
        spec, coherence, n, dx, compensate, road_class=road_class, track=track
    )
    gen = as_generator(rng_or_seed)
    q = synth.spectra([gen], np.float64, delay=wheelbase)[0]
    tracks = scipy.fft.irfft(q, n=n, axis=-1, workers=-1)  # eqs. (6), (15)-(18)
    tracks.setflags(write=False)  # owned here: the road keeps views, no copies
    road = FourWheelRoad(
        tracks[0],
        tracks[1],
        dx,
        wheelbase=wheelbase,
        track=track,
        periodic=True,
        target_n=synth.n,
        target_psd=spec.spatial_psd(synth.n),
        target_coherence=synth.coherence,
    )
    road.__dict__["delayed_tracks"] = tracks[2:]  # fill the cache: same shift, no extra FFT
    return road


def generate_profile(
    seed: np.random.Generator | int | None = 0,
    road_class: str = "C",
    speed_kmh: float = 70.0,
    duration: float = 10.0,
    fs: float = 1000.0,
    *,
    spectrum: RoadSpectrum | None = None,
    coherence: CoherenceSpec | ArrayLike = "ammon",
    compensate: bool = True,
    wheelbase: float = WHEELBASE_DEFAULT,
    track: float = TRACK_DEFAULT,
) -> FourWheelProfile:
    """A four-wheel road as the car drives it: ``duration`` s at ``speed_kmh``, ``fs`` Hz.

    The spatial spacing is dx = V / fs, so every front-wheel sample is a grid point;
    the road holds at least duration V + L metres (no wrap) and at least 1 / n_min.
    """
    spec = _resolve_spectrum(road_class, spectrum)
    v = check_positive("speed_kmh", speed_kmh) / 3.6
    duration = check_positive("duration", duration)
    fs = check_positive("fs", fs)
    wheelbase = check_nonnegative("wheelbase", wheelbase)
    dx = v / fs
    if not 1.0 / (2.0 * dx) > spec.n_max:
        raise ValueError(
            f"fs = {fs:g} Hz is too low at {speed_kmh:g} km/h: dx = V/fs = {dx:g} m is too "
            f"coarse to resolve n_max = {spec.n_max:g} cycles/m; fs must be > "
            f"{2.0 * spec.n_max * v:g} Hz"
        )
    n_t = int(round(duration * fs))
    if n_t < 2:
        raise ValueError(f"duration * fs must give at least 2 samples, got {n_t}")
    offset = int(math.ceil(wheelbase / dx - 1e-9))
    n_needed = max(offset + n_t, int(math.ceil(1.0 / (spec.n_min * dx) - 1e-9)))
    n = scipy.fft.next_fast_len(n_needed, real=True)
    road = generate_road(
        seed,
        road_class=road_class if spectrum is None else None,
        spectrum=spec,
        length_m=n * dx,
        dx=dx,
        coherence=coherence,
        compensate=compensate,
        wheelbase=wheelbase,
        track=track,
    )
    if road.n_samples != n:  # guard against round-off in length_m / dx
        raise RuntimeError("internal error: road length mismatch")
    return road.time_series(v, fs, n_t / fs)

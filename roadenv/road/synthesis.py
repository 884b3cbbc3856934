"""Left/right wheel tracks by inverse FFT with random phases (seed paper, eqs. 3-6, 13-20).

Everything is built in the *spatial* domain: a wheel track is a height profile z(x)
[m] sampled every ``dx`` [m] at ``n_samples`` points; the inverse FFT makes it periodic
with period ``n_samples * dx``. The paper writes the method in time, f = V n (eq. 2);
here f -> n and Delta f -> Delta n, so a road is not tied to one speed.

Spectral amplitudes (eqs. 3-5, spatial form). On the rfft grid n_k = k / (N dx),
Delta n = 1 / (N dx), a one-sided PSD Gd(n_k) is a cosine of variance Gd(n_k) Delta n,
i.e. of amplitude A_k = sqrt(2 Gd Delta n); in numpy's ``irfft`` convention
(x[m] = 1/N sum_k X[k] e^{+j 2 pi k m / N}, Hermitian half implied) that cosine is
X[k] = (N A_k / 2) e^{j phi_k}, so

    |Q_k| = N sqrt(Delta n / 2 * Gd(n_k))  inside [n_min, n_max], 0 outside,  # eq. (4)

which is the paper's eq. (4) with Delta f -> Delta n. The Nyquist bin is never in the
band (we require 1 / (2 dx) > n_max), so the one-sided factor holds for every band bin.
The tracks are the inverse FFT of Q_k = |Q_k| e^{j phi_k} (eqs. 5-6).

Left / right (eqs. 13, 16, 19, 20). The left track is Q1 (eq. 5). The paper's
uncompensated right track Q3 = coh Q1 (eqs. 13, 16) is a linear filter of the left: its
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

Front / rear (eqs. 14, 15, 17). A track delayed by a distance L (the rear wheels, one
wheelbase behind) has the spectrum Q e^{-j 2 pi n_k L} (:func:`delay_factors`), the
paper's e^{-j 2 pi f tau} with f tau = n L (eq. 10: tau = L / V). The geometry of the
four wheels is in :mod:`roadenv.road.profile`.

Batched generation. :func:`generate_lr_tracks_batch` gives every environment its own
``numpy.random.Generator``; it draws each generator's phases in the same order as the
single-road function (left phases, then deficit phases), builds all spectra at once and
runs one batched ``scipy.fft.irfft``. The single-road functions call the same code with
one generator, so row b equals the single-road result bitwise.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.fft
from numpy.typing import ArrayLike, DTypeLike, NDArray

from roadenv._validation import (
    check_choice,
    check_nonnegative,
    check_positive,
    check_positive_int,
)
from roadenv.road.coherence import TRACK_DEFAULT, check_coherence_values, resolve_coherence
from roadenv.road.iso8608 import ISO_CLASSES, RoadSpectrum

#: Fewest rfft bins the band must hold.
MIN_BAND_BINS: int = 4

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


def as_spectrum(spectrum: RoadSpectrum | str) -> RoadSpectrum:
    """The :class:`RoadSpectrum` itself, or the ISO 8608 spectrum of a class letter A..H."""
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


def delay_factors(n: NDArray[np.float64], distance: float) -> NDArray[np.complex128]:
    """e^{-j 2 pi n L}: the spectrum factors that delay a track by a distance L [m].

    The paper's e^{-j 2 pi f tau} (eqs. 14, 15, 17) in space, f tau = n L (eq. 10);
    ``n`` in cycles/m.
    """
    return np.exp(-2j * math.pi * n * distance)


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
            shift = delay_factors(self.n, delay).astype(ctype)  # eqs. (15), (17)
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
    spec = as_spectrum(spectrum)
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
    return generate_lr_tracks_batch(
        [as_generator(rng)],
        spectrum,
        coherence,
        n_samples,
        dx,
        compensate,
        dtype,
        road_class=road_class,
        track=track,
    )[0]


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
    return generate_lr_tracks(rng, spectrum, "none", n_samples, dx, False, dtype)[0]

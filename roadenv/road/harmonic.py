"""Harmonic superposition: the slow, exact reference for the inverse-FFT roads.

The seed paper (section 1) contrasts the IFFT method with Grigoriu's harmonic
superposition (1993, the paper's ref. [10]): a track is a sum of cosines with random
phases evaluated at any distance x [m],

    z_L(x) = sum_i A_i cos(2 pi n_i x + phi_i),  A_i = sqrt(2 Gd(n_i) Delta n),

on ``n_components`` equal cells of the band [n_min, n_max] (midpoints n_i, width
Delta n). A_i is the cosine amplitude behind eq. (4) (there |Q_k| = N A_k / 2). The
right track is built as in :mod:`roadenv.road.synthesis`: coh_i A_i cos(.. + phi_i)
(eq. 16) plus, with the compensation of eq. (20), sqrt(1 - coh_i^2) A_i cos(.. + psi_i)
on new phases. It is not periodic in N dx and costs ~ len(x) * n_components cosines;
the tests and ``benchmarks/bench_road.py`` use it to check the IFFT tracks' spectra
and coherence and to time them.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from roadenv._validation import check_finite_array, check_positive_int
from roadenv.road.coherence import TRACK_DEFAULT, resolve_coherence
from roadenv.road.iso8608 import RoadSpectrum
from roadenv.road.synthesis import CoherenceSpec, as_generator, as_spectrum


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
    spec = as_spectrum(spectrum)
    xs = check_finite_array("x", x).ravel()
    chunk = check_positive_int("chunk", chunk)
    n, width = harmonic_frequencies(spec, n_components)
    cls = spec.road_class if road_class is None else road_class
    coh_fn = resolve_coherence(coherence, cls, track, waviness=spec.waviness, n_check=n)
    coh = coh_fn(n)
    gen = as_generator(rng)
    amp = np.sqrt(2.0 * spec.spatial_psd(n) * width)  # cosine amplitude of eq. (4)
    phi = 2.0 * math.pi * gen.random(n.size)
    left = amp * np.exp(1j * phi)  # eq. (5)
    right = coh * left  # eq. (16)
    if compensate:  # eq. (20)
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

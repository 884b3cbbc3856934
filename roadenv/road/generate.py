"""Generated four-wheel roads: the synthesis of eqs. (3)-(20) packed into road containers.

:func:`generate_road` draws one left/right pair and its wheelbase-delayed copy from a
single spectrum build (:mod:`roadenv.road.synthesis`: eqs. 3-6, 13-20, the delay of
eqs. 15 and 17 applied in the spectrum) and returns the periodic
:class:`~roadenv.road.profile.FourWheelRoad`, its delayed-track cache already filled.
:func:`generate_profile` picks the grid for a drive at speed V sampled at fs
(dx = V / fs, eq. 2: f = V n), so every front-wheel sample falls on a grid point, and
returns the :class:`~roadenv.road.profile.FourWheelProfile` the car feels.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft
from numpy.typing import ArrayLike

from roadenv._validation import check_nonnegative, check_positive
from roadenv.road.coherence import TRACK_DEFAULT
from roadenv.road.iso8608 import RoadSpectrum, iso_class
from roadenv.road.profile import WHEELBASE_DEFAULT, FourWheelProfile, FourWheelRoad
from roadenv.road.synthesis import CoherenceSpec, as_generator, prepare_lr_synthesis


def _resolve_spectrum(road_class: str | None, spectrum: RoadSpectrum | None) -> RoadSpectrum:
    if spectrum is not None:
        if not isinstance(spectrum, RoadSpectrum):
            raise ValueError(f"spectrum must be a RoadSpectrum, got {spectrum!r}")
        return spectrum
    return RoadSpectrum.from_class(road_class or "C")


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
        road_class = iso_class(road_class)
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

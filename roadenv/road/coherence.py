"""Left/right coherence of two parallel wheel tracks (seed paper, section 4, eqs. 7-8).

The coherence here is the paper's eq. (7), *not squared*:

    coh(n) = |Gxy(n)| / sqrt(Gxx(n) Gyy(n))  in [0, 1].                    # eq. (7)

Ammon's form (eq. 8) ``coh(n, B) = [1 + (n B^eps / n_q)^delta]^-q`` is used with the
parameter set of Project Chrono (``projectchrono/chrono``,
``src/chrono_vehicle/terrain/RandomSurfaceTerrain.cpp``, R. Gericke), which writes it
in angular spatial frequency Omega = 2 pi n [rad/m] and track width B [m]:

    coh(Omega) = [1 + (Omega B^a / Omega_p)^w]^-p,

with w the waviness of the road's PSD. The paper gives no values; these are the only
published per-class set we know of. Classes A-E were fitted to measurements;
**F, G and H have no measured set, and use class E's values** (the roughest measured
one). Only the *values* are taken from Chrono, not its synthesis: Chrono's phase
blending of the two tracks does not reproduce this target cross-spectrum.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from roadenv._validation import check_choice, check_in_range, check_positive
from roadenv.road.iso8608 import ISO_CLASSES, N_MAX_DEFAULT, N_MIN_DEFAULT

#: A coherence function: spatial frequency n [cycles/m] -> coh(n) in [0, 1].
CoherenceFn = Callable[[NDArray[np.float64]], NDArray[np.float64]]

#: Ammon/Chrono parameters (Omega_p [rad/m], p [-], a [-]) per ISO class.
#: A-E measured; F-H copy E (no measured set exists).
AMMON_PARAMETERS: dict[str, tuple[float, float, float]] = {
    "A": (8.5, 3.5, 1.0),
    "B": (5.3, 2.2, 1.0),
    "C": (3.0, 1.3, 1.0),
    "D": (1.6, 0.8, 1.0),
    "E": (0.8, 0.5, 1.0),
    "F": (0.8, 0.5, 1.0),
    "G": (0.8, 0.5, 1.0),
    "H": (0.8, 0.5, 1.0),
}

#: Names accepted by :func:`resolve_coherence`.
COHERENCE_MODELS: tuple[str, ...] = ("ammon", "isotropic", "none", "full")

#: Default track width B [m] (paper Table 1, w = 1.610 m is the full track).
TRACK_DEFAULT: float = 1.61


def ammon_coherence(
    n: ArrayLike, road_class: str = "C", track: float = TRACK_DEFAULT, waviness: float = 2.0
) -> NDArray[np.float64]:
    """Ammon's coherence, eq. (8), with Chrono's parameters for ``road_class``.

    Args:
        n: spatial frequency [cycles/m].
        road_class: ISO 8608 class A..H (F-H use E's parameters).
        track: track width B [m].
        waviness: PSD waviness w, the exponent of the form [-].

    Returns:
        coh(n) in [0, 1], same shape as ``n``.
    """
    c = check_choice("road_class", road_class, ISO_CLASSES)
    b = check_positive("track", track)
    w = check_in_range("waviness", waviness, 0.0, 5.0, lo_open=True)
    omega_p, p, a = AMMON_PARAMETERS[c]
    omega = 2.0 * math.pi * np.abs(np.asarray(n, dtype=np.float64))
    return (1.0 + (omega * b**a / omega_p) ** w) ** (-p)  # eq. (8), Omega form


def isotropic_coherence(n: ArrayLike, track: float = TRACK_DEFAULT) -> NDArray[np.float64]:
    """Coherence of an isotropic surface with waviness 2 (Dodds & Robson 1973).

    coh = x K1(x) with x = 2 pi n B (K1: modified Bessel function of the second kind);
    coh -> 1 as n -> 0.
    """
    from scipy.special import k1

    b = check_positive("track", track)
    x = 2.0 * math.pi * np.abs(np.asarray(n, dtype=np.float64)) * b
    out = np.ones_like(x)
    pos = x > 0
    out[pos] = x[pos] * k1(x[pos])
    return out


def check_coherence_values(values: ArrayLike, shape: tuple[int, ...] | None = None) -> NDArray:
    """Return ``values`` as float64, or raise ValueError naming ``coherence`` and [0, 1]."""
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"coherence must return numbers in [0, 1], got {values!r}") from exc
    if shape is not None:
        try:
            arr = np.broadcast_to(arr, shape)
        except ValueError as exc:
            raise ValueError(
                f"coherence must return an array of shape {shape}, got shape {arr.shape}"
            ) from exc
    bad = ~np.isfinite(arr) | (arr < 0.0) | (arr > 1.0)
    if np.any(bad):
        i = int(np.flatnonzero(bad.ravel())[0])
        raise ValueError(
            f"coherence must be in [0, 1] and finite; {int(bad.sum())} bad value(s), "
            f"first {arr.ravel()[i]!r}"
        )
    return arr


def resolve_coherence(
    model: str | float | Callable[[NDArray[np.float64]], ArrayLike],
    road_class: str = "C",
    track: float = TRACK_DEFAULT,
    *,
    waviness: float = 2.0,
    n_check: ArrayLike | None = None,
) -> CoherenceFn:
    """Turn a coherence specification into a checked function coh(n), n in cycles/m.

    Args:
        model: ``"ammon"`` (eq. 8 with :data:`AMMON_PARAMETERS`), ``"isotropic"``,
            ``"none"`` (coh = 0: independent tracks), ``"full"`` (coh = 1: identical
            tracks), a constant in [0, 1], or a callable coh(n) returning values in [0, 1].
        road_class: ISO class for ``"ammon"``.
        track: track width B [m] (``"ammon"``, ``"isotropic"``).
        waviness: PSD waviness w (``"ammon"``).
        n_check: spatial frequencies [cycles/m] on which a callable is validated once
            here (default: 256 log-spaced points over 0.011-2.83 cycles/m).

    Returns:
        A function of n [cycles/m] returning float64 values in [0, 1]; every call
        re-checks the range (cheap) and raises ValueError naming ``coherence``.
    """
    if isinstance(model, str):
        m = check_choice("coherence", model, COHERENCE_MODELS)
        if m == "ammon":
            c = check_choice("road_class", road_class, ISO_CLASSES)
            b = check_positive("track", track)
            w = check_in_range("waviness", waviness, 0.0, 5.0, lo_open=True)
            return lambda n: ammon_coherence(n, c, b, w)
        if m == "isotropic":
            b = check_positive("track", track)
            return lambda n: isotropic_coherence(n, b)
        const = 0.0 if m == "none" else 1.0
        return lambda n: np.full(np.shape(n), const, dtype=np.float64)
    if callable(model):
        user = model

        def checked(n: NDArray[np.float64]) -> NDArray[np.float64]:
            n = np.asarray(n, dtype=np.float64)
            return np.array(check_coherence_values(user(n), n.shape), dtype=np.float64)

        grid = (
            np.geomspace(N_MIN_DEFAULT, N_MAX_DEFAULT, 256)
            if n_check is None
            else np.asarray(n_check, dtype=np.float64)
        )
        checked(grid)  # validate once, before any generation
        return checked
    if isinstance(model, (int, float, np.floating, np.integer)) and not isinstance(model, bool):
        const = check_in_range("coherence", model, 0.0, 1.0)
        return lambda n: np.full(np.shape(n), const, dtype=np.float64)
    raise ValueError(
        f"coherence must be one of {', '.join(COHERENCE_MODELS)}, a number in [0, 1] or a "
        f"callable coh(n) with values in [0, 1]; got {model!r}"
    )

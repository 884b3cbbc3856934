"""International Roughness Index by Sayers' golden car (Sayers 1995, ASTM E1926).

A quarter car per unit sprung mass (k1 = 653 s^-2 tyre, k2 = 63.3 s^-2 suspension,
c = 6.0 s^-1 damper, mu = 0.15 unsprung/sprung mass ratio) runs at 80 km/h over
the profile. With states x = [z_s, dz_s, z_u, dz_u]:

    dx/dt = A x + B y,
    A = [[0, 1, 0, 0], [-k2, -c, k2, c], [0, 0, 0, 1],
         [k2/mu, c/mu, -(k1+k2)/mu, -c/mu]],   B = [0, 0, 0, k1/mu],

and IRI = mean |dz_s - dz_u| / V (m/m; reported x 1000 in m/km).

Implementation (Sayers' algorithm): the input is the profile *slope* smoothed by a
250 mm moving average, u_i = (y[i + k] - y[i]) / (k dx), k = max(1, round(0.25 / dx)),
held constant over each step dt = dx / V. Fed with the slope, the same linear system
has states x / V' in "slope" units, so |x1 - x3| is already |dz_s - dz_u| / V.
Each step is the exact (zero-order-hold) discretisation x <- Ad x + Bd u_i with
Ad = expm(A dt), Bd = int_0^dt expm(A s) B ds (via ``scipy.linalg.expm`` of the
augmented matrix). The state starts at x1 = x3 = slope of the first 11 m, x2 = x4 = 0.
The recursion is run in the modal coordinates of Ad with ``scipy.signal.lfilter``
(exactly the same recursion, in C instead of a Python loop).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from roadenv._validation import check_finite_array, check_positive

#: Golden-car parameters (per unit sprung mass).
K1: float = 653.0  # tyre stiffness / sprung mass [1/s^2]
K2: float = 63.3  # suspension stiffness / sprung mass [1/s^2]
C_DAMP: float = 6.0  # damping / sprung mass [1/s]
MU: float = 0.15  # unsprung / sprung mass [-]
#: Standard simulation speed [km/h].
IRI_SPEED_KMH: float = 80.0
#: Moving-average base length [m].
BASE_LENGTH: float = 0.25
#: Length over which the initial slope is taken [m].
INIT_LENGTH: float = 11.0


def golden_car_matrices() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Continuous-time (A, B) of the golden car, state [z_s, dz_s, z_u, dz_u]."""
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-K2, -C_DAMP, K2, C_DAMP],
            [0.0, 0.0, 0.0, 1.0],
            [K2 / MU, C_DAMP / MU, -(K1 + K2) / MU, -C_DAMP / MU],
        ]
    )
    b = np.array([0.0, 0.0, 0.0, K1 / MU])
    return a, b


def golden_car_discrete(dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact zero-order-hold discretisation (Ad, Bd) over one step dt [s]."""
    dt = check_positive("dt", dt)
    a, b = golden_car_matrices()
    m = np.zeros((5, 5))
    m[:4, :4] = a * dt
    m[:4, 4] = b * dt
    e = scipy.linalg.expm(m)
    return e[:4, :4], e[:4, 4]


def golden_car_response(f: ArrayLike) -> NDArray[np.complex128]:
    """Frequency response from profile slope to x1 - x3 (= (dz_s - dz_u) / V) at f [Hz]."""
    a, b = golden_car_matrices()
    f = np.atleast_1d(np.asarray(f, dtype=np.float64))
    c = np.array([1.0, 0.0, -1.0, 0.0])
    out = np.empty(f.shape, dtype=np.complex128)
    for i, fi in enumerate(f.ravel()):
        out.flat[i] = c @ np.linalg.solve(2j * math.pi * fi * np.eye(4) - a, b)
    return out


def iri(z: ArrayLike, dx: float, *, speed_kmh: float = IRI_SPEED_KMH) -> float:
    """IRI of one longitudinal profile [m/km].

    Args:
        z: profile heights [m], uniformly spaced.
        dx: sample spacing [m].
        speed_kmh: simulation speed [km/h] (80 by definition of the IRI).

    Raises:
        ValueError: if the profile is shorter than the 11 m initialisation length
            plus one base length, or holds NaN / inf.
    """
    y = check_finite_array("z", z)
    if y.ndim != 1:
        raise ValueError(f"z must be a 1-D profile, got shape {y.shape}")
    dx = check_positive("dx", dx)
    v = check_positive("speed_kmh", speed_kmh) / 3.6
    k = max(1, int(round(BASE_LENGTH / dx)))
    i11 = max(1, int(round(INIT_LENGTH / dx)))
    if y.size <= max(i11, k) + 1:
        raise ValueError(
            f"z must span more than {INIT_LENGTH:g} m plus one {BASE_LENGTH:g} m base "
            f"({max(i11, k) + 2} samples at dx = {dx:g} m), got {y.size} samples"
        )
    u = (y[k:] - y[:-k]) / (k * dx)  # 250 mm moving average of the slope
    x0 = np.array([1.0, 0.0, 1.0, 0.0]) * (y[i11] - y[0]) / (i11 * dx)  # slope over 11 m
    ad, bd = golden_car_discrete(dx / v)
    lam, vec = np.linalg.eig(ad)
    w = np.linalg.inv(vec)
    g = w @ bd
    q0 = w @ x0
    c = np.array([1.0, 0.0, -1.0, 0.0]) @ vec
    r = np.zeros(u.size, dtype=np.complex128)
    for m in range(4):  # modal form of x_{i+1} = Ad x_i + Bd u_i
        s, _ = scipy.signal.lfilter([g[m]], [1.0, -lam[m]], u, zi=[lam[m] * q0[m]])
        r += c[m] * s
    return float(1000.0 * np.mean(np.abs(r.real)))


def iri_from_class_estimate(gd_n0: float) -> float:
    """IRI [m/km] ~ 0.554 sqrt(Gd(n0) in 1e-6 m^3) (Kropac & Mucka 2004, w = 2)."""
    return 0.554 * math.sqrt(check_positive("gd_n0", gd_n0) / 1e-6)

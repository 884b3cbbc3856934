"""Road heights under the wheels from a periodic two-track road buffer, compiled with numba.

The environment keeps each episode's road as two periodic tracks (left, right) of
samples every ``dx`` metres. Between samples the height is interpolated linearly, and
a distance outside the buffer wraps around (the road repeats), which is what puts the
rear wheels, one wheelbase behind the front axle, on the end of the buffer at the
start of an episode. The rear wheels run on the front wheels' tracks one wheelbase L
back, ``z_rear(x) = z_front(x - L)`` (the seed paper's delay ``tau = L / V``, eqs. 9-10,
written in distance), so the four heights are those of
:class:`roadenv.road.generate.FourWheelRoad` with ``rear_delay="linear"`` on a periodic
road.

These are the only implementation of the lookup: the env's step and reset kernels and
its renderer call them.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def track_at(track, dx, x):  # type: ignore[no-untyped-def]
    """Height of a periodic track (samples every dx metres) at distance x [m].

    Linear interpolation between the samples around x; x outside [0, n dx) wraps.
    """
    n = track.shape[0]
    u = x / dx
    k = math.floor(u)
    f = u - k
    i0 = int(k)
    if i0 < 0 or i0 >= n:  # the rear wheels at the start, the preview near the end
        i0 %= n
    i1 = i0 + 1
    if i1 == n:
        i1 = 0
    return (1.0 - f) * track[i0] + f * track[i1]


@nb.njit(cache=True, inline="always")
def wheel_heights(road, dx, x_front, wheelbase):  # type: ignore[no-untyped-def]
    """Road under (FL, FR, RL, RR) with the front axle at x_front [m], as a tuple.

    ``road`` (2, n) holds the left and right tracks; the rear wheels see the same
    tracks ``wheelbase`` metres back.
    """
    x_rear = x_front - wheelbase
    return (
        track_at(road[0], dx, x_front),
        track_at(road[1], dx, x_front),
        track_at(road[0], dx, x_rear),
        track_at(road[1], dx, x_rear),
    )


@nb.njit(cache=True)
def track_profile(track, dx, x):  # type: ignore[no-untyped-def]
    """:func:`track_at` at every distance of the 1-D array x [m] (float64 array)."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = track_at(track, dx, x[i])
    return out

"""A measured road made periodic: it repeats with a smooth joint (raised-cosine cross-fade).

A measured road (a .crg scan, a two-track CSV) has an end, and its end is not at the
height or slope of its start. An environment whose episodes can be longer than the
road, or start anywhere on it, drives it as a loop; joined end to start as it is, the
loop would have a step (and a kink) at the joint that no real road has.

:func:`loop_road` makes the loop smooth. With the N samples z[0..N-1] of a track (every
dx metres) and a joint of m = round(joint / dx) samples, the loop has M = N - m samples
(period P = M dx):

    p[k] = w_k z[k] + (1 - w_k) z[M + k],   w_k = (1 - cos(pi k / m)) / 2,   0 <= k < m
    p[k] = z[k],                                                              m <= k < M

The last m samples of the road are cross-faded into its first m with a raised-cosine
(Hann) weight. Across the wrap the loop reads ... z[M-2], z[M-1], z[M], z[M+1] ..., the
road as measured, so nothing changes there. At the other end of the fade it reads
z[m-1] (weighted by 1 - (pi / 2m)^2 or more), z[m], z[m+1] .... The weight w rises
from 0 to 1 with zero slope at both ends, so the loop keeps the height and the slope
of the road where the fade starts and where it ends. Inside it the slope is
p' = w a' + (1 - w) b' + w' (a - b) with a = z(s), b = z(s + P) and
|w'| <= pi / (2 joint). A road whose two ends differ by Delta gets at most
pi Delta / (2 joint) of extra slope, spread over the joint. Every sample of the road
is used; nothing is added to it.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from roadenv._validation import check_positive
from roadenv.road.profile import FourWheelRoad


def joint_samples(joint: float, dx: float) -> int:
    """Samples m = round(joint / dx) of a joint ``joint`` metres long on a grid of ``dx``.

    Raises:
        ValueError: the joint is not a number > 0 or spans fewer than 2 samples (a fade
            over one sample is a jump).
    """
    joint = check_positive("joint", joint)
    dx = check_positive("dx", dx)
    m = int(round(joint / dx))
    if m < 2:
        raise ValueError(f"joint must span at least 2 samples (>= {1.5 * dx:g} m), got {joint:g} m")
    return m


def joint_weights(m: int) -> NDArray[np.float64]:
    """The raised-cosine weights w_k = (1 - cos(pi k / m)) / 2 of the start, k = 0..m-1."""
    return 0.5 * (1.0 - np.cos(math.pi * np.arange(m, dtype=np.float64) / m))


def loop_track(z: NDArray[np.float64], m: int) -> NDArray[np.float64]:
    """One track made periodic: its last ``m`` samples cross-faded into its first ``m``.

    Args:
        z: the N samples of the track [m], N >= 2 m + 1.
        m: samples of the joint, >= 2.

    Returns:
        The M = N - m samples of one period (see the module docstring).
    """
    n = z.shape[0]
    mm = n - m
    out = np.array(z[:mm], dtype=np.float64)
    w = joint_weights(m)
    out[:m] = w * z[:m] + (1.0 - w) * z[mm : mm + m]
    return out


def loop_road(road: FourWheelRoad, joint: float) -> FourWheelRoad:
    """A periodic road that repeats ``road`` with a smooth joint ``joint`` metres long.

    A periodic road is returned as it is (it already joins itself). A measured one
    becomes the periodic road of period (N - m) dx of the module docstring, starting
    at the road's x0, with its rear wheels read on the same tracks one wheelbase back
    (``rear_delay="linear"``, as the env's lookup does).

    Args:
        road: a :class:`~roadenv.road.FourWheelRoad`.
        joint: length of the cross-fade [m], > 0; rounded to whole samples of
            ``road.dx``.

    Raises:
        ValueError: a bad joint, or a road too short for it: the road must be at least
            twice the joint (plus one sample) long, so that the samples faded in and
            the ones faded out are distinct.
    """
    if not isinstance(road, FourWheelRoad):
        raise TypeError(f"road must be a FourWheelRoad, got {type(road).__name__}")
    m = joint_samples(joint, road.dx)
    if road.periodic:
        return road
    n = road.n_samples
    if n < 2 * m + 1:
        raise ValueError(
            f"the road is {road.x_end - road.x0:g} m long ({n} samples every {road.dx:g} m), "
            f"too short for a joint of {joint:g} m ({m} samples): it must be at least "
            f"{2 * m * road.dx:g} m long"
        )
    return replace(
        road,
        left=loop_track(road.left, m),
        right=loop_track(road.right, m),
        periodic=True,
        rear_delay="linear",
    )

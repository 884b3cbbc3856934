"""The semi-active damper's command map: normalised action in [-1, 1] <-> coefficient [N s/m].

The one home of the linear map every layer uses (the env kernel, :class:`RideCore`,
the controllers)::

    c = c_min + (a + 1) / 2 (c_max - c_min),   a clipped to [-1, 1]

and of its inverse ``a = 2 (c - c_min) / (c_max - c_min) - 1``. ``c_min < c_max`` is
guaranteed by :class:`roadenv.vehicle.params.VehicleParams`, so the inverse never
divides by zero.

The functions are plain arithmetic on ``np.minimum`` / ``np.maximum``: they take numpy
arrays or scalars of any shape (the result keeps numpy's type promotion: a float32
action gives float32 coefficients) and compile unchanged inside numba kernels.
:data:`action_to_damping_kernel` and :data:`normalised_damping_kernel` are the numba
builds of the same functions, inlined into the caller (``inline="always"``).
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np


def action_to_damping(action: Any, c_min: float, c_max: float) -> Any:
    """Coefficient [N s/m] commanded by ``action``: ``c_min + (a + 1)/2 (c_max - c_min)``.

    ``action`` is clipped to [-1, 1] first, so the result lies in [c_min, c_max].
    NaN stays NaN (the env refuses non-finite actions before calling this).
    """
    return c_min + 0.5 * (np.minimum(np.maximum(action, -1.0), 1.0) + 1.0) * (c_max - c_min)


def normalised_damping(damping: Any, c_min: float, c_max: float) -> Any:
    """``2 (c - c_min) / (c_max - c_min) - 1``: -1 at c_min, +1 at c_max, not clipped.

    The damper state of the observation (a coefficient outside the range, such as a
    passive setting outside [c_min, c_max] at reset, maps outside [-1, 1]).
    """
    return 2.0 * (damping - c_min) / (c_max - c_min) - 1.0


def damping_to_action(damping: Any, c_min: float, c_max: float) -> Any:
    """The action that commands ``damping`` [N s/m]: :func:`normalised_damping` clipped to
    [-1, 1] (a coefficient outside [c_min, c_max] gives the nearest end).

    ``action_to_damping(damping_to_action(c))`` returns ``c`` for c in [c_min, c_max] up to
    rounding.
    """
    return np.minimum(np.maximum(normalised_damping(damping, c_min, c_max), -1.0), 1.0)


#: :func:`action_to_damping` compiled for numba kernels (inlined where it is called).
action_to_damping_kernel = nb.njit(inline="always")(action_to_damping)
#: :func:`normalised_damping` compiled for numba kernels (inlined where it is called).
normalised_damping_kernel = nb.njit(inline="always")(normalised_damping)

"""The semi-active damper's command map: a normalised action in [-1, 1] <-> a coefficient.

``c = c_min + (a + 1) / 2 (c_max - c_min)`` with ``a`` clipped to [-1, 1], and its inverse
(clipped to the range). Written with ``np.minimum``/``np.maximum`` so one source serves
numpy arrays, Python floats and the numba kernels.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def action_to_damping(action: Any, c_min: float, c_max: float) -> Any:
    """The coefficient [N s/m] an action in [-1, 1] commands (clipped to the box)."""
    a = np.minimum(np.maximum(action, -1.0), 1.0)
    return c_min + 0.5 * (a + 1.0) * (c_max - c_min)


def damping_to_action(damping: Any, c_min: float, c_max: float) -> Any:
    """The normalised action that commands ``damping`` [N s/m] (the nearest end outside)."""
    if c_max <= c_min:
        return 0.0 * np.asarray(damping, dtype=np.float64)
    a = 2.0 * (np.asarray(damping, dtype=np.float64) - c_min) / (c_max - c_min) - 1.0
    return np.minimum(np.maximum(a, -1.0), 1.0)

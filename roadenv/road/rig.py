"""Four-poster rig input: the four wheel heights against time, with no distance.

A rig drives each wheel pan with its own actuator, so its input is four height
signals FL, FR, RL, RR against time and nothing else: no speed, no road, no
wheelbase delay (the rear signals are whatever the rig plays). :class:`RigInput`
holds such a signal; :func:`roadenv.road.io.load_road` returns one for a file with
the columns ``t,FL,FR,RL,RR`` and no ``x``. :func:`roadenv.vehicle.simulate.simulate`
takes it like a :class:`~roadenv.road.FourWheelProfile` (it reads only ``t`` and
``heights``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from roadenv._validation import check_choice, check_finite_array
from roadenv.road import WHEELS


@dataclass(frozen=True, eq=False)
class RigInput:
    """Wheel heights of a four-poster rig against time.

    Attributes:
        t: time [s], strictly increasing, shape (N,), N >= 2.
        heights: height under each wheel [m], shape (4, N), order FL, FR, RL, RR.
    """

    t: NDArray[np.float64]
    heights: NDArray[np.float64]

    def __post_init__(self) -> None:
        t = check_finite_array("t", self.t).copy()
        h = check_finite_array("heights", self.heights).copy()
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"t must be a 1-D array of >= 2 samples, got shape {t.shape}")
        if not np.all(np.diff(t) > 0):
            raise ValueError("t must be strictly increasing")
        if h.shape != (4, t.size):
            raise ValueError(
                f"heights must have shape (4, {t.size}) (FL, FR, RL, RR), got {h.shape}"
            )
        for name, value in (("t", t), ("heights", h)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def n_samples(self) -> int:
        """Number of time samples."""
        return int(self.t.size)

    @property
    def fs(self) -> float:
        """Sampling frequency [Hz] (from the mean step)."""
        return float((self.t.size - 1) / (self.t[-1] - self.t[0]))

    @property
    def duration(self) -> float:
        """t[-1] - t[0] [s]."""
        return float(self.t[-1] - self.t[0])

    def wheel(self, name: str) -> NDArray[np.float64]:
        """Height under wheel ``name`` (FL, FR, RL, RR) [m]."""
        return self.heights[WHEELS.index(check_choice("wheel", name, WHEELS))]

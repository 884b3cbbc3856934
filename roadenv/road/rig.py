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

from roadenv._validation import check_choice
from roadenv.road.profile import WHEELS, TimeSeries, check_wheel_inputs


@dataclass(frozen=True, eq=False)
class RigInput(TimeSeries):
    """Wheel heights of a four-poster rig against time.

    Attributes:
        t: time [s], strictly increasing, shape (N,), N >= 2.
        heights: height under each wheel [m], shape (4, N), order FL, FR, RL, RR.
    """

    t: NDArray[np.float64]
    heights: NDArray[np.float64]

    def __post_init__(self) -> None:
        t, h = check_wheel_inputs(self.t, self.heights)
        for name, value in (("t", t.copy()), ("heights", h.copy())):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def wheel(self, name: str) -> NDArray[np.float64]:
        """Height under wheel ``name`` (FL, FR, RL, RR) [m]."""
        return self.heights[WHEELS.index(check_choice("wheel", name, WHEELS))]

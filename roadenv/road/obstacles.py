"""Discrete obstacles on top of a four-wheel road: bump, speed hump, pothole, step.

Each obstacle is a closed-form height profile h(s) of the distance s = x - position
past its leading edge, added to the left track, the right track or both:

============ ===================================== ======================================
kind         h(s) [m]                              support
============ ===================================== ======================================
``bump``     H sin(pi s / l)  (half sine)          0 <= s <= l, zero elsewhere
``hump``     H / 2 (1 - cos(2 pi s / l))  (cosine) 0 <= s <= l, zero elsewhere
``pothole``  -D  (rectangular, vertical walls)     0 <= s < l, zero elsewhere; one side
``step``     H min(s / l, 1)  (l = 0: H)           s >= 0 (the road stays H higher)
============ ===================================== ======================================

H is ``height`` (bump and hump > 0, step either sign, not 0), D the pothole's
``height`` read as a depth (> 0, the surface goes down), l is ``length`` (> 0; a
step's ramp may be 0 for a sharp joint). A pothole lies on one side only
(``side="left"`` or ``"right"``); the others default to both tracks.

The obstacles live on the tracks, not on the wheels: :func:`add_obstacles` samples
them on a :class:`~roadenv.road.FourWheelRoad`'s grid, and the rear wheels, which
read the same tracks one wheelbase L behind (eqs. 15, 17 of the seed paper), meet
each obstacle L later (L / V later in time). :func:`obstacle_tracks` gives the
(2, N) left/right heights at any distances, for a caller that keeps its own track
buffers. :func:`add_obstacles_to_profile` adds them to a time profile, at x under
the front wheels and x - L under the rear ones. A point-contact tyre does not
bridge a pothole or round off a step: the wheel input has the profile as defined.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from roadenv._validation import (
    check_choice,
    check_finite,
    check_finite_array,
    check_nonnegative,
)
from roadenv.road import FourWheelProfile, FourWheelRoad

#: Obstacle kinds.
OBSTACLE_KINDS: tuple[str, ...] = ("bump", "hump", "pothole", "step")
#: Tracks an obstacle lies on.
SIDES: tuple[str, ...] = ("both", "left", "right")


@dataclass(frozen=True)
class Obstacle:
    """One discrete obstacle across the road or on one track.

    Attributes:
        kind: ``"bump"`` (half sine), ``"hump"`` (cosine speed hump), ``"pothole"``
            (rectangular, one side) or ``"step"`` (transverse joint).
        position: distance of the leading edge along the road [m].
        height: bump / hump height (> 0), step height (either sign, not 0), or the
            pothole's depth (> 0; the surface goes down by it) [m].
        length: bump / hump / pothole length (> 0), or the step's ramp (>= 0) [m].
        side: ``"both"``, ``"left"`` or ``"right"``; a pothole must be on one side.
    """

    kind: str
    position: float
    height: float
    length: float
    side: str = "both"

    def __post_init__(self) -> None:
        kind = check_choice("kind", self.kind, OBSTACLE_KINDS)
        side = check_choice("side", self.side, SIDES)
        position = check_finite("position", self.position)
        height = check_finite("height", self.height)
        length = check_nonnegative("length", self.length)
        if kind == "pothole" and side == "both":
            raise ValueError('a pothole lies on one side: side must be "left" or "right"')
        if kind == "step":
            if height == 0.0:
                raise ValueError("height of a step must be non-zero [m] (negative: a step down)")
        else:
            if not height > 0.0:
                what = "depth" if kind == "pothole" else "height"
                raise ValueError(f"height ({what}) of a {kind} must be > 0 m, got {height!r}")
            if not length > 0.0:
                raise ValueError(f"length of a {kind} must be > 0 m, got {length!r}")
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "side", side)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "height", height)
        object.__setattr__(self, "length", length)

    @property
    def end(self) -> float:
        """Distance of the trailing edge [m] (the end of a step's ramp)."""
        return self.position + self.length

    def profile(self, x: ArrayLike) -> NDArray[np.float64]:
        """Height h(x - position) of the obstacle on the track(s) it lies on [m].

        Args:
            x: distances along the road [m], any shape.

        Returns:
            The closed form of the module table, the shape of ``x``.
        """
        s = check_finite_array("x", x) - self.position
        h, ell = self.height, self.length
        inside = (s >= 0.0) & (s <= ell)
        if self.kind == "bump":
            return np.where(inside, h * np.sin(math.pi * s / ell), 0.0)
        if self.kind == "hump":
            return np.where(inside, 0.5 * h * (1.0 - np.cos(2.0 * math.pi * s / ell)), 0.0)
        if self.kind == "pothole":
            return np.where((s >= 0.0) & (s < ell), -h, 0.0)
        if ell == 0.0:  # step: a sharp joint
            return np.where(s >= 0.0, h, 0.0)
        return h * np.clip(s / ell, 0.0, 1.0)

    def tracks(self, x: ArrayLike) -> NDArray[np.float64]:
        """Heights on the left and right tracks, shape (2, *x.shape) [m]."""
        z = self.profile(x)
        out = np.zeros((2, *z.shape))
        if self.side != "right":
            out[0] = z
        if self.side != "left":
            out[1] = z
        return out


def check_obstacles(obstacles: Iterable[Obstacle]) -> tuple[Obstacle, ...]:
    """Return ``obstacles`` as a tuple, or raise TypeError if one is not an Obstacle."""
    if isinstance(obstacles, Obstacle):
        obstacles = (obstacles,)
    out = tuple(obstacles)
    for i, ob in enumerate(out):
        if not isinstance(ob, Obstacle):
            raise TypeError(f"obstacles[{i}] must be an Obstacle, got {type(ob).__name__}")
    return out


def obstacle_tracks(x: ArrayLike, obstacles: Iterable[Obstacle]) -> NDArray[np.float64]:
    """Sum of the obstacles on the left and right tracks at distances ``x``, (2, *x.shape) [m]."""
    obs = check_obstacles(obstacles)
    xa = check_finite_array("x", x)
    out = np.zeros((2, *xa.shape))
    for ob in obs:
        out += ob.tracks(xa)
    return out


def _check_on_stretch(obs: Sequence[Obstacle], lo: float, hi: float, what: str) -> None:
    for i, ob in enumerate(obs):
        end = ob.position if ob.kind == "step" else ob.end
        if ob.position < lo - 1e-9 or end > hi + 1e-9:
            raise ValueError(
                f"obstacles[{i}] ({ob.kind} from {ob.position:g} to {end:g} m) must lie on "
                f"{what} [{lo:g}, {hi:g}] m"
            )


def add_obstacles(road: FourWheelRoad, obstacles: Iterable[Obstacle]) -> FourWheelRoad:
    """The road with the obstacles added to its left/right tracks at its grid points.

    The rear wheels read the same tracks one wheelbase back, so they meet every
    obstacle L later. The new road interpolates the rear wheels linearly on the
    tracks (``rear_delay="linear"``, as the env does): a band-limited shift would
    ring at a pothole's walls or a step. Its targets stay those of the random part.

    Args:
        road: a :class:`~roadenv.road.FourWheelRoad` (generated or measured).
        obstacles: :class:`Obstacle` objects, each lying on the road
            (``road.x0 <= position`` and ``end <= road.x_end``; a step's position only).
    """
    if not isinstance(road, FourWheelRoad):
        raise TypeError(f"road must be a FourWheelRoad, got {type(road).__name__}")
    obs = check_obstacles(obstacles)
    _check_on_stretch(obs, road.x0, road.x_end, "the road")
    extra = obstacle_tracks(road.x, obs)
    return replace(
        road, left=road.left + extra[0], right=road.right + extra[1], rear_delay="linear"
    )


def add_obstacles_to_profile(
    profile: FourWheelProfile, obstacles: Iterable[Obstacle], wheelbase: float
) -> FourWheelProfile:
    """The time profile with the obstacles under each wheel: x at the front, x - L at the rear.

    Every sample gets the closed form at the wheel's own position (no interpolation).

    Args:
        profile: a :class:`~roadenv.road.FourWheelProfile` (x: front-axle distance).
        obstacles: :class:`Obstacle` objects, each starting where a wheel passes,
            in [x[0] - L, x[-1]].
        wheelbase: L [m] of the car the profile was built for.
    """
    if not isinstance(profile, FourWheelProfile):
        raise TypeError(f"profile must be a FourWheelProfile, got {type(profile).__name__}")
    obs = check_obstacles(obstacles)
    wheelbase = check_nonnegative("wheelbase", wheelbase)
    lo, hi = float(profile.x[0]) - wheelbase, float(profile.x[-1])
    for i, ob in enumerate(obs):
        if not lo - 1e-9 <= ob.position <= hi + 1e-9:
            raise ValueError(
                f"obstacles[{i}] ({ob.kind} at {ob.position:g} m) must start where a wheel "
                f"passes, in [{lo:g}, {hi:g}] m (front axle from {profile.x[0]:g} m, "
                f"wheelbase {wheelbase:g} m)"
            )
    front = obstacle_tracks(profile.x, obs)
    rear = obstacle_tracks(profile.x - wheelbase, obs)
    heights = profile.heights + np.concatenate([front, rear])  # FL, FR, RL, RR
    return replace(profile, heights=heights)


def parse_obstacle(kind: str, text: str) -> Obstacle:
    """An :class:`Obstacle` from ``"POSITION,HEIGHT,LENGTH[,SIDE]"`` (metres).

    A pothole's HEIGHT is its depth (> 0) and its SIDE (left or right) is required;
    a step's LENGTH (its ramp) may be left out for a sharp joint. SIDE defaults to
    both. ValueError names the problem.
    """
    kind = check_choice("kind", kind, OBSTACLE_KINDS)
    parts = [s.strip() for s in str(text).split(",")]
    if kind == "step" and (len(parts) == 2 or (len(parts) == 3 and parts[2] in SIDES)):
        parts.insert(2, "0")  # no ramp: a sharp step
    forms = {
        "pothole": "POSITION,DEPTH,LENGTH,SIDE",
        "step": "POSITION,HEIGHT[,LENGTH][,SIDE]",
    }
    form = forms.get(kind, "POSITION,HEIGHT,LENGTH[,SIDE]")
    if len(parts) not in ((4,) if kind == "pothole" else (3, 4)):
        sides = "left or right" if kind == "pothole" else "left, right or both"
        raise ValueError(f"--{kind} must be {form} (metres; SIDE {sides}), got {text!r}")
    try:
        position, height, length = (float(p) for p in parts[:3])
    except ValueError as exc:
        raise ValueError(f"--{kind} must be {form} with numbers in metres, got {text!r}") from exc
    side = parts[3] if len(parts) == 4 else "both"
    try:
        return Obstacle(kind, position, height, length, side)
    except ValueError as exc:
        raise ValueError(f"--{kind} {text!r}: {exc}") from exc

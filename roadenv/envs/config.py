"""The typed, frozen configuration of RoadRide-v0.

``gym.make("RoadRide-v0", **kwargs)`` fills :class:`RideConfig` from its keyword
arguments; a name that is not a field is a ``TypeError`` listing the valid ones,
and a bad value is a ``ValueError`` naming the field and its range.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from typing import Any

from roadenv._validation import (
    check_bool,
    check_choice,
    check_in_range,
    check_nonnegative,
    check_positive,
)
from roadenv.road.io import check_road_path
from roadenv.road.iso8608 import ISO_CLASSES, iso_class
from roadenv.road.obstacles import OBSTACLE_KINDS, Obstacle
from roadenv.vehicle.params import ModelOptions, VehicleParams

ROAD_CLASSES = ISO_CLASSES
OBS_MODES = ("sensors", "full")
COHERENCE_MODELS = ("ammon", "none", "full")
MIN_ROAD_LENGTH = 100.0  # m, > 1 / n_min of the ISO band (90.9 m)
#: Sides an obstacle of the env lies on; "random" is left or right, drawn each episode.
OBSTACLE_SIDES = ("both", "left", "right", "random")
#: Road kept free of obstacles before the stretch the rear wheels start on (one
#: wheelbase at the end of the periodic road) [m]: a step returns to the road's level
#: over its first half (so the periodic road stays periodic), and the second half
#: keeps the rear wheels' start clear of that return.
OBSTACLE_MARGIN = 1.0
MAX_OBSTACLE_POSITION = 1e5  # m
MIN_ROAD_JOINT = 1.0  # m: a shorter cross-fade is close to a jump
#: Options of the random road, which a measured road (road_file) leaves at these values.
RANDOM_ROAD_DEFAULTS: dict[str, Any] = {"road_class": "C", "coherence": "ammon", "compensate": True}


@dataclass(frozen=True)
class RewardWeights:
    """Weights and reference scales of the reward terms (see the env card).

    Each term is a squared signal divided by its reference squared, times its weight;
    the reward is minus their sum. The references are the RMS values of nominal
    passive dampers at the default condition (class C, 70 km/h, measured over 64
    episodes by ``python benchmarks/calibrate_reward.py``), so that passive dampers
    score about -1 per step there (the continuous weights sum to 1).
    """

    comfort: float = 0.5  # Wk-weighted heave acceleration at the c.o.g.
    roll: float = 0.1  # roll angle
    tyre: float = 0.3  # dynamic tyre load relative to the static load, mean of 4
    travel: float = 0.1  # suspension deflection relative to the travel limit, mean of 4
    bump: float = 1.0  # per wheel on a bump stop, per step (a penalty, not normalised)
    comfort_ref: float = 0.556  # m/s^2, Wk-weighted RMS of passive at C, 70 km/h
    roll_ref: float = 2.03e-3  # rad
    tyre_ref: float = 0.166  # dynamic / static tyre load, RMS
    travel_ref: float = 0.107  # deflection / travel limit, RMS

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name.endswith("_ref"):
                check_positive(f.name, value)
            else:
                check_nonnegative(f.name, value)


@dataclass(frozen=True)
class ObstacleSpec:
    """One discrete obstacle of RoadRide-v0, placed on the road at every reset.

    The shapes are those of :class:`roadenv.road.obstacles.Obstacle` (half-sine bump,
    cosine hump, one-sided rectangular pothole, step). The position is a distance from
    the front axle's start of the episode, so every episode meets the obstacle at
    ``position / V`` (front wheels) and ``(position + wheelbase) / V`` (rear wheels).
    Given to ``gym.make`` as a dict of these fields, e.g.
    ``{"kind": "pothole", "position": (20, 120), "height": 0.04, "length": 0.4,
    "side": "random"}``.
    """

    kind: str  # bump | hump | pothole | step
    position: float | tuple[float, float]  # leading edge past the start [m], or (lo, hi) drawn
    height: float  # bump / hump height > 0, pothole depth > 0, step height != 0 [m]
    length: float  # bump / hump / pothole length > 0, step ramp >= 0 (0: a sharp joint) [m]
    side: str = "both"  # both | left | right | random (left or right, drawn each episode)

    def __post_init__(self) -> None:
        check_choice("kind", self.kind, OBSTACLE_KINDS)
        check_choice("side", self.side, OBSTACLE_SIDES)
        if self.kind == "pothole" and self.side == "both":
            raise ValueError(
                'a pothole lies on one side: side must be "left", "right" or "random", '
                f"got {self.side!r}"
            )
        lo, hi = _pair("position", self.position, 0.0, MAX_OBSTACLE_POSITION)
        object.__setattr__(self, "position", (lo, hi) if _is_pair(self.position) else lo)
        # The shape's own checks (height sign, length), on the first position it can take.
        ob = self.obstacle(lo, "left" if self.side == "random" else self.side)
        object.__setattr__(self, "height", ob.height)
        object.__setattr__(self, "length", ob.length)

    @property
    def position_range(self) -> tuple[float, float]:
        """(lo, hi) of the leading edge [m] (lo == hi for a fixed position)."""
        return _pair("position", self.position, 0.0, MAX_OBSTACLE_POSITION)

    @property
    def reach(self) -> float:
        """The farthest point of the obstacle from the start [m]: its highest position
        plus its length (a step's ramp)."""
        return self.position_range[1] + float(self.length)

    def obstacle(self, position: float, side: str) -> Obstacle:
        """The :class:`~roadenv.road.obstacles.Obstacle` at ``position`` on ``side``."""
        return Obstacle(self.kind, position, self.height, self.length, side)


def check_obstacle_reach(obstacles: tuple[ObstacleSpec, ...], stretch: float, what: str) -> None:
    """Raise ValueError if an obstacle reaches beyond ``stretch`` metres from the start.

    ``stretch`` is the road an episode may place obstacles on: the road's period less
    the wheelbase the rear wheels start on and :data:`OBSTACLE_MARGIN`.
    """
    for i, spec in enumerate(obstacles):
        if spec.reach > stretch + 1e-9:
            raise ValueError(
                f"obstacles[{i}] ({spec.kind}) must lie within {stretch:g} m of the start "
                f"({what}); its position {spec.position!r} plus length {spec.length:g} m "
                f"reaches {spec.reach:g} m"
            )


def _is_pair(value: Any) -> bool:
    return isinstance(value, (tuple, list))


def _pair(name: str, value: Any, lo: float, hi: float) -> tuple[float, float]:
    """A fixed value (a number) or a range (lo, hi) to draw from each episode."""
    if _is_pair(value):
        if len(value) != 2:
            raise ValueError(f"{name} must be a number or a (low, high) pair, got {value!r}")
        a = check_in_range(name, value[0], lo, hi)
        b = check_in_range(name, value[1], lo, hi)
        if a > b:
            raise ValueError(f"{name} range must have low <= high, got {value!r}")
        return (a, b)
    v = check_in_range(name, value, lo, hi)
    return (v, v)


@dataclass(frozen=True)
class RideConfig:
    """Every option of RoadRide-v0. Defaults: the seed paper's condition, a real car's limits.

    Ranges ``(low, high)`` are drawn uniformly each episode from the env's ``np_random``.
    """

    # --- road -------------------------------------------------------------------------
    road_class: str | tuple[str, ...] = "C"  # ISO 8608 class, or a tuple to draw from
    speed_kmh: float | tuple[float, float] = 70.0  # forward speed, fixed or (lo, hi)
    coherence: str = "ammon"  # left/right coherence model: ammon | none | full
    compensate: bool = True  # the seed paper's frequency compensation (eq. 20)
    road_dx: float = 0.05  # road grid spacing [m]; resolves n_max = 2.83 cycles/m
    road_file: str | None = None  # a measured road (.crg, .csv, .npz) instead of the random one
    road_joint: float = 5.0  # raised-cosine cross-fade where a measured road repeats [m]
    obstacles: tuple[ObstacleSpec, ...] = ()  # discrete obstacles, placed every episode
    # --- vehicle ----------------------------------------------------------------------
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    payload_kg: float | tuple[float, float] = 0.0  # added sprung mass, fixed or (lo, hi)
    tyre: str = "unilateral"  # "unilateral" (a wheel can lift off) or "linear" (paper)
    bump_stops: bool = True  # stiff springs beyond +-travel_limit
    travel_limit: float = 0.10  # [m]
    damper_lag: float = 0.015  # first-order damper response time constant [s]; 0 = ideal
    # --- timing -----------------------------------------------------------------------
    episode_seconds: float = 10.0  # episode length (truncation) [s]
    control_hz: float = 100.0  # policy rate [Hz], >= 100 (the Wk filter of the reward)
    substeps: int = 2  # RK4 physics steps per control step (default h = 5 ms)
    # --- observation ------------------------------------------------------------------
    obs_mode: str = "sensors"  # sensors | full
    preview_points: int = 0  # road heights ahead of each front wheel (0 = no preview)
    preview_distance: float = 5.0  # preview reach ahead of each previewed wheel [m]
    preview_rear: bool = False  # also preview ahead of each rear wheel (needs preview_points)
    observe_speed: bool = False  # append the episode's forward speed [m/s] (a speedometer)
    sensor_noise: float = 0.0  # Gaussian noise std as a fraction of each channel's scale
    preview_noise: float = 0.0  # Gaussian error std of every previewed height [m]
    # --- reward and episode end ---------------------------------------------------------
    reward: RewardWeights = field(default_factory=RewardWeights)
    liftoff_seconds: float = 0.2  # a wheel airborne this long ends the episode [s]
    overtravel: float = 0.05  # deflection this far past the bump stop ends the episode [m]

    def __post_init__(self) -> None:
        self._check_road_class()
        self._check_road_file()
        _pair("speed_kmh", self.speed_kmh, 1.0, 250.0)
        _pair("payload_kg", self.payload_kg, 0.0, 1000.0)
        check_choice("coherence", self.coherence, COHERENCE_MODELS)
        check_bool("compensate", self.compensate)
        check_bool("bump_stops", self.bump_stops)
        check_choice("obs_mode", self.obs_mode, OBS_MODES)
        if not isinstance(self.vehicle, VehicleParams):
            raise ValueError("vehicle must be a roadenv.vehicle.VehicleParams")
        if not isinstance(self.reward, RewardWeights):
            raise ValueError("reward must be a roadenv.envs.RewardWeights")
        check_in_range("road_dx", self.road_dx, 1e-3, 0.15)
        check_in_range("episode_seconds", self.episode_seconds, 0.0, 3600.0, lo_open=True)
        # The ISO 2631 Wk filter of the reward needs fs >= 8 f4 = 100 Hz.
        check_in_range("control_hz", self.control_hz, 100.0, 10000.0)
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int):
            raise ValueError(f"substeps must be an integer in [1, 100], got {self.substeps!r}")
        check_in_range("substeps", self.substeps, 1, 100)
        if isinstance(self.preview_points, bool) or not isinstance(self.preview_points, int):
            raise ValueError(
                f"preview_points must be an integer in [0, 1000], got {self.preview_points!r}"
            )
        check_in_range("preview_points", self.preview_points, 0, 1000)
        check_in_range("preview_distance", self.preview_distance, 0.0, 100.0, lo_open=True)
        check_bool("preview_rear", self.preview_rear)
        check_bool("observe_speed", self.observe_speed)
        if self.preview_rear and self.preview_points == 0:
            raise ValueError("preview_rear=True needs preview_points >= 1, got preview_points=0")
        check_in_range("sensor_noise", self.sensor_noise, 0.0, 10.0)
        if self.sensor_noise > 0.0 and self.obs_mode != "sensors":
            raise ValueError(
                f"sensor_noise applies to obs_mode='sensors' only (the full observation is "
                f"the exact state); got sensor_noise={self.sensor_noise!r} with "
                f"obs_mode={self.obs_mode!r}"
            )
        check_in_range("preview_noise", self.preview_noise, 0.0, 1.0)
        if self.preview_noise > 0.0 and self.preview_points == 0:
            raise ValueError(
                f"preview_noise needs a preview (preview_points >= 1), got preview_noise="
                f"{self.preview_noise!r} with preview_points=0"
            )
        check_positive("liftoff_seconds", self.liftoff_seconds)
        check_positive("overtravel", self.overtravel)
        _ = self.model_options  # validates tyre, travel_limit, damper_lag
        if self.n_steps < 1:
            raise ValueError("episode_seconds * control_hz must give at least one step")
        self._check_obstacles()

    def _check_road_class(self) -> None:
        """road_class: a class or a non-empty tuple of them, kept in upper case ("c" is "C")."""
        one = isinstance(self.road_class, str)
        classes = (self.road_class,) if one else self.road_class
        if not isinstance(classes, tuple) or not classes:
            raise ValueError(
                f"road_class must be one of {', '.join(ROAD_CLASSES)} or a tuple of them, "
                f"got {self.road_class!r}"
            )
        upper = tuple(iso_class(c) for c in classes)
        object.__setattr__(self, "road_class", upper[0] if one else upper)

    def _check_road_file(self) -> None:
        """road_file: None or the path of an existing road file; road_joint in its range."""
        check_in_range("road_joint", self.road_joint, MIN_ROAD_JOINT, 1000.0)
        if self.road_file is None:
            return
        if not isinstance(self.road_file, (str, os.PathLike)):
            raise ValueError(
                "road_file must be None or the path of a road file (.npz, .csv or .crg), "
                f"got {type(self.road_file).__name__}"
            )
        path = os.fspath(self.road_file)
        try:
            check_road_path(path)
        except ValueError as exc:
            raise ValueError(f"road_file: {exc}") from exc
        if not os.path.isfile(path):
            raise ValueError(
                f"road_file must be an existing road file, got {path!r} (no such file)"
            )
        object.__setattr__(self, "road_file", path)
        given = [
            f"{name}={getattr(self, name)!r}"
            for name, default in RANDOM_ROAD_DEFAULTS.items()
            if getattr(self, name) != default
        ]
        if given:
            raise ValueError(
                f"{', '.join(given)} describe(s) the random road; with road_file (a measured "
                f"road) leave {', '.join(RANDOM_ROAD_DEFAULTS)} at their defaults"
            )

    def _check_obstacles(self) -> None:
        """obstacles: a tuple of ObstacleSpec, each within the random road's stretch."""
        obs = self.obstacles
        if not isinstance(obs, tuple) or not all(isinstance(o, ObstacleSpec) for o in obs):
            raise ValueError(
                "obstacles must be a tuple of roadenv.envs.ObstacleSpec (gym.make also takes "
                f"a list of dicts of its fields), got {obs!r}"
            )
        if self.road_file is None:  # a measured road is checked when it is loaded
            stretch = self.road_length - self.vehicle.wheelbase - OBSTACLE_MARGIN
            check_obstacle_reach(obs, stretch, "the random road less one wheelbase and 1 m")

    # --- derived ----------------------------------------------------------------------
    @property
    def road_classes(self) -> tuple[str, ...]:
        return (self.road_class,) if isinstance(self.road_class, str) else tuple(self.road_class)

    @property
    def speed_range_kmh(self) -> tuple[float, float]:
        return _pair("speed_kmh", self.speed_kmh, 1.0, 250.0)

    @property
    def payload_range_kg(self) -> tuple[float, float]:
        return _pair("payload_kg", self.payload_kg, 0.0, 1000.0)

    @property
    def dt(self) -> float:
        """Control interval [s]."""
        return 1.0 / self.control_hz

    @property
    def h(self) -> float:
        """Physics step [s]."""
        return self.dt / self.substeps

    @property
    def n_steps(self) -> int:
        """Control steps per episode."""
        return int(round(self.episode_seconds * self.control_hz))

    @property
    def model_options(self) -> ModelOptions:
        return ModelOptions(
            tyre=self.tyre,
            bump_stops=self.bump_stops,
            travel_limit=self.travel_limit,
            damper_lag=self.damper_lag,
        )

    @property
    def road_length(self) -> float:
        """Random road needed per episode at the highest speed [m], with the wheelbase.

        The preview does not lengthen it: the road is periodic, so a preview past its
        end reads its start, and the same seed gives the same road with or without a
        preview (an agent with preview drives the roads every other agent drives).
        """
        v_max = self.speed_range_kmh[1] / 3.6
        needed = v_max * self.episode_seconds + self.vehicle.wheelbase + 1.0
        # The IFFT road resolves the ISO band's lowest frequency (0.011 cycles/m) only if
        # it is at least 1 / n_min long: short episodes still get a 100 m road.
        return max(needed, MIN_ROAD_LENGTH)


def _replace_fields(option: str, base: Any, values: dict[str, Any]) -> Any:
    """``base`` with the fields in ``values``; an unknown name is a TypeError listing the valid ones."""
    names = [f.name for f in dataclasses.fields(base)]
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise TypeError(
            f"unknown {option} field(s) {', '.join(map(repr, unknown))} of RoadRide-v0; "
            f"valid {option} fields: {', '.join(names)}"
        )
    return dataclasses.replace(base, **values)


def _obstacle_specs(value: Any) -> Any:
    """``obstacles`` as a tuple of ObstacleSpec: each item an ObstacleSpec or a dict of its
    fields (an unknown field is a TypeError listing the valid ones, a bad value a
    ValueError naming ``obstacles[i]``). Anything else is left to RideConfig's check."""
    if isinstance(value, (ObstacleSpec, dict)):
        value = [value]
    if not isinstance(value, (list, tuple)):
        return value
    names = [f.name for f in dataclasses.fields(ObstacleSpec)]
    out = []
    for i, item in enumerate(value):
        if isinstance(item, dict):
            unknown = sorted(set(item) - set(names))
            if unknown:
                raise TypeError(
                    f"unknown field(s) {', '.join(map(repr, unknown))} in obstacles[{i}] of "
                    f"RoadRide-v0; valid obstacle fields: {', '.join(names)}"
                )
            missing = [n for n in ("kind", "position", "height", "length") if n not in item]
            if missing:
                raise TypeError(
                    f"obstacles[{i}] of RoadRide-v0 is missing field(s) {', '.join(missing)}; "
                    f"an obstacle has the fields {', '.join(names)}"
                )
            try:
                item = ObstacleSpec(**item)
            except ValueError as exc:
                raise ValueError(f"obstacles[{i}]: {exc}") from exc
        out.append(item)
    return tuple(out)


def make_config(config: RideConfig | None = None, **kwargs: Any) -> RideConfig:
    """A RideConfig from an optional base and keyword overrides.

    ``vehicle`` and ``reward`` may be given as dicts of their fields, ``obstacles`` as a
    list of dicts of :class:`ObstacleSpec`'s fields. An unknown name is a TypeError
    that lists the valid ones.
    """
    base = config if config is not None else RideConfig()
    names = {f.name for f in dataclasses.fields(RideConfig)}
    unknown = sorted(set(kwargs) - names)
    if unknown:
        # Worded as Python's own TypeError ("got an unexpected keyword argument 'x'"),
        # which wrappers such as TorchRL's GymEnv look for to drop an option they try.
        raise TypeError(
            f"RoadRide-v0 got an unexpected keyword argument {unknown[0]!r} (unknown "
            f"option(s) {', '.join(unknown)}); valid options: {', '.join(sorted(names))}"
        )
    for key in ("vehicle", "reward"):
        if isinstance(kwargs.get(key), dict):
            kwargs[key] = _replace_fields(key, getattr(base, key), kwargs[key])
    if "obstacles" in kwargs:
        kwargs["obstacles"] = _obstacle_specs(kwargs["obstacles"])
    for key in ("road_class", "speed_kmh", "payload_kg"):
        if isinstance(kwargs.get(key), list):
            kwargs[key] = tuple(kwargs[key])
    return dataclasses.replace(base, **kwargs) if kwargs else base


def merge_env_kwargs(base: dict[str, Any], over: dict[str, Any] | None) -> dict[str, Any]:
    """``base`` env options with ``over`` on top; the nested ``reward`` and ``vehicle``
    options are merged field by field (``{"reward": {"tyre": 0.5}}`` keeps the recipe's
    other reward weights)."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for key, value in (over or {}).items():
        if key in ("reward", "vehicle") and isinstance(value, dict):
            out[key] = {**dict(out.get(key) or {}), **value}
        else:
            out[key] = value
    return out

"""The typed, frozen configuration of RoadRide-v0.

``gym.make("RoadRide-v0", **kwargs)`` fills :class:`RideConfig` from its keyword
arguments; a name that is not a field is a ``TypeError`` listing the valid ones,
and a bad value is a ``ValueError`` naming the field and its range.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from roadenv._validation import (
    check_bool,
    check_choice,
    check_in_range,
    check_nonnegative,
    check_positive,
)
from roadenv.vehicle.params import ModelOptions, VehicleParams

ROAD_CLASSES = ("A", "B", "C", "D", "E", "F", "G", "H")
OBS_MODES = ("sensors", "full")
COHERENCE_MODELS = ("ammon", "none", "full")
MIN_ROAD_LENGTH = 100.0  # m, > 1 / n_min of the ISO band (90.9 m)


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


def _pair(name: str, value: Any, lo: float, hi: float) -> tuple[float, float]:
    """A fixed value (a number) or a range (lo, hi) to draw from each episode."""
    if isinstance(value, (tuple, list)):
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
    sensor_noise: float = 0.0  # Gaussian noise std as a fraction of each channel's scale
    # --- reward and episode end ---------------------------------------------------------
    reward: RewardWeights = field(default_factory=RewardWeights)
    liftoff_seconds: float = 0.2  # a wheel airborne this long ends the episode [s]
    overtravel: float = 0.05  # deflection this far past the bump stop ends the episode [m]

    def __post_init__(self) -> None:
        classes = (self.road_class,) if isinstance(self.road_class, str) else self.road_class
        if not isinstance(classes, tuple) or not classes:
            raise ValueError(f"road_class must be one of {ROAD_CLASSES} or a tuple of them")
        for c in classes:
            check_choice("road_class", c, ROAD_CLASSES)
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
        if self.preview_rear and self.preview_points == 0:
            raise ValueError("preview_rear=True needs preview_points >= 1, got preview_points=0")
        check_in_range("sensor_noise", self.sensor_noise, 0.0, 10.0)
        if self.sensor_noise > 0.0 and self.obs_mode != "sensors":
            raise ValueError(
                f"sensor_noise applies to obs_mode='sensors' only (the full observation is "
                f"the exact state); got sensor_noise={self.sensor_noise!r} with "
                f"obs_mode={self.obs_mode!r}"
            )
        check_positive("liftoff_seconds", self.liftoff_seconds)
        check_positive("overtravel", self.overtravel)
        _ = self.model_options  # validates tyre, travel_limit, damper_lag
        if self.n_steps < 1:
            raise ValueError("episode_seconds * control_hz must give at least one step")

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
        """Road needed per episode at the highest speed [m], with the wheelbase.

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


def make_config(config: RideConfig | None = None, **kwargs: Any) -> RideConfig:
    """A RideConfig from an optional base and keyword overrides.

    ``vehicle`` and ``reward`` may be given as dicts of their fields. An unknown name
    is a TypeError that lists the valid ones.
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
    for key in ("road_class", "speed_kmh", "payload_kg"):
        if isinstance(kwargs.get(key), list):
            kwargs[key] = tuple(kwargs[key])
    return dataclasses.replace(base, **kwargs) if kwargs else base

"""The observation layouts of RoadRide-v0: every channel's name, unit and noise scale.

A layout is a function of the env's configuration alone (:func:`observation_names`),
so a controller can be bound to it by channel name without building an env, and a
consumer never reads an entry by a hard-coded index. The kernel of
:mod:`roadenv.envs.core` writes the entries at the indices defined here.

Layouts (see the env card in :class:`roadenv.envs.RoadRideEnv`):

- ``sensors``: what a production semi-active car measures (22 channels);
- ``full``: the whole state of the episode, then the comfort filter's states;
- either followed by ``preview_points`` road heights ahead of each front wheel
  (left, then right) and, with ``preview_rear``, ahead of each rear wheel;
- and, with ``observe_speed``, by the episode's forward speed (``speed``, m/s).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from roadenv.comfort.iso2631 import weighting_sos
from roadenv.vehicle.params import CORNERS

if TYPE_CHECKING:
    from roadenv.envs.config import RideConfig

#: (name, unit, noise scale) of a channel; noise std = ``sensor_noise`` * scale.
Channel = tuple[str, str, float]

#: The ``sensors`` observation: what a production semi-active car measures.
SENSOR_CHANNELS: tuple[Channel, ...] = (
    *((f"body_acc_{c}", "m/s^2", 1.0) for c in CORNERS),
    *((f"body_vel_{c}", "m/s", 0.1) for c in CORNERS),
    *((f"deflection_{c}", "m", 0.01) for c in CORNERS),
    *((f"deflection_rate_{c}", "m/s", 0.1) for c in CORNERS),
    ("pitch_rate", "rad/s", 0.02),
    ("roll_rate", "rad/s", 0.02),
    *((f"damping_{c}", "1", 0.0) for c in CORNERS),
)

#: The ``full`` observation's fixed part: the 14 states of the model (from static
#: equilibrium), the road under each wheel and the damper state. The comfort filter's
#: states follow (:func:`full_channels`).
FULL_BASE_CHANNELS: tuple[Channel, ...] = (
    ("heave", "m", 0.0),
    ("pitch", "rad", 0.0),
    ("roll", "rad", 0.0),
    *((f"wheel_{c}", "m", 0.0) for c in CORNERS),
    ("heave_rate", "m/s", 0.0),
    ("pitch_rate", "rad/s", 0.0),
    ("roll_rate", "rad/s", 0.0),
    *((f"wheel_rate_{c}", "m/s", 0.0) for c in CORNERS),
    *((f"road_{c}", "m", 0.0) for c in CORNERS),
    *((f"damping_{c}", "1", 0.0) for c in CORNERS),
)

#: Names of the model's 14 states, in the order of ``roadenv.vehicle.core``.
STATE_NAMES: tuple[str, ...] = tuple(name for name, _, _ in FULL_BASE_CHANNELS[:14])

#: Preview groups in observation order; the rear ones only with ``preview_rear``.
PREVIEW_SIDES: tuple[str, ...] = ("left", "right", "rear_left", "rear_right")

#: Env options that decide the observation layout (and nothing else about the episode).
LAYOUT_OPTIONS: tuple[str, ...] = (
    "obs_mode",
    "preview_points",
    "preview_distance",
    "preview_rear",
    "observe_speed",
    "control_hz",
)

#: The ``observe_speed`` channel, last in either layout: the episode's forward speed,
#: which every car measures (noise-free: a speedometer's error is far below the
#: ``sensors`` noise scales, and the speed is constant over an episode).
SPEED_CHANNEL: Channel = ("speed", "m/s", 0.0)


def _index(channels: tuple[Channel, ...], name: str) -> int:
    return next(i for i, (n, _, _) in enumerate(channels) if n == name)


# Indices the kernel writes (derived from the names, so the two cannot disagree).
OBS_BODY_ACC = _index(SENSOR_CHANNELS, "body_acc_FL")
OBS_BODY_VEL = _index(SENSOR_CHANNELS, "body_vel_FL")
OBS_DEFLECTION = _index(SENSOR_CHANNELS, "deflection_FL")
OBS_DEFLECTION_RATE = _index(SENSOR_CHANNELS, "deflection_rate_FL")
OBS_PITCH_RATE = _index(SENSOR_CHANNELS, "pitch_rate")
OBS_ROLL_RATE = _index(SENSOR_CHANNELS, "roll_rate")
OBS_DAMPING = _index(SENSOR_CHANNELS, "damping_FL")
N_SENSORS = len(SENSOR_CHANNELS)
FULL_STATE = _index(FULL_BASE_CHANNELS, "heave")
FULL_ROAD = _index(FULL_BASE_CHANNELS, "road_FL")
FULL_DAMPING = _index(FULL_BASE_CHANNELS, "damping_FL")
N_FULL_BASE = FULL_FILTER = len(FULL_BASE_CHANNELS)


def n_filter_states(control_hz: float) -> int:
    """States of the reward's ISO 2631 Wk filter at this control rate (two per section)."""
    return 2 * int(weighting_sos("k", control_hz).shape[0])


def full_channels(n_filter: int) -> tuple[Channel, ...]:
    """The ``full`` observation's channels for a comfort filter of ``n_filter`` states."""
    return FULL_BASE_CHANNELS + tuple(
        (f"comfort_filter_{k}", "m/s^2", 0.0) for k in range(n_filter)
    )


def preview_channels(points: int, rear: bool) -> tuple[Channel, ...]:
    """The preview heights: ``points`` per previewed wheel, left then right, front then rear."""
    sides = PREVIEW_SIDES if rear else PREVIEW_SIDES[:2]
    return tuple((f"preview_{side}_{j}", "m", 0.0) for side in sides for j in range(points))


def observation_channels(config: RideConfig) -> tuple[Channel, ...]:
    """Every channel of the observation of an env with this configuration, in order."""
    base = (
        full_channels(n_filter_states(config.control_hz))
        if config.obs_mode == "full"
        else SENSOR_CHANNELS
    )
    speed = (SPEED_CHANNEL,) if config.observe_speed else ()
    return base + preview_channels(config.preview_points, config.preview_rear) + speed


def observation_names(config: RideConfig) -> tuple[str, ...]:
    """The name of every observation entry of an env with this configuration."""
    return tuple(name for name, _, _ in observation_channels(config))


def layout_options(config: RideConfig) -> dict[str, Any]:
    """The options of :data:`LAYOUT_OPTIONS` in ``config``: they reproduce its layout."""
    return {key: getattr(config, key) for key in LAYOUT_OPTIONS}


_SENSOR_NAMES = frozenset(name for name, _, _ in SENSOR_CHANNELS)
_FULL_NAMES = frozenset(name for name, _, _ in FULL_BASE_CHANNELS)


def channel_source(name: str) -> str:
    """The env options that put channel ``name`` in the observation, as text for errors."""
    if name.startswith("preview_"):
        side, _, j = name[len("preview_") :].rpartition("_")
        if side in PREVIEW_SIDES and j.isdigit():
            need = f"preview_points>={int(j) + 1}"
            return f"{need}, preview_rear=True" if side.startswith("rear") else need
    if name.startswith("comfort_filter_"):
        return "obs_mode='full'"
    if name == SPEED_CHANNEL[0]:
        return "observe_speed=True"
    in_sensors, in_full = name in _SENSOR_NAMES, name in _FULL_NAMES
    if in_sensors and in_full:
        return "obs_mode='sensors' or 'full'"
    if in_sensors:
        return "obs_mode='sensors'"
    if in_full:
        return "obs_mode='full'"
    return "no RoadRide-v0 option (not a channel of this env)"

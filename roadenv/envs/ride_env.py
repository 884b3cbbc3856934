"""RoadRide-v0, the single environment: :class:`RideCore` with a batch of one."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from roadenv.envs import _common
from roadenv.envs import core as ec
from roadenv.envs.config import RideConfig, make_config
from roadenv.envs.core import RideCore


class RoadRideEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    Semi-active ride control of a passenger car. The seed paper's 7-DOF full-vehicle
    model (Feng et al. 2013, section 7, Table 1: heave, pitch and roll of the body and
    four wheels) drives at constant speed over a fresh four-wheel ISO 8608 random
    road each episode, built by inverse FFT with the rear wheels on the front
    profile one wheelbase later, left and right tied by Ammon's coherence, and the
    paper's frequency compensation (eq. 20) so that all four tracks keep the ISO
    spectrum. The agent sets the four damper coefficients every control step.
    Default condition: ISO class C at 70 km/h, the paper's. `road_file=` drives a
    measured road instead (OpenCRG `.crg`, or a measured `.csv`/`.npz`), and
    `obstacles=` adds discrete obstacles (bumps, humps, potholes, steps) on top of
    either road (see "Measured roads and obstacles" below).

    ## Action Space

    `Box(-1, 1, (4,), float32)`: one command per damper, order FL, FR, RL, RR, mapped
    linearly to a coefficient in [c_min, c_max] = [300, 5000] N s/m
    (`c = c_min + (a + 1) / 2 (c_max - c_min)`; a = -0.22 is about the nominal passive
    front damping). Values outside the box are clipped; NaN or infinite values
    raise `ValueError`, and so does any shape but `(4,)` (`(N, 4)` in a vector env of
    N). The damper follows its command through a first-order lag
    (`damper_lag`, 15 ms).

    ## Observation Space

    `obs_mode="sensors"` (default): what a production semi-active car measures,
    float32, 22 entries:

    | index | name | unit | source on a real car |
    |---|---|---|---|
    | 0-3 | `body_acc_FL..RR` | m/s^2 | body accelerometers above each wheel |
    | 4-7 | `body_vel_FL..RR` | m/s | the same, integrated (the controller's estimate) |
    | 8-11 | `deflection_FL..RR` | m | ride-height sensors, + in extension |
    | 12-15 | `deflection_rate_FL..RR` | m/s | differentiated ride height |
    | 16 | `pitch_rate` | rad/s | gyro |
    | 17 | `roll_rate` | rad/s | gyro |
    | 18-21 | `damping_FL..RR` | 1 | damper state, normalised to [-1, 1] like the action |

    `obs_mode="full"`: the whole state, float32, 28 entries at 100 Hz (the 14 states
    of the model from static equilibrium, then the road, the dampers and the reward's
    memory):

    | index | name | unit | what |
    |---|---|---|---|
    | 0 | `heave` | m | body heave at the c.o.g. |
    | 1 | `pitch` | rad | body pitch |
    | 2 | `roll` | rad | body roll |
    | 3-6 | `wheel_FL..RR` | m | wheel heights |
    | 7 | `heave_rate` | m/s | |
    | 8 | `pitch_rate` | rad/s | |
    | 9 | `roll_rate` | rad/s | |
    | 10-13 | `wheel_rate_FL..RR` | m/s | wheel vertical velocities |
    | 14-17 | `road_FL..RR` | m | road height under each wheel |
    | 18-21 | `damping_FL..RR` | 1 | damper state, normalised to [-1, 1] like the action |
    | 22-27 | `comfort_filter_k` | m/s^2 | states of the ISO 2631 comfort filter, the reward's memory: two per filter section (8 from a 250 Hz control rate, where the filter keeps its 100 Hz band limit) |

    `env.unwrapped.observation_names` names every entry. Bounds are a physical
    envelope per unit (+-1000 m/s^2, +-50 m/s, +-10 m, +-pi rad, +-50 rad/s) and
    exactly [-1, 1] for the damper state.

    With `preview_points=N > 0`, 2N entries follow: road heights ahead of the left
    (`preview_left_j`) then the right (`preview_right_j`) front wheel, at
    `preview_distance * (j + 1) / N` metres for j = 0 ... N-1, as a camera-equipped car
    sees. `preview_rear=True` adds 2N more, the same distances ahead of the left
    (`preview_rear_left_j`) then the right (`preview_rear_right_j`) rear wheel; up to
    the wheelbase (2.97 m) that is road the front wheels have already passed, which a
    car that records its preview knows. The preview does not change the road: the
    same seed gives the same road with or without it. `observe_speed=True` appends
    one last entry, `speed`, the episode's forward speed in m/s (a speedometer,
    noise-free). `sensor_noise=s` adds Gaussian noise of standard
    deviation s times a channel scale (1 m/s^2, 0.1 m/s, 0.01 m, 0.1 m/s,
    0.02 rad/s; none on the damper state) to the sensors. `preview_noise=e` adds a
    Gaussian error of standard deviation e metres to every previewed height (a preview
    sensor's height error), in either mode, drawn from the episode's seed after the
    sensors' noise; 0 (the default) draws nothing.

    ## Rewards

    `reward = -(comfort + roll + tyre + travel + bump + terminal)` with

    | term | definition (per step) | default weight |
    |---|---|---|
    | comfort | w (a_w / 0.556 m/s^2)^2, a_w the ISO 2631-1 Wk-weighted heave acceleration at the c.o.g., through a causal filter at the control rate (within 2 % of Wk up to 15 Hz at 100 Hz) | 0.5 |
    | roll | w (roll / 2.03e-3 rad)^2 | 0.1 |
    | tyre | w mean_i (F_dyn,i / F_static,i)^2 / 0.166^2, dynamic over static tyre load | 0.3 |
    | travel | w mean_i (d_i / travel_limit)^2 / 0.107^2, suspension deflection | 0.1 |
    | bump | w per wheel on a bump stop | 1.0 |
    | terminal | 3 per remaining step, on a terminating step only | - |

    The references are the RMS values of nominal passive dampers at the default
    condition, so passive dampers score about -1 per step there. Weights and
    references are fields of `RewardWeights` (`reward=` option, e.g.
    `reward={"tyre": 0.55}`): the weights `comfort`, `roll`, `tyre`, `travel`, `bump`
    and the references `comfort_ref`, `roll_ref`, `tyre_ref`, `travel_ref`. Every
    term, with its coefficient applied, is in `info` (`reward_comfort`, `reward_roll`,
    `reward_tyre`, `reward_travel`, `reward_bump`, `reward_terminal`), with the raw
    signals for episode ride metrics: `weighted_acc`, `body_acc`, `pitch`, `roll`,
    `tire_force` (4), `deflection` (4), `bump_force` (4), `damper_energy` (J this
    step), `damping` (4, actual N s/m), `speed_kmh`, `payload_kg`,
    `road_class_index` (the episode's ISO 8608 class, 0 = A ... 7 = H; -1 on a
    `road_file`), and the
    flags `liftoff` and `overtravel`. Every value is a number with a numpy dtype: a
    `numpy.float64`, a `numpy.int64` (the class index), a 0-d bool array (the flags)
    or a float64 array of four (FL, FR, RL, RR), so the vector env (which adds
    Gymnasium's `_key` masks), a `SyncVectorEnv` of single envs and TensorDict-based
    libraries (TorchRL) all see the same keys and types. The single env's `info` is a
    dict built when it is first read (`roadenv.envs._common.StepInfo`, from a copy of
    the step's values), so a step whose info nobody reads costs the physics only;
    reading it any way gives these items, and `dict(info)` is a plain dict of them.

    ## Starting State

    At rest in static equilibrium on the road under the wheels, front axle at x = 0
    (on a measured road: at the episode's start offset);
    dampers at their nominal passive coefficients; comfort filter at zero.

    ## Episode End

    Truncation at `episode_seconds` (10 s = 1,000 steps at 100 Hz). Termination on
    a physical failure only: a wheel airborne (dynamic tyre load at or below minus
    the static load) for `liftoff_seconds` (0.2 s) in a row, or a suspension
    deflection more than `overtravel` (0.05 m) past the bump stop. Neither happens
    with passive dampers at the default condition.

    ## Arguments

    `gym.make("RoadRide-v0", **options)` with any field of
    :class:`roadenv.envs.RideConfig` (an unknown name is a `TypeError` that lists the
    valid ones; a range `(low, high)` or a tuple of classes is drawn per episode from
    the env's `np_random`):

    | option | default | what |
    |---|---|---|
    | `road_class` | `"C"` | ISO 8608 class A-H, or a tuple to draw from, e.g. `("B", "C", "D")` |
    | `speed_kmh` | `70.0` | forward speed [km/h], or `(low, high)`, e.g. `(40, 100)` |
    | `coherence` | `"ammon"` | left/right coherence: `"ammon"`, `"none"` or `"full"` |
    | `compensate` | `True` | the seed paper's frequency compensation (eq. 20) |
    | `road_dx` | `0.05` | road grid spacing [m] |
    | `road_file` | `None` | a measured road (`.crg`, `.csv`, `.npz`) instead of the random one |
    | `road_joint` | `5.0` | raised-cosine cross-fade where a measured road repeats [m] |
    | `obstacles` | `()` | discrete obstacles: a list of dicts of `ObstacleSpec`'s fields `kind`, `position`, `height`, `length`, `side` |
    | `vehicle` | `VehicleParams()` | the car (Table 1), or a dict of its fields |
    | `payload_kg` | `0.0` | added sprung mass [kg], or `(low, high)`, e.g. `(0, 300)` |
    | `tyre` | `"unilateral"` | `"unilateral"` (a wheel can lift off) or `"linear"` (the paper's) |
    | `bump_stops` | `True` | stiff springs beyond +-`travel_limit` |
    | `travel_limit` | `0.1` | suspension travel to the bump stops [m] |
    | `damper_lag` | `0.015` | first-order damper time constant [s]; 0 = ideal |
    | `episode_seconds` | `10.0` | episode length (truncation) [s] |
    | `control_hz` | `100.0` | control rate [Hz], at least 100 |
    | `substeps` | `2` | RK4 physics steps per control step (200 Hz by default) |
    | `obs_mode` | `"sensors"` | `"sensors"` or `"full"` (above) |
    | `preview_points` | `0` | road heights ahead of each previewed wheel (0: no preview) |
    | `preview_distance` | `5.0` | preview reach ahead of each previewed wheel [m] |
    | `preview_rear` | `False` | preview ahead of the rear wheels too (needs `preview_points`) |
    | `observe_speed` | `False` | append the episode's speed [m/s] |
    | `sensor_noise` | `0.0` | sensor noise, as a fraction of each channel's scale |
    | `preview_noise` | `0.0` | preview sensor's height error [m] (needs `preview_points`) |
    | `reward` | `RewardWeights()` | reward weights and references, or a dict of their fields |
    | `liftoff_seconds` | `0.2` | a wheel airborne this long ends the episode [s] |
    | `overtravel` | `0.05` | deflection this far past the bump stop ends the episode [m] |

    `render_mode="rgb_array"` draws a side and a rear view of the car over the road
    with the four coefficients, one frame per control step: `metadata["render_fps"]` is
    `control_hz` (100 by default), so a video recorded with `RecordVideo` plays in real
    time.

    ## Measured roads and obstacles

    `road_file=PATH` loads the road once (at `road_dx`, the tracks at +-track/2 of a
    `.crg`), makes it periodic with a raised-cosine cross-fade of `road_joint` metres
    between its end and its start (height and slope continuous; a periodic `.crg` is
    kept as it is) and shares one read-only copy between all envs. Each episode
    starts at an offset drawn uniformly over the road's period from `np_random`
    (after the speed, payload and noise draws); a road shorter than an episode is
    driven round again. The random road's options (`road_class`, `coherence`,
    `compensate`) keep their defaults with it.
    `obstacles=[{"kind": "pothole", "position": (20, 150), "height": 0.04,
    "length": 0.5, "side": "random"}, ...]`: each obstacle's leading edge lies
    `position` metres past the front axle's start (a `(low, high)` range is drawn
    each episode, like a `"random"` side, left or right), on the shapes of
    `roadenv.road.obstacles`; the rear wheels meet it one wheelbase later. See
    `docs/road.md`.

    ## Version History

    * v0: initial release.
    * v0, info change (0.1.0, before any release): `info["road_class"]` (a letter)
      became `info["road_class_index"]` (an int, 0 = A ... 7 = H, -1 on a `road_file`), so that `info`
      holds numbers only, and the native vector env's info carries Gymnasium's
      `_key` masks; keys, dtypes and values are those of a `SyncVectorEnv` of single
      envs in every autoreset mode. Dynamics, observations and rewards are unchanged.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(
        self,
        render_mode: str | None = None,
        config: RideConfig | None = None,
        **options: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.config = make_config(config, **options)
        self.render_mode = render_mode
        # One frame per control step: a recorded video plays in real time.
        self.metadata = {**type(self).metadata, "render_fps": self.config.control_hz}
        self.core = RideCore(self._core_config(), 1)
        self.action_space = _common.action_space()
        self.observation_space = _common.observation_space(self.core)
        self.observation_names = _common.observation_names(self.core)
        self._info = _common.InfoRow(self.core)
        self._renderer: Any = None
        self._ended = False

    def _core_config(self) -> RideConfig:
        """The configuration of the batched core (the env's own; MORoadRide-v0 overrides it)."""
        return self.config

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if options:
            raise ValueError(
                f"unknown reset option(s) {', '.join(map(repr, sorted(options)))}; "
                "RoadRide-v0's reset takes no options (set env options in gym.make)"
            )
        super().reset(seed=seed)
        self.core.rngs[0] = self.np_random
        self.core.reset()
        self._ended = False
        return self.core.obs[0].copy(), self._info.lazy(0)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action)  # the core copies it into its float64 buffer
        if a.shape != (4,):
            raise ValueError(
                "action must have shape (4,), the damper commands FL, FR, RL, RR in "
                f"[-1, 1]; got shape {a.shape}"
            )
        if self._ended:
            gym.logger.warn(
                "RoadRide-v0: step() called after the episode ended (terminated or "
                "truncated); call reset() first. The car drives on past the episode's end."
            )
        core = self.core
        core.step(a.reshape(1, 4))
        flags = core.flags[0].tolist()
        terminated, truncated = flags[ec.F_TERMINATED], flags[ec.F_TRUNCATED]
        self._ended = self._ended or terminated or truncated
        return (
            core.obs[0].copy(),
            core.terms.item(0, ec.T_REWARD),
            terminated,
            truncated,
            self._info.lazy(0, flags),
        )

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from roadenv.envs.render import RideRenderer

            self._renderer = RideRenderer(self.config)
        return self._renderer.draw(self.core, 0)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

"""The controller interface: bound to an observation layout by channel name, SB3's ``predict``.

A controller is built bound to the observation it will read: ``make_agent(name, env)``
where ``env`` is a RoadRide-v0 env, a Gymnasium vector env, an SB3 VecEnv, a
:class:`~roadenv.envs.RideConfig` or a tuple of channel names
(``env.unwrapped.observation_names``). Binding resolves the channels the law reads
(:attr:`Controller.reads`) to their indices in that layout; a missing channel is a
``ValueError`` naming it and the env options that provide it. ``predict`` refuses an
observation whose width is not the bound layout's, so a controller built for one
layout never runs silently on another (the ``sensors`` layout with three preview
points and the ``full`` layout are both 28 wide: only the names tell them apart).

Binding to an env (or a config) also gives the controller that env's car, whose
damper range ``[c_min, c_max]`` the action maps to, and its reward weights and
control rate; a tuple of names gives Table 1's car and the default reward.

A controller computes four damper coefficients [N s/m] (FL, FR, RL, RR) from a batch
of observations; :class:`Controller` turns them into RoadRide-v0 actions with the
vehicle layer's map (:func:`roadenv.vehicle.damper.damping_to_action`), so any controller can
be handed to ``stable_baselines3.common.evaluation.evaluate_policy`` or to
:func:`roadenv.evaluation.evaluate`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from roadenv.envs.config import RideConfig, make_config
from roadenv.envs.observation import channel_source, layout_options, observation_names
from roadenv.vehicle.damper import damping_to_action
from roadenv.vehicle.params import CORNERS, VehicleParams

#: What a controller can be bound to.
LayoutSource = Any  # gym.Env | VectorEnv | SB3 VecEnv | RideConfig | Sequence[str]


@runtime_checkable
class Policy(Protocol):
    """Anything with SB3's ``predict`` and the env options its observation needs."""

    @property
    def name(self) -> str: ...

    @property
    def env_options(self) -> dict[str, Any] | None: ...

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...


def resolve_layout(source: LayoutSource) -> tuple[tuple[str, ...], RideConfig | None]:
    """(channel names, env configuration or None) of what a controller is bound to.

    Accepts a RoadRide-v0 env (wrapped or not), its Gymnasium vector env (native or a
    ``SyncVectorEnv``), its SB3 VecEnv (native, ``DummyVecEnv``, any VecEnv wrappers),
    a :class:`RideConfig`, or a sequence of channel names.

    Raises:
        TypeError: ``source`` is none of these.
    """
    if isinstance(source, RideConfig):
        return observation_names(source), source
    if isinstance(source, (tuple, list)):
        if not source or not all(isinstance(n, str) for n in source):
            raise TypeError("a layout given as a sequence must hold channel names (strings)")
        names = tuple(source)
        if len(set(names)) != len(names):
            raise ValueError("a layout given as a sequence must not repeat a channel name")
        return names, None
    target = getattr(source, "unwrapped", source)
    names = getattr(target, "observation_names", None)
    config = getattr(target, "config", None)
    if names is None and callable(getattr(source, "get_attr", None)):
        try:  # DummyVecEnv / SyncVectorEnv over single RoadRide-v0 envs
            names = source.get_attr("observation_names")[0]
            config = source.get_attr("config")[0]
        except (AttributeError, IndexError):
            names = None
    if names is None:
        raise TypeError(
            "a controller binds to a RoadRide-v0 env, vector env, SB3 VecEnv, RideConfig or "
            f"a tuple of observation channel names; got {type(source).__name__}"
        )
    return tuple(names), config if isinstance(config, RideConfig) else None


def layout_options_from_names(names: Sequence[str]) -> dict[str, Any] | None:
    """Env options that give exactly this layout, or None if none can be told from the names.

    The observation mode, preview points and rear preview follow from the names; the
    preview distance and the control rate do not, and are the env's defaults.
    """
    names = tuple(names)
    points = sum(1 for n in names if n.startswith("preview_left_"))
    opts: dict[str, Any] = {
        "obs_mode": "full" if "heave" in names else "sensors",
        "preview_points": points,
        "preview_rear": any(n.startswith("preview_rear_left_") for n in names),
        "observe_speed": "speed" in names,
    }
    try:
        ok = observation_names(make_config(**opts)) == names
    except (TypeError, ValueError):
        ok = False
    return opts if ok else None


def bind_channels(owner: str, names: Sequence[str], wanted: Sequence[str]) -> np.ndarray:
    """Indices of ``wanted`` channels in the layout ``names``.

    Raises:
        ValueError: naming every missing channel and the env options that provide it.
    """
    index = {n: i for i, n in enumerate(names)}
    missing = [n for n in wanted if n not in index]
    if missing:
        sources = sorted({channel_source(n) for n in missing})
        raise ValueError(
            f"{owner}: the observation has no channel(s) {', '.join(missing)}; "
            f"they come with {' / '.join(sources)} (bound layout: {len(names)} channels, "
            f"{', '.join(list(names)[:4])}, ...)"
        )
    return np.array([index[n] for n in wanted], dtype=np.int64)


def restart_flags(owner: str, episode_start: Any, batch: int) -> np.ndarray:
    """SB3's ``episode_start`` as a boolean mask (batch,): all False when None.

    Raises:
        ValueError: naming ``owner``, unless there is one flag per observation.
    """
    if episode_start is None:
        return np.zeros(batch, dtype=bool)
    start = np.asarray(episode_start, dtype=bool).reshape(-1)
    if start.shape != (batch,):
        raise ValueError(
            f"{owner}: episode_start must have one flag per observation ({batch}), "
            f"got shape {np.shape(episode_start)}"
        )
    return start


def corner_channels(*groups: str) -> tuple[str, ...]:
    """``group_FL, group_FR, group_RL, group_RR`` for each group, in order."""
    return tuple(f"{g}_{c}" for g in groups for c in CORNERS)


class Controller:
    """Base class of the classical laws: subclasses set :attr:`reads` and :meth:`damping`.

    Args:
        env: what the controller is bound to (see :func:`resolve_layout`).

    Attributes:
        name: registry name of the law.
        reads: the observation channels the law reads, by name.
        default_env_options: env options that give a layout with those channels (used
            to build an env for the law when none is given, e.g. by ``roadenv evaluate``).
        observation_names: the bound layout (every channel of the observation).
        config: the bound env's configuration (None if bound to names).
        params: the car whose damper range the law commands.
        env_options: the options that reproduce the bound layout (None if they cannot
            be told from a tuple of names).
    """

    name: str = "controller"
    reads: tuple[str, ...] = ()
    default_env_options: dict[str, Any] = {"obs_mode": "sensors"}
    #: Designed for one speed (a road register): on an env that draws the speed and
    #: observes it, :func:`agents.make_agent` schedules it (:mod:`agents.schedule`).
    speed_dependent: bool = False

    def __init__(self, env: LayoutSource) -> None:
        names, config = resolve_layout(env)
        self.observation_names: tuple[str, ...] = names
        self.config: RideConfig | None = config
        self.params: VehicleParams = config.vehicle if config is not None else VehicleParams()
        self.env_options: dict[str, Any] | None = (
            layout_options(config) if config is not None else layout_options_from_names(names)
        )
        self._columns = bind_channels(type(self).name, names, self.reads)
        self._slot = {n: k for k, n in enumerate(self.reads)}

    @property
    def obs_dim(self) -> int:
        return len(self.observation_names)

    @property
    def c_min(self) -> float:
        return self.params.c_min

    @property
    def c_max(self) -> float:
        return self.params.c_max

    @property
    def design_config(self) -> RideConfig:
        """The bound env's configuration, or the default one when bound to names."""
        return self.config if self.config is not None else RideConfig()

    def gains(self) -> dict[str, Any]:
        """The law's tunable parameters (empty for fixed laws)."""
        return {}

    def bind(self, env: LayoutSource) -> Controller:
        """The same law with the same gains, bound to ``env``'s layout (and car)."""
        return type(self)(env, **self.gains())

    def signals(self, read: np.ndarray, group: str) -> np.ndarray:
        """The four corner channels ``group_FL..RR`` (n, 4) from the columns the law reads."""
        k = self._slot[f"{group}_FL"]
        return read[:, k : k + 4]

    def damping(self, read: np.ndarray) -> np.ndarray:
        """Damper coefficients (n, 4) [N s/m] from the channels of :attr:`reads` (n, len(reads))."""
        raise NotImplementedError

    def check_observation(self, observation: np.ndarray) -> tuple[np.ndarray, bool]:
        """A float64 batch (n, obs_dim) of ``observation`` and whether it was a single one."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs[None, :] if single else obs
        if batch.ndim != 2 or batch.shape[1] != self.obs_dim:
            raise ValueError(
                f"{self.name}: bound to an observation of {self.obs_dim} channels "
                f"(env options {self.env_options}); got an observation of shape "
                f"{np.shape(observation)}; bind the controller to the env it drives "
                "(make_agent(name, env))"
            )
        return batch, single

    def damper_coefficients(self, observation: np.ndarray) -> np.ndarray:
        """Damper coefficients [N s/m], (4,) or (n, 4), for observations of the bound layout."""
        batch, single = self.check_observation(observation)
        c = np.asarray(self.damping(batch[:, self._columns]), dtype=np.float64)
        return c[0] if single else c

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3-style prediction: actions (4,) or (n, 4) float32 in [-1, 1], and ``state``.

        ``observation`` is one observation (obs_dim,) or a batch (n, obs_dim) of the
        bound layout. The laws are memoryless and deterministic, so ``state``,
        ``episode_start`` and ``deterministic`` are accepted for compatibility and
        ignored.
        """
        c = self.damper_coefficients(observation)
        return damping_to_action(c, self.c_min, self.c_max).astype(np.float32), state

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.gains().items())
        return f"{type(self).__name__}({args})"


class SensorLaw(Controller):
    """A per-corner law on the ``sensors`` channels it names in :attr:`reads`."""

    reads = corner_channels("body_vel", "deflection_rate")


def clipped_ratio(
    force: np.ndarray, v_r: np.ndarray, c_min: float, c_max: float, active: np.ndarray
) -> np.ndarray:
    """``clip(force / v_r, c_min, c_max)`` where ``active``, else ``c_min``.

    ``force`` is a desired strut force in the damper's own sign (``f = c v_r``), so a
    dissipative demand has ``force / v_r >= 0``. Where v_r = 0 and the demand is
    active the ratio is unbounded and gives c_max.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(v_r != 0.0, force / np.where(v_r != 0.0, v_r, 1.0), np.inf)
    return np.where(active, np.clip(ratio, c_min, c_max), c_min)

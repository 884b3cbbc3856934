"""Residual policies: a learned correction on top of a classical law.

Residual policy learning (Silver et al. 2018, "Residual Policy Learning"; Johannink
et al. 2019, "Residual Reinforcement Learning for Robot Control") trains a network
to correct a controller rather than to replace it. Here the policy's damper command
is

    a = clip(a_law + scale * clip(r, -1, 1), -1, 1)

where ``a_law`` is the law's command on the same observation and ``r`` the network's
output. The network observes the env's observation with ``a_law`` appended as four
channels (:data:`RESIDUAL_CHANNELS`), so it knows what it corrects. With ``r = 0`` the
policy is the law, so learning starts from the law's score, not from random dampers,
and the correction only has to learn what the law's linear model misses (the clipped
semi-active force, the bump stops, the reward's non-quadratic terms).

The law is designed once, for the config it is given (in training: the training
env's, or the recipe's ``residual.env`` over it), and that design is part of the
policy: binding the policy to another condition's env checks the layout and keeps the
design, as a trained network keeps its weights. A law with memory (the Kalman laws)
carries it in the policy's ``state``, restarted at ``episode_start``.

A law scheduled on the speed (:mod:`agents.schedule`) runs, between its grid speeds,
a design a little faster than the episode's speed; the network also sees that lead
(:data:`LEAD_CHANNEL`), so that it can tell an exact design from a leading one. With
``roughness=True`` it also sees what the schedule leaves out, the road's roughness
(:data:`ROUGHNESS_CHANNEL`: the class, from the preview sensor's recent heights).

The same :class:`ResidualBase` drives training (``roadenv.training.residual``'s VecEnv
wrapper) and evaluation (:class:`agents.policy.SB3Policy`), so the two cannot differ.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.base import LayoutSource, resolve_layout, restart_flags
from agents.registry import check_agent_name, make_agent
from agents.schedule import ScheduledLaw
from roadenv.envs.observation import PREVIEW_SIDES
from roadenv.vehicle.params import CORNERS

#: Channels appended to the observation the network sees: the law's command per corner.
RESIDUAL_CHANNELS: tuple[str, ...] = tuple(f"base_action_{c}" for c in CORNERS)
#: Largest residual scale: a correction of at most +-2 spans the whole action range.
MAX_RESIDUAL_SCALE = 2.0
#: What the network sees besides the observation: the law's command; or the command and
#: the law's state estimate (its Kalman filter's estimate, then its Wk filter's state);
#: or the command and its change over the last control step.
RESIDUAL_OBSERVE: tuple[str, ...] = ("command", "estimate", "change")
#: Channels ``observe='change'`` appends after the command: its change per corner.
CHANGE_CHANNELS: tuple[str, ...] = tuple(f"base_action_change_{c}" for c in CORNERS)
#: The channel after those under a law scheduled on the speed (:mod:`agents.schedule`):
#: its design's lead on the episode's speed, ``v_design / v - 1`` (0 at a grid speed).
LEAD_CHANNEL = "base_design_lead"
#: With ``roughness=True`` (and a front preview of at least two points), the last
#: channel: the road's roughness as the preview sensor sees it (the class, which a
#: speed schedule does not follow): log10 of the
#: mean squared slope between adjacent previewed points, both tracks, averaged over
#: the episode so far with a time constant of :data:`ROUGHNESS_SECONDS`.
ROUGHNESS_CHANNEL = "road_roughness"
ROUGHNESS_SECONDS = 1.0


@dataclass
class LawMemory:
    """What a residual policy's law remembers between steps: the law's own state (its
    Kalman filter, or None) and its last command (for ``observe='change'``)."""

    law: Any
    command: np.ndarray
    previous: np.ndarray
    roughness: np.ndarray | None = None  # the running mean squared slope (n,), if observed


def check_residual(law: Any, scale: Any, observe: Any = "command") -> None:
    """Refuse a residual spec before any work: an unknown law, a scale outside (0, 2] or
    an ``observe`` not in :data:`RESIDUAL_OBSERVE`."""
    if observe not in RESIDUAL_OBSERVE:
        raise ValueError(
            f"residual.observe must be one of {', '.join(RESIDUAL_OBSERVE)}, got {observe!r}"
        )
    if law is not None:
        if not isinstance(law, str):
            raise ValueError(f"residual.law must be a law name or None, got {law!r}")
        try:
            check_agent_name(law)
        except ValueError as exc:
            raise ValueError(f"residual.law: {exc}") from exc
    if isinstance(scale, bool) or not isinstance(scale, (int, float)):
        raise ValueError(f"residual.scale must be a number in (0, 2], got {scale!r}")
    if not 0.0 < float(scale) <= MAX_RESIDUAL_SCALE:
        raise ValueError(f"residual.scale must be in (0, {MAX_RESIDUAL_SCALE:g}], got {scale!r}")


class ResidualBase:
    """The law under a residual policy, and the two maps around the network.

    Args:
        law: registry name of the law (e.g. ``preview_lqr_kf``).
        design_env: what the law is designed for and bound to (a RideConfig, an env,
            ...: see :func:`agents.base.resolve_layout`); tuned gains as ``make_agent``.
        scale: the residual's reach in action units (``a_law + scale * r``).
        observe: ``command``: the network sees the observation and the law's command;
            ``estimate``: also the law's state estimate (a law with a Kalman filter
            only), the belief a memoryless network cannot form from one observation;
            ``change``: the command and its change over the last control step (which
            tells the network where the law's command is heading).
        roughness: also show the network the road's roughness from the preview
            (:data:`ROUGHNESS_CHANNEL`; needs 2 front preview points or more).
        gains: law parameters over the tuned ones.
    """

    def __init__(
        self,
        law: str,
        design_env: LayoutSource,
        scale: float = 1.0,
        observe: str = "command",
        *,
        roughness: bool = False,
        **gains: Any,
    ) -> None:
        check_residual(law, scale, observe)
        self.law_name = law
        self.scale = float(scale)
        self.observe = observe
        self.law = make_agent(law, design_env, **gains)
        self.observation_names: tuple[str, ...] = tuple(self.law.observation_names)
        names = list(RESIDUAL_CHANNELS)
        if observe == "estimate":
            new_state = getattr(self.law, "new_state", None)
            if isinstance(self.law, ScheduledLaw):
                raise ValueError(
                    f"residual.observe='estimate' needs lqr_kf or preview_lqr_kf designed for "
                    f"one speed (a fixed speed_kmh); {law!r} is scheduled on the speed here "
                    f"(a Kalman estimate's size changes with it); use residual.observe one of "
                    f"{', '.join(o for o in RESIDUAL_OBSERVE if o != 'estimate')}"
                )
            if new_state is None:
                raise ValueError(
                    f"residual.observe='estimate' needs a law with a state estimate "
                    f"(lqr_kf, preview_lqr_kf), got {law!r}"
                )
            st = new_state(1)
            names += [f"estimate_{i}" for i in range(st.x.shape[1])]
            names += [f"estimate_wk_{i}" for i in range(st.w.shape[1])]
        elif observe == "change":
            names += list(CHANGE_CHANNELS)
        self.scheduled = isinstance(self.law, ScheduledLaw)
        if self.scheduled:
            names.append(LEAD_CHANNEL)
        self.roughness = roughness
        self._slopes: tuple[np.ndarray, np.ndarray] | None = None
        if roughness is not False:
            if roughness is not True:
                raise ValueError(f"residual.roughness must be true or false, got {roughness!r}")
            points = sum(1 for n in self.observation_names if n.startswith("preview_left_"))
            if points < 2:
                raise ValueError(
                    "residual.roughness needs a front preview of at least 2 points "
                    f"(preview_points >= 2), the layout has {points}"
                )
            cfg = self.law.design_config
            index = {n: i for i, n in enumerate(self.observation_names)}
            cols = np.array(
                [
                    [index[f"preview_{side}_{j}"] for j in range(points)]
                    for side in PREVIEW_SIDES[:2]
                ]
            )
            self._slopes = (cols, np.array(cfg.preview_distance / points))
            self._roughness_rate = 1.0 / (ROUGHNESS_SECONDS * cfg.control_hz)
            names.append(ROUGHNESS_CHANNEL)
        self.extra_names: tuple[str, ...] = tuple(names)

    @property
    def network_names(self) -> tuple[str, ...]:
        """The channels the network observes: the env's, then :attr:`extra_names`."""
        return (*self.observation_names, *self.extra_names)

    def check_layout(self, env: LayoutSource) -> None:
        """ValueError unless ``env`` has the layout the law was designed on."""
        names, _ = resolve_layout(env)
        if tuple(names) != self.observation_names:
            raise ValueError(
                f"residual law {self.law_name!r} was designed on a {len(self.observation_names)}"
                f"-channel observation; the env has {len(names)} channels"
            )

    def law_actions(
        self, observation: np.ndarray, state: LawMemory | None, episode_start: np.ndarray | None
    ) -> tuple[np.ndarray, LawMemory]:
        """The law's commands on ``observation`` (one or a batch) and its new memory
        (``state``: the memory the last call returned, None at the start)."""
        actions, inner = self.law.predict(
            observation,
            state=None if state is None else state.law,
            episode_start=episode_start,
            deterministic=True,
        )
        actions = np.asarray(actions, dtype=np.float32)
        if state is not None and np.shape(state.command) != actions.shape:
            raise ValueError(
                f"state: the law's memory holds commands of shape {np.shape(state.command)}, "
                f"these observations give {actions.shape}; pass the state returned for the "
                "same batch of envs (or None to start)"
            )
        previous = actions.copy() if state is None else np.array(state.command, copy=True)
        if episode_start is not None:
            start = np.asarray(episode_start, dtype=bool).reshape(-1)
            if actions.ndim == 1:
                previous = actions.copy() if start.any() else previous
            else:
                previous[start] = actions[start]  # an episode's first command has no change
        roughness = None
        if self._slopes is not None:
            roughness = self._roughness(observation, state, episode_start)
        return actions, LawMemory(inner, actions, previous, roughness)

    def _roughness(
        self, observation: np.ndarray, state: LawMemory | None, episode_start: np.ndarray | None
    ) -> np.ndarray:
        """The running mean squared preview slope (n,), restarted at an episode's start."""
        assert self._slopes is not None
        cols, dx = self._slopes
        obs = np.asarray(observation, dtype=np.float64).reshape(-1, len(self.observation_names))
        heights = obs[:, cols]  # (n, 2 sides, points)
        now = np.mean((np.diff(heights, axis=2) / dx) ** 2, axis=(1, 2))
        if state is None or state.roughness is None:
            return now
        start = restart_flags(self.law_name, episode_start, now.shape[0])
        before = np.asarray(state.roughness, dtype=np.float64)
        return np.where(start, now, before + self._roughness_rate * (now - before))

    def augment(
        self, observation: np.ndarray, law_actions: np.ndarray, law_state: LawMemory | None = None
    ) -> np.ndarray:
        """The network's input: the observation with the law's commands appended (and,
        with ``observe='estimate'``, the estimate held in ``law_state``, the memory the
        law returned with those commands; with ``observe='change'``, the commands minus
        the ones before them), then under a scheduled law its design's lead, and with
        ``roughness`` the road's roughness held in ``law_state``)."""
        parts = [np.asarray(observation, dtype=np.float32), np.asarray(law_actions, np.float32)]
        if self.observe == "estimate":
            single = parts[0].ndim == 1
            x = np.asarray(law_state.law.x, dtype=np.float32)
            w = np.asarray(law_state.law.w, dtype=np.float32)
            parts += [x[0], w[0]] if single else [x, w]
        elif self.observe == "change":
            parts.append(parts[1] - np.asarray(law_state.previous, dtype=np.float32))
        if self.scheduled:
            lead = self.law.design_lead(observation, law_state.law).astype(np.float32)
            parts.append(lead if parts[0].ndim == 1 else lead[:, None])
        if self._slopes is not None:
            rough = np.log10(np.maximum(law_state.roughness, 1e-12)).astype(np.float32)
            parts.append(rough if parts[0].ndim == 1 else rough[:, None])
        return np.concatenate(parts, axis=-1)

    def combine(self, law_actions: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """``clip(a_law + scale * clip(r, -1, 1), -1, 1)`` as float32."""
        r = np.clip(np.asarray(residual, dtype=np.float32), -1.0, 1.0)
        out = np.clip(np.asarray(law_actions, dtype=np.float32) + self.scale * r, -1.0, 1.0)
        return out.astype(np.float32)

    def __repr__(self) -> str:
        return f"ResidualBase({self.law_name!r}, scale={self.scale:g}, observe={self.observe!r})"

"""Gain scheduling on the speed: one design per speed of a grid, picked per episode.

The model-based laws with a road register (``preview_lqr``, ``lqr_kf``,
``preview_lqr_kf``) are designed for one speed: the register runs at the control
rate while the road is sampled in space, so the speed sets how many steps the rear
wheels lag the front ones and how early the law acts on a previewed height
(:func:`agents.road_model.fixed_speed`). An env that draws its speed each episode
(``speed_kmh=(lo, hi)``) and puts it in the observation (``observe_speed=True``: a
car knows its speed) gets such a law *scheduled*: :func:`make_agent
<agents.registry.make_agent>` designs it at every speed of the grid
:func:`schedule_speeds` (``lo``, ``hi`` and the multiples of :data:`SCHEDULE_STEP_KMH`
between them) and each episode runs the slowest design at or above its speed, picked at the
episode's first observation and held to its end (the speed is constant over an
episode). Driven at a grid speed, the scheduled law is the law designed for that speed,
command for command.

Between grid speeds an episode runs that design, not the nearest one. The law's score is lopsided in its design speed: a design up to 10 % too
fast scores better than the driven speed's own (it acts on the previewed road a little
early, as the damper's response lag, which the design model omits, asks), and a design
too slow scores much worse (at C 70 km/h: -0.724 designed for 70, -0.702 for 75, -0.779
for 65; ``python benchmarks/law_design_speed.py``). The second table of
``python benchmarks/law_schedule.py`` measures the grid's effect between its speeds.
An episode at a speed outside the range runs a design of its own, at the multiple of
the step at or above its speed, built when it is first needed.

The road class and the payload are not scheduled: the designs take the bound
configuration's (its first class, the car without payload). Neither is observed, and
neither moves the law's score much: driven at B 100, C 70 and D 50 km/h, the law
designed for any of the classes B, C and D scores within 0.1 % of the law designed for
the driven class (``python benchmarks/law_schedule.py``); the design model holds the
car without payload.

Each design keeps its own memory for every env (a Kalman law's estimate has a size
that depends on the speed); a step runs each design on the envs that drive it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.base import Controller, LayoutSource, resolve_layout, restart_flags
from roadenv._validation import check_positive
from roadenv.envs.config import RideConfig
from roadenv.envs.observation import SPEED_CHANNEL

#: Spacing of the speed grid of a scheduled law [km/h].
SCHEDULE_STEP_KMH = 5.0
#: A speed this close to a design's [km/h] runs that design (the observation is float32).
SPEED_TOLERANCE_KMH = 0.01
_SPEED = SPEED_CHANNEL[0]


def schedule_speeds(lo: float, hi: float, step: float = SCHEDULE_STEP_KMH) -> tuple[float, ...]:
    """The design speeds [km/h] of a law scheduled over ``[lo, hi]``: both ends and the
    multiples of ``step`` strictly between them, ascending."""
    step = check_positive("step", step)
    if not 0.0 < lo <= hi:
        raise ValueError(f"a speed range must have 0 < low <= high, got ({lo!r}, {hi!r})")
    inner = np.arange(math.floor(lo / step) + 1, math.ceil(hi / step)) * step
    grid = {float(lo), float(hi), *(float(v) for v in inner if lo < v < hi)}
    return tuple(sorted(grid))


def is_scheduled(config: RideConfig | None) -> bool:
    """Whether a speed-dependent law bound to ``config`` is scheduled: the speed is
    drawn from a range and observed."""
    if config is None:
        return False
    lo, hi = config.speed_range_kmh
    return hi > lo and config.observe_speed


@dataclass
class ScheduleState:
    """A scheduled law's memory (SB3's ``state``): each env's design (an index into
    :attr:`ScheduledLaw.speeds`) and each design's own memory of every env (None for
    a memoryless law)."""

    design: np.ndarray  # -1: no design yet (the next step starts an episode)
    memory: list[Any]


def _rows(memory: Any, rows: np.ndarray) -> Any:
    """The memory of the envs ``rows`` (a copy), for a dataclass of per-env arrays."""
    if memory is None:
        return None
    fields = memory.__dict__
    return type(memory)(**{k: v[rows] for k, v in fields.items()})


def _put(memory: Any, rows: np.ndarray, sub: Any) -> None:
    """Write the memory ``sub`` of the envs ``rows`` back into ``memory``."""
    if memory is None:
        return
    for k, v in memory.__dict__.items():
        v[rows] = sub.__dict__[k]


class ScheduledLaw(Controller):
    """A speed-dependent law designed at each speed of a grid; each episode runs the
    slowest design at or above its observed speed (module docstring).

    Args:
        law: the law's class (``PreviewLQR``, ``LQRKF``, ``PreviewLQRKF``).
        env: what it is bound to: a layout with the ``speed`` channel and a
            configuration that draws the speed from a range.
        step: the grid's spacing [km/h].
        **gains: the law's parameters, the same at every speed.
    """

    def __init__(
        self,
        law: type[Controller],
        env: LayoutSource,
        step: float = SCHEDULE_STEP_KMH,
        **gains: Any,
    ) -> None:
        names, config = resolve_layout(env)
        if not is_scheduled(config):
            raise ValueError(
                f"{law.name}: a speed schedule needs an env that draws speed_kmh from a range "
                "and observes it (observe_speed=True)"
            )
        assert config is not None
        lo, hi = config.speed_range_kmh
        self.name = law.name
        self.law_class = law
        self.step = check_positive("step", step)
        self.speeds = schedule_speeds(lo, hi, self.step)
        self._config = config
        self._gains = dict(gains)
        self.designs: tuple[Controller, ...] = tuple(
            law(dataclasses.replace(config, speed_kmh=v), **gains) for v in self.speeds
        )
        # Designs outside the range, built on first use (speed [km/h] -> index).
        self._all: list[Controller] = list(self.designs)
        self._extra: dict[float, int] = {}
        self.reads = (*self.designs[0].reads, _SPEED)
        self.default_env_options = {**law.default_env_options, "observe_speed": True}
        super().__init__(env)
        self._speed_col = int(self._columns[-1])
        self._grid_kmh = np.asarray(self.speeds)
        self._all_kmh = np.asarray(self.speeds)
        self._stateful = callable(getattr(self.designs[0], "new_state", None))

    def gains(self) -> dict[str, Any]:
        return self.designs[0].gains()

    def bind(self, env: LayoutSource) -> Controller:
        return type(self)(self.law_class, env, self.step, **self.gains())

    def design_index(self, speed: np.ndarray) -> np.ndarray:
        """The design of each speed [m/s]: the slowest grid design at or above it (within
        :data:`SPEED_TOLERANCE_KMH`), an index into :attr:`speeds`. A speed outside the
        grid's range gets a design of its own, at the multiple of :attr:`step` at or
        above it, built on first use (index ``len(speeds)`` and up): the range's
        end is too far from such a speed (at 30 km/h the 40 km/h design leads by 33 %)."""
        kmh = np.asarray(speed, dtype=np.float64).reshape(-1) * 3.6 - SPEED_TOLERANCE_KMH
        idx = np.searchsorted(self._grid_kmh, kmh, side="left")
        lo, hi = self.speeds[0] - 2 * SPEED_TOLERANCE_KMH, self.speeds[-1]
        for i in np.flatnonzero((kmh < lo) | (kmh > hi)):
            target = max(self.step, math.ceil(kmh[i] / self.step) * self.step)
            if kmh[i] < lo and target >= self.speeds[0]:
                idx[i] = 0  # the range's low end is the slowest design at or above it
            else:
                idx[i] = self._outside(target)
        return idx

    @property
    def design_speeds(self) -> tuple[float, ...]:
        """The speed [km/h] of every design built so far, by design index: the grid
        (:attr:`speeds`), then the speeds outside its range, in the order they came."""
        return tuple(float(v) for v in self._all_kmh)

    def _outside(self, kmh: float) -> int:
        """The index of the design at ``kmh`` outside the grid's range, built if new."""
        if kmh not in self._extra:
            config = dataclasses.replace(self._config, speed_kmh=kmh)
            self._all.append(self.law_class(config, **self._gains))
            self._extra[kmh] = len(self._all) - 1
            self._all_kmh = np.append(self._all_kmh, kmh)
        return self._extra[kmh]

    def design_lead(self, observation: np.ndarray, state: ScheduleState) -> np.ndarray:
        """How much faster than each env's speed its design is, ``v_design / v - 1``
        (n,): 0 at a grid speed, up to ``step / v`` between (the design's timing lead)."""
        batch, _ = self.check_observation(observation)
        self._check_state(state, batch.shape[0])
        speed = np.maximum(batch[:, self._speed_col] * 3.6, 1e-9)
        return self._all_kmh[np.maximum(state.design, 0)] / speed - 1.0

    def _check_state(self, state: Any, n: int) -> None:
        if not isinstance(state, ScheduleState) or state.design.shape != (n,):
            got = (
                f"a ScheduleState of {state.design.shape[0]} envs"
                if isinstance(state, ScheduleState)
                else type(state).__name__
            )
            raise ValueError(
                f"{self.name}: state must be the ScheduleState this law returned for a "
                f"batch of {n} (or None at the first step), got {got}"
            )

    def new_state(self, batch: int) -> ScheduleState:
        """The memory of ``batch`` envs before their first episode: no design yet (-1),
        so the next :meth:`predict` starts every env's episode."""
        memory = [d.new_state(batch) if self._stateful else None for d in self._all]
        return ScheduleState(np.full(batch, -1, dtype=np.int64), memory)

    def damping(self, read: np.ndarray) -> np.ndarray:
        raise TypeError(
            f"the scheduled {self.name} picks its design at an episode's start: call "
            "predict(observation, state, episode_start), which carries it"
        )

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3-style prediction with memory, as the law's own: ``state`` is None at the
        first call or the :class:`ScheduleState` the last call returned."""
        batch, single = self.check_observation(observation)
        n = batch.shape[0]
        if state is None:
            state, start = self.new_state(n), np.ones(n, dtype=bool)
        else:
            self._check_state(state, n)
            start = restart_flags(self.name, episode_start, n) | (state.design < 0)
        if start.any():
            state.design[start] = self.design_index(batch[start, self._speed_col])
            while len(state.memory) < len(self._all):  # a design built since the state was
                d = self._all[len(state.memory)]
                state.memory.append(d.new_state(n) if self._stateful else None)
        used = np.unique(state.design)
        if used.size == 1:  # one speed for the whole batch (e.g. an evaluation): no copies
            d = int(used[0])
            actions, state.memory[d] = self._all[d].predict(batch, state.memory[d], start)
            return (actions[0] if single else actions), state
        actions = np.empty((n, 4), dtype=np.float32)
        for d in used:
            rows = np.flatnonzero(state.design == d)
            memory = state.memory[d]
            sub = _rows(memory, rows)
            a, sub = self._all[d].predict(batch[rows], sub, start[rows])
            _put(memory, rows, sub)
            actions[rows] = a
        return (actions[0] if single else actions), state

    def __repr__(self) -> str:
        return (
            f"ScheduledLaw({self.law_class.__name__}, {len(self.speeds)} speeds "
            f"{self.speeds[0]:g}..{self.speeds[-1]:g} km/h, {self.gains()})"
        )

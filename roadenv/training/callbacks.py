"""SB3 callbacks of a training run: signals, checkpoints, the episode log, validation.

- :class:`SignalStop` turns SIGINT/SIGTERM into a clean stop: the handler only sets
  a flag; the callback sees it at the next env step and ends ``learn()``, after
  which the trainer writes a last checkpoint. A second signal is not caught.
  Outside the main thread (a Ray Tune trial) it installs nothing: Python delivers
  signals to the main thread only, and the trial's process owns them.
- :class:`PeriodicCheckpoint` writes a checkpoint every ``freq`` env steps.
- :class:`EpisodeLog` keeps every finished training episode (from ``VecMonitor``)
  for the learning curve and appends them to ``episodes.csv``.
- :class:`Validation` runs the deterministic policy on fixed validation roads every
  ``freq`` env steps and keeps the best model as a run directory ``best/``.
- :class:`TrainingProgress` shows the session's progress over the steps SB3 will
  train (the budget rounded up to whole rollouts; :func:`roadenv._progress.progress_bar`).
"""

from __future__ import annotations

import csv
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from roadenv._progress import ProgressBar, progress_bar

EPISODES_CSV = "episodes.csv"
VALIDATION_CSV = "validation.csv"
EPISODE_FIELDS = ("timesteps", "episode_reward", "episode_length", "reward_per_step", "wall_s")
VALIDATION_FIELDS = (
    "timesteps",
    "mean_reward",
    "body_acc_weighted_rms",
    "tire_force_rms",
    "bump_contacts",
    "terminated",
    "comfort_pct",
    "tyre_pct",
    "wall_s",
)


class TrainingProgress(BaseCallback):
    """The progress of one ``learn()`` over ``total`` steps: a bar on a terminal, plain
    lines in a log (:func:`roadenv._progress.progress_bar`), counting the steps SB3
    counts (``n_envs`` per env step; decisions under an action repeat)."""

    def __init__(self, total: int, desc: str = "training") -> None:
        super().__init__()
        self.total = int(total)
        self.desc = desc
        self.bar: ProgressBar | None = None

    def _on_training_start(self) -> None:
        self.bar = progress_bar(self.total, self.desc, "steps")

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class SignalStop(BaseCallback):
    """Stop ``learn()`` cleanly on SIGINT or SIGTERM (see the module docstring).

    Use as a context manager around ``learn()``: the handlers are installed on entry
    and the previous ones restored on exit. ``received`` is the signal number, if any.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        super().__init__()
        self.received: int | None = None
        self._previous: dict[int, Any] = {}

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        self.received = signum
        # A second signal gets the previous behaviour (e.g. KeyboardInterrupt).
        for s, h in self._previous.items():
            signal.signal(s, h)

    def __enter__(self) -> SignalStop:
        if threading.current_thread() is not threading.main_thread():
            return self  # signal.signal works in the main thread only
        for s in self.SIGNALS:
            self._previous[s] = signal.getsignal(s)
            signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for s, h in self._previous.items():
            signal.signal(s, h)
        self._previous.clear()

    def _on_step(self) -> bool:
        return self.received is None


class PeriodicCheckpoint(BaseCallback):
    """Call ``save(model)`` every ``freq`` env steps (counted in ``num_timesteps``)."""

    def __init__(self, freq: int, save: Callable[[], Any]) -> None:
        super().__init__()
        self.freq = int(freq)
        self.save = save
        self._next = 0

    def _on_training_start(self) -> None:
        n = self.model.num_timesteps
        self._next = (n // self.freq + 1) * self.freq if self.freq > 0 else 0

    def _on_step(self) -> bool:
        if self.freq > 0 and self.model.num_timesteps >= self._next:
            self.save()
            self._next = (self.model.num_timesteps // self.freq + 1) * self.freq
        return True


class EpisodeLog(BaseCallback):
    """Every finished training episode: steps, return, length, return per step, wall time.

    Rows are buffered and appended to ``path`` by :meth:`flush` (the trainer calls it
    with every checkpoint and at the end), so the file never holds episodes past the
    last checkpoint except after a crash; :meth:`truncate` drops those on resume.
    """

    def __init__(self, path: Path, wall_offset: float = 0.0) -> None:
        super().__init__()
        self.path = Path(path)
        self.wall_offset = float(wall_offset)
        self.rows: list[tuple[int, float, int, float, float]] = []
        self._t0 = time.perf_counter()

    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            ep = info.get("episode")
            if ep is not None:
                r, n = float(ep["r"]), int(ep["l"])
                wall = self.wall_offset + time.perf_counter() - self._t0
                self.rows.append((int(self.model.num_timesteps), r, n, r / max(n, 1), wall))
        return True

    def flush(self) -> None:
        """Append the buffered rows to the CSV (with a header if the file is new)."""
        new = not self.path.is_file()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "a", newline="") as fh:
            w = csv.writer(fh)
            if new:
                w.writerow(EPISODE_FIELDS)
            for row in self.rows:
                w.writerow([row[0], f"{row[1]:.6g}", row[2], f"{row[3]:.6g}", f"{row[4]:.2f}"])
        self.rows.clear()

    @staticmethod
    def truncate(path: Path, num_timesteps: int) -> None:
        """Drop rows logged after ``num_timesteps`` (episodes past the last checkpoint)."""
        truncate_csv(path, num_timesteps)


def truncate_csv(path: Path, num_timesteps: int) -> None:
    """Keep the header and the rows whose ``timesteps`` column is <= ``num_timesteps``."""
    if not path.is_file():
        return
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return
    kept = [rows[0]] + [r for r in rows[1:] if r and int(r[0]) <= num_timesteps]
    if len(kept) == len(rows):
        return
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", newline="") as fh:
        csv.writer(fh).writerows(kept)
    tmp.replace(path)


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """A CSV of numbers written by these callbacks, as column arrays (empty if absent)."""
    if not Path(path).is_file():
        return {}
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if len(rows) < 2:
        return {name: np.zeros(0) for name in (rows[0] if rows else [])}
    header, body = rows[0], rows[1:]
    return {name: np.array([float(r[i]) for r in body]) for i, name in enumerate(header)}


class Validation(BaseCallback):
    """Deterministic evaluation on fixed validation roads every ``freq`` env steps.

    ``evaluate(model)`` returns a dict with at least ``mean_reward`` (per step); the
    rows go to ``validation.csv`` and SB3's logger (``eval/...``),
    ``on_best(model)`` is called on a new best mean reward, and then
    ``on_result(num_timesteps, row)`` with every evaluation (a sweep reports it).
    """

    def __init__(
        self,
        freq: int,
        evaluate: Callable[[Any], dict[str, float]],
        path: Path,
        on_best: Callable[[Any], None] | None = None,
        best: float = -np.inf,
        wall_offset: float = 0.0,
        on_result: Callable[[int, dict[str, float]], None] | None = None,
    ) -> None:
        super().__init__()
        self.freq = int(freq)
        self.evaluate = evaluate
        self.path = Path(path)
        self.on_best = on_best
        self.on_result = on_result
        self.best = float(best)
        self.wall_offset = float(wall_offset)
        self._next = 0
        self._t0 = time.perf_counter()

    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()
        n = self.model.num_timesteps
        self._next = (n // self.freq + 1) * self.freq

    def _on_step(self) -> bool:
        if self.model.num_timesteps >= self._next:
            self.run()
            self._next = (self.model.num_timesteps // self.freq + 1) * self.freq
        return True

    def run(self) -> dict[str, float]:
        """Evaluate now, log, write a row, and keep the model if it is the best so far."""
        res = self.evaluate(self.model)
        wall = self.wall_offset + time.perf_counter() - self._t0
        for k, v in res.items():
            self.logger.record(f"eval/{k}", v)
        new = not self.path.is_file()
        with open(self.path, "a", newline="") as fh:
            w = csv.writer(fh)
            if new:
                w.writerow(VALIDATION_FIELDS)
            w.writerow(
                [self.model.num_timesteps]
                + [f"{res.get(k, float('nan')):.6g}" for k in VALIDATION_FIELDS[1:-1]]
                + [f"{wall:.2f}"]
            )
        if res["mean_reward"] > self.best:
            self.best = res["mean_reward"]
            if self.on_best is not None:
                self.on_best(self.model)
        if self.on_result is not None:
            self.on_result(int(self.model.num_timesteps), res)
        return res

"""The progress of a long job: a tqdm bar on a terminal, plain lines anywhere else.

Every long job of the project (training, the evaluation, the oracle, Table 2) shows
its progress through :func:`progress_bar`. On a terminal, or in a notebook, that is
a tqdm bar. When the stream is not a terminal (a pipe, ``tee``, a log file), a bar
would only show when the job ends, so it prints a plain line every
:data:`LINE_PERCENT` percent instead, flushed at once::

    evaluate: 12/50 agents (24 %), 31 s, about 1 min 38 s left; C 70 km/h: skyhook
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterable, Iterator
from typing import Any, Protocol, TypeVar

#: A plain progress line every this many percent of the job (and one at its end).
LINE_PERCENT = 5.0

T = TypeVar("T")


class ProgressBar(Protocol):
    """What a job calls on its progress (tqdm's names)."""

    def update(self, n: int = 1) -> Any: ...

    def set_postfix_str(self, s: str = "") -> Any: ...

    def close(self) -> Any: ...


def progress_bar(
    total: int,
    desc: str,
    unit: str,
    *,
    enabled: bool = True,
    leave: bool = True,
    stream: Any = None,
) -> ProgressBar:
    """The progress of a job of ``total`` units: a tqdm bar where ``stream`` (stderr by
    default) is a terminal or in a notebook, else plain lines (see the module docstring);
    nothing if not ``enabled``. ``unit`` names the counted things (``"roads"``);
    ``leave=False`` clears a terminal's bar when it closes (a nested bar)."""
    if isinstance(total, bool) or not isinstance(total, int) or total < 0:
        raise ValueError(f"total must be an integer >= 0, got {total!r}")
    if not enabled:
        return _Silent()
    out = sys.stderr if stream is None else stream
    if _interactive(out):
        from tqdm.auto import tqdm

        return tqdm(total=total, desc=desc, unit=unit, leave=leave, file=out)  # type: ignore[no-any-return]
    return LineProgress(total, desc, unit, out)


def progress_iter(
    items: Iterable[T],
    desc: str,
    unit: str,
    *,
    enabled: bool = True,
    leave: bool = True,
    stream: Any = None,
    postfix: Any = None,
) -> Iterator[T]:
    """``items`` one by one, with :func:`progress_bar` over them; ``postfix(item)``, if
    given, is the text shown beside the progress after each item."""
    seq = list(items)
    bar = progress_bar(len(seq), desc, unit, enabled=enabled, leave=leave, stream=stream)
    try:
        for item in seq:
            yield item
            if postfix is not None:
                bar.set_postfix_str(str(postfix(item)))
            bar.update(1)
    finally:
        bar.close()


def _interactive(stream: Any) -> bool:
    """Whether a bar can be drawn on ``stream``: a terminal, or a Jupyter kernel."""
    if "ipykernel" in sys.modules:
        return True
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty()) if callable(isatty) else False
    except (OSError, ValueError):  # a closed or detached stream
        return False


def format_seconds(seconds: float) -> str:
    """``42 s``, ``3 min 05 s``, ``2 h 07 min``."""
    s = max(0, int(round(seconds)))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class LineProgress:
    """Plain progress lines for a stream that is not a terminal (see the module docstring).

    ``update`` counts; a line is printed each time the count passes another
    :data:`LINE_PERCENT` percent of ``total``, and ``close`` prints the last count if
    no line showed it (a job that ends early, or is interrupted).
    """

    def __init__(self, total: int, desc: str, unit: str, stream: Any) -> None:
        self.total = int(total)
        self.desc = desc
        self.unit = unit
        self.stream = stream
        self.n = 0
        self.postfix = ""
        self._step = max(1, math.ceil(self.total * LINE_PERCENT / 100.0))
        self._next = self._step
        self._shown = 0
        self._t0 = time.perf_counter()
        self._closed = False

    def update(self, n: int = 1) -> None:
        self.n += int(n)
        if self.n >= self._next or (self.n >= self.total > self._shown):
            self._line()
            self._next = (self.n // self._step + 1) * self._step

    def set_postfix_str(self, s: str = "") -> None:
        self.postfix = str(s)

    def close(self) -> None:
        if not self._closed and self.n != self._shown and self.n > 0:
            self._line()
        self._closed = True

    def _line(self) -> None:
        elapsed = time.perf_counter() - self._t0
        pct = 100.0 * self.n / self.total if self.total else 100.0
        text = f"{self.desc}: {self.n:,}/{self.total:,} {self.unit} ({pct:.0f} %), "
        text += format_seconds(elapsed)
        if 0 < self.n < self.total:
            text += f", about {format_seconds(elapsed * (self.total - self.n) / self.n)} left"
        if self.postfix:
            text += f"; {self.postfix}"
        print(text, file=self.stream, flush=True)
        self._shown = self.n


class _Silent:
    """No progress shown (``enabled=False``)."""

    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, s: str = "") -> None:
        pass

    def close(self) -> None:
        pass

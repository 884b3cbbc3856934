"""The figure of a sweep: the comfort / tyre-load front over the swept configurations.

Built on ``matplotlib.figure.Figure`` (no pyplot state, no backend switch); the
caller writes it (:func:`roadenv.sweep.results.write_summary` does, atomically).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from roadenv.sweep.spec import SweepSpec


def _label(point: dict[str, Any], keys: Sequence[str]) -> str:
    def fmt(v: Any) -> str:
        return f"{v:.3g}" if isinstance(v, float) else str(v)

    if len(keys) == 1:
        return fmt(point.get(keys[0]))
    return ", ".join(f"{k.split('.')[-1]}={fmt(point.get(k))}" for k in keys)


def pareto_front(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the points no other point beats on both x and y (lower is better), by x."""
    order = np.lexsort((y, x))
    front: list[int] = []
    best_y = np.inf
    for i in order:
        if y[i] < best_y:
            front.append(int(i))
            best_y = y[i]
    return np.array(front, dtype=int)


def plot_front(spec: SweepSpec, summaries: Sequence[Any]) -> Figure:
    """Wk-weighted RMS body acceleration against RMS dynamic tyre force, both vs passive
    (``summaries``: the :class:`roadenv.sweep.results.ConfigSummary` rows).

    One point per configuration at the IQM over its seeds, with the 95 % bootstrap
    intervals as error bars and each seed as a small dot; the line joins the
    configurations on the front (none better on both). The classical laws of the
    trials' evaluations are marked as black squares, passive at the origin; the
    shaded corner is the project's target (Wk <= -15 %, tyre load <= +5 %).
    """
    from roadenv.training.final_evaluation import COMFORT_TARGET_PCT, TYRE_TARGET_PCT

    keys = spec.swept_keys
    done = [s for s in summaries if "comfort_pct" in s.metrics and "tyre_pct" in s.metrics]
    fig = Figure(figsize=(7.0, 5.0))
    ax = fig.subplots()
    xs = np.array([s.metrics["tyre_pct"].iqm for s in done])
    ys = np.array([s.metrics["comfort_pct"].iqm for s in done])
    cmap = matplotlib.colormaps["viridis"]
    for j, s in enumerate(done):
        t, c = s.metrics["tyre_pct"], s.metrics["comfort_pct"]
        color = cmap(j / max(1, len(done) - 1))
        ax.plot(t.per_seed, c.per_seed, ".", ms=4, alpha=0.5, color=color)
        ax.errorbar(
            t.iqm,
            c.iqm,
            xerr=[[t.iqm - t.ci95_iqm[0]], [t.ci95_iqm[1] - t.iqm]],
            yerr=[[c.iqm - c.ci95_iqm[0]], [c.ci95_iqm[1] - c.iqm]],
            fmt="o",
            ms=6,
            color=color,
            capsize=2,
            lw=0.9,
        )
        ax.annotate(
            _label(s.point, keys) + f" ({c.seeds} seed{'' if c.seeds == 1 else 's'})",
            (t.iqm, c.iqm),
            xytext=(5, 4),
            textcoords="offset points",
            fontsize=7,
        )
    if len(done) > 1:
        f = pareto_front(xs, ys)
        ax.plot(xs[f], ys[f], "-", color="tab:blue", lw=1.2, alpha=0.6, label="front (IQM)")
    laws: dict[str, list[tuple[float, float, float]]] = {}
    for s in done:
        for law, v in s.baselines.items():
            laws.setdefault(law, []).append(v)
    for law, vals in laws.items():
        c_pct = float(np.mean([v[0] for v in vals]))
        t_pct = float(np.mean([v[1] for v in vals]))
        ax.plot(t_pct, c_pct, "s", color="k", ms=6)
        ax.annotate(law, (t_pct, c_pct), xytext=(5, -10), textcoords="offset points", fontsize=8)
    ax.plot(0.0, 0.0, "x", color="k", ms=7)
    ax.annotate("passive", (0.0, 0.0), xytext=(5, 4), textcoords="offset points", fontsize=8)
    # Keep the target's corner in view, so that every figure shows where it lies.
    ax.plot([TYRE_TARGET_PCT], [COMFORT_TARGET_PCT], alpha=0.0)
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    ax.fill_between(
        [min(x0, TYRE_TARGET_PCT - 1.0), TYRE_TARGET_PCT],
        min(y0, COMFORT_TARGET_PCT - 1.0),
        COMFORT_TARGET_PCT,
        color="tab:green",
        alpha=0.08,
        label=f"target: Wk <= {COMFORT_TARGET_PCT:g} %, tyre <= +{TYRE_TARGET_PCT:g} %",
    )
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.axvline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("RMS dynamic tyre force vs passive [%] (test roads)")
    ax.set_ylabel("Wk-weighted RMS body acceleration vs passive [%]")
    what = ", ".join(keys) if keys else "seeds"
    ax.set_title(f"Comfort / tyre-load front over {what}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    return fig

"""The learning curve of a run: reward per step of the training episodes (and validation)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from roadenv._io import atomic_path
from roadenv.training.callbacks import EPISODES_CSV, VALIDATION_CSV, read_csv

LEARNING_CURVE = "learning_curve.png"


def _rolling(y: np.ndarray, n: int) -> np.ndarray:
    if y.size == 0:
        return y
    n = max(1, min(n, y.size))
    c = np.cumsum(np.insert(y, 0, 0.0))
    out = np.empty_like(y)
    out[n - 1 :] = (c[n:] - c[:-n]) / n
    out[: n - 1] = c[1:n] / np.arange(1, n)
    return out


def plot_learning_curve(
    run_dir: str | Path,
    title: str = "",
    references: Mapping[str, float] | None = None,
    path: str | Path | None = None,
    ylabel: str = "reward per step",
) -> Path:
    """Draw ``learning_curve.png``: episode reward per step vs env steps.

    Training episodes (stochastic policy, from ``episodes.csv``) as points with a
    rolling mean; validation (deterministic policy, ``validation.csv``) as a line if
    present; ``references`` (name -> mean reward per step, e.g. passive and the best
    classical law on the test roads) as horizontal lines. Pass references only when
    they are on the reward the run trained on (``ylabel`` says which reward it is).
    """
    from matplotlib.figure import Figure

    run = Path(run_dir)
    target = Path(path) if path is not None else run / LEARNING_CURVE
    ep = read_csv(run / EPISODES_CSV)
    val = read_csv(run / VALIDATION_CSV)
    fig = Figure(figsize=(7.5, 4.2))
    ax = fig.subplots()
    if ep and ep["timesteps"].size:
        x, y = ep["timesteps"], ep["reward_per_step"]
        ax.plot(x, y, ".", ms=2, alpha=0.25, color="tab:blue", label="training episodes")
        ax.plot(x, _rolling(y, 50), color="tab:blue", lw=1.6, label="training, mean of 50")
    if val and val["timesteps"].size:
        ax.plot(
            val["timesteps"],
            val["mean_reward"],
            "o-",
            ms=3,
            color="tab:orange",
            label="validation (deterministic)",
        )
    styles: list[Any] = ["--", ":", "-."]
    for i, (name, value) in enumerate((references or {}).items()):
        ax.axhline(
            value, ls=styles[i % len(styles)], color="0.3", lw=1.0, label=f"{name} (test roads)"
        )
    ax.set_xlabel("env steps")
    ax.set_ylabel(ylabel)
    if ep and ep["timesteps"].size:
        lo = float(np.percentile(ep["reward_per_step"], 5))
        hi = max(float(np.max(ep["reward_per_step"])), *(references or {0: -np.inf}).values())
        ax.set_ylim(min(lo, *(references or {0: np.inf}).values()) - 0.05, hi + 0.05)
    ax.set_title(title or run.name)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    with atomic_path(target) as tmp:
        fig.savefig(tmp, dpi=110)
    return target

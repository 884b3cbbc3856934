"""Figures of an evaluation: metrics against passive, the body-acceleration PSD, the
comfort / tyre-load trade-off, and the reward per step against the oracle and the
active limit.

Built on ``matplotlib.figure.Figure`` (no pyplot and no backend set: saving a Figure
renders with Agg); the caller writes them (``roadenv.evaluation.report.save`` does so
atomically).
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from roadenv.evaluation.results import EvaluationResult

#: Metrics of the bar chart: name -> axis label.
BAR_METRICS: dict[str, str] = {
    "body_acc_weighted_rms": "Wk RMS acc",
    "vdv": "VDV",
    "roll_rms": "roll RMS",
    "pitch_rms": "pitch RMS",
    "tire_load_rel_rms": "tyre load RMS",
    "deflection_rms": "deflection RMS",
    "mean_reward": "cost/step (-reward)",
}


def plot_metrics_vs_passive(
    result: EvaluationResult, metrics: Sequence[str] | None = None
) -> Figure:
    """Grouped bars: change of each metric against passive [%], one panel per condition.

    Error bars are the 95 % confidence interval of the agent's mean divided by the
    passive mean. ``mean_reward`` is shown as the change of the cost (minus the
    reward), so that lower is better for every bar.
    """
    names = list(metrics) if metrics is not None else list(BAR_METRICS)
    agents = [a for a in result.agents if a != result.reference]
    n_cond = len(result.conditions)
    fig = Figure(figsize=(max(7.0, 1.1 * len(names) + 0.4 * len(agents)), 3.2 * n_cond))
    axes = fig.subplots(n_cond, 1, squeeze=False)[:, 0]
    x = np.arange(len(names))
    width = 0.8 / max(1, len(agents))
    cmap = matplotlib.colormaps["tab10"]
    for ax, cond in zip(axes, result.conditions, strict=True):
        ref = cond.stats[result.reference]
        for j, agent in enumerate(agents):
            vals, lo, hi = [], [], []
            for m in names:
                st = cond.stats[agent][m]
                r = ref[m].mean
                sign = -1.0 if m == "mean_reward" else 1.0
                if r == 0.0 or not np.isfinite(st.vs_passive_pct):
                    vals.append(np.nan)
                    lo.append(0.0)
                    hi.append(0.0)
                    continue
                v = sign * st.vs_passive_pct
                half = 100.0 * (st.ci95[1] - st.ci95[0]) / 2.0 / abs(r)
                vals.append(v)
                lo.append(half if np.isfinite(half) else 0.0)
                hi.append(half if np.isfinite(half) else 0.0)
            ax.bar(
                x + (j - (len(agents) - 1) / 2) * width,
                vals,
                width,
                yerr=[lo, hi],
                label=agent,
                color=cmap(result.agents.index(agent) % 10),
                capsize=1.5,
                error_kw={"linewidth": 0.6},
            )
        ax.axhline(0.0, color="k", linewidth=0.8)
        ax.set_xticks(x, [BAR_METRICS.get(m, m) for m in names], fontsize=8)
        ax.set_ylabel("change vs passive [%]")
        ax.set_title(
            f"{cond.road_heading}, {cond.speed_kmh:g} km/h "
            f"({result.episodes} roads; lower is better)",
            fontsize=9,
        )
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=7, ncol=min(5, max(1, len(agents))), loc="best")
    fig.tight_layout()
    return fig


def plot_psd(result: EvaluationResult) -> Figure:
    """Welch PSD of the heave acceleration at the c.o.g. per agent, one panel per condition."""
    n_cond = len(result.conditions)
    fig = Figure(figsize=(6.5, 3.4 * n_cond))
    axes = fig.subplots(n_cond, 1, squeeze=False)[:, 0]
    cmap = matplotlib.colormaps["tab10"]
    for ax, cond in zip(axes, result.conditions, strict=True):
        for j, agent in enumerate(result.agents):
            f, p = cond.psd.get(agent, (np.zeros(0), np.zeros(0)))
            if f.size < 2:
                continue
            ref = agent == result.reference
            ax.loglog(
                f[1:],
                p[1:],
                label=agent,
                color="k" if ref else cmap(j % 10),
                linewidth=1.6 if ref else 1.0,
            )
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("PSD of heave acc [(m/s²)²/Hz]")
        ax.set_title(
            f"Body heave acceleration, {cond.road_title}, {cond.speed_kmh:g} km/h",
            fontsize=9,
        )
        ax.grid(which="both", alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return fig


def plot_comfort_vs_tyre(result: EvaluationResult) -> Figure:
    """The ride-comfort / road-holding trade-off: one point per agent, one panel per condition.

    x: RMS dynamic tyre load (mean of the four corners, relative to the static load)
    against passive [%]; y: Wk-weighted RMS body acceleration against passive [%].
    Lower left is better on both; error bars are the 95 % confidence intervals of the
    means, relative to the passive mean.
    """
    n_cond = len(result.conditions)
    fig = Figure(figsize=(6.0, 4.2 * n_cond))
    axes = fig.subplots(n_cond, 1, squeeze=False)[:, 0]
    cmap = matplotlib.colormaps["tab10"]
    xm, ym = "tire_load_rel_rms", "body_acc_weighted_rms"
    for ax, cond in zip(axes, result.conditions, strict=True):
        ref = cond.stats[result.reference]
        for agent in result.agents:
            sx, sy = cond.stats[agent][xm], cond.stats[agent][ym]
            x, y = sx.vs_passive_pct, sy.vs_passive_pct
            if not (np.isfinite(x) and np.isfinite(y)):
                continue
            ex = [[100 * (sx.mean - sx.ci95[0]) / ref[xm].mean],
                  [100 * (sx.ci95[1] - sx.mean) / ref[xm].mean]]  # fmt: skip
            ey = [[100 * (sy.mean - sy.ci95[0]) / ref[ym].mean],
                  [100 * (sy.ci95[1] - sy.mean) / ref[ym].mean]]  # fmt: skip
            is_ref = agent == result.reference
            color = "k" if is_ref else cmap(result.agents.index(agent) % 10)
            ax.errorbar(x, y, xerr=ex, yerr=ey, fmt="o", ms=5, color=color, capsize=2, lw=0.8)
            ax.annotate(agent, (x, y), xytext=(4, 4), textcoords="offset points", fontsize=7)
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("RMS dynamic tyre load vs passive [%]")
        ax.set_ylabel("Wk-weighted RMS body acc vs passive [%]")
        ax.set_title(
            f"Comfort against road holding, {cond.road_title}, {cond.speed_kmh:g} km/h",
            fontsize=9,
        )
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_reward_per_step(result: EvaluationResult) -> Figure:
    """Mean reward per step of every agent, one panel per condition, higher is better.

    One point per agent with the 95 % confidence interval of its mean (passive in
    black), labelled with its gap closed when the evaluation has an oracle; the oracle
    (the non-causal semi-active optimum) and the active limit (optimal active control
    on the linear model, when given) are horizontal lines across the panel.
    """
    n_cond = len(result.conditions)
    agents = [a for a in result.agents if a != result.oracle]
    fig = Figure(figsize=(max(6.5, 0.6 * len(agents) + 3.0), 3.4 * n_cond))
    axes = fig.subplots(n_cond, 1, squeeze=False)[:, 0]
    cmap = matplotlib.colormaps["tab10"]
    for index, (ax, cond) in enumerate(zip(axes, result.conditions, strict=True)):
        for xi, agent in enumerate(agents):
            st = cond.stats[agent]["mean_reward"]
            err = [[st.mean - st.ci95[0]], [st.ci95[1] - st.mean]]
            if not np.all(np.isfinite(err)):
                err = [[0.0], [0.0]]
            ref = agent == result.reference
            color = "k" if ref else cmap(result.agents.index(agent) % 10)
            ax.errorbar(xi, st.mean, yerr=err, fmt="o", ms=5, color=color, capsize=3, lw=0.9)
            g = result.gap_closed(index, agent)
            if g is not None and np.isfinite(g):
                ax.annotate(f"{g:.2f}", (xi, st.mean), xytext=(6, 0), textcoords="offset points",
                            va="center", fontsize=7)  # fmt: skip
        if result.oracle is not None:
            r_o = cond.stats[result.oracle]["mean_reward"].mean
            ax.axhline(r_o, color="tab:green", linestyle="--", linewidth=1.2,
                       label=f"{result.oracle} (semi-active optimum): {r_o:.3f}")  # fmt: skip
        if cond.active_bound_reward is not None:
            ax.axhline(cond.active_bound_reward, color="tab:red", linestyle=":", linewidth=1.4,
                       label=f"active limit: {cond.active_bound_reward:.3f}")  # fmt: skip
        ax.set_xticks(np.arange(len(agents)), agents, rotation=30, ha="right", fontsize=8)
        ax.set_xlim(-0.6, len(agents) - 0.2)
        ax.set_ylabel("mean reward per step")
        title = f"Reward per step, road class {cond.road_class}, {cond.speed_kmh:g} km/h"
        if result.oracle is not None:
            title += f" ({result.episodes} roads; labels: gap closed)"
        ax.set_title(title, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
        if result.oracle is not None or cond.active_bound_reward is not None:
            ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig

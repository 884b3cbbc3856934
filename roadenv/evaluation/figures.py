"""Figures of an evaluation: metrics against passive, the body-acceleration PSD, the
comfort / tyre-load trade-off (against passive, or in MORoadRide-v0's objectives), and
the reward per step against the oracle and the active limit.

Built on ``matplotlib.figure.Figure`` (no pyplot and no backend set: saving a Figure
renders with Agg); the caller writes them (``roadenv.evaluation.report.save`` does so
atomically).
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

from roadenv.evaluation.results import ConditionResult, EvaluationResult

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

    Error bars are the paired 95 % interval of the change against passive on the same
    roads, as the tables test it (a seed group: the bootstrap interval over its runs and
    the roads; :meth:`~roadenv.evaluation.results.ConditionResult.change_ci95`).
    ``mean_reward`` is shown as the change of the cost (minus the reward), so that lower
    is better for every bar.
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
                ci_lo, ci_hi = _change_interval(cond, agent, m, result.reference)
                below, above = st.vs_passive_pct - ci_lo, ci_hi - st.vs_passive_pct
                if sign < 0.0:
                    below, above = above, below
                vals.append(v)
                lo.append(below if np.isfinite(below) else 0.0)
                hi.append(above if np.isfinite(above) else 0.0)
            ax.bar(
                x + (j - (len(agents) - 1) / 2) * width,
                vals,
                width,
                yerr=[lo, hi],
                label=result.display_name(agent),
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


def _change_interval(
    cond: ConditionResult, agent: str, metric: str, reference: str
) -> tuple[float, float]:
    """The paired 95 % interval [%] of ``agent``'s change of ``metric`` against the
    reference (:meth:`ConditionResult.change_ci95`); NaN for the reference itself."""
    ci = cond.change_ci95(agent, metric, reference)
    return (np.nan, np.nan) if ci is None else ci


def plot_psd(result: EvaluationResult) -> Figure:
    """Welch PSD of the heave acceleration at the c.o.g. per agent, one panel per condition
    (a seed group: the mean of its runs' PSDs)."""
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
                label=result.display_name(agent),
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


#: Axes of :func:`plot_comfort_vs_tyre`: space -> (x metric, y metric, x label, y label).
TRADE_OFF_SPACES: dict[str, tuple[str, str, str, str]] = {
    "relative": (
        "tire_load_rel_rms",
        "body_acc_weighted_rms",
        "RMS dynamic tyre load vs passive [%]",
        "Wk-weighted RMS body acc vs passive [%]",
    ),
    "objectives": (
        "objective_tyre",
        "objective_comfort",
        "tyre-load objective [1/step]: mean (F_dyn / F_static)² / tyre_ref²",
        "comfort objective [1/step]: mean (a_w / comfort_ref)²",
    ),
}
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "h")


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the points not dominated in both coordinates (lower is better), by x.

    A point is dominated when another is at least as low in both and lower in one.
    """
    idx = [
        i
        for i, (x, y) in enumerate(points)
        if not any(
            (u <= x and v <= y) and (u < x or v < y) for j, (u, v) in enumerate(points) if j != i
        )
    ]
    return sorted(idx, key=lambda i: points[i])


def plot_comfort_vs_tyre(result: EvaluationResult, space: str = "relative") -> Figure:
    """The ride-comfort / road-holding trade-off: one point per agent, one panel per condition.

    Every agent of the result is placed, whatever it is (a classical law, a trained
    policy, an oracle): colour and marker by its position in ``result.agents``.

    ``space="relative"``: x the RMS dynamic tyre load (mean of the four corners,
    relative to the static load) against passive [%], y the Wk-weighted RMS body
    acceleration against passive [%]; error bars are the paired 95 % intervals of the
    changes against passive on the same roads, as the tables test them (a seed group:
    the bootstrap interval over its runs and the roads;
    :meth:`~roadenv.evaluation.results.ConditionResult.change_ci95`); passive, at the
    origin by definition, has none.

    ``space="objectives"``: MORoadRide-v0's tyre-load (x) and comfort (y) objectives,
    the reward's terms before their weights, per step (``objective_*`` metrics), with
    95 % confidence intervals; the agents on the Pareto front of the two (none better
    in both) are joined by a line; both axes are logarithmic. Lower left is better on
    both, in either space.
    """
    if space not in TRADE_OFF_SPACES:
        raise ValueError(f"space must be one of {', '.join(TRADE_OFF_SPACES)}, got {space!r}")
    xm, ym, xlabel, ylabel = TRADE_OFF_SPACES[space]
    relative = space == "relative"
    n_cond = len(result.conditions)
    fig = Figure(figsize=(6.4, 4.4 * n_cond))
    axes = fig.subplots(n_cond, 1, squeeze=False)[:, 0]
    cmap = matplotlib.colormaps["tab10"]
    for ax, cond in zip(axes, result.conditions, strict=True):
        placed: list[tuple[float, float]] = []
        names: list[str] = []
        for k, agent in enumerate(result.agents):
            sx, sy = cond.stats[agent][xm], cond.stats[agent][ym]
            is_ref = agent == result.reference
            if relative:
                x, y = sx.vs_passive_pct, sy.vs_passive_pct
                cx = _change_interval(cond, agent, xm, result.reference)
                cy = _change_interval(cond, agent, ym, result.reference)
            else:
                x, y = sx.mean, sy.mean
                cx, cy = cond.mean_ci95(agent, xm), cond.mean_ci95(agent, ym)
            if not (np.isfinite(x) and np.isfinite(y)):
                continue
            ex = None if relative and is_ref else [[x - cx[0]], [cx[1] - x]]
            ey = None if relative and is_ref else [[y - cy[0]], [cy[1] - y]]
            color = "k" if is_ref else cmap(k % 10)
            marker = _MARKERS[(k // 10) % len(_MARKERS)] if not is_ref else "o"
            ax.errorbar(
                x, y, xerr=ex, yerr=ey, fmt=marker, ms=5, color=color, capsize=2, lw=0.8,
                label=result.display_name(agent),
            )  # fmt: skip
            ax.annotate(result.display_name(agent), (x, y), xytext=(4, 4),
                        textcoords="offset points", fontsize=7)  # fmt: skip
            placed.append((float(x), float(y)))
            names.append(agent)
        if relative:
            ax.axhline(0.0, color="0.6", lw=0.8)
            ax.axvline(0.0, color="0.6", lw=0.8)
        elif placed:
            # Squared normalised RMS values: a law that doubles an RMS quadruples its
            # objective, so log axes keep the good agents apart from the bad.
            ax.set_xscale("log")
            ax.set_yscale("log")
            for axis in (ax.xaxis, ax.yaxis):
                axis.set_major_locator(LogLocator(subs=(1.0, 1.5, 2.0, 3.0, 5.0, 7.0)))
                axis.set_major_formatter(FormatStrFormatter("%g"))
                axis.set_minor_formatter(NullFormatter())
            front = pareto_front(placed)
            ax.plot(
                [placed[i][0] for i in front],
                [placed[i][1] for i in front],
                "-",
                color="0.5",
                lw=0.9,
                zorder=0,
                label="Pareto front",
            )
        ax.set_xlabel(xlabel, fontsize=8 if not relative else None)
        ax.set_ylabel(ylabel, fontsize=8 if not relative else None)
        what = "Comfort against road holding" if relative else "MORoadRide-v0 objectives"
        ax.set_title(f"{what}, {cond.road_title}, {cond.speed_kmh:g} km/h", fontsize=9)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_reward_per_step(result: EvaluationResult) -> Figure:
    """Mean reward per step of every agent, one panel per condition, higher is better.

    One point per agent with the 95 % confidence interval of its mean (passive in
    black; a seed group at the mean over its runs, with the bootstrap interval over its
    runs and the roads, and each run's mean as a tick beside it), labelled with its gap closed when the evaluation has an
    oracle; the oracle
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
            ci = cond.mean_ci95(agent, "mean_reward")
            err = [[st.mean - ci[0]], [ci[1] - st.mean]]
            if not np.all(np.isfinite(err)):
                err = [[0.0], [0.0]]
            ref = agent == result.reference
            color = "k" if ref else cmap(result.agents.index(agent) % 10)
            ax.errorbar(xi, st.mean, yerr=err, fmt="o", ms=5, color=color, capsize=3, lw=0.9)
            runs = cond.seed_runs.get(agent, {})
            if runs:  # each run's mean beside the group's
                per_run = [float(np.mean(per["mean_reward"])) for per in runs.values()]
                ax.plot(np.full(len(per_run), xi + 0.12), per_run, "_", ms=7, color=color, mew=1.0)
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
        ax.set_xticks(np.arange(len(agents)), [result.display_name(a) for a in agents],
                      rotation=30, ha="right", fontsize=8)  # fmt: skip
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

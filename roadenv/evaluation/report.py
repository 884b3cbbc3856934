"""Outputs of an evaluation: markdown tables, CSV, JSON and figures, all written atomically.

JSON layout::

    {"episodes": N, "seed": S, "seeds": [S, S + N - 1], "env_options": {...},
     "agents": {AGENT: {"class", "gains", "env_options"}},
     "metrics": {METRIC: {"unit", "definition"}},
     "conditions": [{"road_class": "C", "speed_kmh": 70.0, "roads_match": true,
                     "active_bound_reward": R or null,
                     "oracle": {"warm_start", "maxiter", "seeds", "mean_reward",
                                "warm_start_mean_reward", "seconds", "iterations",
                                "evaluations", "seconds_per_road"} or null,
                     "agents": {AGENT: {METRIC: {"mean", "ci95": [lo, hi],
                                                 "vs_passive_pct", "p_value"},
                                        "gap_closed": G or null}}}],
     "summary": {AGENT: {"C 70 km/h": {"body_acc_weighted_rms_vs_passive_pct", "mean_reward"}}}}

``gap_closed`` is ``(R_agent - R_passive) / (R_oracle - R_passive)``, R the mean reward
per step (null without an oracle); ``active_bound_reward`` the active limit (null when
no function for it was given to ``evaluate``). With an oracle, :func:`save` also writes
its commands, ``oracle_actions.npz``. Non-finite numbers (a CI from one episode, a
change against a zero reference) are null.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
from pathlib import Path
from typing import Any

from roadenv._io import atomic_path, atomic_write_text
from roadenv.evaluation.figures import (
    pareto_front,
    plot_comfort_vs_tyre,
    plot_metrics_vs_passive,
    plot_psd,
    plot_reward_per_step,
)
from roadenv.evaluation.oracle import oracle_actions, save_actions
from roadenv.evaluation.results import ConditionResult, EvaluationResult
from roadenv.evaluation.rollout import METRICS, OBJECTIVE_METRICS

#: Columns of the markdown table: metric -> (header, display scale).
TABLE_COLUMNS: dict[str, tuple[str, float]] = {
    "body_acc_weighted_rms": ("Wk RMS [m/s²]", 1.0),
    "vdv": ("VDV [m/s^1.75]", 1.0),
    "body_acc_max": ("peak acc [m/s²]", 1.0),
    "roll_rms": ("roll RMS [mrad]", 1e3),
    "pitch_rms": ("pitch RMS [mrad]", 1e3),
    "tire_load_rel_rms": ("tyre load RMS [-]", 1.0),
    "tire_load_loss_max": ("peak tyre-load loss [-]", 1.0),
    "deflection_rms": ("defl. RMS [mm]", 1e3),
    "bump_contacts": ("bump contacts", 1.0),
    "damper_energy": ("damper energy [kJ]", 1e-3),
    "mean_reward": ("reward/step", 1.0),
    "terminated": ("terminated", 1.0),
}
#: Significance level marked in the tables.
ALPHA = 0.05
#: Files :func:`save` writes (figures only with ``plots=True``).
RESULT_FILES = ("results.md", "results.csv", "results.json", "episodes.csv")
FIGURE_FILES = (
    "metrics_vs_passive.png",
    "body_acc_psd.png",
    "comfort_vs_tyre.png",
    "reward_per_step.png",
)
#: The oracle's commands (with an oracle in the evaluation).
ORACLE_ACTIONS_FILE = "oracle_actions.npz"
#: Files ``save(..., objectives=True)`` adds (the figure only with ``plots=True``).
OBJECTIVE_FILES = ("objectives.md", "objectives.csv", "objectives_comfort_vs_tyre.png")


def _f(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _jsonable(x: Any) -> Any:
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _jsonable(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if hasattr(x, "tolist"):
        return x.tolist()
    if isinstance(x, float):
        return _f(x)
    if isinstance(x, (int, str, bool)) or x is None:
        return x
    return str(x)


def summary(result: EvaluationResult) -> dict[str, dict[str, dict[str, float | None]]]:
    """agent -> condition label -> weighted-RMS change vs passive [%] and mean reward."""
    out: dict[str, dict[str, dict[str, float | None]]] = {}
    for name in result.agents:
        out[name] = {}
        for c in result.conditions:
            s = c.stats[name]
            out[name][c.label] = {
                "body_acc_weighted_rms_vs_passive_pct": _f(
                    s["body_acc_weighted_rms"].vs_passive_pct
                ),
                "mean_reward": _f(s["mean_reward"].mean),
            }
    return out


def oracle_record(result: EvaluationResult, c: ConditionResult) -> dict[str, Any] | None:
    """The oracle's cost and rewards on each road of condition ``c`` (None without it)."""
    if result.oracle is None or not c.oracle:
        return None
    runs = c.oracle
    seconds = [r.seconds for r in runs]
    return {
        **_jsonable(result.agent_info[result.oracle]["gains"]),
        "seeds": [r.seed for r in runs],
        "mean_reward": [_f(r.mean_reward) for r in runs],
        "warm_start_mean_reward": [_f(r.warm_start_mean_reward) for r in runs],
        "seconds": seconds,
        "iterations": [r.iterations for r in runs],
        "evaluations": [r.evaluations for r in runs],
        "seconds_per_road": _f(sum(seconds) / len(seconds)),
    }


def to_dict(result: EvaluationResult) -> dict[str, Any]:
    """The JSON document (see the module docstring)."""
    return {
        "episodes": result.episodes,
        "seed": result.seed,
        "seeds": [result.seed, result.seed + result.episodes - 1],
        "reference": result.reference,
        "env_options": _jsonable(result.env_options),
        "agents": _jsonable(result.agent_info),
        "metrics": {m: {"unit": u, "definition": d} for m, (u, d) in METRICS.items()},
        "conditions": [
            {
                "road_class": c.road_class,
                "speed_kmh": c.speed_kmh,
                "roads_match": c.roads_match,
                "active_bound_reward": _f(c.active_bound_reward),
                "oracle": oracle_record(result, c),
                "agents": {
                    name: {
                        **{m: st.to_dict() for m, st in c.stats[name].items()},
                        "gap_closed": _f(result.gap_closed(i, name)),
                    }
                    for name in result.agents
                },
            }
            for i, c in enumerate(result.conditions)
        ],
        "summary": summary(result),
    }


def to_json(result: EvaluationResult) -> str:
    return json.dumps(to_dict(result), indent=2, allow_nan=False) + "\n"


def _num(x: float) -> str:
    if not math.isfinite(x):
        return "-"
    if x == 0.0:
        return "0"
    if abs(x) >= 100:
        return f"{x:.0f}"
    return f"{x:.3g}" if abs(x) < 1 else f"{x:.3f}".rstrip("0").rstrip(".")


def _cell(result: EvaluationResult, st: Any, scale: float, is_ref: bool) -> str:
    text = _num(st.mean * scale)
    if is_ref or not math.isfinite(st.vs_passive_pct):
        return text
    star = "*" if st.p_value is not None and st.p_value < ALPHA else ""
    return f"{text} ({st.vs_passive_pct:+.1f} %{star})"


def condition_markdown(result: EvaluationResult, index: int) -> str:
    """The markdown table of one condition."""
    c = result.conditions[index]
    gap = result.oracle is not None
    headers = [h for h, _ in TABLE_COLUMNS.values()] + (["gap closed"] if gap else [])
    lines = [
        f"### {c.road_heading}, {c.speed_kmh:g} km/h",
        "",
        f"{result.episodes} episodes per agent (road seeds {result.seed}..{result.seed + result.episodes - 1}, "
        "the same roads for every agent); mean, with the change against passive in % "
        f"(* p < {ALPHA:g}, paired t-test).",
        "",
        "| agent | " + " | ".join(headers) + " |",
        "|---|" + "---:|" * len(headers),
    ]
    for name in result.agents:
        cells = [
            _cell(result, c.stats[name][m], scale, name == result.reference)
            for m, (_, scale) in TABLE_COLUMNS.items()
        ]
        if gap:
            g = result.gap_closed(index, name)
            cells.append("-" if g is None or not math.isfinite(g) else f"{g:.3f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", _bounds_markdown(result, c)]
    if not c.roads_match:
        lines += ["", "Warning: the agents did not all drive the same roads."]
    return "\n".join(lines) + "\n"


def _bounds_markdown(result: EvaluationResult, c: ConditionResult) -> str:
    """The oracle's definition and cost, and the active limit, of one condition."""
    parts = []
    rec = oracle_record(result, c)
    if rec is not None:
        parts.append(
            f"gap closed = (R - R_passive) / (R_oracle - R_passive), R the mean reward per "
            f"step; {result.oracle} = the non-causal semi-active optimum on each road "
            f"(L-BFGS-B from {rec['warm_start']}'s commands, at most {rec['maxiter']} "
            f"iterations), {rec['seconds_per_road']:.1f} s per road."
        )
    bound = c.active_bound_reward
    parts.append(
        "Active limit (optimal active control, linear model): "
        + ("not computed." if bound is None else f"{bound:.3f} reward/step.")
    )
    return " ".join(parts)


def summary_markdown(result: EvaluationResult) -> str:
    """Agents x conditions: weighted-RMS change vs passive and mean reward per step."""
    labels = [c.label for c in result.conditions]
    lines = [
        "### Summary: Wk-weighted RMS body acceleration vs passive [%] / mean reward per step",
        "",
        "| agent | " + " | ".join(labels) + " |",
        "|---|" + "---:|" * len(labels),
    ]
    for name in result.agents:
        cells = []
        for c in result.conditions:
            s = c.stats[name]
            pct = s["body_acc_weighted_rms"].vs_passive_pct
            pct_txt = "0 (ref.)" if name == result.reference else f"{pct:+.1f} %"
            cells.append(f"{pct_txt} / {s['mean_reward'].mean:.3f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def to_markdown(result: EvaluationResult) -> str:
    """One table per condition, then (with several conditions) the summary table."""
    parts = [condition_markdown(result, i) for i in range(len(result.conditions))]
    if len(result.conditions) > 1:
        parts.append(summary_markdown(result))
    return "\n".join(parts)


def to_csv(result: EvaluationResult) -> str:
    """Long-format aggregate table: one row per condition, agent and metric."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "road_class",
            "speed_kmh",
            "agent",
            "metric",
            "unit",
            "mean",
            "ci95_lo",
            "ci95_hi",
            "vs_passive_pct",
            "p_value",
            "episodes",
        ]
    )

    def g(x: float | None) -> str:
        return "" if x is None or not math.isfinite(x) else repr(float(x))

    for c in result.conditions:
        for name in result.agents:
            for m, st in c.stats[name].items():
                w.writerow(
                    [
                        c.road_class,
                        f"{c.speed_kmh:g}",
                        name,
                        m,
                        METRICS[m][0],
                        g(st.mean),
                        g(st.ci95[0]),
                        g(st.ci95[1]),
                        g(st.vs_passive_pct),
                        g(st.p_value),
                        result.episodes,
                    ]
                )
    return buf.getvalue()


def episodes_csv(result: EvaluationResult) -> str:
    """Per-episode values: one row per condition, agent and episode (road seed)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = list(METRICS)
    w.writerow(["road_class", "speed_kmh", "agent", "episode", "seed", *names])
    for c in result.conditions:
        for agent in result.agents:
            per = c.per_episode[agent]
            for i in range(result.episodes):
                w.writerow(
                    [
                        c.road_class,
                        f"{c.speed_kmh:g}",
                        agent,
                        i,
                        result.seed + i,
                        *(repr(float(per[m][i])) for m in names),
                    ]
                )
    return buf.getvalue()


def objectives_markdown(result: EvaluationResult) -> str:
    """Per condition: every agent's MORoadRide-v0 objectives (mean +- 95 % CI half-width,
    lower is better), and whether it is on the comfort / tyre-load Pareto front."""
    heads = [m.removeprefix("objective_") for m in OBJECTIVE_METRICS]
    parts = []
    for c in result.conditions:
        pts = [
            (c.stats[a]["objective_tyre"].mean, c.stats[a]["objective_comfort"].mean)
            for a in result.agents
        ]
        finite = [i for i, (x, y) in enumerate(pts) if math.isfinite(x) and math.isfinite(y)]
        front = {finite[i] for i in pareto_front([pts[i] for i in finite])}
        lines = [
            f"### Objectives, road class {c.road_class}, {c.speed_kmh:g} km/h",
            "",
            f"MORoadRide-v0's objectives as costs per step (the reward's terms before their "
            f"weights; the vector reward is minus these), mean +- 95 % CI over "
            f"{result.episodes} roads; front: on the comfort / tyre-load Pareto front.",
            "",
            "| agent | " + " | ".join(heads) + " | front |",
            "|---|" + "---:|" * len(heads) + ":---:|",
        ]
        for k, name in enumerate(result.agents):
            cells = []
            for m in OBJECTIVE_METRICS:
                st = c.stats[name][m]
                half = (st.ci95[1] - st.ci95[0]) / 2.0
                cells.append(_num(st.mean) + (f" +- {_num(half)}" if math.isfinite(half) else ""))
            lines.append(f"| {name} | " + " | ".join(cells) + f" | {'yes' if k in front else ''} |")
        parts.append("\n".join(lines) + "\n")
    return "\n".join(parts)


def objectives_csv(result: EvaluationResult) -> str:
    """One row per condition and agent: each objective's mean and 95 % CI."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = [f"{m}{suffix}" for m in OBJECTIVE_METRICS for suffix in ("", "_ci95_lo", "_ci95_hi")]
    w.writerow(["road_class", "speed_kmh", "agent", *cols, "episodes"])

    def g(x: float) -> str:
        return "" if not math.isfinite(x) else repr(float(x))

    for c in result.conditions:
        for name in result.agents:
            row = []
            for m in OBJECTIVE_METRICS:
                st = c.stats[name][m]
                row += [g(st.mean), g(st.ci95[0]), g(st.ci95[1])]
            w.writerow([c.road_class, f"{c.speed_kmh:g}", name, *row, result.episodes])
    return buf.getvalue()


def save(
    result: EvaluationResult, out_dir: str | Path, plots: bool = True, objectives: bool = False
) -> list[Path]:
    """Write :data:`RESULT_FILES` (and :data:`FIGURE_FILES`) into ``out_dir``, each atomically.

    With an oracle in the evaluation, also :data:`ORACLE_ACTIONS_FILE`: one (n_steps, 4)
    float32 array of commands per episode, named ``{road_class}{speed_kmh:g}_{seed}``.
    With ``objectives=True`` also :data:`OBJECTIVE_FILES`: the per-objective table and
    CSV, and every agent on the plane of MORoadRide-v0's comfort and tyre-load
    objectives (with ``plots``).
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out must be a directory, got the file {str(out)!r}")
    texts = {
        "results.md": to_markdown(result),
        "results.csv": to_csv(result),
        "results.json": to_json(result),
        "episodes.csv": episodes_csv(result),
    }
    written: list[Path] = []
    for name, text in texts.items():
        atomic_write_text(out / name, text)
        written.append(out / name)
    if result.oracle is not None:
        arrays: dict[str, Any] = {}
        for c in result.conditions:
            arrays.update(oracle_actions(c.oracle, c.road_class, c.speed_kmh))
        save_actions(out / ORACLE_ACTIONS_FILE, arrays)
        written.append(out / ORACLE_ACTIONS_FILE)
    if objectives:
        for name, text in (
            ("objectives.md", objectives_markdown(result)),
            ("objectives.csv", objectives_csv(result)),
        ):
            atomic_write_text(out / name, text)
            written.append(out / name)
    if plots:
        plotters: list[tuple[str, Any]] = list(
            zip(
                FIGURE_FILES,
                (plot_metrics_vs_passive, plot_psd, plot_comfort_vs_tyre, plot_reward_per_step),
                strict=True,
            )
        )
        if objectives:
            plotters.append(
                (OBJECTIVE_FILES[2], lambda r: plot_comfort_vs_tyre(r, space="objectives"))
            )
        for name, fn in plotters:
            fig = fn(result)
            with atomic_path(out / name) as tmp:
                fig.savefig(tmp, dpi=120)
            written.append(out / name)
    return written

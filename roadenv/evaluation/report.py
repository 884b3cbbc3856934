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

A seed group (several training runs evaluated as one agent,
:class:`~roadenv.evaluation.harness.SeedGroup`) has its metrics on the mean over its
runs on each road, and, under the agent in each condition, the aggregation over runs
(:func:`roadenv.evaluation.aggregate.aggregate_seeds`)::

    "seeds": S, "iqm": {METRIC: IQM}, "ci95_seeds": {METRIC: [lo, hi]},
    "ci95_seeds_mean": {METRIC: [lo, hi]}, "per_seed": {RUN: {METRIC: mean}},
    "reward_versus": {AGENT: {"iqm_pct", "mean_pct", "ci95_pct", "per_seed_pct"}},
    "seed_bootstrap": {"confidence", "n_resamples", "road_resampling", "iqm_convention",
                       "bootstrap_seed"}

``iqm`` is the interquartile mean over runs of each run's mean over the roads,
``ci95_seeds`` its 95 % bootstrap interval (runs and roads resampled), and
``ci95_seeds_mean`` the same interval of the mean over runs, and ``reward_versus``
the % change of the group's mean reward against each single-run agent on the same roads
(positive: better), with its paired interval
(:func:`roadenv.evaluation.harness.seed_group_versus`). In ``results.csv`` the
evaluation's rows then have the columns ``seeds, iqm, iqm_ci95_lo, iqm_ci95_hi``
(empty for a plain agent), and ``episodes.csv`` has one row per run and road of the
group, with a last column ``run``. Without a seed group the tables, CSV and JSON are
as before.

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

import numpy as np

from roadenv._io import atomic_path, atomic_write_text
from roadenv.evaluation.aggregate import SeedAggregate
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
#: How a seed group's intervals were computed (``seed_bootstrap`` in results.json).
SEED_BOOTSTRAP_KEYS = (
    "confidence",
    "n_resamples",
    "road_resampling",
    "iqm_convention",
    "bootstrap_seed",
)
#: Columns results.csv gains when the evaluation has a seed group (empty for plain agents).
SEED_CSV_COLUMNS = ("seeds", "iqm", "iqm_ci95_lo", "iqm_ci95_hi")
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


def seed_group_record(c: ConditionResult, name: str) -> dict[str, Any]:
    """The aggregation over the runs of seed group ``name`` in condition ``c`` (for JSON)."""
    aggs = c.seed_stats[name]
    done = [a for a in aggs.values() if a is not None]
    record: dict[str, Any] = {
        "seeds": len(c.seed_runs[name]),
        "iqm": {m: None if a is None else _f(a.iqm) for m, a in aggs.items()},
        "ci95_seeds": {
            m: [None, None] if a is None else [_f(a.ci95_iqm[0]), _f(a.ci95_iqm[1])]
            for m, a in aggs.items()
        },
        "ci95_seeds_mean": {
            m: [None, None] if a is None else [_f(a.ci95_mean[0]), _f(a.ci95_mean[1])]
            for m, a in aggs.items()
        },
        "per_seed": {
            run: {m: _f(float(np.mean(v))) for m, v in per.items()}
            for run, per in c.seed_runs[name].items()
        },
    }
    versus = c.seed_versus.get(name, {})
    record["reward_versus"] = {
        other: None
        if a is None
        else {
            "iqm_pct": _f(a.iqm),
            "mean_pct": _f(a.mean),
            "ci95_pct": [_f(a.ci95_iqm[0]), _f(a.ci95_iqm[1])],
            "per_seed_pct": [_f(v) for v in a.per_seed],
        }
        for other, a in versus.items()
    }
    if done:
        how = done[0].to_dict()
        record["seed_bootstrap"] = {k: how[k] for k in SEED_BOOTSTRAP_KEYS}
    return record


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
                        **(seed_group_record(c, name) if name in c.seed_runs else {}),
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


def _interval(value: float, ci: tuple[float, float], scale: float) -> str:
    """``value [lo, hi]`` in display units."""
    return f"{_num(value * scale)} [{_num(ci[0] * scale)}, {_num(ci[1] * scale)}]"


def _cell(st: Any, scale: float, is_ref: bool, agg: SeedAggregate | None = None) -> str:
    """A table cell: the mean (a seed group: the IQM over runs [95 % CI]) and the change
    against passive with its significance mark."""
    text = _num(st.mean * scale) if agg is None else _interval(agg.iqm, agg.ci95_iqm, scale)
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
        aggs = c.seed_stats.get(name, {})
        cells = [
            _cell(c.stats[name][m], scale, name == result.reference, aggs.get(m))
            for m, (_, scale) in TABLE_COLUMNS.items()
        ]
        if gap:
            g = result.gap_closed(index, name)
            cells.append("-" if g is None or not math.isfinite(g) else f"{g:.3f}")
        lines.append(f"| {result.display_name(name)} | " + " | ".join(cells) + " |")
    lines += ["", _bounds_markdown(result, c)]
    if not c.roads_match:
        lines += ["", "Warning: the agents did not all drive the same roads."]
    for name in c.seed_runs:
        lines += ["", seed_group_markdown(result, c, name)]
    return "\n".join(lines) + "\n"


def seed_group_markdown(result: EvaluationResult, c: ConditionResult, name: str) -> str:
    """What a seed group's row shows, and the table of its runs in condition ``c``."""
    runs = c.seed_runs[name]
    aggs = c.seed_stats[name]
    done = [a for a in aggs.values() if a is not None]
    how = (
        f"{done[0].n_resamples} resamples of the runs and of one set of roads shared by all runs"
        if done
        else "not computed"
    )
    lines = [
        f"{result.display_name(name)}: {len(runs)} training runs as one agent, each on the "
        f"same roads. Its row shows, per metric, the interquartile mean (IQM) over the runs "
        f"of each run's mean over the roads, with its 95 % bootstrap interval [lo, hi] "
        f"({how}); the change against passive and the test are those of the mean over the "
        "runs on each road (as are the gap closed and the figures). Per run:",
        "",
        "| run | " + " | ".join(h for h, _ in TABLE_COLUMNS.values()) + " |",
        "|---|" + "---:|" * len(TABLE_COLUMNS),
    ]
    for run, per in runs.items():
        cells = [_num(float(np.mean(per[m])) * scale) for m, (_, scale) in TABLE_COLUMNS.items()]
        lines.append(f"| {run} | " + " | ".join(cells) + " |")
    for label, value, ci in (
        ("mean [95 % CI]", "mean", "ci95_mean"),
        ("IQM [95 % CI]", "iqm", "ci95_iqm"),
    ):
        cells = []
        for m, (_, scale) in TABLE_COLUMNS.items():
            a = aggs[m]
            cells.append("-" if a is None else _interval(getattr(a, value), getattr(a, ci), scale))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    versus = {o: a for o, a in c.seed_versus.get(name, {}).items() if a is not None}
    if versus:
        lines += [
            "",
            f"{result.display_name(name)}'s reward against each single-run agent on the same roads: the "
            "change of the mean reward per step in % (positive: better), IQM over the runs "
            "with its 95 % bootstrap interval, paired (each resample draws the runs and "
            "one set of roads for both agents):",
            "",
            "| against | change, IQM [95 % CI] | beats it at 95 % |",
            "|---|---:|---|",
        ]
        for other, a in versus.items():
            iv = f"{a.iqm:+.2f} [{a.ci95_iqm[0]:+.2f}, {a.ci95_iqm[1]:+.2f}] %"
            verdict = "yes" if a.ci95_iqm[0] > 0 else ("no: worse" if a.ci95_iqm[1] < 0 else "no")
            lines.append(f"| {result.display_name(other)} | {iv} | {verdict} |")
    return "\n".join(lines)


def _bounds_markdown(result: EvaluationResult, c: ConditionResult) -> str:
    """The oracle's definition and cost, and the active limit, of one condition."""
    parts = []
    rec = oracle_record(result, c)
    if rec is not None:
        how = (
            f"its commands saved in {rec['saved']}, replayed"
            if "saved" in rec
            else f"L-BFGS-B from {rec['warm_start']}'s commands, at most {rec['maxiter']} "
            f"iterations, {rec['seconds_per_road']:.1f} s per road"
        )
        parts.append(
            f"gap closed = (R - R_passive) / (R_oracle - R_passive), R the mean reward per "
            f"step; {result.oracle} = the non-causal semi-active optimum on each road ({how})."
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
        lines.append(f"| {result.display_name(name)} | " + " | ".join(cells) + " |")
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
            *(SEED_CSV_COLUMNS if result.seed_groups else ()),
        ]
    )

    def g(x: float | None) -> str:
        return "" if x is None or not math.isfinite(x) else repr(float(x))

    for c in result.conditions:
        for name in result.agents:
            for m, st in c.stats[name].items():
                row: list[Any] = [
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
                if result.seed_groups:
                    agg = c.seed_stats.get(name, {}).get(m)
                    row.append(len(c.seed_runs[name]) if name in c.seed_runs else "")
                    if agg is None:
                        row += ["", "", ""]
                    else:
                        row += [g(agg.iqm), g(agg.ci95_iqm[0]), g(agg.ci95_iqm[1])]
                w.writerow(row)
    return buf.getvalue()


def episodes_csv(result: EvaluationResult) -> str:
    """Per-episode values: one row per condition, agent and episode (road seed); a seed
    group has one row per run and episode, the run named in a last column ``run``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = list(METRICS)
    groups = bool(result.seed_groups)
    w.writerow(
        [
            "road_class",
            "speed_kmh",
            "agent",
            "episode",
            "seed",
            *names,
            *(["run"] if groups else []),
        ]
    )
    for c in result.conditions:
        for agent in result.agents:
            drives = (
                c.seed_runs[agent].items() if agent in c.seed_runs else [("", c.per_episode[agent])]
            )
            for run, per in drives:
                for i in range(result.episodes):
                    w.writerow(
                        [
                            c.road_class,
                            f"{c.speed_kmh:g}",
                            agent,
                            i,
                            result.seed + i,
                            *(repr(float(per[m][i])) for m in names),
                            *([run] if groups else []),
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
            lines.append(
                f"| {result.display_name(name)} | "
                + " | ".join(cells)
                + f" | {'yes' if k in front else ''} |"
            )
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

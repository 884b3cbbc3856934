"""The files of a sweep: ``results.csv`` / ``results.json`` (one row per trial),
``summary.md`` / ``summary.json`` (per configuration, the spread over seeds) and the
comfort / tyre-load front (``front.png``). Every file is written atomically.

A row has the columns ``trial``, ``config`` (the configuration's index), ``seed``,
one per swept key (named as in the spec), ``status`` (``ok``, ``stopped`` by the
scheduler, or ``error``), ``node`` (the Ray node id the trial ran on), ``reward``
(mean reward per step), ``comfort_pct`` and ``tyre_pct`` (Wk-weighted RMS body
acceleration and RMS dynamic tyre force against nominal passive dampers, both on the
trial's test roads), then ``val_metric`` (the last validation value of the spec's
metric), ``timesteps``, ``train_seconds``, ``run_dir`` and ``message`` (an error's).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from roadenv._io import atomic_path, atomic_write_text
from roadenv.evaluation.aggregate import SeedAggregate, aggregate_seeds, format_aggregate
from roadenv.sweep.spec import SweepSpec

RESULTS_CSV = "results.csv"
RESULTS_JSON = "results.json"
SUMMARY_MD = "summary.md"
SUMMARY_JSON = "summary.json"
FRONT_PNG = "front.png"
STATUSES = ("ok", "stopped", "error")
HEAD_COLUMNS = ("trial", "config", "seed")
TAIL_COLUMNS = (
    "status",
    "node",
    "reward",
    "comfort_pct",
    "tyre_pct",
    "val_metric",
    "timesteps",
    "train_seconds",
    "run_dir",
    "message",
)
#: Summary metric -> (per-road metric in trial.json, against passive?, label).
SUMMARY_METRICS: dict[str, tuple[str, bool, str]] = {
    "reward": ("mean_reward", False, "reward / step"),
    "comfort_pct": ("body_acc_weighted_rms", True, "Wk RMS vs passive [%]"),
    "tyre_pct": ("tire_force_rms", True, "tyre load RMS vs passive [%]"),
}


def columns(spec: SweepSpec) -> list[str]:
    """The results columns of a sweep of ``spec``."""
    return [*HEAD_COLUMNS, *spec.swept_keys, *TAIL_COLUMNS]


def make_row(
    spec: SweepSpec,
    name: str,
    config: int | None,
    seed: int,
    point: Mapping[str, Any],
    status: str,
    run_dir: str | Path,
    *,
    record: Mapping[str, Any] | None = None,
    node: str | None = None,
    timesteps: int | None = None,
    val_metric: float | None = None,
    message: str | None = None,
) -> dict[str, Any]:
    """One results row (``record``: the trial's ``trial.json`` when it finished)."""
    if status not in STATUSES:
        raise ValueError(f"status must be one of {', '.join(STATUSES)}, got {status!r}")
    rec = dict(record or {})
    row: dict[str, Any] = {"trial": name, "config": config, "seed": seed}
    for key in spec.swept_keys:
        v = point.get(key)
        row[key] = list(v) if isinstance(v, tuple) else v
    row.update(
        status=status,
        node=rec.get("node") or node,
        reward=rec.get("reward") if status == "ok" else None,
        comfort_pct=rec.get("comfort_pct") if status == "ok" else None,
        tyre_pct=rec.get("tyre_pct") if status == "ok" else None,
        val_metric=rec.get("val_metric", val_metric),
        timesteps=rec.get("timesteps", timesteps),
        train_seconds=rec.get("train_seconds"),
        run_dir=str(run_dir),
        message=message if message is not None else rec.get("message"),
    )
    return row


def _csv_cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return ",".join(str(x) for x in v)
    return str(v)


def results_csv(spec: SweepSpec, rows: Sequence[Mapping[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = columns(spec)
    w.writerow(cols)
    for r in rows:
        w.writerow([_csv_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def _json_value(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _json_value(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_value(x) for x in v]
    return v


def write_results(
    out_dir: str | Path, spec: SweepSpec, rows: Sequence[Mapping[str, Any]], **meta: Any
) -> list[Path]:
    """``results.csv`` and ``results.json`` (rows sorted by configuration, seed, name)."""
    out = Path(out_dir)
    ordered = sorted(rows, key=_row_order)
    doc = {
        "spec": spec.source,
        "search": spec.search,
        "scheduler": spec.scheduler,
        "metric": spec.metric,
        "seeds": list(spec.seeds),
        "swept_keys": spec.swept_keys,
        "columns": columns(spec),
        **_json_value(meta),
        "trials": [_json_value(dict(r)) for r in ordered],
    }
    atomic_write_text(out / RESULTS_CSV, results_csv(spec, ordered))
    atomic_write_text(out / RESULTS_JSON, json.dumps(doc, indent=2) + "\n")
    return [out / RESULTS_CSV, out / RESULTS_JSON]


def _row_order(r: Mapping[str, Any]) -> tuple[int, int, str]:
    c = r.get("config")
    return (c if isinstance(c, int) else 10**9, int(r.get("seed") or 0), str(r.get("trial")))


def best_row(spec: SweepSpec, rows: Sequence[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    """The finished trial that is best on the spec's metric (on its test roads)."""
    key = spec.result_field
    ok = [r for r in rows if r.get("status") == "ok" and _is_num(r.get(key))]
    if not ok:
        return None
    sign = 1.0 if spec.metric_mode == "max" else -1.0
    return max(ok, key=lambda r: sign * float(r[key]))


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


# --- the summary over seeds -----------------------------------------------------------
@dataclass(frozen=True)
class ConfigSummary:
    """One configuration over its seeds.

    Attributes:
        config: the configuration index; point: its swept values.
        trials: names of its trials; statuses: their statuses.
        metrics: summary metric -> :class:`SeedAggregate` over the ``ok`` trials
            (absent when none finished, or their test roads differ).
        baselines: law -> (comfort_pct, tyre_pct, reward), means over the ok trials.
    """

    config: int
    point: dict[str, Any]
    trials: tuple[str, ...]
    statuses: tuple[str, ...]
    metrics: dict[str, SeedAggregate]
    baselines: dict[str, tuple[float, float, float]]

    @property
    def n_ok(self) -> int:
        return sum(s == "ok" for s in self.statuses)


def summarize(
    rows: Sequence[Mapping[str, Any]],
    records: Mapping[str, Mapping[str, Any]],
    spec: SweepSpec,
    n_resamples: int = 10_000,
) -> list[ConfigSummary]:
    """Per configuration: the seed aggregation of reward, comfort and tyre load.

    Each metric is aggregated over the configuration's ``ok`` trials (seeds) on their
    per-road values (:func:`roadenv.evaluation.aggregate.aggregate_seeds`: mean, IQM,
    95 % bootstrap intervals resampling seeds and one set of roads shared by them, as
    every trial is scored on the same test roads, ``eval_seed`` and up); comfort and
    tyre load are changes against passive on the same roads, as in ``results.csv``.
    """
    groups: dict[int, list[Mapping[str, Any]]] = {}
    for r in sorted(rows, key=_row_order):
        c = r.get("config")
        if isinstance(c, int):
            groups.setdefault(c, []).append(r)
    out = []
    for c, group in groups.items():
        ok = [records[r["trial"]] for r in group if r["status"] == "ok" and r["trial"] in records]
        metrics: dict[str, SeedAggregate] = {}
        if ok and len({len(rec["per_road"]["policy"]["mean_reward"]) for rec in ok}) == 1:
            for name, (m, relative, _) in SUMMARY_METRICS.items():
                x = np.array([rec["per_road"]["policy"][m] for rec in ok])
                ref = np.array([rec["per_road"]["passive"][m] for rec in ok]) if relative else None
                metrics[name] = aggregate_seeds(
                    x, ref, n_resamples=n_resamples, road_resampling="shared", seed=c
                )
        laws: dict[str, list[tuple[float, float, float]]] = {}
        for rec in ok:
            for law, s in rec.get("baselines", {}).items():
                if all(_is_num(s.get(k)) for k in ("comfort_pct", "tyre_pct", "reward")):
                    laws.setdefault(law, []).append((s["comfort_pct"], s["tyre_pct"], s["reward"]))
        out.append(
            ConfigSummary(
                config=c,
                point={k: group[0].get(k) for k in spec.swept_keys},
                trials=tuple(r["trial"] for r in group),
                statuses=tuple(r["status"] for r in group),
                metrics=metrics,
                baselines={
                    law: tuple(float(np.mean(col)) for col in zip(*v, strict=True))  # type: ignore[misc]
                    for law, v in laws.items()
                },
            )
        )
    return out


def _cell(v: Any) -> str:
    if isinstance(v, list):
        return ",".join(map(str, v))
    return "" if v is None else f"{v:g}" if isinstance(v, float) else str(v)


def summary_markdown(spec: SweepSpec, summaries: Sequence[ConfigSummary]) -> str:
    """The Markdown of ``summary.md``."""
    keys = spec.swept_keys
    lines = [
        f"# Sweep summary: {spec.source}",
        "",
        f"{len(summaries)} configuration(s) x seeds {', '.join(map(str, spec.seeds))}; "
        f"search {spec.search}, scheduler {spec.scheduler}, metric {spec.metric}.",
        "",
        "Per configuration, over its finished (`ok`) seeds: the interquartile mean (IQM; "
        "rliable's convention, `scipy.stats.trim_mean(x, 0.25)`) with its 95 % bootstrap "
        "interval [lo, hi] (seeds resampled, and the test roads of each seed; 10,000 "
        "resamples), then the mean. Comfort (Wk-weighted RMS body acceleration) and tyre "
        "load (RMS dynamic tyre force) are changes against nominal passive dampers on the "
        "same test roads; the reward is the env's default reward per step on the test roads, "
        "whatever weights a trial trained with (the classical laws' tuning reward).",
        "",
    ]
    head = ["config", *keys, "seeds ok"]
    for _, _, label in SUMMARY_METRICS.values():
        head += [f"{label}: IQM [95 % CI]", "mean"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for s in summaries:
        row = [str(s.config), *(_cell(s.point.get(k)) for k in keys), f"{s.n_ok} / {len(s.trials)}"]
        for name in SUMMARY_METRICS:
            agg = s.metrics.get(name)
            if agg is None:
                row += ["n/a", "n/a"]
            else:
                digits = 3
                row += [
                    format_aggregate(agg, digits),
                    f"{agg.mean:+.{digits}g}" if agg.relative else f"{agg.mean:.{digits}g}",
                ]
        lines.append("| " + " | ".join(row) + " |")
    laws: dict[str, list[tuple[float, float, float]]] = {}
    for s in summaries:
        for law, v in s.baselines.items():
            laws.setdefault(law, []).append(v)
    if laws:
        lines += ["", "Classical laws on the same test roads (means over the trials):", ""]
        lines.append(
            "| law | reward / step | Wk RMS vs passive [%] | tyre load RMS vs passive [%] |"
        )
        lines.append("|---|---:|---:|---:|")
        for law, vals in laws.items():
            c, t, r = (float(np.mean(col)) for col in zip(*vals, strict=True))
            lines.append(f"| {law} | {r:.3g} | {c:+.3g} | {t:+.3g} |")
    other = [
        (name, st)
        for s in summaries
        for name, st in zip(s.trials, s.statuses, strict=True)
        if st != "ok"
    ]
    if other:
        lines += [
            "",
            "Trials that did not finish: " + ", ".join(f"{n} ({st})" for n, st in other) + ".",
        ]
    return "\n".join(lines) + "\n"


def write_summary(
    out_dir: str | Path,
    spec: SweepSpec,
    rows: Sequence[Mapping[str, Any]],
    records: Mapping[str, Mapping[str, Any]],
    figure: bool = True,
) -> list[Path]:
    """``summary.md``, ``summary.json`` and (with ``figure``) ``front.png``."""
    out = Path(out_dir)
    summaries = summarize(rows, records, spec)
    doc = {
        "spec": spec.source,
        "configurations": [
            {
                "config": s.config,
                "point": _json_value(s.point),
                "trials": list(s.trials),
                "statuses": list(s.statuses),
                "metrics": {k: _json_value(a.to_dict()) for k, a in s.metrics.items()},
                "baselines": {
                    law: {"comfort_pct": v[0], "tyre_pct": v[1], "reward": v[2]}
                    for law, v in s.baselines.items()
                },
            }
            for s in summaries
        ],
    }
    atomic_write_text(out / SUMMARY_MD, summary_markdown(spec, summaries))
    atomic_write_text(out / SUMMARY_JSON, json.dumps(doc, indent=2) + "\n")
    written = [out / SUMMARY_MD, out / SUMMARY_JSON]
    if figure and any("comfort_pct" in s.metrics for s in summaries):
        from roadenv.sweep.plots import plot_front

        fig = plot_front(spec, summaries)
        with atomic_path(out / FRONT_PNG) as tmp:
            fig.savefig(tmp, dpi=120)
        written.append(out / FRONT_PNG)
    return written

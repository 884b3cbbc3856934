"""The README's benchmark table from ``results/benchmark/results.json``.

    python benchmarks/readme_table.py [results/benchmark/results.json [EXTRA.json ...]]

Prints, per agent, its information and the mean reward per step with the gap closed in
brackets at each condition, then the active limit. Agents evaluated later on the same
roads (``results/benchmark-students/results.json`` by default, when it exists: the
learned students, cheap to evaluate) are added before the oracle, their gap closed
against the main file's passive dampers and oracle; the passive dampers of both files
must pay the same on every road (the same roads, to the bit). ``tests/docs`` checks
that the README holds exactly this table under its marker.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

#: What each agent knows (the README's "information" column).
INFORMATION = {
    "passive": "none",
    "hybrid": "sensors",
    "sh_add": "sensors",
    "lqr": "full state",
    "lqr_kf": "sensors",
    "preview_lqr": "full state, preview",
    "preview_lqr_kf": "sensors, preview",
    "mpc": "full state",
    "preview_mpc": "full state, preview",
    "preview_mpc_kf": "sensors, preview",
    "ppo": "sensors, preview",
    "sac-n30": "sensors, preview",
    "mpc-student": "sensors, preview",
    "mpc-student-general": "sensors, preview, speed",
    "ppo-full": "full state, preview",
    "sac": "full state, preview",
    "oracle": "the whole road",
}
#: How the README names an agent (shipped models by their directory).
LABELS = {
    "ppo": "`models/ppo` (PPO, `ppo-default`)",
    "sac-n30": "`models/sac-n30` (SAC)",
    "mpc-student": "`models/mpc-student` (DAgger)",
    "mpc-student-general": "`models/mpc-student-general` (DAgger, B to D, 40 to 110 km/h)",
    "ppo-full": "`models/ppo-full` (PPO)",
    "sac": "`models/sac` (SAC)",
}
RESULTS = Path(__file__).resolve().parents[1] / "results"
DEFAULT = RESULTS / "benchmark" / "results.json"
EXTRA = RESULTS / "benchmark-students" / "results.json"


def _passive_rewards(doc: dict) -> list[list[float]]:
    from csv import DictReader

    path = Path(doc["_path"]).with_name("episodes.csv")
    with open(path, newline="") as f:
        rows = [r for r in DictReader(f) if r["agent"] == "passive"]
    return [
        [
            float(r["mean_reward"])
            for r in rows
            if (r["road_class"], float(r["speed_kmh"])) == (c["road_class"], c["speed_kmh"])
        ]
        for c in doc["conditions"]
    ]


def _row(name: str, conds: list[dict], gaps: list[float | None]) -> str:
    cells = []
    for c, gap in zip(conds, gaps, strict=True):
        g = "" if gap is None else f" ({gap:.2f})"
        cells.append(f"{c['agents'][name]['mean_reward']['mean']:.3f}{g}")
    return f"| {LABELS.get(name, name)} | {INFORMATION.get(name, '')} | " + " | ".join(cells) + " |"


def table(path: Path = DEFAULT, extras: tuple[Path, ...] | None = None) -> str:
    doc = json.loads(Path(path).read_text())
    doc["_path"] = str(path)
    conds = doc["conditions"]
    if extras is None:
        extras = (EXTRA,) if EXTRA.is_file() else ()
    head = " | ".join(f"{c['road_class']} {c['speed_kmh']:g} km/h" for c in conds)
    lines = [f"| agent | information | {head} |", "|---|---|" + "---:|" * len(conds)]
    for name in doc["agents"]:
        if name == "oracle":
            for extra in extras:
                lines += _extra_rows(doc, Path(extra))
        lines.append(_row(name, conds, [c["agents"][name].get("gap_closed") for c in conds]))
    bound = [c.get("active_bound_reward") for c in conds]
    if all(b is not None for b in bound):
        lines.append(
            "| active limit | full state, preview, any force | "
            + " | ".join(f"{b:.3f}" for b in bound)
            + " |"
        )
    return "\n".join(lines)


def _extra_rows(doc: dict, path: Path) -> list[str]:
    """Rows of the agents of ``path`` (not passive, nor an oracle it replayed), gap closed
    against ``doc``'s oracle."""
    extra = json.loads(path.read_text())
    extra["_path"] = str(path)
    keys = [(c["road_class"], c["speed_kmh"]) for c in doc["conditions"]]
    if [(c["road_class"], c["speed_kmh"]) for c in extra["conditions"]] != keys or (
        extra["seed"], extra["episodes"]) != (doc["seed"], doc["episodes"]):  # fmt: skip
        raise ValueError(f"{path}: not the conditions and roads of the benchmark")
    if _passive_rewards(extra) != _passive_rewards(doc):
        raise ValueError(f"{path}: its passive dampers did not drive the benchmark's roads")
    rows = []
    for name in extra["agents"]:
        if name in ("passive", "oracle"):
            continue
        gaps = []
        for c, e in zip(doc["conditions"], extra["conditions"], strict=True):
            r = e["agents"][name]["mean_reward"]["mean"]
            p = c["agents"]["passive"]["mean_reward"]["mean"]
            o = c["agents"]["oracle"]["mean_reward"]["mean"]
            gaps.append((r - p) / (o - p))
        rows.append(_row(name, extra["conditions"], gaps))
    return rows


if __name__ == "__main__":
    paths = [Path(p) for p in sys.argv[1:]]
    print(table(paths[0], tuple(paths[1:])) if paths else table())

"""The README's benchmark table from ``results/benchmark/results.json``.

    python benchmarks/readme_table.py [results/benchmark/results.json]

Prints, per agent, its information and the mean reward per step with the gap closed in
brackets at each condition, then the active limit. ``tests/docs`` checks that the README
holds exactly this table under its marker.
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
    "ppo-full": "full state, preview",
    "sac": "full state, preview",
    "oracle": "the whole road",
}
#: How the README names an agent (shipped models by their directory).
LABELS = {
    "ppo": "`models/ppo` (PPO, `ppo-default`)",
    "sac-n30": "`models/sac-n30` (SAC)",
    "mpc-student": "`models/mpc-student` (DAgger)",
    "ppo-full": "`models/ppo-full` (PPO)",
    "sac": "`models/sac` (SAC)",
}
DEFAULT = Path(__file__).resolve().parents[1] / "results" / "benchmark" / "results.json"


def table(path: Path = DEFAULT) -> str:
    doc = json.loads(Path(path).read_text())
    conds = doc["conditions"]
    head = " | ".join(f"{c['road_class']} {c['speed_kmh']:g} km/h" for c in conds)
    lines = [f"| agent | information | {head} |", "|---|---|" + "---:|" * len(conds)]
    for name in doc["agents"]:
        cells = []
        for c in conds:
            a = c["agents"][name]
            gap = a.get("gap_closed")
            g = "" if gap is None else f" ({gap:.2f})"
            cells.append(f"{a['mean_reward']['mean']:.3f}{g}")
        label = LABELS.get(name, name)
        lines.append(f"| {label} | {INFORMATION.get(name, '')} | " + " | ".join(cells) + " |")
    bound = [c.get("active_bound_reward") for c in conds]
    if all(b is not None for b in bound):
        lines.append(
            "| active limit | full state, preview, any force | "
            + " | ".join(f"{b:.3f}" for b in bound)
            + " |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT))

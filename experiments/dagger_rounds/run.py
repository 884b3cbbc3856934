"""What each DAgger round of the mpc-student recipe reaches on the 50 test roads.

    python experiments/dagger_rounds/run.py --runs models/mpc-student-seeds \
        --reference results/mpc-student/results.json

For every seed run of the recipe and every round's student (round 0: cloning alone, the
teacher drove; round r: r rounds of DAgger), the student drives the 50 test roads at
C 70 km/h; the gap closed is against the passive dampers and the oracle of the
reference evaluation (the same roads). Labels and wall times come from each run's
``imitation.json``. Writes ``results.json`` and ``results.md`` here.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from agents import load_policy
from roadenv._io import atomic_path
from roadenv.evaluation.rollout import env_for, rollout
from roadenv.training.imitation import IMITATION_JSON, ImitationPreset, Student, write_sb3_run

HERE = Path(__file__).parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", required=True, help="the folder of seed*/ imitation runs")
    ap.add_argument("--reference", required=True, help="an evaluation's results.json (C 70)")
    ap.add_argument("--episodes", type=int, default=50)
    args = ap.parse_args()
    ref = json.loads(Path(args.reference).read_text())["conditions"][0]
    passive = float(ref["agents"]["passive"]["mean_reward"]["mean"])
    oracle = float(np.mean(ref["oracle"]["mean_reward"][: args.episodes]))
    rows = []
    for run in sorted(Path(args.runs).glob("seed*")):
        doc = json.loads((run / IMITATION_JSON).read_text())
        preset = ImitationPreset.from_dict(doc["preset"])
        env = env_for(args.episodes, {"road_class": "C", "speed_kmh": 70.0, **preset.env})
        labels = 0
        seconds = 0.0
        for entry in sorted(doc["rounds"], key=lambda e: e["round"]):
            r = entry["round"]
            labels += entry["labels"]
            seconds += entry["label_seconds"] + entry["fit_seconds"]
            student = Student.load(run / "students" / f"round{r}.npz")
            with tempfile.TemporaryDirectory() as tmp:
                write_sb3_run(Path(tmp), student, preset, int(doc["seed"]))
                policy = load_policy(tmp)
                reward = float(
                    np.mean(rollout(policy, env, 0, record=False).metrics["mean_reward"])
                )
            rows.append({
                "run": run.name, "round": r, "labels": labels, "seconds": seconds,
                "reward": reward, "gap_closed": (reward - passive) / (oracle - passive),
            })  # fmt: skip
            print(rows[-1], flush=True)
    doc = {"passive": passive, "oracle": oracle, "episodes": args.episodes, "rows": rows}
    with atomic_path(HERE / "results.json") as tmp:
        tmp.write_text(json.dumps(doc, indent=2) + "\n")
    lines = [
        f"C 70 km/h, {args.episodes} test roads; passive {passive:.4f}, oracle {oracle:.4f}.",
        "",
        "| method | teacher labels | wall time [s] | reward/step (mean over seeds) | gap closed |",
        "|---|---:|---:|---:|---:|",
    ]
    for r in sorted({row["round"] for row in rows}):
        sel = [row for row in rows if row["round"] == r]
        name = (
            "cloning alone (the teacher drove)"
            if r == 0
            else f"+ {r} DAgger round{'s' if r > 1 else ''}"
        )
        lines.append(
            f"| {name} | {int(np.mean([s['labels'] for s in sel])):,} | "
            f"{np.mean([s['seconds'] for s in sel]):.0f} | "
            f"{np.mean([s['reward'] for s in sel]):.4f} | "
            f"{np.mean([s['gap_closed'] for s in sel]):.3f} "
            f"({min(s['gap_closed'] for s in sel):.3f} to {max(s['gap_closed'] for s in sel):.3f}) |"
        )
    with atomic_path(HERE / "results.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
